"""``panav evaluate``: every episode with the A* baseline, each selector and the oracle.

Paper, EXPERIMENTS, Table II. Each episode runs in :func:`~panav.evaluation.episode.run_episode`
(threads of this process, or Ray tasks: :mod:`.executors`); finished episodes are resumed
from their ``episode.json``. Outputs (``OUTDIR``): ``episodes/<NN>_<area>_<start>_<goal>/``
(see :mod:`.episode`), then ``results.json`` (:class:`~panav.records.Results`),
``results.md``, ``results.csv``, ``leaderboard.csv``, ``results_bars.png`` and ``report.html``.
"""
from __future__ import annotations

import fnmatch
import hashlib
import json
import os
import re
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .. import render
from .._io import (KIND_FILES, _files_below, folder_lock, foreign_files, write_bytes_atomic, write_json_atomic, write_marker,
                   write_text_atomic)
from ..errors import InputError, PanavError, check_number
from ..maps import load_bundle
from ..pipeline import PlanOptions, costmap_for
from ..records import BASELINE, ORACLE, AreaRef, EpisodeResult, Results, read_plan_file
from ..report import write_evaluation_report
from ..selection import RateLimiters
from .episode import Episode, run_episode
from .executors import EXECUTORS, run_on_ray
from .risk import SENSITIVE_TYPES, check_risk_options, sigma_d_default
from .summary import leaderboard_csv, summarise, table_csv, table_markdown


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", text).strip("-")


def map_identity(area: str) -> str:
    """A content hash [hex] of a map folder's maps.npz and scene.json: a rebuilt map is a new map."""
    h = hashlib.sha256()
    for name in ("scene.json", "maps.npz"):
        with open(Path(area) / name, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    return h.hexdigest()


def unique_names(paths: list[str]) -> dict[str, str]:
    """Short labels for map folders: the folder name, with as many parent names as it takes to be unique."""
    parts = {p: Path(p).parts for p in paths}
    out: dict[str, str] = {}
    for p in paths:
        for k in range(1, len(parts[p]) + 1):
            label = "/".join(parts[p][-k:])
            if sum(1 for q in paths if "/".join(parts[q][-k:]) == label) == 1:
                break
        out[p] = label
    return out


def _key(ep: Episode, selectors, opts, sensitive, sigma_d, privacy_weights=(), map_id: str = "") -> str:
    d = {"episode": asdict(ep), "selectors": list(selectors), "opts": repr(opts), "sensitive": list(sensitive),
         "sigma_d": sigma_d, "privacy_weights": list(privacy_weights), "map": map_id}
    return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


@dataclass(frozen=True)
class EvaluationOptions:
    """What ``panav evaluate`` can be told beyond the planning options (:class:`~panav.pipeline.PlanOptions`).

    Attributes
    ----------
    selectors : tuple of str
        The selectors compared (registered names or ``vlm:NAME``), in table order.
    sensitive_types : tuple of str
        Room types of the risk field's sources.
    sigma_d : float
        Scaling factor of the risk field (sigma = mu / sigma_d), dimensionless.
    save_field : bool
        Also write each episode's risk field as ``risk_field.npy`` (float32 (H, W)).
    resume : bool
        Reuse finished episodes whose settings and map are unchanged.
    workers : int
        Episodes evaluated at once (local executor).
    privacy_weights : tuple of float
        lambdas [m per m at exposure 1] at which privacy-path also runs (the sweep in pareto.png).
    executor : str
        ``local`` (threads) or ``ray``.
    ray_address : str or None
        An existing Ray cluster (None: a local Ray instance for the run).
    """

    selectors: tuple[str, ...] = ("shortest", "privacy")
    sensitive_types: tuple[str, ...] = SENSITIVE_TYPES
    sigma_d: float = sigma_d_default
    save_field: bool = False
    resume: bool = True
    workers: int = 2
    privacy_weights: tuple[float, ...] = ()
    executor: str = "local"
    ray_address: str | None = None

    def validate(self, plan: PlanOptions) -> None:
        """InputError naming the first bad option (``plan``: the planning options the selectors run with)."""
        if not self.selectors:
            raise InputError("give at least one selector")
        if len(set(self.selectors)) != len(self.selectors):
            raise InputError("a selector is named twice in --selectors")
        plan.validate(tuple(self.selectors))
        check_risk_options(self.sensitive_types, self.sigma_d)
        check_number("--workers", self.workers, lo=1, hi=256)
        if self.executor not in EXECUTORS:
            raise InputError(f"unknown --executor '{self.executor}'", hint=f"one of {', '.join(EXECUTORS)}")
        from ..selection.registry import max_privacy_weight

        if not all(np.isfinite(v) and 0 <= v <= max_privacy_weight for v in self.privacy_weights):
            raise InputError(f"--privacy-weights must be numbers from 0 to {max_privacy_weight:g}, got "
                             f"{self.privacy_weights}")


def evaluate(episodes: list[Episode], outdir: str | os.PathLike, options: EvaluationOptions | None = None, *,
             plan: PlanOptions | None = None, backend=None, progress=None, area_names: dict[str, str] | None = None,
             limiters: RateLimiters | None = None) -> Results:
    """Run every episode (in parallel threads or Ray tasks), resuming finished ones; write the results.

    Parameters
    ----------
    episodes : list of Episode
    outdir : path-like
        The output folder (created; panav's from then on).
    options : EvaluationOptions, optional
    plan : PlanOptions, optional, keyword-only
        How every episode is planned and its selectors run.
    backend : ChatBackend, optional, keyword-only
        The VLM client of every episode (tests; local executor only).
    progress : callable, optional, keyword-only
        ``progress("episodes", done, total)``.
    area_names : dict, optional, keyword-only
        Labels of the map folders in the tables (default: their shortest unique names).
    limiters : RateLimiters, optional, keyword-only
        The VLM request limits every episode keeps to (None: one set for this run).

    Returns
    -------
    Results
        What ``results.json`` holds.
    """
    ev = options or EvaluationOptions()
    opts = plan or PlanOptions()
    ev.validate(opts)
    if ev.executor == "ray" and backend is not None:
        raise InputError("a backend object cannot be sent to Ray tasks; give the VLM settings instead")
    for area in sorted({e.area for e in episodes}):  # fail early, before any work
        if not all((Path(area) / f).is_file() for f in ("scene.json", "maps.npz")):
            raise InputError(f"episode area is not a map folder: {area}", hint="build it with `panav build ... -o`")
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    with folder_lock(outdir):  # two runs into one folder take turns, whole runs at a time
        return _evaluate(episodes, outdir, ev, opts, backend=backend, progress=progress, area_names=area_names,
                         limiters=limiters)


def _evaluate(episodes, outdir: Path, ev: EvaluationOptions, opts: PlanOptions, *, backend, progress, area_names,
              limiters) -> Results:
    selectors, sensitive_types, sigma_d, save_field = ev.selectors, ev.sensitive_types, ev.sigma_d, ev.save_field
    resume, workers, privacy_weights = ev.resume, ev.workers, tuple(float(v) for v in ev.privacy_weights)
    executor, ray_address = ev.executor, ev.ray_address
    foreign = set(foreign_files(outdir))  # a folder of the user's written into with --force: its files stay theirs
    clash = sorted(f for f in foreign if any(fnmatch.fnmatchcase(f, p) for p in KIND_FILES["evaluation"]))
    if clash:
        raise InputError(f"{outdir} holds files of yours that an evaluation would overwrite: {', '.join(clash[:5])}",
                         hint="give a new folder, or move them")
    owned = set(_files_below(outdir)) - foreign  # the manifest: exactly the files panav wrote, kept up to date
    written_lock = threading.Lock()

    def record(names) -> None:
        with written_lock:
            owned.update(names)
            write_marker(outdir, "evaluation", files=sorted(f for f in owned if (outdir / f).exists()))

    record(())
    bundles: dict[str, object] = {}
    lock = threading.Lock()
    limiters = limiters if limiters is not None else RateLimiters()

    def bundle_of(area):
        """The area's bundle and costmap, loaded and built once for all its episodes."""
        with lock:
            if area not in bundles:
                b = load_bundle(area)
                bundles[area] = (b, costmap_for(b, opts))
            return bundles[area]

    names = {**unique_names(sorted({e.area for e in episodes})), **(area_names or {})}
    identity = {a: map_identity(a) for a in sorted({e.area for e in episodes})}
    keys = [_key(ep, selectors, opts, sensitive_types, sigma_d, privacy_weights, identity[ep.area])
            for ep in episodes]
    run_key = hashlib.sha256("".join(keys).encode()).hexdigest()[:16]
    old = outdir / "results.json"
    if old.is_file():  # results of other settings or maps must never stand beside this run's episodes
        try:
            stale = json.loads(old.read_text()).get("run_key") != run_key
        except ValueError:
            stale = True
        if stale:
            for f in ("results.json", "results.md", "results.csv", "results_bars.png"):
                (outdir / f).unlink(missing_ok=True)
    done = [0]

    def folder_of(i, ep):
        return outdir / "episodes" / _slug(f"{i:02d}_{names.get(ep.area, Path(ep.area).name)}_{ep.start}_{ep.goal}")

    def resumed(i, ep):
        """The saved result of episode i when its settings and map are unchanged, else None."""
        marker = folder_of(i, ep) / "episode.json"
        if resume and marker.is_file():
            try:
                saved = json.loads(marker.read_text())
                if saved.get("key") == keys[i]:
                    read_plan_file(folder_of(i, ep) / "plan.json")  # a damaged episode is computed again
                    return EpisodeResult.from_dict(saved["row"])
            except (ValueError, KeyError, TypeError, RecursionError, InputError):
                return None
        return None

    def finish(i, ep, row, fresh):
        folder = folder_of(i, ep)
        if fresh:
            write_json_atomic(folder / "episode.json", {"key": keys[i], "row": row.to_dict()})
            record(_snapshot(outdir, folder) - foreign)
        return row.with_(plan=str((folder / "plan.json").relative_to(outdir)))

    def one(item):
        i, ep = item
        row = resumed(i, ep)
        fresh = row is None
        if fresh:
            try:
                bundle, costmap = bundle_of(ep.area)
                row = run_episode(ep, bundle, selectors=selectors, opts=opts, outdir=folder_of(i, ep),
                                  sensitive_types=sensitive_types, sigma_d=sigma_d, save_field=save_field,
                                  backend=backend, costmap=costmap, privacy_weights=privacy_weights,
                                  limiters=limiters)
            except BaseException as exc:  # nothing half-written: panav's files of this episode go (it is recomputed);
                _remove_ours(outdir, folder_of(i, ep), foreign)  # the user's files in its folder stay
                if isinstance(exc, PanavError):  # which episode of the file it was, and that the others are kept
                    exc.message = (f"episode {i + 1} of {len(episodes)} ({ep.start} -> {ep.goal} on "
                                   f"{names.get(ep.area, Path(ep.area).name)}): {exc.message}")
                    exc.hint = "; ".join(filter(None, (exc.hint, "fix or drop that episode: the finished ones are kept "
                                                                 "and not computed again")))
                raise
        row = finish(i, ep, row, fresh)
        with lock:
            done[0] += 1
            if progress:
                progress("episodes", done[0], len(episodes))
        return row

    if executor == "ray":
        rows: list = [resumed(i, ep) for i, ep in enumerate(episodes)]
        todo = [i for i, r in enumerate(rows) if r is None]
        jobs = [{"episode": episodes[i], "area": episodes[i].area, "folder": folder_of(i, episodes[i]).resolve(),
                 "selectors": tuple(selectors), "opts": opts, "sensitive_types": tuple(sensitive_types),
                 "sigma_d": sigma_d, "save_field": save_field, "privacy_weights": privacy_weights} for i in todo]
        for i, d in zip(todo, run_on_ray(jobs, address=ray_address, progress=progress) if jobs else []):
            rows[i] = EpisodeResult.from_dict(d)
        rows = [finish(i, ep, r, i in todo) for i, (ep, r) in enumerate(zip(episodes, rows))]
    else:
        with ThreadPoolExecutor(max(1, workers)) as pool:
            rows = list(pool.map(one, enumerate(episodes)))
    rows = [r.with_(area=names.get(r.area, Path(r.area).name)) for r in rows]
    methods = [BASELINE, *selectors, ORACLE]
    summary = summarise(rows, methods)
    results = Results(run_key, {names[a]: AreaRef(a, identity[a]) for a in identity}, tuple(rows), summary,
                      tuple(methods), {"sensitive_types": list(sensitive_types), "sigma_d": sigma_d})
    write_json_atomic(outdir / "results.json", results.to_dict())
    write_text_atomic(outdir / "results.md", table_markdown(summary, methods))
    write_text_atomic(outdir / "results.csv", table_csv(summary, methods))
    write_text_atomic(outdir / "leaderboard.csv", leaderboard_csv(summary.leaderboard))
    areas = list(summary.areas)
    write_bytes_atomic(outdir / "results_bars.png", render.bar_chart_png(
        areas, methods, {a: {m: summary.areas[a][m].p_risk for m in methods} for a in areas},
        {a: {m: summary.areas[a][m].length_m for m in methods} for a in areas}))
    write_evaluation_report(outdir, results)
    record(("results.json", "results.md", "results.csv", "leaderboard.csv", "results_bars.png", "report.html"))
    return results


def _snapshot(outdir: Path, folder: Path) -> set[str]:
    """The files below ``folder`` now (paths relative to ``outdir``)."""
    return {f"{folder.relative_to(outdir).as_posix()}/{f}" for f in _files_below(folder)} if folder.is_dir() else set()


def _remove_ours(outdir: Path, folder: Path, foreign: set[str]) -> None:
    """Remove panav's files of an unfinished episode (everything in ``folder`` but the user's, ``foreign``: paths
    relative to ``outdir``) and the folders left empty; the user's files and folders stay."""
    import contextlib

    for rel in _snapshot(outdir, folder) - foreign:
        p = outdir / rel
        if p.is_file() or p.is_symlink():
            with contextlib.suppress(OSError):
                p.unlink()
    if folder.is_dir():
        for d in sorted((p for p in folder.rglob("*") if p.is_dir()), key=lambda p: len(p.parts), reverse=True):
            if d.relative_to(outdir).as_posix() not in foreign:  # an empty folder of the user's stays
                with contextlib.suppress(OSError):
                    d.rmdir()
        with contextlib.suppress(OSError):
            folder.rmdir()

"""``panav evaluate``: every episode with the A* baseline, each selector and the oracle.

Paper, EXPERIMENTS, Table II: per area, P_risk and distance summed over its episodes,
one row per method. The oracle is the candidate with the lowest P_risk: the best any
selector could do with these candidates.

Outputs (``OUTDIR``): ``episodes/<NN>_<area>_<start>_<goal>/`` with ``plan.json``
(candidates with ``cells`` and ``p_risk``, the baseline's ``p_risk``, every selector's
choice), candidate pictures, ``risk_field.png`` (and ``risk_field.npy`` with
``save_field``), ``episode.json`` (written last: a finished episode is not recomputed);
then ``results.json``, ``results.md``, ``results.csv`` and ``results_bars.png``.
"""
from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import re
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .._io import MARKER, atomic_path, load_structured, write_bytes_atomic, write_json_atomic, write_text_atomic
from ..errors import DataFormatError, InputError
from .results import EpisodeResult, MethodResult, SweepPoint
from .risk import SENSITIVE_TYPES, p_risk, risk_field, sigma_d_default

BASELINE, ORACLE = "astar", "oracle"
choice_threshold = 0.10  # a building "offers a discreet alternative" when the oracle saves at least this share of P_risk


def pareto_front(points: list[tuple[int, float, float]]) -> list[int]:
    """Ids of the (id, distance, P_risk) points that no other point dominates (both <=, one <).

    Sorted by distance; ties in both values keep the lower id only.
    """
    front: list[int] = []
    best = np.inf
    for cid, _, risk in sorted(points, key=lambda p: (p[1], p[2], p[0])):
        if risk < best:
            front.append(cid)
            best = risk
    return front


def choice_of(astar_risk: float, oracle_risk: float) -> float | None:
    """``1 - oracle / A*``: the share of A*'s P_risk that the best candidate avoids (None when A* has none)."""
    return round(1.0 - oracle_risk / astar_risk, 4) if astar_risk > 0 else None


@dataclass(frozen=True)
class Episode:
    """One evaluation episode (``area``: a map folder, absolute or relative to the episodes file)."""

    area: str
    start: str
    goal: str
    instruction: str = ""


def load_episodes(path: str | os.PathLike) -> tuple[list[Episode], Path]:
    """Read ``{"episodes": [{area, start, goal, instruction}]}`` (YAML or JSON).

    Returns the episodes (areas resolved against the file's folder) and that folder.
    """
    path = Path(path)
    data = load_structured(path)
    if not isinstance(data, dict) or not isinstance(data.get("episodes"), list) or not data["episodes"]:
        raise DataFormatError(f"{path}: expected a non-empty 'episodes' list")
    out = []
    for i, e in enumerate(data["episodes"]):
        if not isinstance(e, dict) or not all(k in e for k in ("area", "start", "goal")):
            raise DataFormatError(f"{path}: episode #{i + 1} needs area, start and goal")
        area = Path(str(e["area"]))
        if not area.is_absolute():
            area = (path.parent / area).resolve()
        out.append(Episode(str(area), str(e["start"]), str(e["goal"]), str(e.get("instruction", ""))))
    return out, path.parent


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


def _method(cid, cells_len, length_m, risk, kind: str = "route") -> MethodResult:
    return MethodResult(round(float(risk), 6), int(cells_len), round(float(length_m), 3), cid, kind)


def _vote_stats(sel, vlm_opts) -> dict:
    """One VLM selection's figures for the leaderboard: votes, valid ones, fallback, tokens, latencies [s], cost."""
    votes = sel.record.get("votes", [])
    prompt = sum(int((v.get("usage") or {}).get("prompt_tokens", 0)) for v in votes)
    completion = sum(int((v.get("usage") or {}).get("completion_tokens", 0)) for v in votes)
    cost = None
    if vlm_opts is not None and (vlm_opts.price_per_1k_input_tokens is not None
                                 or vlm_opts.price_per_1k_output_tokens is not None):
        cost = round(prompt / 1000 * (vlm_opts.price_per_1k_input_tokens or 0.0)
                     + completion / 1000 * (vlm_opts.price_per_1k_output_tokens or 0.0), 6)
    return {"votes": len(votes), "valid": sum(1 for v in votes if v.get("valid")),
            "fallback": sel.fallback is not None, "vote_agreement": (sel.record.get("vlm") or {}).get("vote_agreement"),
            "prompt_tokens": prompt, "completion_tokens": completion, "cost": cost,
            "latencies_s": [round(float(v.get("latency_s", 0.0)), 4) for v in votes
                            if v.get("valid") and not v.get("cached")]}


def run_episode(ep: Episode, bundle, *, selectors, opts, outdir: Path, sensitive_types=SENSITIVE_TYPES,
                sigma_d: float = sigma_d_default, save_field: bool = False, backend=None, cache=None,
                costmap=None, privacy_weights: tuple[float, ...] = ()) -> dict:
    """Evaluate one episode; write its folder; return its results row (without ``plan``).

    The oracle chooses among the candidate routes (kind ``route``, the paper's candidates);
    a privacy-path selector's own path is scored like any method and may beat it.
    ``privacy_weights``: lambdas at which ``privacy-path`` also runs, for the curve in
    ``pareto.png`` (rule weights).
    """
    from dataclasses import replace

    from .. import render
    from ..pipeline import plan_candidates, selection_input
    from ..selection import run_selector

    plan, pics = plan_candidates(bundle, ep.start, ep.goal, ep.instruction, opts, costmap=costmap)
    inp = selection_input(plan, bundle, pics.payload, pics.mime, opts, backend=backend, cache=cache, costmap=costmap)
    rooms = bundle.rooms
    ids = {r.name: r.id for r in rooms}
    field = risk_field(bundle.maps.room_id, [r.type for r in rooms], ids[ep.start], ids[ep.goal],
                       sensitive_types=sensitive_types, sigma_d=sigma_d)
    base = plan.baseline
    methods = {BASELINE: _method(None, base.length_cells, base.length_m, p_risk(field.G, base.cells))}
    selections, vlm_stats = {}, {}
    for name in selectors:
        sel = run_selector(name, inp)
        plan = plan.with_selection(sel)
        inp.plan = plan
        c = plan.candidate(sel.selected)
        methods[name] = _method(c.id, c.path.length_cells, c.path.length_m, p_risk(field.G, c.path.cells), c.kind)
        selections[name] = {"selected": sel.selected, "selector": sel.selector, "kind": c.kind,
                            **({"fallback": dict(sel.fallback)} if sel.fallback else {})}
        vlm = sel.record.get("vlm")
        if isinstance(vlm, dict) and "vote_agreement" in vlm:
            selections[name]["vote_agreement"] = vlm["vote_agreement"]
        if c.kind != "route":
            selections[name]["record"] = dict(sel.record)
        if "votes" in sel.record:
            vlm_stats[name] = _vote_stats(sel, inp.options.profiles.get(name[4:]) if name.startswith("vlm:")
                                          else inp.options.vlm)
    risks = {c.id: p_risk(field.G, c.path.cells) for c in plan.candidates}
    routes = plan.routes
    best = min(routes, key=lambda c: (risks[c.id], c.path.length_m, c.id))
    methods[ORACLE] = _method(best.id, best.path.length_cells, best.path.length_m, risks[best.id])
    points = [(c.id, c.path.length_m, risks[c.id]) for c in routes]
    front = pareto_front(points)
    sweep = []
    for lam in privacy_weights:
        s2 = run_selector("privacy-path", replace(inp, options=replace(inp.options, privacy_weight=float(lam))))
        path = s2.candidate.path
        sweep.append({"privacy_weight": float(lam), "length_m": round(path.length_m, 3),
                      "length_cells": path.length_cells, "p_risk": round(p_risk(field.G, path.cells), 6),
                      "rooms": list(path.rooms)})
    outdir.mkdir(parents=True, exist_ok=True)
    marks = {m: (v.length_m, v.p_risk) for m, v in methods.items()}
    curve = [(p["length_m"], p["p_risk"], f"λ={p['privacy_weight']:g}") for p in sweep]
    write_bytes_atomic(outdir / "pareto.png", render.pareto_png(
        points, front, marks, title=f"{Path(ep.area).name}: {ep.start} -> {ep.goal}", curve=curve or None))
    render.save_plan_pictures(plan, bundle.maps, outdir, max_side=opts.max_image_px, room_labels=opts.room_labels,
                              encoded=pics.png)
    chosen = plan.candidate(plan.selected)
    img = render.risk_field_image(field.G, field.domain, [(f"path_{c.id}", c.path.cells) for c in plan.candidates],
                                  chosen=(f"{plan.selector}: path_{chosen.id}", chosen.path.cells),
                                  max_side=opts.max_image_px)
    render.save_png(img, outdir / "risk_field.png", max_side=opts.max_image_px)
    from ..report import field_png

    write_bytes_atomic(outdir / "risk_layer.png", field_png(field.G, field.domain))  # the report's layer
    if save_field:
        with atomic_path(outdir / "risk_field.npy") as tmp:
            with open(tmp, "wb") as fh:
                np.save(fh, field.G.astype(np.float32))
    d = plan.to_dict()
    for c in d["candidates"]:
        c["p_risk"] = round(risks[c["id"]], 6)
    d["baseline_astar"]["p_risk"] = methods[BASELINE].p_risk
    d["selections"] = selections
    d["risk"] = {"sensitive_types": list(sensitive_types), "sigma_d": sigma_d, "sigma_cells": round(field.sigma, 4)}
    d["pareto_front"] = front
    if sweep:
        d["privacy_sweep"] = sweep
    write_json_atomic(outdir / "plan.json", d, indent=None)
    return EpisodeResult(ep.area, ep.start, ep.goal, ep.instruction, methods,
                         choice_of(methods[BASELINE].p_risk, methods[ORACLE].p_risk),
                         tuple((cid, dist, r) for cid, dist, r in points), tuple(front),
                         tuple(SweepPoint(p["privacy_weight"], p["p_risk"], p["length_cells"], p["length_m"])
                               for p in sweep), vlm=vlm_stats)


def evaluate(episodes: list[Episode], outdir: str | os.PathLike, *, selectors=("shortest", "privacy"), opts=None,
             sensitive_types=SENSITIVE_TYPES, sigma_d: float = sigma_d_default, save_field: bool = False,
             resume: bool = True, workers: int = 2, backend=None, progress=None, area_names=None,
             privacy_weights: tuple[float, ...] = (), executor: str = "local", ray_address: str | None = None) -> dict:
    """Run every episode (in parallel threads), resuming finished ones; write the results.

    Returns the content of ``results.json``.
    """
    from ..maps import load_bundle
    from ..pipeline import PlanOptions

    opts = opts or PlanOptions()
    if not selectors:
        raise InputError("give at least one selector")
    if len(set(selectors)) != len(selectors):
        raise InputError("a selector is named twice in --selectors")
    opts.validate(tuple(selectors))
    from ..errors import check_number
    from .risk import check_risk_options

    check_risk_options(sensitive_types, sigma_d)
    check_number("--workers", workers, lo=1, hi=256)
    from .executors import EXECUTORS

    if executor not in EXECUTORS:
        raise InputError(f"unknown --executor '{executor}'", hint=f"one of {', '.join(EXECUTORS)}")
    if executor == "ray" and backend is not None:
        raise InputError("a backend object cannot be sent to Ray tasks; give the VLM settings instead")
    privacy_weights = tuple(float(v) for v in privacy_weights)
    if not all(np.isfinite(v) and v >= 0 for v in privacy_weights):
        raise InputError(f"--privacy-weights must be numbers >= 0, got {privacy_weights}")
    for area in sorted({e.area for e in episodes}):  # fail early, before any work
        if not all((Path(area) / f).is_file() for f in ("scene.json", "maps.npz")):
            raise InputError(f"episode area is not a map folder: {area}", hint="build it with `panav build ... -o`")
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    if not (outdir / MARKER).exists():  # panav's from now on: a rerun may resume and rewrite it
        write_text_atomic(outdir / MARKER, json.dumps({"tool": "panav", "kind": "evaluation"}) + "\n")
    bundles: dict[str, object] = {}
    lock = threading.Lock()

    def bundle_of(area):
        """The area's bundle and costmap, loaded and built once for all its episodes."""
        with lock:
            if area not in bundles:
                from ..pipeline import costmap_for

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
                    return EpisodeResult.from_dict(saved["row"])
            except (ValueError, KeyError, TypeError):
                return None
        return None

    def finish(i, ep, row, fresh):
        folder = folder_of(i, ep)
        if fresh:
            write_json_atomic(folder / "episode.json", {"key": keys[i], "row": row.to_dict()})
        return row.with_(plan=str((folder / "plan.json").relative_to(outdir)))

    def one(item):
        i, ep = item
        row = resumed(i, ep)
        fresh = row is None
        if fresh:
            bundle, costmap = bundle_of(ep.area)
            row = run_episode(ep, bundle, selectors=selectors, opts=opts, outdir=folder_of(i, ep),
                              sensitive_types=sensitive_types, sigma_d=sigma_d, save_field=save_field,
                              backend=backend, costmap=costmap, privacy_weights=privacy_weights)
        row = finish(i, ep, row, fresh)
        with lock:
            done[0] += 1
            if progress:
                progress("episodes", done[0], len(episodes))
        return row

    if executor == "ray":
        from .executors import run_on_ray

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
    results = {"run_key": run_key, "areas": {names[a]: {"path": a, "maps_sha256": identity[a]} for a in identity},
               "episodes": [r.to_dict() for r in rows], "summary": summary, "methods": methods,
               "risk": {"sensitive_types": list(sensitive_types), "sigma_d": sigma_d}}
    write_json_atomic(outdir / "results.json", results)
    write_text_atomic(outdir / "results.md", table_markdown(summary, methods))
    write_text_atomic(outdir / "results.csv", table_csv(summary, methods))
    write_text_atomic(outdir / "leaderboard.csv", leaderboard_csv(summary.get("leaderboard") or []))
    from .. import render

    areas = list(summary["areas"])
    write_bytes_atomic(outdir / "results_bars.png", render.bar_chart_png(
        areas, methods, {a: {m: summary["areas"][a][m]["p_risk"] for m in methods} for a in areas},
        {a: {m: summary["areas"][a][m]["length_cells"] for m in methods} for a in areas}))
    from ..report import write_evaluation_report

    write_evaluation_report(outdir, results)
    return results


def summarise(rows: list[EpisodeResult], methods: list[str]) -> dict:
    """Per area and method: sums of P_risk, cells and metres; ratios to A* and the oracle; choice; agreement.

    Returns results.json's ``summary`` (JSON-shaped: it is written as it is).
    """
    areas: dict[str, dict] = {}
    for r in rows:
        a = areas.setdefault(r.area, {m: {"p_risk": 0.0, "length_cells": 0, "length_m": 0.0, "episodes": 0}
                                      for m in methods})
        for m in methods:
            v = r.methods[m]
            a[m]["p_risk"] += v.p_risk
            a[m]["length_cells"] += v.length_cells
            a[m]["length_m"] += v.length_m
            a[m]["episodes"] += 1
    for a in areas.values():
        base, orc = a[BASELINE], a[ORACLE]
        for m in methods:
            a[m]["p_risk_vs_oracle"] = round(a[m]["p_risk"] / orc["p_risk"], 4) if orc["p_risk"] else None
            a[m]["p_risk"] = round(a[m]["p_risk"], 3)
            a[m]["length_m"] = round(a[m]["length_m"], 2)
            a[m]["p_risk_vs_astar"] = round(a[m]["p_risk"] / base["p_risk"], 4) if base["p_risk"] else None
            a[m]["distance_vs_astar"] = round(a[m]["length_cells"] / base["length_cells"], 4) if base["length_cells"] else None
    sweep: dict[str, dict[float, dict]] = {}
    for r in rows:
        for pt in r.privacy_sweep:
            acc = sweep.setdefault(r.area, {}).setdefault(pt.privacy_weight, {"p_risk": 0.0, "length_cells": 0})
            acc["p_risk"] += pt.p_risk
            acc["length_cells"] += pt.length_cells
    choice = {name: choice_of(a[BASELINE]["p_risk"], a[ORACLE]["p_risk"]) for name, a in areas.items()}
    leaderboard = _leaderboard(rows, [m for m in methods if m not in (BASELINE, ORACLE)])
    out = {"areas": areas, "choice": choice, "leaderboard": leaderboard,
           "discreet_alternative": {name: c is not None and c >= choice_threshold for name, c in choice.items()}}
    if sweep:
        out["privacy_sweep"] = {
            a: [{"privacy_weight": lam, "p_risk": round(v["p_risk"], 3), "length_cells": v["length_cells"],
                 "p_risk_vs_astar": round(v["p_risk"] / areas[a][BASELINE]["p_risk"], 4)
                 if areas[a][BASELINE]["p_risk"] else None,
                 "distance_vs_astar": round(v["length_cells"] / areas[a][BASELINE]["length_cells"], 4)}
                for lam, v in sorted(per.items())] for a, per in sweep.items()}
    for sel in [m for m in methods if m not in (BASELINE, ORACLE)]:
        if any(r.methods[sel].kind != "route" for r in rows):
            continue  # a path of its own (privacy-path): compared by P_risk / oracle, never "agrees"
        agree = [r.methods[sel].path_id == r.methods[ORACLE].path_id for r in rows]
        out.setdefault("oracle_agreement", {})[sel] = round(sum(agree) / len(agree), 4) if agree else None
    return out


def _leaderboard(rows: list[EpisodeResult], selectors: list[str]) -> list[dict]:
    """One row per selector over every episode: P_risk and distance / A*, oracle agreement, and the VLM figures."""
    out = []
    a_r = sum(r.methods[BASELINE].p_risk for r in rows)
    a_d = sum(r.methods[BASELINE].length_cells for r in rows)
    o_r = sum(r.methods[ORACLE].p_risk for r in rows)
    for s in selectors:
        pr = sum(r.methods[s].p_risk for r in rows)
        row = {"selector": s, "episodes": len(rows),
               "p_risk_vs_astar": round(pr / a_r, 4) if a_r else None,
               "p_risk_vs_oracle": round(pr / o_r, 4) if o_r else None,
               "distance_vs_astar": round(sum(r.methods[s].length_cells for r in rows) / a_d, 4) if a_d else None,
               "oracle_agreement": None if any(r.methods[s].kind != "route" for r in rows) else
               round(sum(r.methods[s].path_id == r.methods[ORACLE].path_id for r in rows) / len(rows), 4)}
        stats = [r.vlm[s] for r in rows if s in r.vlm]
        if stats:
            lat = [x for st in stats for x in st["latencies_s"]]
            agree = [st["vote_agreement"] for st in stats if st["vote_agreement"] is not None]
            votes = sum(st["votes"] for st in stats)
            costs = [st["cost"] for st in stats if st["cost"] is not None]
            row.update({"vote_agreement": round(float(np.mean(agree)), 4) if agree else None,
                        "valid_votes": round(sum(st["valid"] for st in stats) / votes, 4) if votes else None,
                        "fallbacks": sum(bool(st["fallback"]) for st in stats),
                        "prompt_tokens": sum(st["prompt_tokens"] for st in stats),
                        "completion_tokens": sum(st["completion_tokens"] for st in stats),
                        "latency_p50_s": round(float(np.percentile(lat, 50)), 3) if lat else None,
                        "latency_p95_s": round(float(np.percentile(lat, 95)), 3) if lat else None,
                        "cost": round(sum(costs), 6) if costs else None})
        out.append(row)
    return out


def table_markdown(summary: dict, methods: list[str]) -> str:
    """The paper's Table II layout: one row per method; per area P_risk and Distance (cells)."""
    areas = list(summary["areas"])
    head = "| Method | " + " | ".join(f"{a} P_risk | {a} Distance" for a in areas) + " |"
    sep = "|---|" + "---:|---:|" * len(areas)
    lines = ["# Results (Table II layout): P_risk and distance [cells], summed over each area's episodes", "",
             head, sep]
    for m in methods:
        cells = []
        for a in areas:
            v = summary["areas"][a][m]
            ratio = "" if m == BASELINE or v["p_risk_vs_astar"] is None else \
                f" ({100 * v['p_risk_vs_astar']:.0f}%)"
            cells.append(f"{v['p_risk']:.3f}{ratio} | {v['length_cells']}")
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    lines += ["", "Percentages: P_risk relative to the A* baseline."]
    if summary.get("choice"):
        lines += ["", f"Choice (1 - oracle / A* P_risk: the share of A*'s exposure the best candidate avoids; "
                  f">= {choice_threshold:.2f} means the building offers a discreet alternative):", ""]
        for a in areas:
            lines.append(f"- {a}: {choice_line(a, summary)}")
    if summary.get("privacy_sweep"):
        lines += ["", "privacy-path along the lambda sweep (P_risk / A*, distance / A*):", ""]
        for a, pts in summary["privacy_sweep"].items():
            lines.append(f"- {a}: " + "; ".join(
                f"λ={p['privacy_weight']:g}: {p['p_risk_vs_astar']:.2f}, {p['distance_vs_astar']:.2f}x"
                for p in pts if p["p_risk_vs_astar"] is not None))
    board = summary.get("leaderboard") or []
    if any("prompt_tokens" in r for r in board):
        lines += ["", "Leaderboard (all episodes):", "",
                  "| selector | P_risk / A* | / oracle | distance / A* | oracle agreement | vote agreement | valid votes | "
                  "fallbacks | prompt tokens | completion tokens | latency p50 [s] | p95 [s] | cost |",
                  "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]

        def f(v, d=2):
            return "–" if v is None else (f"{v:.{d}f}" if isinstance(v, float) else str(v))

        for r in board:
            lines.append(f"| {r['selector']} | {f(r['p_risk_vs_astar'])} | {f(r['p_risk_vs_oracle'])} | "
                         f"{f(r['distance_vs_astar'])} | {f(r['oracle_agreement'])} | {f(r.get('vote_agreement'))} | "
                         f"{f(r.get('valid_votes'))} | {f(r.get('fallbacks'))} | {f(r.get('prompt_tokens'))} | "
                         f"{f(r.get('completion_tokens'))} | {f(r.get('latency_p50_s'), 3)} | "
                         f"{f(r.get('latency_p95_s'), 3)} | {f(r.get('cost'), 4)} |")
    if summary.get("oracle_agreement"):
        lines += ["", "Agreement with the oracle (fraction of episodes choosing the lowest-P_risk candidate): "
                  + ", ".join(f"{k} {v:.2f}" for k, v in summary["oracle_agreement"].items())]
    return "\n".join(lines) + "\n"


def choice_line(area: str, summary: dict) -> str:
    """One sentence: does this area offer a discreet alternative, at what distance."""
    c = summary["choice"].get(area)
    o = summary["areas"][area][ORACLE]
    if c is None:
        return "choice n/a: the A* path has no P_risk, so there is nothing to avoid"
    if c >= choice_threshold:
        return (f"choice {c:.2f}: a discreet alternative exists (best candidate at {100 * (1 - c):.0f}% of A*'s "
                f"P_risk, {o['distance_vs_astar']:.2f}x its distance)")
    return f"choice {c:.2f}: no discreet alternative (every route passes about as many occupied rooms as A*)"


LEADERBOARD_COLUMNS = ("selector", "episodes", "p_risk_vs_astar", "p_risk_vs_oracle", "distance_vs_astar",
                       "oracle_agreement", "vote_agreement", "valid_votes", "fallbacks", "prompt_tokens",
                       "completion_tokens", "latency_p50_s", "latency_p95_s", "cost")


def leaderboard_csv(board: list[dict]) -> str:
    """The leaderboard as CSV: one row per selector (VLM columns empty for the others)."""
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(LEADERBOARD_COLUMNS)
    for r in board:
        w.writerow(["" if r.get(c) is None else r.get(c) for c in LEADERBOARD_COLUMNS])
    return buf.getvalue()


def table_csv(summary: dict, methods: list[str]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["area", "method", "p_risk", "distance_cells", "distance_m", "p_risk_vs_astar", "distance_vs_astar",
                "episodes"])
    for a, per in summary["areas"].items():
        for m in methods:
            v = per[m]
            w.writerow([a, m, v["p_risk"], v["length_cells"], v["length_m"], v["p_risk_vs_astar"],
                        v["distance_vs_astar"], v["episodes"]])
    return buf.getvalue()

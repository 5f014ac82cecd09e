"""One evaluation episode: plan, pictures, every selector, the risk field, the oracle; its folder.

An episode's folder holds ``plan.json`` (version 2: candidates with ``cells`` and ``p_risk``,
the baseline's ``p_risk``, every selector's choice under ``evaluation``), the candidate
pictures, ``pareto.png``, ``risk_field.png``, ``risk_layer.png`` (the report's layer) and,
with ``save_field``, ``risk_field.npy``. The harness (:mod:`.harness`) writes
``episode.json`` after it, so a finished episode is not recomputed.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .. import render
from .._io import atomic_path, load_structured, write_bytes_atomic, write_json_atomic
from ..errors import DataFormatError
from ..pipeline import plan_candidates, selection_input
from ..records import BASELINE, ORACLE, EpisodeResult, EvaluationRecord, MethodResult, SweepPoint, VoteStats
from ..report import field_png
from ..selection import run_selector
from .risk import SENSITIVE_TYPES, p_risk, risk_field, sigma_d_default
from .summary import choice_of, pareto_front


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
        if not isinstance(e["area"], str) or not e["area"].strip():
            raise DataFormatError(f"{path}: episode #{i + 1}: area must name a map folder, got {e['area']!r}"[:200])
        area = Path(str(e["area"]))
        if not area.is_absolute():
            area = (path.parent / area).resolve()
        out.append(Episode(str(area), str(e["start"]), str(e["goal"]), str(e.get("instruction", ""))))
    return out, path.parent


def _method(cid, cells_len, length_m, risk, kind: str = "route") -> MethodResult:
    return MethodResult(round(float(risk), 6), int(cells_len), round(float(length_m), 3), cid, kind)


def _vote_stats(sel, vlm_opts) -> VoteStats:
    """One VLM selection's figures for the leaderboard: votes, valid ones, fallback, tokens, latencies [s], cost."""
    votes = sel.record.get("votes", [])
    prompt = sum(int((v.get("usage") or {}).get("prompt_tokens", 0)) for v in votes)
    completion = sum(int((v.get("usage") or {}).get("completion_tokens", 0)) for v in votes)
    cost = None
    if vlm_opts is not None and (vlm_opts.price_per_1k_input_tokens is not None
                                 or vlm_opts.price_per_1k_output_tokens is not None):
        cost = round(prompt / 1000 * (vlm_opts.price_per_1k_input_tokens or 0.0)
                     + completion / 1000 * (vlm_opts.price_per_1k_output_tokens or 0.0), 6)
    return VoteStats(len(votes), sum(1 for v in votes if v.get("valid")), sel.fallback is not None,
                     (sel.record.get("vlm") or {}).get("vote_agreement"), prompt, completion, cost,
                     tuple(round(float(v.get("latency_s", 0.0)), 4) for v in votes
                           if v.get("valid") and not v.get("cached")))


def run_episode(ep: Episode, bundle, *, selectors, opts, outdir: Path, sensitive_types=SENSITIVE_TYPES,
                sigma_d: float = sigma_d_default, save_field: bool = False, backend=None, cache=None,
                costmap=None, privacy_weights: tuple[float, ...] = (), limiters=None) -> EpisodeResult:
    """Evaluate one episode; write its folder; return its result (without ``plan``).

    The oracle chooses among the candidate routes (kind ``route``, the paper's candidates);
    a privacy-path selector's own path is scored like any method and may beat it.
    ``privacy_weights``: lambdas at which ``privacy-path`` also runs, for the curve in
    ``pareto.png`` (rule weights). ``limiters``: the VLM request limits shared by the run's
    episodes (:class:`~panav.selection.RateLimiters`; None: this episode's own).
    """

    plan, pics = plan_candidates(bundle, ep.start, ep.goal, ep.instruction, opts, costmap=costmap)
    inp = selection_input(plan, bundle, pics.payload, pics.mime, opts, backend=backend, cache=cache, costmap=costmap,
                          limiters=limiters)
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
        inp = inp.with_plan(plan)
        c = plan.candidate(sel.selected)
        methods[name] = _method(c.id, c.path.length_cells, c.path.length_m, p_risk(field.G, c.path.cells), c.kind)
        selections[name] = {"selected": sel.selected, "selector": sel.selector, "kind": c.kind,
                            **({"fallback": dict(sel.fallback)} if sel.fallback else {})}
        vlm = sel.record.get("vlm")
        if isinstance(vlm, dict) and "vote_agreement" in vlm:
            selections[name]["vote_agreement"] = vlm["vote_agreement"]
        if c.kind == "privacy-path":  # a path the selector drew: its record (lambda, budget) goes with it
            selections[name]["record"] = dict(sel.record)
        if "votes" in sel.record:
            vlm_stats[name] = _vote_stats(sel, inp.options.profiles.get(name[4:]) if name.startswith("vlm:")
                                          else inp.options.vlm)
    risks = {c.id: p_risk(field.G, c.path.cells) for c in plan.candidates}
    routes = plan.routes
    best = min(routes, key=lambda c: (risks[c.id], c.path.length_m, c.id))
    methods[ORACLE] = _method(best.id, best.path.length_cells, best.path.length_m, risks[best.id], best.kind)
    points = [(c.id, c.path.length_m, risks[c.id]) for c in routes]
    front = pareto_front(points)
    sweep = []
    for lam in privacy_weights:
        s2 = run_selector("privacy-path", replace(inp, options=replace(inp.options, privacy_weight=float(lam), max_detour=None)))
        path = s2.candidate.path
        sweep.append({"privacy_weight": float(lam), "length_m": round(path.length_m, 3),
                      "length_cells": path.length_cells, "p_risk": round(p_risk(field.G, path.cells), 6),
                      "rooms": list(path.rooms)})
    outdir.mkdir(parents=True, exist_ok=True)
    marks = {m: (v.length_m, v.p_risk) for m, v in methods.items()}
    curve = [(p["length_m"], p["p_risk"], f"λ={p['privacy_weight']:g}") for p in sweep]
    budget = None
    rec = next((s["record"]["privacy_path"] for s in selections.values()
                if isinstance(s.get("record", {}).get("privacy_path"), dict)
                and s["record"]["privacy_path"].get("shortest_length_m")), None)
    if opts.detour_budget is not None and (rec or opts.max_detour is not None):
        # the budget line (privacy-path ran within it, or it was asked for): R x the shortest feasible path
        shortest = rec["shortest_length_m"] if rec else base.length_m
        budget = (float(opts.detour_budget), float(opts.detour_budget) * float(shortest))
    write_bytes_atomic(outdir / "pareto.png", render.pareto_png(
        points, front, marks, title=f"{Path(ep.area).name}: {ep.start} -> {ep.goal}", curve=curve or None,
        budget=budget))
    render.save_plan_pictures(plan, bundle.maps, outdir, max_side=opts.max_image_px, room_labels=opts.room_labels,
                              encoded=pics.png)
    chosen = plan.candidate(plan.selected)
    img = render.risk_field_image(field.G, field.domain, [(f"path_{c.id}", c.path.cells) for c in plan.candidates],
                                  chosen=(f"{plan.selector}: path_{chosen.id}", chosen.path.cells),
                                  max_side=opts.max_image_px)
    render.save_png(img, outdir / "risk_field.png", max_side=opts.max_image_px)
    write_bytes_atomic(outdir / "risk_layer.png", field_png(field.G, field.domain))  # the report's layer
    if save_field:
        with atomic_path(outdir / "risk_field.npy") as tmp:
            with open(tmp, "wb") as fh:
                np.save(fh, field.G.astype(np.float32))
    evaluation = EvaluationRecord(selections, {"sensitive_types": list(sensitive_types), "sigma_d": sigma_d,
                                               "sigma_cells": round(field.sigma, 4)}, tuple(front), tuple(sweep))
    write_json_atomic(outdir / "plan.json", evaluated_plan_dict(plan, risks, methods[BASELINE].p_risk, evaluation),
                      indent=None)
    return EpisodeResult(ep.area, ep.start, ep.goal, ep.instruction, methods,
                         choice_of(methods[BASELINE].p_risk, methods[ORACLE].p_risk),
                         tuple((cid, dist, r) for cid, dist, r in points), tuple(front),
                         tuple(SweepPoint(p["privacy_weight"], p["p_risk"], p["length_cells"], p["length_m"])
                               for p in sweep), vlm=vlm_stats)


def evaluated_plan_dict(plan, risks: dict[int, float], baseline_p_risk: float, evaluation: EvaluationRecord) -> dict:
    """An episode's plan.json (version 2): the plan, each candidate's and the baseline's P_risk, and the
    evaluation's record under ``evaluation``."""
    d = plan.to_dict()
    for c in d["candidates"]:
        c["p_risk"] = round(risks[c["id"]], 6)
    d["baseline_astar"]["p_risk"] = baseline_p_risk
    d["evaluation"] = evaluation.to_dict()
    return d

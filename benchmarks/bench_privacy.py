"""Issue 9: the privacy benchmark. Every archetype x 5 seeds x 3 episodes (the paper's:
office to the farthest office, conference room and WC), the same room program for
every archetype (S3DIS Area_3's 21 rooms by type), so that only the floor plan differs.

Per archetype and selector: P_risk relative to A* and to the oracle (ratios of sums over
the 15 episodes, as Table II sums per area), distance relative to A*, and the share of
episodes where the selector picks the oracle's candidate; per archetype the choice
(1 - oracle / A*). A report, not a test: no thresholds.
"""
from __future__ import annotations

import multiprocessing as mp
import os
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from common import Result

ARCHETYPES = ("double-loaded", "core", "wings", "ring")
SEEDS = range(5)
PRESET = "area3"
SPACING_M = 0.05  # [m] surface point spacing (coarser than the demo's 0.04 m, same maps)
SWEEP = (0.0, 0.5, 1.0, 2.0, 4.0, 8.0)  # privacy-path's lambda [m of detour per m at exposure 1]
BUDGETS = (1.2, 1.5, 1.8, 2.0, 2.5, 3.0)  # privacy-path's --max-detour R (issue 20)
RANGES_M = (1.5, 2.0, 3.0)  # [m] exposure ranges whose rank agreement with P_risk is measured (issue 20, part 4)
FRONTIER = 4  # --frontier: privacy-frontier paths added to the candidates (issue 20)


def selectors() -> tuple[str, ...]:
    from panav.selection import selector_names

    return tuple(s for s in selector_names() if s != "vlm" and not s.endswith("-vlm"))


def _one(args) -> list[dict]:
    archetype, seed, tmp = args
    from panav.evaluation import EvaluationOptions, evaluate, load_episodes
    from panav.pipeline import build_bundle, write_bundle
    from panav.synth import synthesize

    root = Path(tmp) / f"{archetype}_{seed}"
    w = synthesize(root, preset=PRESET, archetype=archetype, seed=seed, spacing_m=SPACING_M, area="Area_1")
    write_bundle(build_bundle(w["s3dis"]), root / "maps" / "Area_1")
    eps = load_episodes(w["episodes"])[0]
    res = evaluate(eps, root / "ev", EvaluationOptions(selectors=selectors(), resume=False, workers=1,
                                                       privacy_weights=SWEEP))
    rows = [{"archetype": archetype, "seed": seed, **r.to_dict(), "budgets": {}} for r in res.episodes]
    import json

    import numpy as np

    from panav.maps import load_bundle
    from panav.planning import path_exposure
    from panav.selection.privacy import rule_exposure

    maps = load_bundle(root / "maps" / "Area_1").maps
    for row, ep in zip(rows, res.episodes):  # issue 20: does the planner's exposure rank routes as P_risk does?
        plan = json.loads((root / "ev" / ep.plan).read_text())
        E = rule_exposure(maps, ep.instruction, exclude=(ep.start, ep.goal))
        routes = [c for c in plan["candidates"] if c["kind"] == "route"]
        ex = [path_exposure(E, np.asarray(c["cells"]).reshape(-1, 2), maps.grid.resolution) for c in routes]
        pr = [c["p_risk"] for c in routes]
        row["exposure_vs_p_risk"] = _spearman(ex, pr)
        row["pairs_ordered_alike"] = [int((ex[i] - ex[j]) * (pr[i] - pr[j]) > 0) for i in range(len(ex))
                                      for j in range(i + 1, len(ex)) if ex[i] != ex[j] and pr[i] != pr[j]]

    from panav.pipeline import PlanOptions

    for R in BUDGETS:  # privacy-path within each detour budget
        b = evaluate(eps, root / f"ev_R{R}", EvaluationOptions(selectors=("privacy-path",), resume=False, workers=1),
                     plan=PlanOptions(selector="privacy-path", max_detour=R))
        for row, ep in zip(rows, b.episodes):
            rec = json.loads((root / f"ev_R{R}" / ep.plan).read_text())["evaluation"]["selections"]["privacy-path"]
            m = ep.methods["privacy-path"]
            row["budgets"][str(R)] = {"p_risk": m.p_risk, "length_m": m.length_m,
                                      "length_ratio": rec["record"]["privacy_path"]["length_ratio"],
                                      "searches": rec["record"]["privacy_path"]["searches"]}
    f = evaluate(eps, root / "ev_frontier", EvaluationOptions(selectors=("shortest", "privacy"), resume=False,
                                                              workers=1), plan=PlanOptions(frontier=FRONTIER))
    for row, ep in zip(rows, f.episodes):  # issue 20: the privacy frontier's paths added to the candidates
        row["frontier"] = {m: {"p_risk": ep.methods[m].p_risk, "length_m": ep.methods[m].length_m,
                               "kind": ep.methods[m].kind} for m in ("shortest", "privacy", "oracle")}
        # issue 20, part 4: which exposure range ranks the candidates (routes + frontier) as P_risk does
        plan = json.loads((root / "ev_frontier" / ep.plan).read_text())
        cands = plan["candidates"]
        pr = [c["p_risk"] for c in cands]
        row["range_rank"] = {}
        for rng in RANGES_M:
            E = rule_exposure(maps, ep.instruction, exclude=(ep.start, ep.goal), range_m=rng)
            ex = [path_exposure(E, np.asarray(c["cells"]).reshape(-1, 2), maps.grid.resolution) for c in cands]
            row["range_rank"][str(rng)] = _spearman(ex, pr)
    return rows


def _spearman(x: list[float], y: list[float]) -> float | None:
    """Spearman's rank correlation (None for fewer than 3 candidates or a constant side)."""
    if len(x) < 3:
        return None
    from scipy.stats import spearmanr

    rho = spearmanr(x, y).statistic
    return None if rho != rho else round(float(rho), 4)


def run_benchmark(archetypes=ARCHETYPES, seeds=SEEDS) -> tuple[list[dict], float]:
    """Every episode's row (archetype, seed, methods, choice); and the wall time [s]."""
    os.environ.setdefault("PANAV_CACHE_DIR", tempfile.mkdtemp(prefix="panav-bench-cache-"))
    t0 = time.perf_counter()
    # spawn, not fork: the compiled kernels' OpenMP threads must not be forked
    with tempfile.TemporaryDirectory() as tmp, ProcessPoolExecutor(2, mp_context=mp.get_context("spawn")) as pool:
        rows = [r for part in pool.map(_one, [(a, s, tmp) for a in archetypes for s in seeds]) for r in part]
    return rows, time.perf_counter() - t0


def summarise(rows: list[dict], sels: tuple[str, ...]) -> dict:
    """Per archetype: choice, and per selector the ratios to A* and to the oracle and the oracle matches."""
    out = {}
    for a in dict.fromkeys(r["archetype"] for r in rows):
        rs = [r for r in rows if r["archetype"] == a]

        def total(m, key):
            return sum(r["methods"][m][key] for r in rs)

        astar_r, oracle_r, astar_d = total("astar", "p_risk"), total("oracle", "p_risk"), total("astar", "length_m")
        per = {"episodes": len(rs), "choice": round(1 - oracle_r / astar_r, 4) if astar_r else None,
               "oracle": {"p_risk_vs_astar": round(oracle_r / astar_r, 4),
                          "distance_vs_astar": round(total("oracle", "length_m") / astar_d, 4)},
               "episodes_with_choice": sum(1 for r in rs if (r.get("choice") or 0) >= 0.10)}
        for s in sels:
            per[s] = {"p_risk_vs_astar": round(total(s, "p_risk") / astar_r, 4),
                      "p_risk_vs_oracle": round(total(s, "p_risk") / oracle_r, 4) if oracle_r else None,
                      "distance_vs_astar": round(total(s, "length_m") / astar_d, 4),
                      "oracle_match": None if any(r["methods"][s].get("kind", "route") != "route" for r in rs) else
                      round(sum(r["methods"][s]["path_id"] == r["methods"]["oracle"]["path_id"] for r in rs) / len(rs),
                            4)}
        per["privacy_sweep"] = [
            {"privacy_weight": lam,
             "p_risk_vs_astar": round(sum(p["p_risk"] for r in rs for p in r["privacy_sweep"]
                                          if p["privacy_weight"] == lam) / astar_r, 4),
             "p_risk_vs_oracle": round(sum(p["p_risk"] for r in rs for p in r["privacy_sweep"]
                                           if p["privacy_weight"] == lam) / oracle_r, 4) if oracle_r else None,
             "distance_vs_astar": round(sum(p["length_m"] for r in rs for p in r["privacy_sweep"]
                                            if p["privacy_weight"] == lam) / astar_d, 4)} for lam in SWEEP]
        rhos = [r["exposure_vs_p_risk"] for r in rs if r.get("exposure_vs_p_risk") is not None]
        pairs = [p for r in rs for p in r.get("pairs_ordered_alike", [])]
        per["exposure_vs_p_risk"] = {"mean_spearman": round(sum(rhos) / len(rhos), 3) if rhos else None,
                                     "episodes": len(rhos), "candidate_pairs": len(pairs),
                                     "pairs_ordered_alike": round(sum(pairs) / len(pairs), 3) if pairs else None}
        per["budgets"] = [
            {"max_detour": R,
             "p_risk_vs_astar": round(sum(r["budgets"][str(R)]["p_risk"] for r in rs) / astar_r, 4),
             "p_risk_vs_oracle": round(sum(r["budgets"][str(R)]["p_risk"] for r in rs) / oracle_r, 4)
             if oracle_r else None,
             "distance_vs_astar": round(sum(r["budgets"][str(R)]["length_m"] for r in rs) / astar_d, 4),
             "max_length_ratio": round(max(r["budgets"][str(R)]["length_ratio"] for r in rs), 4),
             "max_searches": max(r["budgets"][str(R)]["searches"] for r in rs)}
            for R in BUDGETS if all(str(R) in r.get("budgets", {}) for r in rs)]
        per["range_rank"] = {}
        for rng in RANGES_M:
            v = [r["range_rank"][str(rng)] for r in rs if r.get("range_rank", {}).get(str(rng)) is not None]
            per["range_rank"][str(rng)] = {"mean_spearman": round(sum(v) / len(v), 3) if v else None,
                                           "episodes": len(v)}
        if all("frontier" in r for r in rs):  # the k routes plus the frontier: against A* and the routes' oracle
            per["frontier"] = {m: {"p_risk_vs_astar": round(sum(r["frontier"][m]["p_risk"] for r in rs) / astar_r, 4),
                                   "p_risk_vs_oracle": round(sum(r["frontier"][m]["p_risk"] for r in rs) / oracle_r, 4)
                                   if oracle_r else None,
                                   "distance_vs_astar": round(sum(r["frontier"][m]["length_m"] for r in rs) / astar_d,
                                                              4),
                                   "frontier_chosen": sum(r["frontier"][m]["kind"] == "frontier" for r in rs)}
                               for m in ("privacy", "oracle")}
        out[a] = per
    return out


def budget_markdown(summary: dict) -> str:
    """privacy-path per detour budget and archetype: P_risk / A*, / oracle, distance / A*, the longest length ratio."""
    lines = ["| archetype | " + " | ".join(f"R = {R:g}" for R in BUDGETS) + " |", "|---|" + "---:|" * len(BUDGETS)]
    for a, per in summary.items():
        lines.append(f"| {a} | " + " | ".join(
            f"{p['p_risk_vs_astar']:.2f} / {p['p_risk_vs_oracle']:.2f} / {p['distance_vs_astar']:.2f}x "
            f"(≤ {p['max_length_ratio']:.2f})" for p in per.get("budgets", [])) + " |")
    return "\n".join(lines)


def frontier_markdown(summary: dict) -> str:
    lines = ["| archetype | privacy rule: P_risk / A*, / oracle, distance / A* (frontier picks) | oracle over routes + "
             "frontier: P_risk / A*, / oracle, distance / A* (frontier picks) |", "|---|---:|---:|"]
    for a, per in summary.items():
        f = per.get("frontier")
        if not f:
            continue
        cells = [f"{f[m]['p_risk_vs_astar']:.2f}, {f[m]['p_risk_vs_oracle']:.2f}, {f[m]['distance_vs_astar']:.2f}x "
                 f"({f[m]['frontier_chosen']} of {per['episodes']})" for m in ("privacy", "oracle")]
        lines.append(f"| {a} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def range_markdown(summary: dict) -> str:
    """Mean Spearman of the exposure integral against P_risk over each episode's candidates, per exposure range."""
    lines = ["| archetype | " + " | ".join(f"range {r:g} m" for r in RANGES_M) + " |", "|---|" + "---:|" * len(RANGES_M)]
    for a, per in summary.items():
        rr = per.get("range_rank", {})
        lines.append(f"| {a} | " + " | ".join(
            "-" if rr.get(str(r), {}).get("mean_spearman") is None else
            f"{rr[str(r)]['mean_spearman']:.2f} ({rr[str(r)]['episodes']})" for r in RANGES_M) + " |")
    means = [[per["range_rank"][str(r)]["mean_spearman"] for per in summary.values()
              if per.get("range_rank", {}).get(str(r), {}).get("mean_spearman") is not None] for r in RANGES_M]
    lines.append("| mean | " + " | ".join(f"{sum(m) / len(m):.2f}" if m else "-" for m in means) + " |")
    return "\n".join(lines)


def sweep_markdown(summary: dict) -> str:
    lams = [p["privacy_weight"] for p in next(iter(summary.values()))["privacy_sweep"]]
    lines = ["| archetype | " + " | ".join(f"λ={lam:g}" for lam in lams) + " |", "|---|" + "---:|" * len(lams)]
    for a, per in summary.items():
        lines.append(f"| {a} | " + " | ".join(f"{p['p_risk_vs_astar']:.2f} / {p['p_risk_vs_oracle']:.2f} / "
                                               f"{p['distance_vs_astar']:.2f}x" for p in per["privacy_sweep"]) + " |")
    return "\n".join(lines)


def table_markdown(summary: dict, sels: tuple[str, ...]) -> str:
    lines = ["| archetype | choice | oracle P_risk / A* (dist) | " + " | ".join(
        f"{s}: P_risk / A*, / oracle, dist / A*, matches" for s in sels) + " |",
        "|---|---:|---:|" + "---:|" * len(sels)]
    for a, per in summary.items():
        cells = [f"{per[s]['p_risk_vs_astar']:.2f}, {per[s]['p_risk_vs_oracle']:.2f}, "
                 f"{per[s]['distance_vs_astar']:.2f}x, "
                 + ("n/a" if per[s]["oracle_match"] is None else f"{per[s]['oracle_match']:.2f}") for s in sels]
        lines.append(f"| {a} | {per['choice']:.2f} | {per['oracle']['p_risk_vs_astar']:.2f} "
                     f"({per['oracle']['distance_vs_astar']:.2f}x) | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def bench_privacy() -> list[Result]:
    sels = selectors()
    rows, wall = run_benchmark()
    summary = summarise(rows, sels)
    out = []
    for a, per in summary.items():
        for s in sels:
            v = per[s]
            out.append(Result(9, f"privacy {a}: {s} P_risk / A*", v["p_risk_vs_astar"], "x", "report (no target)", True,
                              details={**v, "choice": per["choice"], "oracle": per["oracle"],
                                       "episodes": per["episodes"], "episodes_with_choice": per["episodes_with_choice"]}))
    from panav.planning import max_detour_default

    pp = "privacy-path"
    for a, per in summary.items():  # issue 20's targets at the default budget
        out.append(Result(20, f"privacy-path at the default budget, {a}: P_risk / oracle",
                          per[pp]["p_risk_vs_oracle"], "x", "<= 1.00", per[pp]["p_risk_vs_oracle"] <= 1.0,
                          details={"max_detour": max_detour_default, "p_risk_vs_astar": per[pp]["p_risk_vs_astar"],
                                   "distance_vs_astar": per[pp]["distance_vs_astar"]}))
    dl = summary.get("double-loaded")
    if dl:
        out.append(Result(20, "privacy-path at the default budget, double-loaded: P_risk / A*", dl[pp]["p_risk_vs_astar"],
                          "x", "<= 0.25", dl[pp]["p_risk_vs_astar"] <= 0.25))
    over = [(a, b["max_detour"], b["max_length_ratio"]) for a, per in summary.items() for b in per["budgets"]
            if b["max_length_ratio"] > b["max_detour"] + 1e-6]
    out.append(Result(20, "privacy-path budgets exceeded (every archetype x budget)", len(over), "", "0", not over,
                      details={"over": over}))
    out.append(Result(9, "privacy benchmark wall time", round(wall, 1), "s", "report", True,
                      details={"table_md": table_markdown(summary, sels) + "\n\nprivacy-path along the lambda sweep "
                               "(P_risk / A*, P_risk / oracle, distance / A*):\n\n" + sweep_markdown(summary)
                               + "\n\nprivacy-path per detour budget R (P_risk / A*, P_risk / oracle, distance / A*, "
                               "(the longest path / its shortest)):\n\n" + budget_markdown(summary)
                               + f"\n\nthe k routes plus up to {FRONTIER} privacy-frontier paths (--frontier "
                               f"{FRONTIER}; / oracle: the routes' oracle, without the frontier):\n\n"
                               + frontier_markdown(summary)
                               + "\n\nthe exposure integral against P_risk over each episode's route candidates, per "
                               "archetype: mean Spearman (episodes with 3 or more candidates), share of candidate "
                               "pairs both order alike: " + ", ".join(
                                   f"{a} {per['exposure_vs_p_risk']['mean_spearman']} "
                                   f"({per['exposure_vs_p_risk']['episodes']} episodes), "
                                   f"{per['exposure_vs_p_risk']['pairs_ordered_alike']} of "
                                   f"{per['exposure_vs_p_risk']['candidate_pairs']} pairs" for a, per in summary.items())
                               + "\n\nthe exposure range against P_risk: mean Spearman over each episode's routes "
                               "and frontier paths (episodes):\n\n" + range_markdown(summary),
                               "summary": summary,
                               "buildings": len(ARCHETYPES) * len(SEEDS), "episodes": len(rows)}))
    return out


BENCHES = [bench_privacy]

if __name__ == "__main__":
    s = selectors()
    r, wall = run_benchmark()
    summ = summarise(r, s)
    print(table_markdown(summ, s))
    print(sweep_markdown(summ))
    print(budget_markdown(summ))
    print(range_markdown(summ))
    print(f"{len(r)} episodes in {wall:.1f} s")

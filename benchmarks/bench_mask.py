"""Issue 31, part 7: does the exported privacy mask steer the robot's own planner?

Every archetype x 3 seeds x the paper's 3 episodes. For each episode panav plans (shortest: the A* baseline and the
candidates' P_risk) and exports the Nav2 files (``map.pgm`` + ``privacy_mask.pgm``) with the mask's exposure range
R. Then the robot's planner runs on the exported files only, with no panav path given, as Nav2 would:

- the global costmap: the static layer from ``map.pgm`` (occupied and unknown lethal), the inflation layer
  (inscribed radius 0.2 m lethal; beyond, 252 exp(-3 (d - 0.2)) out to 0.55 m, Nav2's defaults), and the keepout
  filter on ``privacy_mask.pgm`` (map_server's scale reading, 0-100, as costmap cost x 2.52, taken as the max with
  the other layers);
- NavFn's cost model: a cell costs 50 + 0.8 x its costmap cost (COST_NEUTRAL, COST_FACTOR), 8-connected;
- Smac Planner 2D's: 1 + 2.0 x cost / 252 (cost_travel_multiplier).

Reported per archetype and planner: P_risk relative to A* and to the candidate oracle (sums over the episodes, as
Table II), and the distance relative to A*. Targets: NavFn's model at the default range <= 0.35 of A*'s P_risk on
double-loaded floors (a discreet corridor exists), never worse than A* (<= 1.00) elsewhere.
"""
from __future__ import annotations

import json
import multiprocessing as mp
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from common import Result

ARCHETYPES = ("double-loaded", "core", "wings", "ring")
SEEDS = range(3)
RANGES_M = (2.0, 3.0)  # [m] the mask's exposure range, measured
PLANNERS = ("navfn", "smac2d")
inscribed_m, inflation_m, scaling = 0.2, 0.55, 3.0  # Nav2's inflation layer defaults (robot radius 0.2 m)


def costmap_cost(map_pgm: np.ndarray, mask_pgm: np.ndarray, resolution: float) -> np.ndarray:
    """Nav2's global costmap of the exported files (uint8-like float (H, W), 0-252; inf lethal)."""
    from scipy import ndimage

    blocked = map_pgm < 250  # occupied (0) and unknown (205): lethal, as the static layer reads trinary
    d = ndimage.distance_transform_edt(~blocked) * resolution
    infl = np.where(d <= inscribed_m, np.inf,
                    np.where(d <= inflation_m, 252.0 * np.exp(-scaling * (d - inscribed_m)), 0.0))
    mask = (1.0 - mask_pgm.astype(np.float64) / 255.0) * 100.0  # map_server's scale reading: 0-100
    return np.maximum(infl, np.round(mask) * 2.52)


def robot_path(cost: np.ndarray, start, goal, planner: str) -> np.ndarray:
    """The planner's cheapest path (cells (K, 2)) on the costmap (``inf`` lethal)."""
    from panav.planning import astar

    if planner == "navfn":
        step = (50.0 + 0.8 * cost) / 50.0  # >= 1: A*'s heuristic stays admissible
    else:
        step = 1.0 + 2.0 * cost / 252.0
    cells, total = astar(np.where(np.isfinite(cost), step, np.inf).astype(np.float32), start, goal)
    return cells if np.isfinite(total) else np.empty((0, 2), np.int64)


def _one(args) -> list[dict]:
    archetype, seed, tmp = args
    from PIL import Image

    from panav.evaluation import EvaluationOptions, evaluate, load_episodes
    from panav.evaluation.risk import p_risk
    from panav.export import ExportOptions, export_nav2
    from panav.maps import load_bundle
    from panav.pipeline import build_bundle, write_bundle
    from panav.planning import load_plan
    from panav.synth import synthesize

    root = Path(tmp) / f"{archetype}_{seed}"
    w = synthesize(root, preset="area3", archetype=archetype, seed=seed, spacing_m=0.05, area="Area_1")
    write_bundle(build_bundle(w["s3dis"]), root / "maps" / "Area_1")
    bundle = load_bundle(root / "maps" / "Area_1")
    eps = load_episodes(w["episodes"])[0]
    res = evaluate(eps, root / "ev", EvaluationOptions(selectors=("shortest",), resume=False, workers=1,
                                                       save_field=True))
    rows = []
    for ep in res.episodes:
        folder = root / "ev" / Path(ep.plan).parent
        plan_d = json.loads((root / "ev" / ep.plan).read_text())
        G = np.load(folder / "risk_field.npy")
        base = np.asarray(plan_d["baseline_astar"]["cells"]).reshape(-1, 2)
        oracle = min(c["p_risk"] for c in plan_d["candidates"])
        row = {"archetype": archetype, "seed": seed, "episode": f"{ep.start}->{ep.goal}",
               "astar": {"p_risk": p_risk(G, base), "length_cells": len(base)}, "oracle_p_risk": oracle, "mask": {}}
        plan = load_plan(root / "ev" / ep.plan)
        for R in RANGES_M:
            out = root / f"nav2_{Path(ep.plan).parent.name}_{R}"
            export_nav2(bundle, out, plan=plan, opts=ExportOptions(exposure_range_m=R))
            mp_ = np.asarray(Image.open(out / "map.pgm"))
            mk = np.asarray(Image.open(out / "privacy_mask.pgm"))
            assert mp_.shape == G.shape, (mp_.shape, G.shape)
            cost = costmap_cost(mp_, mk, bundle.grid.resolution)
            for planner in PLANNERS:
                cells = robot_path(cost, tuple(base[0]), tuple(base[-1]), planner)
                steps = np.linalg.norm(np.diff(cells, axis=0), axis=1).sum() if len(cells) > 1 else 0.0
                row["mask"][f"{planner}@{R:g}"] = {"p_risk": p_risk(G, cells) if len(cells) else None,
                                                    "length_cells": float(steps)}
        rows.append(row)
    return rows


def _summary(rows: list[dict]) -> dict:
    out = {}
    for a in ARCHETYPES:
        rs = [r for r in rows if r["archetype"] == a]
        astar = sum(r["astar"]["p_risk"] for r in rs)
        oracle = sum(r["oracle_p_risk"] for r in rs)
        per = {"episodes": len(rs), "oracle_vs_astar": oracle / astar if astar else None}
        for key in rs[0]["mask"]:
            ok = [r for r in rs if r["mask"][key]["p_risk"] is not None]
            pr = sum(r["mask"][key]["p_risk"] for r in ok)
            a_ok = sum(r["astar"]["p_risk"] for r in ok)  # over the episodes the planner found a path in
            o_ok = sum(r["oracle_p_risk"] for r in ok)
            d_ok = sum(r["astar"]["length_cells"] for r in ok)
            per[key] = {"p_risk_vs_astar": pr / a_ok if a_ok else None,
                        "p_risk_vs_oracle": pr / o_ok if o_ok else None,
                        "distance_vs_astar": sum(r["mask"][key]["length_cells"] for r in ok) / d_ok if d_ok else None,
                        "no_path": len(rs) - len(ok)}
        out[a] = per
    return out


def table_markdown(summary: dict) -> str:
    keys = [f"{p}@{R:g}" for R in RANGES_M for p in PLANNERS]
    head = "| archetype | oracle / A* | " + " | ".join(
        f"{k.split('@')[0]} (mask range {k.split('@')[1]} m): P_risk / A*, / oracle, dist / A*" for k in keys) + " |"
    lines = [head, "|---|---:|" + "---:|" * len(keys)]
    for a, per in summary.items():
        cells = [f"{per[k]['p_risk_vs_astar']:.2f}, {per[k]['p_risk_vs_oracle']:.2f}, {per[k]['distance_vs_astar']:.2f}x"
                 + (f" ({per[k]['no_path']} no path)" if per[k]["no_path"] else "") for k in keys]
        lines.append(f"| {a} | {per['oracle_vs_astar']:.2f} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def bench_mask() -> list[Result]:
    with tempfile.TemporaryDirectory() as tmp, ProcessPoolExecutor(2, mp_context=mp.get_context("spawn")) as pool:
        rows = [r for rs in pool.map(_one, [(a, s, tmp) for a in ARCHETYPES for s in SEEDS]) for r in rs]
    summary = _summary(rows)
    from panav.export.nav2 import ExportOptions

    default = f"navfn@{ExportOptions().exposure_range_m:g}"
    dl = summary["double-loaded"][default]["p_risk_vs_astar"]
    worst_else = max(summary[a][default]["p_risk_vs_astar"] for a in ARCHETYPES if a != "double-loaded")
    details = {"table_md": table_markdown(summary), "summary": summary, "rows": rows}
    return [Result(31, "NavFn-model planner on the exported mask: P_risk / A*, double-loaded", round(dl, 3), "x",
                   "<= 0.35", dl <= 0.35, details=details),
            Result(31, "NavFn-model planner on the exported mask: worst P_risk / A* elsewhere", round(worst_else, 3),
                   "x", "<= 1.00", worst_else <= 1.0)]


BENCHES = [bench_mask]


if __name__ == "__main__":
    for r in bench_mask():
        print(r.name, r.value, r.target, r.ok)
        if "table_md" in r.details:
            print(r.details["table_md"])

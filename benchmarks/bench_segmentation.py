"""Issue 12: ``--rooms auto`` against the truth of synthetic buildings.

Every archetype of ``panav synth`` with S3DIS Area_3's room program (21 rooms, about
1.5 M points at the demo's 4 cm spacing) x 3 seeds, through both routes: the S3DIS
folder (its annotations ignored) and the unlabelled PLY scan; plus the Area_4 and
Area_5a presets (their own archetypes, larger floors); and harder copies of the first
seed's PLY of each archetype: turned by 30 degrees in its frame, with its ceiling cut
off at 2.3 m (no lintel can be seen), with only 15 % of its points (built at 10 cm, as
the sparse-scan warning advises), and (double-loaded only) georeferenced, shifted to
500000 E, 5000000 N, which must score as its local twin does. The targets are
judged on the plain PLY and S3DIS routes; the copies are reported beside them.

Quality: mean room IoU, share of rooms at IoU >= 0.5, corridor IoU, door recall and
precision (:mod:`panav.evaluation.segmentation`). Speed: :func:`panav.maps.auto_rooms`
(first map pass, segmentation, the split of the points) on the ~1.5 M-point floors,
against the baseline of building the maps of the same floor with its true rooms.
"""
from __future__ import annotations

import json
import os
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from common import Result

ARCHETYPES = ("double-loaded", "core", "wings", "ring")
SEEDS = (1, 2, 3)
EXTRA = (("area4", None, 1), ("area5a", None, 1))  # (preset, archetype, seed): larger floors
UTM_SHIFT = (500000.0, 5000000.0)  # [m] a georeferenced copy's offset


def _variant_ply(src: Path, dst: Path, *, shift=(0.0, 0.0), yaw_deg: float = 0.0, drop_above_m=None,
                 keep: float = 1.0, resolution=None) -> None:
    """A copy of a PLY scan turned by ``yaw_deg`` about the origin, shifted by ``shift`` [m] (float64
    coordinates), with points higher than ``drop_above_m`` above its lowest point removed and a random
    ``keep`` share of its points kept (seeded). ``resolution`` is for the build, not the copy."""
    from plyfile import PlyData, PlyElement

    v = PlyData.read(str(src))["vertex"].data
    if keep < 1.0:
        v = v[np.random.default_rng(0).random(len(v)) < keep]
    if drop_above_m is not None:
        v = v[v["z"] - v["z"].min() <= drop_above_m]
    dt = [(n, "f8") if n in ("x", "y", "z") else (n, v.dtype[n]) for n in v.dtype.names]
    w = np.empty(len(v), dtype=dt)
    for n in v.dtype.names:
        w[n] = v[n]
    xy = _turn(np.column_stack([w["x"], w["y"]]), yaw_deg) + np.asarray(shift)
    w["x"], w["y"] = xy[:, 0], xy[:, 1]
    PlyData([PlyElement.describe(w, "vertex")], byte_order="<").write(str(dst))


def _turn(xy, yaw_deg: float) -> np.ndarray:
    a = np.radians(yaw_deg)
    return np.asarray(xy, np.float64) @ np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]])


def _variant_truth(truth: dict, *, shift=(0.0, 0.0), yaw_deg: float = 0.0) -> dict:
    return {"rooms": [dict(r, footprint_m=(_turn(r["footprint_m"], yaw_deg) + shift).tolist()) for r in truth["rooms"]],
            "doors": [dict(d, center_m=(_turn([d["center_m"]], yaw_deg)[0] + shift).tolist()) for d in truth["doors"]]}


#: (route label, keywords of _variant_ply): the harder copies of the first seed's PLY of each archetype
VARIANTS = (("ply-utm", {"shift": UTM_SHIFT}), ("ply-turned-30deg", {"yaw_deg": 30.0}),
            ("ply-no-ceiling", {"drop_above_m": 2.3}), ("ply-15pct-points-10cm", {"keep": 0.15, "resolution": 0.1}))


PRIVACY_SELECTORS = ("privacy", "privacy-path")


def _privacy_rows(found, match: dict, episodes_file, truth: dict) -> list[dict]:
    """The privacy benchmark's episodes on an auto-segmented map: the selectors on the map as found (every room
    'room') and as a perfect `panav label` would leave it (each region typed as the true room it covers); P_risk
    always from the true types (offices and conference rooms)."""
    from dataclasses import replace

    from panav.evaluation import load_episodes
    from panav.evaluation.risk import p_risk, risk_field
    from panav.maps import MapBundle, build_maps
    from panav.pipeline import PlanOptions, plan_candidates, selection_input
    from panav.selection import run_selector
    from panav.topology import topology_from_maps

    maps = build_maps(found.scene)
    edges = topology_from_maps(maps).edges
    true_type = {match[r["name"]]: r["type"] for r in truth["rooms"] if match.get(r["name"]) and r["type"] != "hallway"}
    labelled = replace(maps, rooms=tuple(replace(r, type=true_type.get(r.name, r.type)) for r in maps.rooms))
    bundles = {"unlabelled": MapBundle(maps, edges=edges), "labelled": MapBundle(labelled, edges=edges)}
    ids = {r.name: r.id for r in maps.rooms}
    opts = PlanOptions(max_image_px=256)
    rows = []
    for ep in load_episodes(episodes_file)[0]:  # loop over episodes (3 per building)
        s, g = match.get(ep.start), match.get(ep.goal)
        if s is None or g is None or s == g:
            continue
        # the true types; a region that covers no true room is no source (risk_field takes a room typed 'room'
        # for an office)
        field = risk_field(maps.room_id, [true_type.get(r.name, "<unmatched>") for r in maps.rooms], ids[s], ids[g])
        row = {}
        for label, b in bundles.items():
            plan, pics = plan_candidates(b, s, g, ep.instruction, opts)
            inp = selection_input(plan, b, pics.payload, pics.mime, opts)
            if label == "unlabelled":
                risks = {c.id: p_risk(field.G, c.path.cells) for c in plan.routes}
                best = min(plan.routes, key=lambda c: (risks[c.id], c.path.length_m))
                row["astar"] = (p_risk(field.G, plan.baseline.cells), plan.baseline.length_m)
                row["oracle"] = (risks[best.id], best.path.length_m)
                row["candidates"] = len(plan.routes)
            for name in PRIVACY_SELECTORS:
                sel = run_selector(name, inp)
                c = plan.with_selection(sel).candidate(sel.selected)
                row[f"{name} ({label})"] = (p_risk(field.G, c.path.cells), c.path.length_m)
        rows.append(row)
    return rows


def _score(src, truth: dict, *, route: str, resolution=None) -> dict:
    from panav.evaluation.segmentation import score_segmentation
    from panav.ingest import load_scene
    from panav.maps import auto_rooms

    sc = load_scene(src, rooms="auto")
    t0 = time.perf_counter()
    found = auto_rooms(sc, **({} if resolution is None else {"map_options": {"resolution": resolution},
                                                             "segment_options": {"resolution_m": resolution}}))
    sec = time.perf_counter() - t0
    s = score_segmentation(found.segmentation, truth["rooms"], truth["doors"], offset_m=sc.offset_m)
    return {"route": route, "points": sc.n_points, "seconds": round(sec, 3), **s.to_dict(), "_found": found}


def run_cases(cases, tmp: Path) -> list[dict]:
    from panav.ingest import load_scene
    from panav.maps import build_maps
    from panav.synth import synthesize

    rows = []
    for preset, archetype, seed in cases:  # loop over buildings
        root = tmp / f"{preset}_{archetype}_{seed}"
        w = synthesize(root, preset=preset, archetype=archetype, seed=seed, formats=("s3dis", "ply"))
        truth = json.loads(Path(w["truth"]).read_text())
        base = dict(preset=preset, archetype=truth["archetype"], seed=seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for route, src in (("ply", w["ply"]), ("s3dis", w["s3dis"])):
                rows.append(base | _score(src, truth, route=route))
                if route == "ply" and preset == "area3":
                    rows[-1]["privacy"] = _privacy_rows(rows[-1]["_found"], rows[-1]["match"], w["episodes"], truth)
                rows[-1].pop("_found")
            labelled = load_scene(w["s3dis"])
            t0 = time.perf_counter()
            build_maps(labelled)
            rows[-1]["baseline_seconds"] = rows[-2]["baseline_seconds"] = round(time.perf_counter() - t0, 3)
            if preset == "area3" and seed == SEEDS[0]:
                for label, kw in VARIANTS:
                    if label == "ply-utm" and truth["archetype"] != ARCHETYPES[0]:
                        continue
                    dst = root / f"{label}.ply"
                    _variant_ply(Path(w["ply"]), dst, **{k: v for k, v in kw.items() if k != "resolution"})
                    t = _variant_truth(truth, shift=kw.get("shift", (0.0, 0.0)), yaw_deg=kw.get("yaw_deg", 0.0))
                    rows.append(base | _score(dst, t, route=label, resolution=kw.get("resolution")))
                    rows[-1].pop("_found")
    return rows


def _privacy_summary(rows) -> dict:
    """Per archetype: oracle and selectors as P_risk / A*, / oracle and distance / A* (sums over the episodes)."""
    out = {}
    for a in ARCHETYPES:
        eps = [e for r in rows if r["archetype"] == a and "privacy" in r for e in r["privacy"]]
        if not eps:
            continue
        ar, ad = sum(e["astar"][0] for e in eps), sum(e["astar"][1] for e in eps)
        orc = sum(e["oracle"][0] for e in eps)
        per = {"episodes": len(eps), "choice": round(1 - orc / ar, 4) if ar else None,
               "candidates_mean": round(float(np.mean([e["candidates"] for e in eps])), 2)}
        for m in [k for k in eps[0] if k not in ("astar", "candidates")]:
            per[m] = {"p_risk_vs_astar": round(sum(e[m][0] for e in eps) / ar, 4) if ar else None,
                      "p_risk_vs_oracle": round(sum(e[m][0] for e in eps) / orc, 4) if orc else None,
                      "distance_vs_astar": round(sum(e[m][1] for e in eps) / ad, 4)}
        out[a] = per
    return out


def _privacy_table(summary: dict) -> str:
    if not summary:
        return "(no episodes)"
    methods = [k for k in next(iter(summary.values())) if k not in ("episodes", "choice", "candidates_mean")]
    lines = ["| archetype | episodes | choice | " + " | ".join(f"{m}: P_risk / A*, / oracle, dist / A*"
                                                             for m in methods) + " |",
             "|---|---:|---:|" + "---:|" * len(methods)]
    for a, per in summary.items():
        cells = [f"{per[m]['p_risk_vs_astar']:.2f}, {per[m]['p_risk_vs_oracle']:.2f}, {per[m]['distance_vs_astar']:.2f}x"
                 for m in methods]
        lines.append(f"| {a} | {per['episodes']} | {per['choice']:.2f} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _table(rows) -> str:
    head = ("| preset | archetype | seed | route | points | mean room IoU | IoU >= 0.5 | corridor IoU | door recall "
            "| door precision | rooms found / true | hallway segments found / true | time [s] |")
    lines = [head, "|" + "---|" * 13]
    for r in rows:
        lines.append(f"| {r['preset']} | {r['archetype']} | {r['seed']} | {r['route']} | {r['points']:,} | "
                     f"{r['mean_room_iou']:.3f} | {r['share_iou_50']:.2f} | {r['corridor_iou']:.3f} | "
                     f"{r['door_recall']:.3f} | {r['door_precision']:.3f} | {r['rooms_found']} / {r['rooms_true']} | "
                     f"{r['hallways_found']} / {r['hallways_true']} | {r['seconds']:.2f} |")
    return "\n".join(lines)


def bench_segmentation() -> list[Result]:
    os.environ.setdefault("PANAV_CACHE_DIR", tempfile.mkdtemp(prefix="panav-bench-cache-"))
    cases = [("area3", a, s) for a in ARCHETYPES for s in SEEDS] + list(EXTRA)
    with tempfile.TemporaryDirectory() as tmp:
        rows = run_cases(cases, Path(tmp))
    main = [r for r in rows if r["route"] in ("ply", "s3dis")]
    iou = float(np.mean([r["mean_room_iou"] for r in main]))
    share = float(np.mean([r["share_iou_50"] for r in main]))
    corridor = float(np.mean([r["corridor_iou"] for r in main]))
    recall = float(np.sum([r["door_recall"] * r["doors_true"] for r in main]) / np.sum([r["doors_true"] for r in main]))
    prec_n = np.sum([r["doors_found"] for r in main])
    precision = float(np.sum([r["door_precision"] * r["doors_found"] for r in main]) / prec_n) if prec_n else 1.0
    worst = min(main, key=lambda r: r["mean_room_iou"])
    per_arch = {a: round(float(np.mean([r["mean_room_iou"] for r in main if r["archetype"] == a])), 4)
                for a in sorted({r["archetype"] for r in main})}
    floor = [r for r in main if r["preset"] == "area3"]
    slow = max(floor, key=lambda r: r["seconds"])
    med = float(np.median([r["seconds"] for r in floor]))
    ratio = float(np.median([r["seconds"] / r["baseline_seconds"] for r in floor]))
    utm = [r for r in rows if r["route"] == "ply-utm"]
    twin = next(r for r in rows if r["route"] == "ply" and r["seed"] == SEEDS[0] and r["archetype"] == ARCHETYPES[0]
                and r["preset"] == "area3")
    utm_same = bool(utm) and all(abs(utm[0][k] - twin[k]) < 0.01 for k in ("mean_room_iou", "corridor_iou",
                                                                         "door_recall", "door_precision"))
    variants = {label: {k: round(float(np.mean([r[k] for r in rows if r["route"] == label])), 4)
                        for k in ("mean_room_iou", "share_iou_50", "corridor_iou", "door_recall", "door_precision")}
                for label, _ in VARIANTS}
    privacy = _privacy_summary(rows)
    details = {"cases": rows, "table_md": _table(rows) + "\n\nprivacy on the auto-segmented area3 floors (PLY, "
               "no hand-drawn rooms; P_risk from the true room types):\n\n" + _privacy_table(privacy),
               "privacy_on_auto_maps": privacy, "per_archetype_mean_room_iou": per_arch, "variants": variants,
               "worst_case": {k: worst[k] for k in ("preset", "archetype", "seed", "route", "mean_room_iou")},
               "share_iou_50": round(share, 4), "corridor_iou": round(corridor, 4),
               "door_precision": round(precision, 4), "georeferenced_same_scores": utm_same}
    return [
        Result(12, "segmentation: mean room IoU", round(iou, 4), "", ">= 0.85", iou >= 0.85, details=details),
        Result(12, "segmentation: door recall", round(recall, 4), "", ">= 0.9", recall >= 0.9,
               details={"door_precision": round(precision, 4)}),
        Result(12, "segmentation: 1.5 M-point floor", round(slow["seconds"], 3), "s", "< 5 s", slow["seconds"] < 5.0,
               baseline="build_maps with the true rooms (median ratio)", ratio=round(ratio, 2),
               details={"points": slow["points"], "median_s": round(med, 3), "slowest": slow["archetype"]}),
        Result(12, "segmentation: georeferenced scan scores as its local twin", float(utm_same), "", "true",
               utm_same, details={"utm": utm[0] if utm else None}),
    ]


BENCHES = [bench_segmentation]

if __name__ == "__main__":
    for b in BENCHES:
        for r in b():
            print(r.name, r.value, r.unit, r.target, r.ok)
            if "table_md" in r.details:
                print(r.details["table_md"])

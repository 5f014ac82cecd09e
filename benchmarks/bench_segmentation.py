"""Issue 12: ``--rooms auto`` against the truth of synthetic buildings.

Every archetype of ``panav synth`` with S3DIS Area_3's room program (21 rooms, about
1.5 M points at the demo's 4 cm spacing) x 3 seeds, through both routes: the S3DIS
folder (its annotations ignored) and the unlabelled PLY scan; plus the Area_4 and
Area_5a presets (their own archetypes, larger floors); and harder copies of the first
seed's PLY of each archetype: turned by 30 degrees in its frame, with its ceiling cut
off at 2.3 m (no lintel can be seen), and (double-loaded only) georeferenced, shifted
to 500000 E, 5000000 N, which must score as its local twin does. The targets are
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


def _variant_ply(src: Path, dst: Path, *, shift=(0.0, 0.0), yaw_deg: float = 0.0, drop_above_m=None) -> None:
    """A copy of a PLY scan turned by ``yaw_deg`` about the origin, shifted by ``shift`` [m] (float64
    coordinates) and with points higher than ``drop_above_m`` above its lowest point removed."""
    from plyfile import PlyData, PlyElement

    v = PlyData.read(str(src))["vertex"].data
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
            ("ply-no-ceiling", {"drop_above_m": 2.3}))


def _score(src, truth: dict, *, route: str) -> dict:
    from panav.evaluation.segmentation import score_segmentation
    from panav.ingest import load_scene
    from panav.maps import auto_rooms

    sc = load_scene(src, rooms="auto")
    t0 = time.perf_counter()
    found = auto_rooms(sc)
    sec = time.perf_counter() - t0
    s = score_segmentation(found.segmentation, truth["rooms"], truth["doors"], offset_m=sc.offset_m)
    return {"route": route, "points": sc.n_points, "seconds": round(sec, 3), **s.to_dict()}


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
            labelled = load_scene(w["s3dis"])
            t0 = time.perf_counter()
            build_maps(labelled)
            rows[-1]["baseline_seconds"] = rows[-2]["baseline_seconds"] = round(time.perf_counter() - t0, 3)
            if preset == "area3" and seed == SEEDS[0]:
                for label, kw in VARIANTS:
                    if label == "ply-utm" and truth["archetype"] != ARCHETYPES[0]:
                        continue
                    dst = root / f"{label}.ply"
                    _variant_ply(Path(w["ply"]), dst, **kw)
                    t = _variant_truth(truth, shift=kw.get("shift", (0.0, 0.0)), yaw_deg=kw.get("yaw_deg", 0.0))
                    rows.append(base | _score(dst, t, route=label))
    return rows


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
    details = {"cases": rows, "table_md": _table(rows), "per_archetype_mean_room_iou": per_arch, "variants": variants,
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

"""Issue 19: ``build --rooms auto`` under real scan conditions, against the truth of a synthetic floor.

The area3 floor (double-loaded, seed 3, 4 cm spacing) as an unlabelled scan, through the user's
path (:func:`panav.pipeline.build_bundle`: levelling, storeys, glass, then the segmentation),
clean and under each condition of :mod:`panav.synth.conditions`: tilted 1-3 deg (rolled and
pitched), 2-3 cm noise, thinned to 5 and 10 cm spacing (built at the resolution the sparse-scan
warning advises), intensity only and no colour at all, a dozen people in the corridors, two
closed doors, a glass wall over a sill, a second storey above, and PCD (binary, x y z
intensity as FAST-LIO writes it) and E57 (a posed scan) copies. Each case: mean room IoU,
rooms at IoU >= 0.5, door recall (:mod:`panav.evaluation.segmentation`), and what the user is
told (the warnings' classes and first words).

Targets: tilt <= 3 deg, noise <= 3 cm, 10 cm spacing and the colourless copies score within
0.03 (mean room IoU) of the clean floor; every other case ends right (within 0.03) or with a
warning that names its problem.
"""
from __future__ import annotations

import json
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from common import Result

WITHIN = 0.03  # mean room IoU of a case against the clean floor's


def _cases(xyz, rgb, truth, tmp: Path) -> list[tuple[str, Path, dict, str]]:
    """(label, file, build options, what is expected: 'same' or the problem a warning must name)."""
    from panav.synth import conditions as C

    spacing = float(truth["spacing_m"])
    grey = (rgb.astype(np.float64) @ [0.3, 0.5, 0.2] * 16).astype(np.uint16)
    out = []

    def ply(label, x, c=rgb, intensity=None, expect="same", plan_from=None, **opts):
        p = C.write_cloud(tmp / f"{label}.ply", x, c, intensity)
        out.append((label, p, dict(opts, plan_from=plan_from) if plan_from else opts, expect))

    ply("clean", xyz)
    for r, p in ((1.0, 0.0), (0.0, 2.0), (2.1, 2.1), (3.0, 0.0)):
        x, _ = C.tilt(xyz, rgb, roll_deg=r, pitch_deg=p)
        ply(f"tilt {np.hypot(r, p):.1f} deg (roll {r:g}, pitch {p:g})", x)
    for s in (0.02, 0.03):
        x, _ = C.noise(xyz, rgb, sigma_m=s, seed=1)
        ply(f"noise {s * 100:.0f} cm", x)
    for s, res in ((0.05, 0.05), (0.10, 0.10)):
        x, c = C.thin(xyz, rgb, spacing_m=s, from_spacing_m=spacing, seed=1)
        ply(f"thinned to {s * 100:.0f} cm (built at {res * 100:.0f} cm)", x, c, resolution=res)
    ply("intensity only", xyz, None, grey)
    ply("no colour, no intensity", xyz, None)
    x, c = C.tilt(xyz, rgb, roll_deg=1.5)
    ply("tilt 1.5 deg, intensity only", x, None, grey)
    x, c = C.people(xyz, rgb, truth, n=12, seed=2)
    ply("12 people in the corridors", x, c)
    offices = [r["name"] for r in truth["rooms"] if r["type"] == "office"][:2]
    x, c, _ = C.close_doors(xyz, rgb, truth, offices, seed=2)
    ply(f"closed doors ({', '.join(offices)})", x, c, expect="blocked", plan_from=offices[0])
    conf = next((r["name"] for r in truth["rooms"] if r["type"] == "conferenceRoom"), offices[0])
    x, c, _ = C.glass_wall(xyz, rgb, truth, conf)
    ply(f"glass wall ({conf})", x, c, expect="glass")
    ply(f"glass wall ({conf}), reference: glass detection off", x, c, expect="reference", glass=False)
    x, c = C.second_storey(xyz, rgb)
    ply("second storey above", x, c, expect="storeys")
    import pypcd4

    pc = pypcd4.PointCloud.from_xyzi_points(np.column_stack([xyz, grey]).astype(np.float32))
    p = tmp / "fast_lio.pcd"
    pc.save(str(p), encoding=pypcd4.Encoding.BINARY)
    out.append(("PCD (binary, x y z intensity)", p, {}, "same"))
    import pye57

    p = tmp / "scan.e57"
    e = pye57.E57(str(p), mode="w")
    yaw, t = 0.8, np.array([10.0, -4.0, 1.2])
    R = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    loc = (xyz - t) @ R
    e.write_scan_raw({"cartesianX": loc[:, 0], "cartesianY": loc[:, 1], "cartesianZ": loc[:, 2],
                      "colorRed": rgb[:, 0], "colorGreen": rgb[:, 1], "colorBlue": rgb[:, 2]},
                     rotation=np.array([np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]), translation=t)
    e.close()
    out.append(("E57 (one posed scan)", p, {}, "same"))
    return out


def run() -> list[dict]:
    from panav.evaluation.segmentation import score_segmentation
    from panav.maps.metric import MapParams
    from panav.maps.segment import SegmentOptions
    from panav.pipeline import BuildOptions, build_bundle
    from panav.synth import conditions as C
    from panav.synth import synthesize

    rows = []
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        w = synthesize(tmp / "floor", preset="area3", seed=3, formats=("ply",))
        truth = json.loads(Path(w["truth"]).read_text())
        xyz, rgb = C.read_cloud(w["ply"])
        for label, path, opts, expect in _cases(xyz, rgb, truth, tmp):  # loop over cases (~18 builds)
            res = opts.get("resolution")
            opts = dict(opts)
            o = BuildOptions(rooms="auto", cache=False, glass=opts.get("glass", True),
                             **({"maps": MapParams(resolution=res), "segment": SegmentOptions(resolution_m=res)}
                                if res else {}))
            t0 = time.perf_counter()
            with warnings.catch_warnings(record=True) as seen:
                warnings.simplefilter("always")
                built = build_bundle(path, o)
            sec = time.perf_counter() - t0
            s = score_segmentation(built.found.segmentation, truth["rooms"], truth["doors"])
            told = sorted({f"{type(x.message).__name__}: {str(x.message)[:90]}" for x in seen
                           if type(x.message).__name__ not in ("ScanNoteWarning",)})
            if opts.get("plan_from"):  # a plan out of the room behind a closed door: what does the user hear?
                told.append(_plan_error(built.bundle, s.match.get(opts["plan_from"])))
            scan = built.bundle.scan or {}
            rows.append({"case": label, "expect": expect, "points": built.n_points, "seconds": round(sec, 2),
                         "mean_room_iou": round(s.mean_room_iou, 4), "share_iou_50": round(s.share_iou_50, 3),
                         "door_recall": round(s.door_recall, 3), "rooms_found": s.rooms_found,
                         "rooms_true": s.rooms_true, "told": told,
                         "tilt_found_deg": (scan.get("level") or {}).get("tilt_deg"),
                         "storeys": (scan.get("storeys") or {}).get("floors_z"), "colour": scan.get("colour")})
    clean = rows[0]["mean_room_iou"]
    for r in rows:
        r["delta_iou"] = round(r["mean_room_iou"] - clean, 4)
        same = abs(r["delta_iou"]) <= WITHIN
        named = r["expect"] != "same" and any(r["expect"] in t for t in r["told"])
        r["outcome"] = "right" if same else ("warned" if named else "SILENTLY WRONG")
        if r["expect"] == "reference":
            r["outcome"] = "reference (" + ("right" if same else "wrong") + ")"
    return rows


def _plan_error(bundle, start: str | None) -> str:
    from panav.errors import PanavError
    from panav.pipeline import PlanOptions, plan_candidates

    if start is None:
        return "(the closed room was not found)"
    goal = max(bundle.rooms, key=lambda r: np.hypot(*np.subtract(r.center_m, bundle.maps.room(start).center_m)))
    try:
        plan_candidates(bundle, start, goal.name, "", PlanOptions(max_image_px=128))
    except PanavError as exc:
        return f"{type(exc).__name__}: {exc.message[:140]}"
    return "planned (no error)"


def _short(told: str) -> str:
    """A warning's class; a planning error's class and what it names."""
    kind, _, text = told.partition(": ")
    if kind == "NoRouteError" and "blocked" in text:
        return "plan: NoRouteError naming the blocked passage and where it is"
    return kind


def _table(rows) -> str:
    lines = ["| case | mean room IoU | vs clean | IoU >= 0.5 | door recall | rooms found / true | what the user is "
             "told | outcome |", "|---|---:|---:|---:|---:|---:|---|---|"]
    for r in rows:
        told = "; ".join(_short(t) for t in r["told"]) or "-"
        lines.append(f"| {r['case']} | {r['mean_room_iou']:.3f} | {r['delta_iou']:+.3f} | {r['share_iou_50']:.2f} | "
                     f"{r['door_recall']:.2f} | {r['rooms_found']} / {r['rooms_true']} | {told} | {r['outcome']} |")
    return "\n".join(lines)


def bench_prepare_cost() -> dict:
    """Levelling and storeys of a 10-million-point scan (the area3 floor tiled 7 times, tilted 1.5 deg), against
    reading it: what they add to a build."""
    from panav.ingest import load_scene
    from panav.pipeline.build import prepare_scan
    from panav.synth import conditions as C
    from panav.synth import synthesize

    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        w = synthesize(tmp / "floor", preset="area3", seed=3, formats=("ply",))
        xyz, rgb = C.read_cloud(w["ply"])
        span = float(np.ptp(xyz[:, 0])) + 2.0
        big = np.vstack([xyz + [k * span, 0.0, 0.0] for k in range(7)])
        big, _ = C.tilt(big, np.tile(rgb, (7, 1)), roll_deg=1.2, pitch_deg=0.9)
        C.write_cloud(tmp / "big.ply", big, np.tile(rgb, (7, 1)))
        t0 = time.perf_counter()
        scene = load_scene(tmp / "big.ply", rooms="auto", cache=False)
        t1 = time.perf_counter()
        _, meta, _ = prepare_scan(scene)
        t2 = time.perf_counter()
    return {"points": scene.n_points, "read_s": round(t1 - t0, 3), "level_storeys_s": round(t2 - t1, 3),
            "ratio": round((t2 - t1) / (t1 - t0), 3), "tilt_found_deg": meta["level"]["tilt_deg"]}


def bench_conditions() -> list[Result]:
    rows = run()
    cost = bench_prepare_cost()
    by = {r["case"]: r for r in rows}
    target_cases = [c for c in by if c.startswith(("tilt", "noise", "thinned to 10", "intensity", "no colour"))]
    worst = max(target_cases, key=lambda c: abs(by[c]["delta_iou"]))
    silent = [r["case"] for r in rows if r["outcome"] == "SILENTLY WRONG"]
    details = {"cases": rows, "table_md": _table(rows), "clean_mean_room_iou": rows[0]["mean_room_iou"]}
    return [
        Result(19, "scan conditions: worst of tilt <= 3 deg, noise <= 3 cm, 10 cm, colourless (IoU vs clean)",
               by[worst]["delta_iou"], "", f"within {WITHIN}", abs(by[worst]["delta_iou"]) <= WITHIN,
               details=details | {"worst_case": worst}),
        Result(19, "scan conditions: cases silently wrong", float(len(silent)), "", "0", not silent,
               details={"silent": silent}),
        Result(19, f"levelling + storeys of a {cost['points'] / 1e6:.1f} M-point scan", cost["level_storeys_s"], "s",
               "reported", True, baseline="reading the same PLY (load_scene)", ratio=cost["ratio"], details=cost),
    ]


BENCHES = [bench_conditions]

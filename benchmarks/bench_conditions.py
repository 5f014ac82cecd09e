"""Issue 19 (seeds and types: issue 32): ``build --rooms auto`` under real scan conditions, against the truth.

The area3 floor (double-loaded, 4 cm spacing; seeds 3-7, each case's worst seed shown) as an unlabelled scan, through the user's
path (:func:`panav.pipeline.build_bundle`: levelling, storeys, glass, then the segmentation),
clean and under each condition of :mod:`panav.synth.conditions`: tilted 1-3 deg (rolled and
pitched), turned 0.4 rad in its frame (with and without 1 cm noise), 1-3 cm noise, thinned to 5 and 10 cm spacing (built at the resolution the sparse-scan
warning advises), intensity only and no colour at all, a dozen people in the corridors, two
closed doors, a glass wall over a sill, a second storey above, and PCD (binary, x y z
intensity as FAST-LIO writes it) and E57 (a posed scan) copies. Each case: mean room IoU,
rooms at IoU >= 0.5, door recall (:mod:`panav.evaluation.segmentation`), and what the user is
told (the warnings' classes and first words).

Each case also counts its mistyped rooms (a room whose region is typed hallway, or a corridor's typed room) and
how many of them the build marked uncertain (``Region.type_uncertain``, rooms.yaml's comment).

Targets: tilt <= 3 deg, noise <= 3 cm, 10 cm spacing and the colourless copies score no more than
0.03 (mean room IoU) below the clean floor on every seed; every other case ends right (within 0.03) or with a
warning that names its problem; no room mistyped without the mark.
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


def _turned(xyz: np.ndarray, truth: dict, yaw: float) -> tuple[np.ndarray, dict]:
    """The cloud and its truth turned by ``yaw`` [rad] about z (about the origin)."""
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s], [s, c]])
    out = xyz.copy()
    out[:, :2] = xyz[:, :2] @ R.T
    t = json.loads(json.dumps(truth))
    for r in t["rooms"]:
        r["footprint_m"] = (np.asarray(r["footprint_m"]) @ R.T).round(4).tolist()
    for d in t["doors"]:
        d["center_m"] = (np.asarray(d["center_m"]) @ R.T).round(4).tolist()
    return out, t


def _cases(xyz, rgb, truth, tmp: Path) -> list[tuple[str, Path, dict, str]]:
    """(label, file, build options, what is expected: 'same' or the problem a warning must name)."""
    from panav.synth import conditions as C

    spacing = float(truth["spacing_m"])
    grey = (rgb.astype(np.float64) @ [0.3, 0.5, 0.2] * 16).astype(np.uint16)
    out = []

    def ply(label, x, c=rgb, intensity=None, expect="same", plan_from=None, **opts):
        p = C.write_cloud(tmp / f"{label.replace('/', '_')}.ply", x, c, intensity)
        out.append((label, p, dict(opts, plan_from=plan_from) if plan_from else opts, expect))

    ply("clean", xyz)
    for yaw, sigma in ((0.4, 0.0), (0.4, 0.01), (0.0, 0.01)):  # a floor turned in its frame, 1 cm noise
        x = xyz
        if sigma:
            x, _ = C.noise(x, rgb, sigma_m=sigma, seed=1)
        label = " ".join(filter(None, [f"turned {yaw:g} rad" if yaw else "", f"noise {sigma * 100:.0f} cm" if sigma
                                       else ""]))
        if yaw:
            x, turned = _turned(x, truth, yaw)
            ply(label, x, truth=turned)
        else:
            ply(label, x)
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


SEEDS = (3, 4, 5, 6, 7)  # the area3 floor (double-loaded) under five seeds: each case's worst seed is shown


def _mistyped(seg, s, truth: dict) -> tuple[int, int, int]:
    """(true rooms whose region has the wrong kind, hallway or not; of those, how many are marked uncertain;
    regions marked uncertain whose kind is right)."""
    regions = {r.name: r for r in seg.regions}
    wrong = flagged = 0
    right_marked = set()
    for r in truth["rooms"]:
        found = regions.get(s.match.get(r["name"]) or "")
        if found is None:
            continue
        if (found.type == "hallway") == (r["type"] == "hallway"):
            if found.type_uncertain:
                right_marked.add(found.name)
            continue
        wrong += 1
        flagged += found.type_uncertain
    return wrong, flagged, len(right_marked)


def _one_seed(seed: int) -> list[dict]:
    warnings.simplefilter("ignore")
    from panav.evaluation.segmentation import score_segmentation
    from panav.maps.metric import MapParams
    from panav.maps.segment import SegmentOptions
    from panav.pipeline import BuildOptions, build_bundle
    from panav.synth import conditions as C
    from panav.synth import synthesize

    rows = []
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        w = synthesize(tmp / "floor", preset="area3", seed=seed, formats=("ply",))
        truth = json.loads(Path(w["truth"]).read_text())
        xyz, rgb = C.read_cloud(w["ply"])
        for label, path, opts, expect in _cases(xyz, rgb, truth, tmp):  # loop over cases (~21 builds)
            res = opts.get("resolution")
            opts = dict(opts)
            case_truth = opts.pop("truth", truth)
            o = BuildOptions(rooms="auto", cache=False, glass=opts.get("glass", True),
                             **({"maps": MapParams(resolution=res), "segment": SegmentOptions(resolution_m=res)}
                                if res else {}))
            t0 = time.perf_counter()
            with warnings.catch_warnings(record=True) as seen:
                warnings.simplefilter("always")
                built = build_bundle(path, o)
            sec = time.perf_counter() - t0
            s = score_segmentation(built.found.segmentation, case_truth["rooms"], case_truth["doors"])
            told = sorted({f"{type(x.message).__name__}: {str(x.message)[:90]}" for x in seen
                           if type(x.message).__name__ not in ("ScanNoteWarning",)})
            if opts.get("plan_from"):  # a plan out of the room behind a closed door: what does the user hear?
                told.append(_plan_error(built.bundle, s.match.get(opts["plan_from"])))
            wrong, flagged, false_marks = _mistyped(built.found.segmentation, s, case_truth)
            scan = built.bundle.scan or {}
            rows.append({"case": label, "seed": seed, "expect": expect, "points": built.n_points,
                         "seconds": round(sec, 2), "mean_room_iou": round(s.mean_room_iou, 4),
                         "share_iou_50": round(s.share_iou_50, 3), "door_recall": round(s.door_recall, 3),
                         "rooms_found": s.rooms_found, "rooms_true": s.rooms_true, "told": told,
                         "mistyped": wrong, "mistyped_marked": flagged, "marked_though_right": false_marks,
                         "tilt_found_deg": (scan.get("level") or {}).get("tilt_deg"),
                         "storeys": (scan.get("storeys") or {}).get("floors_z"), "colour": scan.get("colour")})
    clean = rows[0]["mean_room_iou"]
    for r in rows:
        r["delta_iou"] = round(r["mean_room_iou"] - clean, 4)
    return rows


def run() -> list[dict]:
    """Every case on every seed (two processes), then per case: the mean over the seeds and the worst seed."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(2, mp_context=mp.get_context("spawn")) as pool:
        per_seed = [r for part in pool.map(_one_seed, SEEDS) for r in part]
    rows = []
    for case in dict.fromkeys(r["case"] for r in per_seed):  # the cases in their order
        runs = [r for r in per_seed if r["case"] == case]
        worst = min(runs, key=lambda r: r["delta_iou"] if r["expect"] == "same" else r["mean_room_iou"])
        told = sorted({t for r in runs for t in r["told"]})
        row = {"case": case, "expect": runs[0]["expect"], "seeds": [r["seed"] for r in runs],
               "mean_room_iou": round(float(np.mean([r["mean_room_iou"] for r in runs])), 4),
               "share_iou_50": round(float(np.mean([r["share_iou_50"] for r in runs])), 3),
               "door_recall": round(float(np.mean([r["door_recall"] for r in runs])), 3),
               "delta_iou": round(float(np.mean([r["delta_iou"] for r in runs])), 4),
               "worst": {k: worst[k] for k in ("seed", "mean_room_iou", "delta_iou", "rooms_found", "rooms_true")},
               "mistyped": sum(r["mistyped"] for r in runs), "mistyped_marked": sum(r["mistyped_marked"] for r in runs),
               "marked_though_right": sum(r["marked_though_right"] for r in runs),
               "told": told, "runs": runs}
        same = all(r["delta_iou"] >= -WITHIN for r in runs)  # no worse than the clean floor by more than WITHIN
        named = row["expect"] != "same" and any(row["expect"] in t for t in told)
        silent_type = row["mistyped"] > row["mistyped_marked"]
        row["outcome"] = ("right" if same and not silent_type else "warned" if named
                          else "SILENTLY WRONG" + (" (types)" if same else ""))
        if row["expect"] == "reference":
            row["outcome"] = "reference (" + ("right" if same else "wrong") + ")"
        rows.append(row)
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
    lines = [f"| case | mean room IoU ({len(SEEDS)} seeds) | worst seed: IoU (vs clean) | IoU >= 0.5 | door recall | "
             "mistyped rooms (marked uncertain) | marked, type right | what the user is told | outcome |",
             "|---|---:|---:|---:|---:|---:|---:|---|---|"]
    for r in rows:
        told = "; ".join(sorted({_short(t) for t in r["told"]})) or "-"
        w = r["worst"]
        lines.append(f"| {r['case']} | {r['mean_room_iou']:.3f} | seed {w['seed']}: {w['mean_room_iou']:.3f} "
                     f"({w['delta_iou']:+.3f}) | {r['share_iou_50']:.2f} | {r['door_recall']:.2f} | "
                     f"{r['mistyped']} ({r['mistyped_marked']}) | {r['marked_though_right']} | {told} | {r['outcome']} |")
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
    worst = min(target_cases, key=lambda c: by[c]["worst"]["delta_iou"])  # the largest drop on any seed
    silent = [r["case"] for r in rows if r["outcome"].startswith("SILENTLY WRONG")]
    details = {"cases": rows, "table_md": _table(rows), "clean_mean_room_iou": rows[0]["mean_room_iou"],
               "seeds": list(SEEDS)}
    return [
        Result(19, "scan conditions: worst of tilt <= 3 deg, noise <= 3 cm, 10 cm, colourless (IoU vs clean)",
               by[worst]["worst"]["delta_iou"], "", f"at most {WITHIN} below, every seed",
               by[worst]["worst"]["delta_iou"] >= -WITHIN, details=details | {"worst_case": worst}),
        Result(19, "scan conditions: cases silently wrong", float(len(silent)), "", "0", not silent,
               details={"silent": silent}),
        Result(19, f"levelling + storeys of a {cost['points'] / 1e6:.1f} M-point scan", cost["level_storeys_s"], "s",
               "reported", True, baseline="reading the same PLY (load_scene)", ratio=cost["ratio"], details=cost),
    ]


BENCHES = [bench_conditions]

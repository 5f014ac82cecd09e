"""Issue 22: ``--rooms auto`` of real robot floor maps against their hand-drawn ground truth.

The maps are ipa_room_segmentation's test maps (Bormann et al., ICRA 2016; repository
ipa320/ipa_coverage_planning, folder ``ipa_room_segmentation/common/files/test_maps``),
0.05 m per pixel. Their licence (academic, non-commercial) keeps them out of this
repository: the benchmark reads them from the folder named by ``PANAV_IPA_MAPS`` (default
``../shared/data/ipa_maps`` beside the checkout) and is skipped, saying so, without it.

Each map (plain and ``_furnitures``) goes through the user's path: a map_server YAML
beside the PNG, :func:`panav.ingest.gridmap.load_map`, then
:func:`panav.maps.occupancy.maps_from_grid_map` with the default options (nothing is tuned
per map). Scores as ipa's evaluation computes them
(:func:`panav.evaluation.segmentation.score_ipa`): the ground-truth rooms are the
8-connected free components of ``NAME_gt_segmentation.png`` (>= 250, > 100 px), panav's
segments are counted on the map's free pixels. Two readings: panav's segments as built
(corridors split S3DIS-style at junctions and every 10 m, the route graph's nodes), and with
each corridor whole (the hallway segments of one corridor, ``Region.corridor``, as one region:
ipa's ground truth draws a building's connected corridors as one room).
"""
from __future__ import annotations

import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from common import IPA_PUBLIC_SUITE as PUBLIC_SUITE
from common import Result, ipa_folder, ipa_map_yaml

REAL_SCANS = ("lab_a_scan", "lab_d_scan", "Freiburg52_scan", "lab_intel")  # SLAM maps of real runs
PLANS = ("office_b", "office_f")  # drawn from building plans

def score_map(png: Path, gt_png: Path, tmp: Path) -> dict:
    from PIL import Image

    from panav.evaluation.segmentation import ipa_truth_rooms, score_ipa
    from panav.ingest.gridmap import load_map
    from panav.maps.occupancy import maps_from_grid_map

    yaml = ipa_map_yaml(png, tmp)
    t = time.perf_counter()
    gm = load_map(yaml)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        made = maps_from_grid_map(gm)
    seconds = time.perf_counter() - t
    truth = ipa_truth_rooms(np.asarray(Image.open(gt_png)))
    maps = made.maps
    labels = np.where(gm.free, maps.room_id, -1)
    corridor = {r.name: r.corridor for r in made.segmentation.regions}
    first: dict[str, int] = {}  # each corridor's segments take the id of its first
    whole_id = np.array([first.setdefault(corridor.get(r.name) or r.name, i) for i, r in enumerate(maps.rooms)] + [-1])
    merged = np.where(labels >= 0, whole_id[labels], -1)
    s, m = score_ipa(labels, truth), score_ipa(merged, truth)
    # the ceiling of recall: the truth itself restricted to the map's free pixels (furniture covers part of a room)
    cap = score_ipa(np.where(gm.free & (truth > 0), truth - 1, -1), truth)
    return {"map": png.stem, "seconds": round(seconds, 3), "rooms_true": s.n_true, "segments": s.n_found,
            "recall": round(s.recall, 4), "precision": round(s.precision, 4), "iou50": round(s.matched_share, 4),
            "recall_whole": round(m.recall, 4), "precision_whole": round(m.precision, 4),
            "iou50_whole": round(m.matched_share, 4), "recall_ceiling": round(cap.recall, 4),
            "cells": int(gm.values.size)}


def bench_ipa_maps() -> list[Result]:
    folder = ipa_folder()
    if folder is None:
        return [Result(22, "real maps: skipped (no ipa maps)", 0.0, "", f"set PANAV_IPA_MAPS to a folder of "
                       f"{PUBLIC_SUITE}", True, details={"skipped": True})]
    rows = []
    with tempfile.TemporaryDirectory() as td:
        for name in (*REAL_SCANS, *PLANS):
            for variant in ("", "_furnitures"):
                png, gt = folder / f"{name}{variant}.png", folder / f"{name}_gt_segmentation.png"
                if png.is_file() and gt.is_file():
                    rows.append(score_map(png, gt, Path(td)))
    if not rows:
        return [Result(22, "real maps: skipped (no ipa maps)", 0.0, "", f"no NAME.png + NAME_gt_segmentation.png "
                       f"in {folder}", True, details={"skipped": True})]
    lines = ["| map | true rooms | segments | recall | precision | IoU >= 0.5 | each corridor whole: recall / "
             "precision / IoU >= 0.5 | recall ceiling | s |", "|---|---:|---:|---:|---:|---:|---|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['map']} | {r['rooms_true']} | {r['segments']} | {r['recall']:.3f} | {r['precision']:.3f} | "
                     f"{r['iou50']:.3f} | {r['recall_whole']:.3f} / {r['precision_whole']:.3f} / "
                     f"{r['iou50_whole']:.3f} | {r['recall_ceiling']:.3f} | {r['seconds']:.2f} |")
    real = [r for r in rows if r["map"].split("_furnitures")[0] in REAL_SCANS]

    def mean(key, rs=real):
        return round(float(np.mean([r[key] for r in rs])), 4) if rs else 0.0

    details = {"maps": rows, "table_md": "\n".join(lines), "folder_note": PUBLIC_SUITE,
               "development_set": "the six maps of ../shared/data/ipa_maps; the suite's other 14 are held out"}
    out = [
        Result(22, "real maps (SLAM scans): recall", mean("recall"), "", ">= 0.95", mean("recall") >= 0.95,
               details=details),
        Result(22, "real maps (SLAM scans): precision", mean("precision"), "", ">= 0.95", mean("precision") >= 0.95,
               details={"table_md": "\n".join([
                   f"| SLAM maps, mean of {len(real)} | recall | precision | rooms at IoU >= 0.5 |", "|---|---:|---:|---:|",
                   f"| as built | {mean('recall'):.3f} | {mean('precision'):.3f} | {mean('iou50'):.3f} |",
                   f"| each corridor whole | {mean('recall_whole'):.3f} | {mean('precision_whole'):.3f} | "
                   f"{mean('iou50_whole'):.3f} |",
                   f"| ceiling (the truth on the free pixels) | {mean('recall_ceiling'):.3f} | 1.000 | 1.000 |",
                   "| target | 0.95 | 0.95 | 0.90 |"])}),
        Result(22, "real maps (SLAM scans): rooms at IoU >= 0.5", mean("iou50"), "", ">= 0.90", mean("iou50") >= 0.90),
        Result(22, "real maps (SLAM scans), each corridor whole: recall", mean("recall_whole"), "", ">= 0.95",
               mean("recall_whole") >= 0.95),
        Result(22, "real maps (SLAM scans), each corridor whole: precision", mean("precision_whole"), "", ">= 0.95",
               mean("precision_whole") >= 0.95),
        Result(22, "real maps (SLAM scans), each corridor whole: rooms at IoU >= 0.5", mean("iou50_whole"), "",
               ">= 0.90", mean("iou50_whole") >= 0.90),
        Result(22, "real maps (SLAM scans): recall ceiling (the truth on the free pixels)", mean("recall_ceiling"), "",
               "reported", True),
        Result(22, "real maps (plans): rooms at IoU >= 0.5", mean("iou50", [r for r in rows if r not in real]), "",
               "reported", True),
        Result(22, "real maps: slowest map, read and segmented", round(max(r["seconds"] for r in rows), 3), "s",
               "reported", True),
    ]
    return out


def bench_synthetic_robot_maps() -> list[Result]:
    """The wall-line cuts of 2-D maps (``wall_gaps``) on robot maps of the synthetic archetypes (seed 1; clean, and
    with 2 % speckle and 25 clutter blobs), scored the ipa way against the floor's true rooms: they must not split
    rooms that have doors (nothing is held out here, so this guards the held-out maps' plain offices)."""
    from panav.evaluation.segmentation import score_ipa
    from panav.ingest.gridmap import load_map
    from panav.maps.occupancy import maps_from_grid_map
    from panav.pipeline import build_bundle
    from panav.synth import synthesize
    from panav.synth.robotmap import robot_map

    rows = []
    with tempfile.TemporaryDirectory() as td, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tmp = Path(td)
        for arch in ("double-loaded", "core", "wings", "ring"):
            b = build_bundle(synthesize(tmp / arch, preset="area3", archetype=arch, seed=1,
                                        formats=("s3dis",))["s3dis"]).bundle
            for label, speckle, blobs in (("clean", 0.0, 0), ("speckle + clutter", 0.02, 25)):
                rm = robot_map(b.maps, tmp / arch / label.replace(" ", ""), yaw_rad=0.0, shift_m=(0.0, 0.0),
                               speckle=speckle, blobs=blobs, missing=0.0)
                gm = load_map(rm.yaml)
                H, W = gm.values.shape
                rr, cc = np.indices((H, W))
                r2, c2 = b.maps.grid.world_to_cell((gm.origin[0] + (cc + 0.5) * gm.resolution).ravel(),
                                                   (gm.origin[1] + (H - 1 - rr + 0.5) * gm.resolution).ravel())
                ok = b.maps.grid.contains(r2, c2)
                t = np.full(H * W, -1)
                t[ok] = b.maps.room_id[r2[ok], c2[ok]]
                truth = np.where(gm.free.ravel(), t + 1, 0).reshape(H, W)
                got = {}
                for cuts in (False, True):
                    m = maps_from_grid_map(gm, segment_options={"wall_gaps": cuts}).maps
                    got[cuts] = score_ipa(np.where(gm.free, m.room_id, -1), truth)
                rows.append({"floor": f"{arch}, {label}", **{f"{k}_{c}": round(getattr(got[c], k), 4)
                             for c in (False, True) for k in ("recall", "precision", "matched_share")}})
    worst = min(r["matched_share_True"] - r["matched_share_False"] for r in rows)
    lines = ["| robot map | recall, no cuts / cuts | precision | rooms at IoU >= 0.5 |", "|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['floor']} | {r['recall_False']:.3f} / {r['recall_True']:.3f} | {r['precision_False']:.3f} / "
                     f"{r['precision_True']:.3f} | {r['matched_share_False']:.3f} / {r['matched_share_True']:.3f} |")
    worst_recall = min(r["recall_True"] - r["recall_False"] for r in rows)
    return [Result(22, "synthetic robot maps: wall-line cuts against none, worst change of rooms matched", round(worst, 4), "",
                   ">= 0 (the cuts split no room with a door)", worst >= 0, details={"rows": rows,
                                                                                    "table_md": "\n".join(lines)}),
            Result(22, "synthetic robot maps: wall-line cuts against none, worst change of recall", round(worst_recall, 4),
                   "", ">= -0.005 (no room loses a piece to a cut)", worst_recall >= -0.005)]


WILLOW_PLANNED = 30  # room pairs planned on the Willow map (a seeded sample)


def bench_willow_map() -> list[Result]:
    """Issue 31: the Willow Garage SLAM map (a development file, ``PANAV_REAL_MAPS`` or ``../shared/data/real_maps``)
    built as a user would (``build willow.yaml --rooms auto``, no option): the share of rooms left out of routing
    (target <= 2 %), the share of room pairs with a route through circulation (hallways), and the plan between the
    map's first and last room (exit 0 asked). No room truth: the figures are what routing can reach."""
    import itertools
    import os

    from panav.errors import PanavError
    from panav.pipeline import build_bundle
    from panav.pipeline.build import BuildOptions
    from panav.pipeline.plan import PlanOptions, plan_candidates
    from panav.planning.routes import iter_routes
    from panav.topology import topomap_from_bundle

    here = Path(__file__).resolve().parent
    folder = Path(os.environ.get("PANAV_REAL_MAPS", here.parent.parent / "shared" / "data" / "real_maps"))
    yaml = folder / "willow" / "willow-2010-02-18-0.10.yaml"
    if not yaml.is_file():
        return [Result(31, "Willow map: skipped (no file)", 0.0, "", f"set PANAV_REAL_MAPS to a folder holding "
                       f"willow/{yaml.name}", True, details={"skipped": True})]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t = time.perf_counter()
        res = build_bundle(yaml, BuildOptions(rooms="auto", cache=False))
        seconds = time.perf_counter() - t
    b = res.bundle
    g = topomap_from_bundle(b.rooms, b.edges).graph()
    rooms = sorted((n for n, d in g.nodes(data=True) if d.get("type") != "hallway"),
                   key=lambda s: (s.rstrip("0123456789"), int(s[len(s.rstrip("0123456789")):] or 0)))
    left = [n for n in rooms if g.degree(n) == 0]
    pairs = list(itertools.combinations(rooms, 2))
    routed = sum(next(iter_routes(g, a, c), None) is not None for a, c in pairs if a not in left and c not in left)
    first, last = rooms[0], rooms[-1]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            plan, _ = plan_candidates(b, first, last, "carry a file", PlanOptions())
        plan_exit, plan_note = 0, f"{len(plan.candidates)} candidate(s)"
    except PanavError as exc:
        plan_exit, plan_note = 3, exc.message
    rng = np.random.default_rng(0)  # a seeded sample of pairs planned on the map (A* paths realised)
    sample = [pairs[i] for i in rng.choice(len(pairs), size=min(WILLOW_PLANNED, len(pairs)), replace=False)]
    planned, failed = 0, []
    for a, c in sample:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                plan_candidates(b, a, c, "carry a file", PlanOptions(frontier=0))
            planned += 1
        except PanavError as exc:
            failed.append(f"{a} -> {c}: {exc.message[:120]}")
    halls = sum(1 for n, d in g.nodes(data=True) if d.get("type") == "hallway")
    details = {"rooms": len(rooms), "hallway_segments": halls, "left_out": left, "pairs": len(pairs),
               "pairs_routed": routed, "plan": f"{first} -> {last}", "plan_exit": plan_exit, "plan_note": plan_note,
               "build_s": round(seconds, 2), "development_file": True, "sample_planned": planned,
               "sample": len(sample), "sample_failed": failed[:10]}
    share_left = len(left) / max(len(rooms), 1)
    details["table_md"] = "\n".join([
        "| Willow (development file) | measured | target |", "|---|---|---|",
        f"| rooms (not hallway) / hallway segments | {len(rooms)} / {halls} | |",
        f"| rooms left out of routing | {len(left)} ({share_left:.1%}) | <= 2 % |",
        f"| room pairs with a route through hallways | {routed} of {len(pairs)} | every room reachable |",
        f"| sampled pairs planned on the map (A*) | {planned} of {len(sample)} | |",
        f"| `plan {first} -> {last}` | exit {plan_exit} ({plan_note}) | exit 0 |",
        f"| build, no option | {seconds:.1f} s | |"])
    return [
        Result(31, "Willow map: rooms left out of routing", round(share_left, 4), "", "<= 0.02",
               share_left <= 0.02, details=details),
        Result(31, "Willow map: room pairs with a route through hallways", round(routed / max(len(pairs), 1), 4),
               "", "reported", True),
        Result(31, "Willow map: plan first room -> last room, exit code", float(plan_exit), "", "0",
               plan_exit == 0),
        Result(31, f"Willow map: {len(sample)} sampled room pairs planned on the map", round(planned / max(len(sample), 1), 4),
               "", "reported", True),
    ]


VARIETY_YAWS_DEG = (0.0, 36.0)  # [deg] walls along the grid, and at 36 / 126 deg to it (a pentagon's plan)
VARIETY_RESOLUTIONS = (0.05, 0.1)  # [m] a slam_toolbox map's usual cells
VARIETY_SEEDS = (1, 2)


def _robot_case(b, out: Path, *, yaw_deg: float, res: float, seed: int):
    """A robot map of bundle ``b``'s floor (speckle, clutter, a part never explored; walls at ``yaw_deg`` to the
    grid, ``res`` m cells) and its truth on the map's pixels, each floor's corridors one region (as ipa's ground
    truth draws them). Returns (the map's image, uint8 (H, W); truth, int (H, W), 0 none)."""
    import math

    from PIL import Image

    from panav.ingest.gridmap import load_map
    from panav.synth.robotmap import robot_map

    rm = robot_map(b.maps, out, yaw_rad=math.radians(yaw_deg), shift_m=(3.0, -2.0), resolution=res, speckle=0.01,
                   blobs=25, missing=0.15, seed=seed)
    gm = load_map(rm.yaml)
    H, W = gm.values.shape
    rr, cc = np.indices((H, W))
    mx = gm.origin[0] + (cc + 0.5) * gm.resolution - rm.x_m  # robot map -> the floor's frame
    my = gm.origin[1] + (H - 1 - rr + 0.5) * gm.resolution - rm.y_m
    c, s = math.cos(rm.yaw_rad), math.sin(rm.yaw_rad)
    lx, ly = c * mx + s * my, -s * mx + c * my
    r2, c2 = b.maps.grid.world_to_cell(lx.ravel(), ly.ravel())
    ok = b.maps.grid.contains(r2, c2)
    # every corridor whole on both sides (the floor's truth cuts its corridors S3DIS-style, as panav does, but not
    # at the same places): one label for all hallway cells
    hall_t = np.array([r.type == "hallway" for r in b.maps.rooms] + [False])
    t = np.full(H * W, -1)
    t[ok] = b.maps.room_id[r2[ok], c2[ok]]
    t = np.where(hall_t[t], len(b.maps.rooms), t)
    truth = np.where(gm.free.ravel(), t + 1, 0).reshape(H, W)
    return np.asarray(Image.open(Path(rm.yaml).with_name("map.pgm"))), truth


def _segment_and_score(img: np.ndarray, truth: np.ndarray, res: float, out: Path, *, halves_at: int | None = None):
    """Segment the robot map ``img`` (uint8 (H, W), map_server's trinary values; ``res`` m cells) with the defaults
    and score it against ``truth`` as ipa scores, the hallway segments as one region (one per side of column
    ``halves_at`` when two floors share the map). Returns (scores, seconds)."""
    from PIL import Image

    from panav.evaluation.segmentation import score_ipa
    from panav.ingest.gridmap import load_map
    from panav.maps.occupancy import maps_from_grid_map

    out.mkdir(parents=True, exist_ok=True)
    Image.fromarray(img, mode="L").save(out / "map.pgm")
    (out / "map.yaml").write_text(f"image: map.pgm\nmode: trinary\nresolution: {res}\norigin: [0.0, 0.0, 0.0]\n"
                                  "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    gm = load_map(out / "map.yaml")
    t0 = time.perf_counter()
    m = maps_from_grid_map(gm).maps
    seconds = time.perf_counter() - t0
    hall = np.array([r.type == "hallway" for r in m.rooms] + [False])[m.room_id]
    found = np.where(hall, len(m.rooms), m.room_id)
    if halves_at is not None:
        found = np.where(hall & (np.arange(found.shape[1])[None, :] >= halves_at), len(m.rooms) + 1, found)
    return score_ipa(np.where(gm.free, found, -1), truth), seconds


def _floor_bundle(arch: str, seed: int, tmp: Path):
    from panav.pipeline import build_bundle
    from panav.synth import synthesize

    return build_bundle(synthesize(tmp, preset="area3", archetype=arch, seed=seed, formats=("s3dis",))["s3dis"]).bundle


def _variety_case(args) -> list[dict]:
    """One archetype and seed: its robot maps at every yaw and cell size (speckle, clutter, a part never
    explored), each segmented with the defaults and scored against the floor's rooms as ipa scores."""
    arch, seed, td = args
    warnings.simplefilter("ignore")
    tmp = Path(td) / f"{arch}_{seed}"
    b = _floor_bundle(arch, seed, tmp / "floor")
    rows = []
    for yaw in VARIETY_YAWS_DEG:
        for res in VARIETY_RESOLUTIONS:
            img, truth = _robot_case(b, tmp / f"y{yaw:g}_r{res:g}", yaw_deg=yaw, res=res, seed=seed)
            sc, seconds = _segment_and_score(img, truth, res, tmp / f"y{yaw:g}_r{res:g}_seg")
            rows.append({"archetype": arch, "seed": seed, "yaw_deg": yaw, "resolution_m": res,
                         "recall": round(sc.recall, 4), "precision": round(sc.precision, 4),
                         "iou50": round(sc.matched_share, 4), "seconds": round(seconds, 2)})
    return rows


def _every_archetype(case) -> list[dict]:
    """``case((archetype, seed, folder))``'s rows for every archetype and seed of :data:`VARIETY_SEEDS`, two
    processes at a time (each builds its floor)."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    with tempfile.TemporaryDirectory() as td:
        jobs = [(a, s, td) for a in ("double-loaded", "core", "wings", "ring") for s in VARIETY_SEEDS]
        with ProcessPoolExecutor(2, mp_context=mp.get_context("spawn")) as pool:
            return [r for part in pool.map(case, jobs) for r in part]


TWO_ANGLES_DEG = (36.0, 72.0)  # [deg] the second floor's walls to the grid (a pentagonal plan's two families)
TWO_ANGLES_RES = 0.05  # [m]


def _two_angles_case(args) -> list[dict]:
    """One archetype and seed: the floor's robot map along the grid and a second at each of
    :data:`TWO_ANGLES_DEG`, each alone and both side by side in one map (3 m of unknown between)."""
    arch, seed, td = args
    warnings.simplefilter("ignore")
    tmp = Path(td) / f"two_{arch}_{seed}"
    b = _floor_bundle(arch, seed, tmp / "floor")
    res = TWO_ANGLES_RES
    a, ta = _robot_case(b, tmp / "y0", yaw_deg=0.0, res=res, seed=seed)
    alone0, _ = _segment_and_score(a, ta, res, tmp / "y0_seg")
    rows = []
    for yaw in TWO_ANGLES_DEG:
        c, tc = _robot_case(b, tmp / f"y{yaw:g}", yaw_deg=yaw, res=res, seed=seed + 10)
        alone, _ = _segment_and_score(c, tc, res, tmp / f"y{yaw:g}_seg")
        gap = int(round(3.0 / res))
        img = np.full((max(a.shape[0], c.shape[0]), a.shape[1] + gap + c.shape[1]), 205, np.uint8)  # unknown
        truth = np.zeros(img.shape, np.int64)
        img[:a.shape[0], :a.shape[1]], truth[:a.shape[0], :a.shape[1]] = a, ta
        off = a.shape[1] + gap
        img[:c.shape[0], off:] = c
        truth[:c.shape[0], off:] = np.where(tc > 0, tc + ta.max(), 0)
        both, seconds = _segment_and_score(img, truth, res, tmp / f"both{yaw:g}_seg", halves_at=off)
        rows.append({"archetype": arch, "seed": seed, "yaw_deg": yaw, "alone_0_iou50": round(alone0.matched_share, 4),
                     "alone_iou50": round(alone.matched_share, 4), "together_iou50": round(both.matched_share, 4),
                     "together_recall": round(both.recall, 4), "together_precision": round(both.precision, 4),
                     "seconds": round(seconds, 2)})
    return rows


def bench_two_wall_angles() -> list[Result]:
    """Issue 31: walls at two angles in one map (a pentagonal plan's 36 and 72 deg families stand-in): each
    archetype's robot map along the grid beside the same floor's map at 36 or 72 deg, segmented as one map with the
    defaults. Rows: the map at 72 deg alone (the variety benchmark has 0 and 36 deg), and both together against the
    mean of each alone: one angle must not cost the other's rooms."""
    rows = _every_archetype(_two_angles_case)
    lines = ["| second floor's walls | alone, 0 deg | alone, at the angle | both in one map | recall | precision |",
             "|---|---:|---:|---:|---:|---:|"]
    out = []
    for yaw in TWO_ANGLES_DEG:
        sub = [r for r in rows if r["yaw_deg"] == yaw]
        a0, a1, both = (float(np.mean([r[k] for r in sub])) for k in ("alone_0_iou50", "alone_iou50", "together_iou50"))
        lines.append(f"| {yaw:g} deg | {a0:.3f} | {a1:.3f} | {both:.3f} | "
                     f"{np.mean([r['together_recall'] for r in sub]):.3f} | "
                     f"{np.mean([r['together_precision'] for r in sub]):.3f} |")
        loss = round(both - (a0 + a1) / 2, 4)
        out.append(Result(31, f"two wall angles in one map (0 and {yaw:g} deg): rooms at IoU >= 0.5, together less "
                          "the mean alone", loss, "", ">= -0.02", loss >= -0.02,
                          details={"rows": sub, "table_md": "\n".join(lines)} if yaw == TWO_ANGLES_DEG[-1] else
                          {"rows": sub}))
    steep = TWO_ANGLES_DEG[-1]
    a = float(np.mean([r["alone_iou50"] for r in rows if r["yaw_deg"] == steep]))
    out.append(Result(31, f"synthetic robot maps at {steep:g} deg to the grid: rooms at IoU >= 0.5", round(a, 4), "",
                      ">= 0.90", a >= 0.90))
    return out


def bench_robot_map_variety() -> list[Result]:
    """Issue 31: robot maps the development never saw, made from the synthetic archetypes: walls along the grid and
    at 36 deg to it, 5 and 10 cm cells, speckle, clutter and a part never explored (2 seeds each), segmented with
    the defaults and scored as ipa scores against the floors' rooms, each floor's corridors as one region on both
    sides (as ipa's ground truth draws them). Reported apart from the six development maps (target there: rooms at
    IoU >= 0.5 >= 0.90)."""
    rows = _every_archetype(_variety_case)
    lines = ["| walls to the grid | cells | recall | precision | rooms at IoU >= 0.5 | worst case (IoU >= 0.5) |",
             "|---|---|---:|---:|---:|---|"]
    for yaw in VARIETY_YAWS_DEG:
        for res in VARIETY_RESOLUTIONS:
            sub = [r for r in rows if r["yaw_deg"] == yaw and r["resolution_m"] == res]
            w = min(sub, key=lambda r: r["iou50"])
            lines.append(f"| {yaw:g} deg | {res * 100:g} cm | {np.mean([r['recall'] for r in sub]):.3f} | "
                         f"{np.mean([r['precision'] for r in sub]):.3f} | {np.mean([r['iou50'] for r in sub]):.3f} | "
                         f"{w['archetype']} seed {w['seed']}: {w['iou50']:.2f} |")
    iou50 = float(np.mean([r["iou50"] for r in rows]))
    lines.append(f"| **all** | | {np.mean([r['recall'] for r in rows]):.3f} | "
                 f"{np.mean([r['precision'] for r in rows]):.3f} | **{iou50:.3f}** | |")
    return [Result(31, "synthetic robot maps of every archetype: rooms at IoU >= 0.5", round(iou50, 4), "",
                   ">= 0.90", iou50 >= 0.90, details={"rows": rows, "table_md": "\n".join(lines)})]


LASER_SEEDS = (1, 2, 3)
LASER_FINE_M = 0.025  # [m] the finer cells slam_toolbox and Cartographer offer ...
LASER_FINE_SEEDS = (1,)  # ... on one seed of each floor (and the noisy maps')
LASER_NOISE_M = 0.02  # [m] a planar lidar's range noise (one sigma): a wall's hits scattered across it


def _routable_share(bundle, seed: int, pairs_max: int = 40) -> tuple[float, int]:
    """The share of (up to ``pairs_max``, a seeded sample) pairs of the rooms with a passage (hallway segments left
    out) that plan with the defaults, and how many rooms have no passage (on a laser map: a room seen only through
    its door, which no route can enter)."""
    import itertools

    from panav.errors import NoRouteError
    from panav.planning import plan_routes
    from panav.topology import topomap_from_bundle

    linked = {n for e in bundle.edges for n in (e.a, e.b)}
    rooms = sorted(r.name for r in bundle.maps.rooms if r.type != "hallway")
    routable = [r for r in rooms if r in linked]
    graph = topomap_from_bundle(bundle.rooms, bundle.edges).graph()
    pairs = list(itertools.combinations(routable, 2))
    rng = np.random.default_rng(seed)
    pick = ([pairs[i] for i in sorted(rng.choice(len(pairs), min(pairs_max, len(pairs)), replace=False))]
            if pairs else [])
    ok = 0
    for a, b in pick:  # loop over sampled pairs (tens)
        try:
            plan_routes(bundle.maps, graph, a, b)
            ok += 1
        except NoRouteError:
            pass
    return ok / max(len(pick), 1), len(rooms) - len(routable)


def _laser_case(args) -> list[dict]:
    """One archetype and seed: the 2-D map a robot's planar lidar would save of the floor (``panav synth --format
    map``: rays at 0.25 m through every room, the furniture's shadows unknown), built with the defaults and as before
    the laser room space (the rooms found on the map's free cells as they are: ``laser_room_space`` passed over in
    this worker process only), each scored against the floor's truth, with the share of room pairs that plan."""
    arch, seed, tmp, res, noise = args
    warnings.simplefilter("ignore")
    import panav.maps.occupancy as occupancy
    from panav.evaluation.segmentation import score_segmentation
    from panav.pipeline import build_bundle
    from panav.pipeline.build import BuildOptions
    from panav.synth import generate_building
    from panav.synth.lidar import robot_grid_map

    b = generate_building("small", seed=seed) if arch == "small" else generate_building("area3", archetype=arch,
                                                                                         seed=seed)
    yaml = robot_grid_map(b, tmp / f"{arch}{seed}_{res}_{noise}", seed=seed, resolution=res, range_noise_m=noise)
    row = {"archetype": arch, "seed": seed, "resolution": res, "range_noise_m": noise}
    room_space = occupancy.laser_room_space
    for key, fn in (("", room_space), ("before_", lambda free, occupied, unknown, **_: (free, unknown))):
        occupancy.laser_room_space = fn
        try:
            t = time.perf_counter()
            built = build_bundle(yaml, BuildOptions(cache=False))
            row[f"{key}seconds"] = round(time.perf_counter() - t, 3)
        finally:
            occupancy.laser_room_space = room_space
        sc = score_segmentation(built.found.segmentation, b.truth["rooms"], b.truth["doors"])
        row.update({f"{key}iou": round(sc.mean_room_iou, 4), f"{key}at50": round(sc.share_iou_50, 4),
                    f"{key}door": round(sc.door_recall, 4), f"{key}hall": round(sc.corridor_iou, 4)})
        share, alone = _routable_share(built.bundle, seed)
        row.update({f"{key}pairs": round(share, 4), f"{key}no_passage": alone})
    return [row]


def bench_laser_maps() -> list[Result]:
    """Issue 32: the robot's own 2-D laser map (slam_toolbox, GMapping, Cartographer 2-D) of every archetype and the
    README's small floor, 3 seeds each on 5 cm cells, and seed 1 on 2.5 cm cells and with 2 cm range noise
    (:func:`panav.synth.lidar.robot_grid_map`): mean room IoU, rooms at IoU >=
    0.5, door recall and corridor IoU with the defaults (furniture shadows filled, laser spray left out:
    :func:`panav.maps.occupancy.laser_room_space`), beside the same segmentation of the map's free cells as they are.
    Synthetic maps only: no development file has room truth of this kind."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    with tempfile.TemporaryDirectory() as td, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        floors = ("small", "double-loaded", "core", "wings", "ring")
        cases = [(a, s, Path(td), 0.05, 0.0) for a in floors for s in LASER_SEEDS]
        cases += [(a, s, Path(td), LASER_FINE_M, 0.0) for a in floors for s in LASER_FINE_SEEDS]
        cases += [(a, s, Path(td), 0.05, LASER_NOISE_M) for a in floors for s in LASER_FINE_SEEDS]
        with ProcessPoolExecutor(2, mp_context=mp.get_context("spawn")) as pool:
            every = [r for part in pool.map(_laser_case, cases) for r in part]
    rows = [r for r in every if r["resolution"] == 0.05 and not r["range_noise_m"]]
    fine = [r for r in every if r["resolution"] == LASER_FINE_M]
    noisy = [r for r in every if r["range_noise_m"]]
    keys = ("iou", "at50", "door", "hall", "pairs")

    def means(sub: list[dict], prefix: str = "") -> dict:  # each figure's mean over maps, rounded as reported
        return {k: round(float(np.mean([r[prefix + k] for r in sub])), 4) for k in keys}

    def row(label: str, sub: list[dict], now: dict, was: dict, bold: str = "") -> str:  # a table row, baseline in ()
        alone = f"{sum(r['no_passage'] for r in sub)} ({sum(r['before_no_passage'] for r in sub)})"
        return (f"| {label} | " + " | ".join(f"{bold}{now[k]:.3f}{bold} ({was[k]:.3f})" for k in keys)
                + f" | {alone} |")

    mean, was = means(rows), means(rows, "before_")
    fine_mean, fine_was = means(fine), means(fine, "before_")
    noisy_mean, noisy_was = means(noisy), means(noisy, "before_")
    worse = [r for r in every if r["iou"] < r["before_iou"] - 0.01]
    lines = ["| floor | room IoU (free cells only) | rooms at IoU >= 0.5 | door recall | corridor IoU | pairs of "
             "rooms with a passage that plan | rooms with no passage |", "|---|---:|---:|---:|---:|---:|---:|"]
    for arch in dict.fromkeys(r["archetype"] for r in rows):
        sub = [r for r in rows if r["archetype"] == arch]
        lines.append(row(arch, sub, {k: np.mean([r[k] for r in sub]) for k in keys},
                         {k: np.mean([r["before_" + k] for r in sub]) for k in keys}))
    seeds = ", ".join(map(str, LASER_FINE_SEEDS))
    lines += [row("**all**", rows, mean, was, bold="**"),
              row(f"**all, {LASER_FINE_M * 100:g} cm cells** (seed {seeds})", fine, fine_mean, fine_was),
              row(f"**all, {LASER_NOISE_M * 100:g} cm range noise** (seed {seeds})", noisy, noisy_mean, noisy_was)]
    details = {"rows": rows, "fine_rows": fine, "noisy_rows": noisy, "table_md": "\n".join(lines), "before": was}
    return [Result(32, "robot laser maps: mean room IoU", mean["iou"], "", ">= 0.85", mean["iou"] >= 0.85,
                   baseline=f"free cells only: {was['iou']}", details=details),
            Result(32, "robot laser maps: rooms at IoU >= 0.5", mean["at50"], "", ">= 0.90", mean["at50"] >= 0.90,
                   baseline=f"free cells only: {was['at50']}"),
            Result(32, "robot laser maps: door recall", mean["door"], "", ">= 0.85", mean["door"] >= 0.85,
                   baseline=f"free cells only: {was['door']}"),
            Result(32, "robot laser maps: pairs of rooms with a passage that plan", mean["pairs"], "", "reported", True,
                   baseline=f"free cells only: {was['pairs']}"),
            Result(32, f"robot laser maps at {LASER_FINE_M * 100:g} cm cells: mean room IoU", fine_mean["iou"], "",
                   ">= 0.85", fine_mean["iou"] >= 0.85, baseline=f"free cells only: {fine_was['iou']}"),
            Result(32, f"robot laser maps at {LASER_FINE_M * 100:g} cm cells: door recall", fine_mean["door"], "",
                   ">= 0.85", fine_mean["door"] >= 0.85, baseline=f"free cells only: {fine_was['door']}"),
            Result(32, f"robot laser maps with {LASER_NOISE_M * 100:g} cm range noise: mean room IoU", noisy_mean["iou"],
                   "", ">= 0.85", noisy_mean["iou"] >= 0.85, baseline=f"free cells only: {noisy_was['iou']}"),
            Result(32, "robot laser maps: maps worse than the free cells only (room IoU, by more than 0.01)",
                   len(worse), "", "0", not worse, details={"worse": worse})]


BENCHES = [bench_ipa_maps, bench_synthetic_robot_maps, bench_laser_maps, bench_willow_map,
           bench_robot_map_variety, bench_two_wall_angles]

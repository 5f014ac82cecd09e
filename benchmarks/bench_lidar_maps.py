"""Issue 30: a robot's lidar SLAM map in, the right rooms out, with no option.

Every archetype (the area3 room counts) x 3 seeds x {VLP-16 at 0.45 m, Livox Mid-360 at 0.3 m, Ouster OS1-64 at
0.6 m} (:func:`panav.synth.lidar.simulate`: first returns, 2 cm range noise, the map's 12 cm voxel filter,
intensity only), written as FAST-LIO writes it (binary PCD, ``x y z intensity``) with its trajectory (TUM). Each map
is built as a user would, ``build map.pcd --rooms auto`` with no option, and again with ``--trajectory
traj.tum``; beside it, what users do today: a pcd2pgm-style projection with hand thresholds (points 0.1-1.8 m above
the floor occupied, cells within 0.35 m of a floor return free, the rest unknown, 5 cm cells) written as a
map_server map and built through panav's map.yaml path. Scores against the building's truth
(:mod:`panav.evaluation.segmentation`): mean room IoU, rooms at IoU >= 0.5, door recall, hallway IoU; and the
build's time against a dense (4 cm) scan of the same floor, built with its defaults in the same run. Each walk
is simulated once more over a dark floor (1 % of the floor's returns kept: a real FAST-LIO office map has returns on
5 % of its floor, the simulated ones on 20-60 %), built with no option: a Mid-360, whose field rises to 52 deg,
then sees its ceiling far better than its floor. And once more through a 20 cm voxel filter (the issue's maps have
10-20 cm between points; the others here 12 cm), and once more with half the rooms behind glass fronts (floor to
ceiling beside the door; glass is specular: the map holds it as short dashes where the sensor passed square to it
and sees the room through it, as the real FAST-LIO office map's meeting rooms), once more with half the rooms
fronted by translucent screens beside the door (frosted glass, a slatted panel: up to 2.2 m, open above, returning
a few of the rays at any angle), and the default map turned on its
frame (20, -25 or 30 deg by seed: a SLAM map's frame is wherever the robot started), all reported, not targets.

Targets: with default options every map builds (exit 0) with mean room IoU >= 0.85, rooms at IoU >= 0.5 >= 0.90,
door recall >= 0.95; every case at or above the baseline's mean room IoU; with the trajectory at least as good;
the build within 2x the dense scan's time; on the dark floors, every map built on its own floor. Reported beside
them: the share of room pairs (up to 40 a map) that plan with the defaults, against the dense scan's, and the dark
floors' room IoU, door recall and pairs. The real FAST-LIO map of the development set is built too when
``PANAV_REAL_MAPS`` (or ``../shared/data/real_maps``) holds it: its figures (no truth: rooms, hallways, passages,
rooms left out of routing) are reported, never a target.
"""
from __future__ import annotations

import json
import multiprocessing as mp
import os
import tempfile
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np

from common import Result

ARCHETYPES = ("double-loaded", "core", "wings", "ring")
SENSORS = ("vlp16", "mid360", "os1-64")  # at their usual mounts: 0.45, 0.3 and 0.6 m
SEEDS = (1, 2, 3)
DARK_FLOOR_KEEP = 0.01  # the dark-floor condition: this share of the floor's returns kept (simulate's floor_keep)
WRONG_FLOOR_M = 0.15  # [m] a build whose floor is further than this from the building's is on the wrong floor
COARSE_VOXEL_M = 0.2  # [m] the coarse-filter condition: the map's voxel filter (the others' is 12 cm)
GLASS_SHARE = 0.5  # the glass-front condition: this share of the rooms glazed beside their doors (simulate's glass)
SCREEN_SHARE = 0.5  # the screen condition: this share of the rooms fronted by a translucent screen (simulate's screens)
TURN_DEG = {1: 20.0, 2: -25.0, 3: 30.0}  # [deg] the turned condition: each seed's map turned by this about z
BASELINE_BAND_M = (0.1, 1.8)  # [m] the hand thresholds of a pcd2pgm-style projection
BASELINE_FREE_M = 0.35  # [m]
BASELINE_CELL_M = 0.05  # [m]


def pcd2pgm(xyz: np.ndarray, floor_z: float, out: Path) -> Path:
    """The projection users make by hand, as a map_server map (``map.yaml`` + ``map.pgm``): occupied where a point
    lies in :data:`BASELINE_BAND_M`, free within :data:`BASELINE_FREE_M` of a floor return, unknown elsewhere."""
    from PIL import Image
    from scipy import ndimage

    res = BASELINE_CELL_M
    lo = xyz[:, :2].min(axis=0) - 0.5
    hi = xyz[:, :2].max(axis=0) + 0.5
    W, H = (np.ceil((hi - lo) / res).astype(int) + 1).tolist()
    col = np.floor((xyz[:, 0] - lo[0]) / res).astype(int)
    row = H - 1 - np.floor((xyz[:, 1] - lo[1]) / res).astype(int)
    h = xyz[:, 2] - floor_z
    occ = np.zeros((H, W), bool)
    o = (h > BASELINE_BAND_M[0]) & (h < BASELINE_BAND_M[1])
    occ[row[o], col[o]] = True
    floor = np.zeros((H, W), bool)
    f = np.abs(h) < 0.05
    floor[row[f], col[f]] = True
    free = (ndimage.distance_transform_edt(~floor) * res <= BASELINE_FREE_M) & ~occ
    img = np.full((H, W), 205, np.uint8)
    img[free] = 254
    img[occ] = 0
    out.mkdir(parents=True, exist_ok=True)
    Image.fromarray(img).save(out / "map.pgm")
    (out / "map.yaml").write_text(f"image: map.pgm\nmode: trinary\nresolution: {res}\n"
                                  f"origin: [{lo[0]:.4f}, {lo[1]:.4f}, 0.0]\nnegate: 0\noccupied_thresh: 0.65\n"
                                  "free_thresh: 0.196\n")
    return out / "map.yaml"


def _score(result, truth: dict) -> dict:
    from panav.evaluation.segmentation import score_segmentation

    found = result.found
    off = found.scene.offset_m[:2] if hasattr(found, "scene") else (0.0, 0.0)
    s = score_segmentation(found.segmentation, truth["rooms"], truth["doors"], offset_m=off)
    return {"iou": round(s.mean_room_iou, 4), "at50": round(s.share_iou_50, 4), "door": round(s.door_recall, 4),
            "hall": round(s.corridor_iou, 4), "rooms_found": s.rooms_found, "rooms_true": s.rooms_true}


PAIRS = 40  # room pairs planned per map (a seeded sample)


def plan_share(bundle, seed: int) -> float:
    """The share of (up to :data:`PAIRS`) pairs of its rooms (hallway segments left out) that ``panav plan`` plans
    with its defaults on a built bundle: a route a robot's owner gets, or exit 3."""
    import itertools

    from panav.errors import NoRouteError
    from panav.planning import plan_routes
    from panav.topology import topomap_from_bundle

    maps = bundle.maps
    graph = topomap_from_bundle(bundle.rooms, bundle.edges).graph()
    rooms = sorted(r.name for r in maps.rooms if r.type != "hallway")
    pairs = list(itertools.combinations(rooms, 2))
    rng = np.random.default_rng(seed)
    pick = [pairs[i] for i in sorted(rng.choice(len(pairs), min(PAIRS, len(pairs)), replace=False))] if pairs else []
    ok = 0
    for a, b in pick:  # loop over sampled pairs (tens)
        try:
            plan_routes(maps, graph, a, b)
            ok += 1
        except NoRouteError:
            pass
    return ok / max(len(pick), 1)


def _one(args) -> list[dict]:
    archetype, seed, tmp = args
    warnings.simplefilter("ignore")
    from panav.pipeline import build_bundle
    from panav.pipeline.build import BuildOptions
    from panav.synth import generate_building
    from panav.synth.lidar import simulate
    from panav.synth.writers import write_ply_scan

    b = generate_building("area3", archetype=archetype, seed=seed)
    root = Path(tmp) / f"{archetype}_{seed}"
    rows = []
    dense, _ = write_ply_scan(b, root / "dense")
    t = time.perf_counter()
    dense_res = build_bundle(dense, BuildOptions(rooms="auto", cache=False))
    dense_s = time.perf_counter() - t
    dense_plans = plan_share(dense_res.bundle, seed)
    for sensor in SENSORS:
        m = simulate(b, sensor, seed=seed)
        d = root / sensor
        d.mkdir(parents=True)
        pcd, traj = m.write_pcd(d / "map.pcd"), m.write_tum(d / "traj.tum")
        row = {"archetype": archetype, "seed": seed, "sensor": sensor, "points": int(len(m.xyz)),
               "dense_s": round(dense_s, 3), "dense_plans": round(dense_plans, 3)}
        for label, opts in (("default", BuildOptions(rooms="auto", cache=False)),
                            ("trajectory", BuildOptions(rooms="auto", cache=False, trajectory=traj))):
            t = time.perf_counter()
            try:
                res = build_bundle(pcd, opts)
            except Exception as exc:  # a failed build is a finding: exit != 0 for the user
                row[label] = {"exit": 2, "error": str(exc)[:200]}
                continue
            row[label] = _score(res, b.truth) | {"exit": 0, "seconds": round(time.perf_counter() - t, 3),
                                                  "cloud": (res.bundle.scan or {}).get("cloud", {}).get("kind")}
            if label == "default":
                row[label]["plans"] = round(plan_share(res.bundle, seed), 3)
        floor_off = {"floor_off_m": lambda res: round(abs(res.bundle.maps.floor_z - float(b.truth["floor_z"])), 3)}
        # the same sensor and walk over a dark floor (1 % of its returns)
        row["dark"] = _condition(simulate(b, sensor, seed=seed, floor_keep=DARK_FLOOR_KEEP), d / "dark.pcd", b.truth,
                                 seed, extra=floor_off)
        # the same sensor and walk, the map saved through a 20 cm voxel filter
        row["coarse"] = _condition(simulate(b, sensor, seed=seed, map_voxel_m=COARSE_VOXEL_M), d / "coarse.pcd",
                                   b.truth, seed)
        # the same map, its frame turned about z (the truth with it)
        c, s_ = np.cos(np.radians(TURN_DEG[seed])), np.sin(np.radians(TURN_DEG[seed]))
        rot = np.array([[c, -s_], [s_, c]])
        xyz = m.xyz.astype(np.float64)
        xyz[:, :2] = xyz[:, :2] @ rot.T
        truth = json.loads(json.dumps(b.truth))
        for r in truth["rooms"]:
            r["footprint_m"] = (np.asarray(r["footprint_m"]) @ rot.T).tolist()
        for dr in truth["doors"]:
            dr["center_m"] = (np.asarray(dr["center_m"]) @ rot.T).tolist()
        row["turned"] = _condition(replace(m, xyz=xyz.astype(np.float32)), d / "turned.pcd", truth, seed,
                                   plans=False) | {"deg": TURN_DEG[seed]}
        # the same sensor and walk, half the rooms behind glass fronts
        row["glass"] = _condition(simulate(b, sensor, seed=seed, glass=GLASS_SHARE), d / "glass.pcd", b.truth, seed)
        # the same sensor and walk, half the rooms fronted by translucent screens (open above)
        row["screens"] = _condition(simulate(b, sensor, seed=seed, screens=SCREEN_SHARE), d / "screens.pcd", b.truth,
                                    seed)
        yaml_path = pcd2pgm(m.xyz.astype(np.float64), float(b.truth["floor_z"]), d / "pcd2pgm")
        try:
            row["baseline"] = _score(build_bundle(yaml_path, BuildOptions(rooms="auto", cache=False)), b.truth)
        except Exception as exc:
            row["baseline"] = {"iou": 0.0, "at50": 0.0, "door": 0.0, "hall": 0.0, "error": str(exc)[:200]}
        rows.append(row)
    return rows


def _condition(lidar_map, path: Path, truth: dict, seed: int, *, plans: bool = True, extra: dict | None = None) -> dict:
    """A condition's map written to ``path``, built with no option and scored against ``truth`` (with the share of
    room pairs that plan, and ``extra``: name -> a figure of the build); a failed build scores 0 with exit 2."""
    from panav.pipeline import build_bundle
    from panav.pipeline.build import BuildOptions

    lidar_map.write_pcd(path)
    try:
        res = build_bundle(path, BuildOptions(rooms="auto", cache=False))
    except Exception as exc:  # a failed build is a finding: exit != 0 for the user
        return {"exit": 2, "error": str(exc)[:200], "iou": 0.0, "at50": 0.0, "door": 0.0}
    out = _score(res, truth) | {"exit": 0}
    if plans:
        out["plans"] = round(plan_share(res.bundle, seed), 3)
    return out | {k: f(res) for k, f in (extra or {}).items()}


def _condition_details(rows, label: str, *, plans: bool = True) -> dict:
    """A condition's means over the maps (rooms at IoU >= 0.5, door recall, pairs that plan) and its worst map."""
    worst = min(rows, key=lambda r: r[label].get("iou", 0.0))
    keys = ("at50", "door", "plans") if plans else ("at50", "door")
    return ({k: round(_mean(rows, label, k), 3) for k in keys}
            | {"worst": {k: worst[k] for k in ("archetype", "sensor", "seed")} | worst[label]})


def _real_map() -> dict | None:
    """The development set's FAST-LIO office map built with no option: what it gives (no truth)."""
    from panav.pipeline import build_bundle
    from panav.pipeline.build import BuildOptions

    here = Path(__file__).resolve().parent
    folder = Path(os.environ.get("PANAV_REAL_MAPS", here.parent.parent / "shared" / "data" / "real_maps"))
    f = folder / "office_fastlio_gongwei.pcd"
    if not f.is_file():
        return None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        t = time.perf_counter()
        try:
            res = build_bundle(f, BuildOptions(rooms="auto", cache=False))
        except Exception as exc:
            return {"file": f.name, "exit": 2, "error": str(exc)[:200]}
    seg = res.found.segmentation
    halls = sum(r.type == "hallway" for r in seg.regions)
    left_out = [str(w.message)[:160] for w in caught if "left out of routing" in str(w.message)]
    return {"file": f.name, "exit": 0, "seconds": round(time.perf_counter() - t, 2),
            "cloud": (res.bundle.scan or {}).get("cloud"), "rooms": len(seg.regions) - halls, "hallways": halls,
            "passages": len(seg.passages), "left_out_warning": left_out[:1]}


def _mean(rows, label, key):
    vals = [r[label].get(key, 0.0) for r in rows if label in r]
    return float(np.mean(vals)) if vals else 0.0


def bench_lidar_maps() -> list[Result]:
    with tempfile.TemporaryDirectory() as tmp:
        jobs = [(a, s, tmp) for a in ARCHETYPES for s in SEEDS]
        with ProcessPoolExecutor(2, mp_context=mp.get_context("spawn")) as pool:
            rows = [r for part in pool.map(_one, jobs) for r in part]
    real = _real_map()
    ok_exit = all(r["default"].get("exit") == 0 for r in rows)
    iou, at50, door, hall = (_mean(rows, "default", k) for k in ("iou", "at50", "door", "hall"))
    t_iou, t_at50, t_door = (_mean(rows, "trajectory", k) for k in ("iou", "at50", "door"))
    b_iou, b_at50, b_door = (_mean(rows, "baseline", k) for k in ("iou", "at50", "door"))
    below_base = [f"{r['archetype']}/{r['sensor']}/{r['seed']}" for r in rows
                  if r["default"].get("iou", 0.0) < r["baseline"].get("iou", 0.0)]
    worst = min(rows, key=lambda r: r["default"].get("iou", 0.0))
    time_ratio = float(np.median([r["default"]["seconds"] / r["dense_s"] for r in rows if "seconds" in r["default"]]))
    plans = _mean(rows, "default", "plans")
    d_iou = _mean(rows, "dark", "iou")
    wrong_floor = [f"{r['archetype']}/{r['sensor']}/{r['seed']}" for r in rows
                   if r["dark"].get("exit") != 0 or r["dark"].get("floor_off_m", 0.0) > WRONG_FLOOR_M]
    c_iou = _mean(rows, "coarse", "iou")
    coarse_by_sensor = {s: round(_mean([r for r in rows if r["sensor"] == s], "coarse", "iou"), 3) for s in SENSORS}
    g_iou, r_iou = _mean(rows, "glass", "iou"), _mean(rows, "turned", "iou")
    s_iou = _mean(rows, "screens", "iou")
    dense_plans = float(np.mean([r["dense_plans"] for r in rows]))
    # the table: per archetype and sensor, means over the seeds
    lines = ["| archetype | sensor | room IoU | at IoU >= 0.5 | door recall | hallway IoU | with trajectory (IoU, doors) "
             "| pcd2pgm baseline (IoU, at 0.5, doors) |", "|---|---|---|---|---|---|---|---|"]
    for a in ARCHETYPES:
        for s in SENSORS:
            sub = [r for r in rows if r["archetype"] == a and r["sensor"] == s]
            lines.append(f"| {a} | {s} | {_mean(sub, 'default', 'iou'):.3f} | {_mean(sub, 'default', 'at50'):.2f} | "
                         f"{_mean(sub, 'default', 'door'):.2f} | {_mean(sub, 'default', 'hall'):.2f} | "
                         f"{_mean(sub, 'trajectory', 'iou'):.3f}, {_mean(sub, 'trajectory', 'door'):.2f} | "
                         f"{_mean(sub, 'baseline', 'iou'):.3f}, {_mean(sub, 'baseline', 'at50'):.2f}, "
                         f"{_mean(sub, 'baseline', 'door'):.2f} |")
    lines.append(f"| **all** | | **{iou:.3f}** | **{at50:.2f}** | **{door:.2f}** | **{hall:.2f}** | "
                 f"{t_iou:.3f}, {t_door:.2f} | {b_iou:.3f}, {b_at50:.2f}, {b_door:.2f} |")
    details = {"rows": rows, "real_map": real, "table_md": "\n".join(lines),
               "worst": {k: worst[k] for k in ("archetype", "sensor", "seed")} | worst["default"]}
    base = "the pcd2pgm-style projection through map.yaml"
    return [
        Result(30, "lidar map: mean room IoU (default options)", round(iou, 3), "", ">= 0.85, exit 0 on every map",
               iou >= 0.85 and ok_exit, base, round(iou / max(b_iou, 1e-9), 2), details),
        Result(30, "lidar map: rooms at IoU >= 0.5", round(at50, 3), "", ">= 0.90", at50 >= 0.90, base,
               round(at50 / max(b_at50, 1e-9), 2)),
        Result(30, "lidar map: door recall", round(door, 3), "", ">= 0.95", door >= 0.95, base,
               round(door / max(b_door, 1e-9), 2)),
        Result(30, "lidar map: cases below the baseline's room IoU", len(below_base), "cases", "0", not below_base,
               details={"cases": below_base}),
        Result(30, "lidar map: with the trajectory, mean room IoU", round(t_iou, 3), "", ">= without",
               t_iou >= iou - 1e-9, "without the trajectory", round(t_iou / max(iou, 1e-9), 3),
               {"at50": round(t_at50, 3), "door": round(t_door, 3)}),
        Result(30, "lidar map: build time / dense scan's", round(time_ratio, 2), "x", "<= 2", time_ratio <= 2.0,
               "build of a dense 4 cm scan of the same floor", round(time_ratio, 2)),
        Result(30, "lidar map: room pairs that plan (default options)", round(plans, 3), "", "report", True,
               "a dense 4 cm scan of the same floor", round(plans / max(dense_plans, 1e-9), 2),
               {"dense": round(dense_plans, 3), "pairs_per_map": PAIRS,
                "worst": min(rows, key=lambda r: r["default"].get("plans", 0.0))["default"].get("plans")}),
        Result(30, f"lidar map: a dark floor ({DARK_FLOOR_KEEP:.0%} of its returns), mean room IoU", round(d_iou, 3),
               "", f"every map on its floor (within {WRONG_FLOOR_M} m), exit 0", not wrong_floor,
               "the same walk with every floor return", round(d_iou / max(iou, 1e-9), 3),
               _condition_details(rows, "dark") | {"wrong_floor": wrong_floor}),
        Result(30, f"lidar map: a {COARSE_VOXEL_M * 100:.0f} cm voxel filter, mean room IoU", round(c_iou, 3), "",
               "report", all(r["coarse"].get("exit") == 0 for r in rows), "the same walks through the 12 cm filter",
               round(c_iou / max(iou, 1e-9), 3),
               _condition_details(rows, "coarse") | {"by_sensor": coarse_by_sensor}),
        Result(30, f"lidar map: glass fronts ({GLASS_SHARE:.0%} of the rooms), mean room IoU", round(g_iou, 3), "",
               "report", all(r["glass"].get("exit") == 0 for r in rows), "the same walks with solid walls",
               round(g_iou / max(iou, 1e-9), 3),
               _condition_details(rows, "glass")),
        Result(30, f"lidar map: translucent screens ({SCREEN_SHARE:.0%} of the rooms), mean room IoU", round(s_iou, 3),
               "", "report", all(r["screens"].get("exit") == 0 for r in rows), "the same walks with solid walls",
               round(s_iou / max(iou, 1e-9), 3), _condition_details(rows, "screens")),
        Result(30, "lidar map: turned on its frame (20, -25, 30 deg), mean room IoU", round(r_iou, 3), "", "report",
               all(r["turned"].get("exit") == 0 for r in rows), "the same maps along the grid",
               round(r_iou / max(iou, 1e-9), 3),
               _condition_details(rows, "turned", plans=False)),
    ]


BENCHES = [bench_lidar_maps]

if __name__ == "__main__":
    for r in bench_lidar_maps():
        print(json.dumps(r.to_dict() | {"details": {k: v for k, v in r.details.items() if k != "rows"}}, indent=1))

"""Issue 23: ``panav align MAP --to robot_map.yaml`` finds the scan's pose in the robot's map by itself.

Pairs: every archetype's area3 floor (seed 1; the scan's bundle at 2 cm, from its unlabelled PLY)
against robot maps made from it (:func:`panav.synth.robotmap.robot_map`: thin wall surfaces at
5 cm, 2 % speckle, 25 clutter blobs, the quarter of the floor with the largest x never seen),
each at 5 random poses (yaw 0-360 deg, shift +-30 m), and the larger area4 floor at 2; and the six development maps of
``../shared/data/ipa_maps`` (``PANAV_IPA_MAPS``), each used in turn as the scan (its plain map
as a bundle, at 5 cm) against a robot map made from its furnished variant, and the other way
round, at 2 random poses each.

Scored: the largest error at the four corners of the scan's free space [cm] and the yaw error
[deg] of the stored transform against the truth; a case succeeds within 5 cm and 0.5 deg. A
case that is not a success must end unsure (:class:`panav.export.register.UnsureAlignmentError`),
never with a confident wrong pose. Time: the registration of the largest floor.
"""
from __future__ import annotations

import math
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from common import Result, ipa_folder, ipa_map_yaml

ARCHETYPES = ("double-loaded", "core", "wings", "ring")
POSES = 5
IPA_POSES = 2
CORNER_CM, YAW_DEG = 5.0, 0.5


def _case(bundle, robot_dir: Path, maps_for_robot, rng, label: str, seed: int) -> dict:
    from panav.export.frames import Alignment
    from panav.export.register import UnsureAlignmentError, register_to_map, scan_points
    from panav.ingest.gridmap import load_map
    from panav.synth.robotmap import robot_map

    yaw = float(rng.uniform(0, 2 * np.pi))
    shift = tuple(float(v) for v in rng.uniform(-30, 30, 2))
    rm = robot_map(maps_for_robot, robot_dir, yaw_rad=yaw, shift_m=shift, seed=seed)
    gm = load_map(rm.yaml)
    truth = Alignment(rm.x_m, rm.y_m, rm.yaw_rad)
    corners = scan_points(bundle.maps)[2]
    t0 = time.perf_counter()
    row = {"case": label, "yaw_deg": round(math.degrees(yaw), 1), "shift_m": [round(v, 2) for v in shift]}
    try:
        reg = register_to_map(bundle, gm)
    except UnsureAlignmentError as exc:
        row.update(outcome="unsure", seconds=round(time.perf_counter() - t0, 2), message=exc.message[:160])
        return row
    a = reg.alignment
    off = np.asarray((bundle.frame_offset_m or (0, 0))[:2])
    err = float(np.hypot(*(a.apply(corners + off) - truth.apply(corners)).T).max()) * 100
    dyaw = abs(math.degrees(math.remainder(a.yaw_rad - truth.yaw_rad, 2 * math.pi)))
    ok = err <= CORNER_CM and dyaw <= YAW_DEG
    row.update(outcome="right" if ok else "WRONG", corner_cm=round(err, 2), yaw_err_deg=round(dyaw, 3),
               seconds=round(reg.seconds, 2), confidence=round(reg.confidence, 3), overlap=round(reg.overlap, 3),
               residual_cm=round(reg.residual_m * 100, 2), inliers=round(reg.inlier_share, 3))
    return row


def run() -> list[dict]:
    from panav.pipeline import BuildOptions, build_bundle
    from panav.synth import synthesize

    rows = []
    with tempfile.TemporaryDirectory() as td, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tmp = Path(td)
        rng = np.random.default_rng(23)
        for arch in ARCHETYPES:  # loop over floors, then poses
            w = synthesize(tmp / arch, preset="area3", archetype=arch, seed=1, formats=("ply",))
            b = build_bundle(w["ply"], BuildOptions(rooms="auto", cache=False)).bundle
            for k in range(POSES):
                rows.append(_case(b, tmp / arch / f"robot{k}", b.maps, rng, f"{arch} #{k + 1}", k))
        w = synthesize(tmp / "area4", preset="area4", seed=1, formats=("ply",))  # a larger floor, for the time
        b = build_bundle(w["ply"], BuildOptions(rooms="auto", cache=False)).bundle
        x0, x1, y0, y1 = b.grid.extent_m
        size = f"{x1 - x0:.0f} x {y1 - y0:.0f} m"
        for k in range(2):
            rows.append(_case(b, tmp / "area4" / f"robot{k}", b.maps, rng, f"area4 ({size}) #{k + 1}", 50 + k))
        folder = ipa_folder()
        if folder is not None:
            names = sorted(p.stem for p in folder.glob("*.png") if not p.stem.endswith(("_furnitures", "_segmentation")))
            for name in names:
                built = {}
                for v in ("", "_furnitures"):
                    y = ipa_map_yaml(folder / f"{name}{v}.png", tmp)
                    built[v] = build_bundle(y, BuildOptions(cache=False)).bundle
                for scan_v, robot_v in (("", "_furnitures"), ("_furnitures", "")):
                    for k in range(IPA_POSES):
                        label = f"ipa {name}{scan_v or ' (plain)'} vs robot {robot_v or 'plain'} #{k + 1}"
                        rows.append(_case(built[scan_v], tmp / f"{name}{scan_v}_r{k}", built[robot_v].maps, rng,
                                          label, 100 + k))
    return rows


def _table(rows) -> str:
    lines = ["| case | yaw [deg] | outcome | corner error [cm] | yaw error [deg] | confidence | overlap | s |",
             "|---|---:|---|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['case']} | {r['yaw_deg']} | {r['outcome']} | {r.get('corner_cm', '-')} | "
                     f"{r.get('yaw_err_deg', '-')} | {r.get('confidence', '-')} | {r.get('overlap', '-')} | "
                     f"{r['seconds']} |")
    return "\n".join(lines)


def _summary(rows) -> str:
    """Per floor: cases right / unsure / wrong, the corner and yaw errors of the right ones, the slowest."""
    groups: dict[str, list[dict]] = {}
    for r in rows:
        key = r["case"].split(" #")[0].split(" (")[0] if not r["case"].startswith("ipa") else \
            "ipa " + r["case"].split()[1].replace("_furnitures", "")
        groups.setdefault(key, []).append(r)
    lines = ["| floor | cases | right | unsure | wrong | corner error, right [cm] (max) | yaw error, right [deg] "
             "(max) | wrong by [cm] | slowest [s] |", "|---|---:|---:|---:|---:|---:|---:|---|---:|"]
    def wrong_by(bad) -> str:
        return ", ".join(str(round(r["corner_cm"])) for r in bad) or "-"

    for k, rs in groups.items():
        ok = [r for r in rs if r["outcome"] == "right"]
        bad = [r for r in rs if r["outcome"] == "WRONG"]
        lines.append(f"| {k} | {len(rs)} | {len(ok)} | {sum(r['outcome'] == 'unsure' for r in rs)} | {len(bad)} | "
                     f"{max((r['corner_cm'] for r in ok), default=0):.2f} | "
                     f"{max((r['yaw_err_deg'] for r in ok), default=0):.3f} | "
                     f"{wrong_by(bad)} | {max(r['seconds'] for r in rs):.2f} |")
    return "\n".join(lines)


def bench_align() -> list[Result]:
    rows = run()
    n = len(rows)
    right = sum(r["outcome"] == "right" for r in rows)
    wrong = [r["case"] for r in rows if r["outcome"] == "WRONG"]
    big = [r for r in rows if r["case"].startswith("area4")]
    slow = max(r["seconds"] for r in big)
    details = {"cases": rows, "table_md": _table(rows), "readme_md": _summary(rows)}
    return [
        Result(23, "align --to: cases within 5 cm and 0.5 deg", round(right / n, 4), "", ">= 0.95",
               right / n >= 0.95, details=details),
        Result(23, "align --to: confident wrong poses", float(len(wrong)), "", "0", not wrong,
               details={"wrong": wrong}),
        Result(23, f"align --to: slowest registration of the {big[0]['case'].split('(')[1].split(')')[0]} area4 floor",
               slow, "s", "<= 5 s (a 40 x 25 m floor)", slow <= 5.0,
               details={"area3_slowest_s": max(r["seconds"] for r in rows if r["case"].split()[0] in ARCHETYPES)}),
    ]


BENCHES = [bench_align]

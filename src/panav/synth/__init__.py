"""Synthetic S3DIS-format buildings for tests, benchmarks and the demo (no download needed)."""
from __future__ import annotations

import os
from pathlib import Path

from .._io import atomic_dir, write_json_atomic
from .archetypes import ARCHETYPE_HELP, ARCHETYPES
from .building import PRESETS, Preset, SynthBuilding, SynthRoom, generate_building
from .writers import format_rows, write_mat, write_ply_scan, write_s3dis

SYNTH_FORMATS = ("s3dis", "mat", "ply", "pcd", "map", "mesh")  #: pcd: a lidar SLAM map; map: a robot's 2-D map


def synthesize(out: str | os.PathLike, *, preset: str = "small", archetype: str | None = None, seed: int = 0,
               spacing_m: float = 0.04, area: str = "Area_1", formats: tuple[str, ...] = ("s3dis",),
               force: bool = False) -> dict:
    """Generate a building and write it to ``out`` in the given formats, plus ``truth.json`` and ``episodes.json``.

    ``out`` is written as a whole folder (atomically; it replaces an earlier one). Returns a dict of what was
    written (paths) and the building's size.
    """
    from ..errors import InputError

    bad = [f for f in formats if f not in SYNTH_FORMATS]
    if bad:
        raise InputError(f"unknown synth format(s): {', '.join(bad)}", hint=f"use {', '.join(SYNTH_FORMATS)}")
    b = generate_building(preset, archetype=archetype, seed=seed, spacing_m=spacing_m, area=area)
    out = Path(out)
    written: dict = {"area": area, "archetype": b.truth["archetype"], "rooms": len(b.rooms), "points": b.n_points}
    with atomic_dir(out, kind="synthetic dataset", force=force) as tmp:  # written whole, like every panav output folder

        def final(p) -> str:
            return str(out / Path(p).relative_to(tmp))

        if "s3dis" in formats:
            written["s3dis"] = final(write_s3dis(b, tmp))
        if "mat" in formats:
            written["mat"] = final(write_mat(b, tmp / f"area_{area.split('_', 1)[-1].lower()}" / "3d" /
                                             "pointcloud.mat", area=area))
        if "ply" in formats:
            ply, rooms = write_ply_scan(b, tmp / "scan", seed=seed)
            written["ply"], written["rooms_file"] = final(ply), final(rooms)
        if "pcd" in formats:  # what FAST-LIO / LIO-SAM saves: the map and the trajectory
            from .lidar import simulate

            m = simulate(b, "vlp16", seed=seed)
            (tmp / "lidar").mkdir()
            written["pcd"] = final(m.write_pcd(tmp / "lidar" / "map.pcd"))
            written["trajectory"] = final(m.write_tum(tmp / "lidar" / "trajectory.tum"))
        if "map" in formats:  # what slam_toolbox saves: the robot's own 2-D map
            from .lidar import robot_grid_map

            written["map"] = final(robot_grid_map(b, tmp / "robot_map", seed=seed))
        if "mesh" in formats:  # what a Matterport / Polycam / BIM export gives: a coloured triangle mesh
            from .mesh import building_mesh, write_obj

            (tmp / "mesh").mkdir()
            corners, colors = building_mesh(b.layout, floor_z=b.truth["floor_z"], ceiling_m=b.truth["ceiling_height_m"],
                                            seed=seed)
            written["mesh"] = final(write_obj(corners, colors, tmp / "mesh" / "building.obj"))
        write_json_atomic(tmp / "truth.json", b.truth)
        written["truth"] = str(out / "truth.json")
        write_json_atomic(tmp / "episodes.json", {"episodes": paper_episodes(b.truth, area_dir=f"maps/{area}")})
        written["episodes"] = str(out / "episodes.json")
    return written


PAPER_INSTRUCTIONS = {  # the paper's Table I
    "office": "send a classified file from the office to the HR office",
    "conferenceRoom": "send fragile equipment from the office to the meeting room",
    "WC": "send medicine from the office to the bathroom",
}


def paper_episodes(truth: dict, *, area_dir: str) -> list[dict]:
    """The paper's three episodes for a building: from one office to the farthest office,
    conference room and WC (far apart, so the corridors offer several routes)."""
    import numpy as np

    rooms = {r["name"]: (r["type"], np.asarray(r["footprint_m"]).mean(axis=0)) for r in truth["rooms"]}
    by_type = {t: [n for n, (tt, _) in rooms.items() if tt == t] for t in PAPER_INSTRUCTIONS}

    def far(s, t):
        return max((n for n in by_type[t] if n != s), key=lambda n: float(np.linalg.norm(rooms[n][1] - rooms[s][1])),
                   default=None)

    def spread(s):
        return sum(float(np.linalg.norm(rooms[far(s, t)][1] - rooms[s][1])) for t in PAPER_INSTRUCTIONS if far(s, t))

    if not by_type["office"]:
        return []
    start = max(sorted(by_type["office"]), key=spread)
    return [{"area": area_dir, "start": start, "goal": far(start, t), "instruction": text}
            for t, text in PAPER_INSTRUCTIONS.items() if far(start, t)]


__all__ = ["ARCHETYPES", "ARCHETYPE_HELP", "PRESETS", "Preset", "SYNTH_FORMATS", "SynthBuilding", "SynthRoom", "format_rows", "generate_building",
           "synthesize", "write_mat", "write_ply_scan", "write_s3dis"]

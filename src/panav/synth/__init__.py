"""Synthetic S3DIS-format buildings for tests, benchmarks and the demo (no download needed)."""
from __future__ import annotations

import os
from pathlib import Path

from .._io import write_json_atomic
from .building import PRESETS, Preset, SynthBuilding, SynthRoom, generate_building
from .writers import format_rows, write_mat, write_ply_scan, write_s3dis

SYNTH_FORMATS = ("s3dis", "mat", "ply")


def synthesize(out: str | os.PathLike, *, preset: str = "small", seed: int = 0, spacing_m: float = 0.04,
               area: str = "Area_1", formats: tuple[str, ...] = ("s3dis",)) -> dict:
    """Generate a building and write it to ``out`` in the given formats, plus ``truth.json``.

    Returns a dict of what was written (paths) and the building's size.
    """
    from ..errors import InputError

    bad = [f for f in formats if f not in SYNTH_FORMATS]
    if bad:
        raise InputError(f"unknown synth format(s): {', '.join(bad)}", hint=f"use {', '.join(SYNTH_FORMATS)}")
    b = generate_building(preset, seed=seed, spacing_m=spacing_m, area=area)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written: dict = {"area": area, "rooms": len(b.rooms), "points": b.n_points}
    if "s3dis" in formats:
        written["s3dis"] = str(write_s3dis(b, out))
    if "mat" in formats:
        written["mat"] = str(write_mat(b, out / f"area_{area.split('_', 1)[-1].lower()}" / "3d" / "pointcloud.mat",
                                       area=area))
    if "ply" in formats:
        ply, rooms = write_ply_scan(b, out / "scan", seed=seed)
        written["ply"], written["rooms_file"] = str(ply), str(rooms)
    write_json_atomic(out / "truth.json", b.truth)
    written["truth"] = str(out / "truth.json")
    return written


__all__ = ["PRESETS", "Preset", "SYNTH_FORMATS", "SynthBuilding", "SynthRoom", "format_rows", "generate_building",
           "synthesize", "write_mat", "write_ply_scan", "write_s3dis"]

"""Stage 1, ingest: point clouds (S3DIS, 2D-3D-S .mat, PLY, LAS/LAZ) to a :class:`Scene`."""
from __future__ import annotations

import os
from pathlib import Path

from ..errors import InputError
from .mat import load_mat
from .s3dis import find_rooms, load_room, load_s3dis
from .scan import RoomPolygon, assign_rooms, load_rooms_file, load_scan, local_offset, merge_rooms, split_scene
from .scene import CLASS_INDEX, ROOM_TYPES, S3DIS_CLASSES, Room, Scene, room_type_from_name
from .txt import PointTable, read_xyzrgb

FORMATS = ("auto", "s3dis", "mat", "ply", "las")


def detect_format(path: str | os.PathLike) -> str:
    """'s3dis' for a folder, else by suffix ('mat', 'ply', 'las')."""
    path = Path(path)
    if path.is_dir():
        return "s3dis"
    fmt = {".mat": "mat", ".ply": "ply", ".las": "las", ".laz": "las"}.get(path.suffix.lower())
    if fmt is None:
        raise InputError(f"unknown format: {path.name}",
                         hint="give an S3DIS Area/room folder, a .mat, .ply, .las or .laz file, or --format")
    return fmt


def load_scene(path: str | os.PathLike, *, fmt: str = "auto", rooms: str | os.PathLike | None = None,
               cache: bool = True, progress=None, tolerance_m: float = 0.25) -> Scene:
    """Load any supported source into a :class:`Scene` (see the format loaders).

    ``rooms='auto'`` gives every point as one room, to be segmented
    (:func:`panav.maps.segment_free_space`), whatever rooms the source has.
    """
    path = Path(path)
    if not path.exists():
        raise InputError(f"no such file or folder: {path}")
    if fmt not in FORMATS:
        raise InputError(f"unknown format '{fmt}'", hint=f"one of {', '.join(FORMATS)}")
    fmt = detect_format(path) if fmt == "auto" else fmt
    auto = isinstance(rooms, str) and rooms == "auto"
    if fmt in ("s3dis", "mat"):  # rooms come with the data; 'auto' ignores them
        scene = load_s3dis(path, cache=cache, progress=progress) if fmt == "s3dis" else load_mat(path)
        return merge_rooms(scene) if auto else scene
    return load_scan(path, rooms=rooms, fmt=fmt, tolerance_m=tolerance_m)


__all__ = ["CLASS_INDEX", "FORMATS", "ROOM_TYPES", "S3DIS_CLASSES", "PointTable", "Room", "RoomPolygon",
           "Scene", "assign_rooms", "detect_format", "find_rooms", "load_mat", "load_room", "load_rooms_file",
           "load_s3dis", "load_scan", "load_scene", "local_offset", "merge_rooms", "read_xyzrgb",
           "room_type_from_name", "split_scene"]

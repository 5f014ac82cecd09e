"""Any supported source to a :class:`~panav.ingest.scene.Scene`: the format by suffix, then its reader."""
from __future__ import annotations

import os
from pathlib import Path

from ..errors import InputError
from .scene import Scene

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
               cache: bool = True, progress=None, tolerance_m: float = 0.25, room_field: str | None = None) -> Scene:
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
        if fmt == "s3dis":
            from .s3dis import load_s3dis

            scene = load_s3dis(path, cache=cache, progress=progress)
        else:
            from .mat import load_mat

            scene = load_mat(path)
        if not auto:
            return scene
        from .scan import merge_rooms

        return merge_rooms(scene)
    from .scan import load_scan

    return load_scan(path, rooms=rooms, fmt=fmt, tolerance_m=tolerance_m, room_field=room_field)

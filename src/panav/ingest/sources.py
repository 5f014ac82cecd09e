"""Any supported source to a :class:`~panav.ingest.scene.Scene`: the format by suffix, then its reader."""
from __future__ import annotations

import os
from pathlib import Path

from ..errors import InputError
from .scene import Scene

FORMATS = ("auto", "s3dis", "mat", "ply", "las", "pcd", "e57", "mesh", "map")
#: What panav reads, for error messages: every format and how it is recognised.
READS = ("an S3DIS Area or room folder, a 2D-3D-S .mat, a point cloud (.ply, .las, .laz, .pcd, .e57), "
         "a mesh (.obj, .glb, .gltf, .ply with faces) or a robot's 2-D map (map_server .yaml)")


def detect_format(path: str | os.PathLike) -> str:
    """The format of a source: 's3dis' for a folder, else by suffix (``.mat``: 'mat'; ``.yaml``/``.yml``: 'map', a
    map_server map; scans: :func:`panav.ingest.scan.scan_format`)."""
    from .scan import scan_format

    path = Path(path)
    if path.is_dir():
        return "s3dis"
    suffix = path.suffix.lower()
    fmt = {".mat": "mat", ".yaml": "map", ".yml": "map"}.get(suffix) or scan_format(path)
    if fmt is None:
        raise InputError(f"unknown format: {path.name}", hint=f"panav reads {READS}; or name one with --format "
                                                              f"({', '.join(FORMATS[1:])})")
    return fmt


def load_scene(path: str | os.PathLike, *, fmt: str = "auto", rooms: str | os.PathLike | None = None,
               cache: bool = True, progress=None, tolerance_m: float = 0.25, room_field: str | None = None,
               spacing_m: float | None = None, up: str | None = None) -> Scene:
    """Load any supported source into a :class:`Scene` (see the format loaders).

    ``spacing_m`` [m]: the sample spacing of a mesh; ``up``: a scan's or mesh's up axis as stored (x, y or z). ``rooms='auto'`` gives every point as one room, to be segmented
    (:func:`panav.maps.segment_free_space`), whatever rooms the source has.
    """
    path = Path(path)
    if not path.exists():
        raise InputError(f"no such file or folder: {path}")
    if fmt not in FORMATS:
        raise InputError(f"unknown format '{fmt}'", hint=f"one of {', '.join(FORMATS)}")
    fmt = detect_format(path) if fmt == "auto" else fmt
    if fmt == "map":
        raise InputError(f"{path.name} is a 2-D map, not a point cloud",
                         hint="build it with panav.pipeline.build_bundle (panav build MAP.yaml)")
    auto = isinstance(rooms, str) and rooms == "auto"
    if up is not None and fmt in ("s3dis", "mat"):
        raise InputError(f"--up is for scans and meshes; {path.name} is {fmt} (z is up)")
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

    if up is not None and fmt in ("s3dis", "mat"):
        raise InputError(f"--up is for scans and meshes; {path.name} is {fmt} (z is up)")
    return load_scan(path, rooms=rooms, fmt=fmt, tolerance_m=tolerance_m, room_field=room_field, spacing_m=spacing_m,
                     up=up)

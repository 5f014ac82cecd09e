"""Stage 1, ingest: point clouds (S3DIS, 2D-3D-S .mat, PLY, LAS/LAZ, PCD, E57) and meshes to a :class:`Scene`;
a robot's map_server map to a :class:`GridMap`.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

_EXPORTS = {name: module for module, names in {
    ".mat": ("load_mat",),
    ".s3dis": ("find_rooms", "load_room", "load_s3dis"),
    ".scan": ("RoomPolygon", "assign_rooms", "load_rooms_file", "load_scan", "local_offset", "merge_rooms",
                   "split_scene"),
    ".scene": ("CLASS_INDEX", "ROOM_TYPES", "S3DIS_CLASSES", "Room", "Scene", "room_type_from_name"),
    ".txt": ("PointTable", "read_xyzrgb"),
    ".sources": ("FORMATS", "detect_format", "load_scene"),
    ".pcd": ("read_pcd",),
    ".e57": ("read_e57",),
    ".mesh": ("read_mesh",),
    ".raw": ("RawCloud",),
    ".gridmap": ("GridMap", "MapAlphaWarning", "decode_map_image", "load_map"),
}.items() for name in names}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)

if TYPE_CHECKING:  # for type checkers and IDEs: the same names, imported eagerly
    from .mat import load_mat
    from .s3dis import find_rooms, load_room, load_s3dis
    from .scan import RoomPolygon, assign_rooms, load_rooms_file, load_scan, local_offset, merge_rooms, split_scene
    from .scene import CLASS_INDEX, ROOM_TYPES, S3DIS_CLASSES, Room, Scene, room_type_from_name
    from .txt import PointTable, read_xyzrgb
    from .sources import FORMATS, detect_format, load_scene
    from .pcd import read_pcd
    from .e57 import read_e57
    from .mesh import read_mesh
    from .raw import RawCloud
    from .gridmap import GridMap, MapAlphaWarning, decode_map_image, load_map

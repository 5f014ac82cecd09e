"""Stage 1, ingest: point clouds (S3DIS, 2D-3D-S .mat, PLY, LAS/LAZ) to a :class:`Scene`.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

_EXPORTS = {
    "load_mat": ".mat",
    "find_rooms": ".s3dis",
    "load_room": ".s3dis",
    "load_s3dis": ".s3dis",
    "RoomPolygon": ".scan",
    "assign_rooms": ".scan",
    "load_rooms_file": ".scan",
    "load_scan": ".scan",
    "local_offset": ".scan",
    "merge_rooms": ".scan",
    "split_scene": ".scan",
    "CLASS_INDEX": ".scene",
    "ROOM_TYPES": ".scene",
    "S3DIS_CLASSES": ".scene",
    "Room": ".scene",
    "Scene": ".scene",
    "room_type_from_name": ".scene",
    "PointTable": ".txt",
    "read_xyzrgb": ".txt",
    "FORMATS": ".sources",
    "detect_format": ".sources",
    "load_scene": ".sources",
}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)

if TYPE_CHECKING:  # for type checkers and IDEs: the same names, imported eagerly
    from .mat import load_mat
    from .s3dis import find_rooms, load_room, load_s3dis
    from .scan import RoomPolygon, assign_rooms, load_rooms_file, load_scan, local_offset, merge_rooms, split_scene
    from .scene import CLASS_INDEX, ROOM_TYPES, S3DIS_CLASSES, Room, Scene, room_type_from_name
    from .txt import PointTable, read_xyzrgb
    from .sources import FORMATS, detect_format, load_scene

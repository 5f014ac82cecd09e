"""Stage 2, metric maps: top-view colour map, traversability map, room map, on one grid.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

_EXPORTS = {name: module for module, names in {
    ".bundle": ("BUNDLE_VERSION", "BundleInfo", "read_bundle_info", "Edge", "MapBundle", "load_bundle", "save_bundle", "update_scene_json"),
    ".grid": ("Grid",),
    ".metric": ("NO_ROOM", "MapParams", "MetricMaps", "RoomInfo", "build_maps", "estimate_floor_z"),
    ".segment": ("Passage", "Region", "Segmentation", "SegmentOptions", "overhead_map", "segment_free_space"),
    ".auto": ("AutoRooms", "SparseScanWarning", "auto_rooms"),
    ".level": ("Levelling", "Storeys", "find_storeys", "keep_storey", "level_scene"),
    ".glass": ("GlassWalls", "find_glass_walls"),
    ".occupancy": ("GridMapMaps", "maps_from_grid_map"),
}.items() for name in names}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)

if TYPE_CHECKING:  # for type checkers and IDEs: the same names, imported eagerly
    from .bundle import BUNDLE_VERSION, BundleInfo, read_bundle_info, Edge, MapBundle, load_bundle, save_bundle, update_scene_json
    from .grid import Grid
    from .metric import NO_ROOM, MapParams, MetricMaps, RoomInfo, build_maps, estimate_floor_z
    from .segment import Passage, Region, SegmentOptions, Segmentation, overhead_map, segment_free_space
    from .auto import AutoRooms, SparseScanWarning, auto_rooms
    from .level import Levelling, Storeys, find_storeys, keep_storey, level_scene
    from .glass import GlassWalls, find_glass_walls
    from .occupancy import GridMapMaps, maps_from_grid_map

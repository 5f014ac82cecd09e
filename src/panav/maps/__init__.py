"""Stage 2, metric maps: top-view colour map, traversability map, room map, on one grid."""
from .bundle import BUNDLE_VERSION, MapBundle, load_bundle, save_bundle, update_scene_json
from .grid import Grid
from .metric import NO_ROOM, MapParams, MetricMaps, RoomInfo, build_maps, estimate_floor_z
from .segment import Passage, Region, Segmentation, overhead_map, segment_free_space
from .auto import AutoRooms, SparseScanWarning, auto_rooms

__all__ = ["BUNDLE_VERSION", "NO_ROOM", "AutoRooms", "Grid", "MapBundle", "MapParams", "MetricMaps", "Passage",
           "Region", "RoomInfo", "Segmentation", "SparseScanWarning", "auto_rooms", "build_maps", "estimate_floor_z", "load_bundle",
           "overhead_map", "save_bundle", "segment_free_space", "update_scene_json"]

"""Stage 2, metric maps: top-view colour map, traversability map, room map, on one grid."""
from .bundle import BUNDLE_VERSION, MapBundle, load_bundle, save_bundle, update_scene_json
from .grid import Grid
from .metric import NO_ROOM, MapParams, MetricMaps, RoomInfo, build_maps, estimate_floor_z

__all__ = ["BUNDLE_VERSION", "NO_ROOM", "Grid", "MapBundle", "MapParams", "MetricMaps", "RoomInfo", "build_maps",
           "estimate_floor_z", "load_bundle", "save_bundle", "update_scene_json"]

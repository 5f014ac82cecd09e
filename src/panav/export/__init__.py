"""Stage 7, export: Nav2 map, waypoints, route graph and privacy mask; scan-to-map alignment."""
from .frames import Alignment, estimate_alignment, parse_pair
from .nav2 import (ExportOptions, decode_scale, decode_trinary, export_nav2, occupancy_image, privacy_exposure,
                   route_graph, thin_path)

__all__ = ["Alignment", "ExportOptions", "decode_scale", "decode_trinary", "estimate_alignment", "export_nav2",
           "occupancy_image", "parse_pair", "privacy_exposure", "route_graph", "thin_path"]

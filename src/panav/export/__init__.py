"""Stage 7, export: Nav2 map, waypoints, route graph and privacy mask; scan-to-map alignment (point pairs, or
found by itself on the robot's map).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

_EXPORTS = {name: module for module, names in {
    ".frames": ("Alignment", "estimate_alignment", "parse_pair"),
    ".register": ("Registration", "UnsureAlignmentError", "register_to_map"),
    ".nav2": ("ExportOptions", "decode_scale", "decode_trinary", "export_nav2", "occupancy_image",
                   "privacy_exposure", "route_graph", "thin_path"),
}.items() for name in names}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)

if TYPE_CHECKING:  # for type checkers and IDEs: the same names, imported eagerly
    from .frames import Alignment, estimate_alignment, parse_pair
    from .register import Registration, UnsureAlignmentError, register_to_map
    from .nav2 import (ExportOptions, decode_scale, decode_trinary, export_nav2, occupancy_image, privacy_exposure,
        route_graph, thin_path)

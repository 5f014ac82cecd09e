"""Stage 3, topological map: rooms as nodes, doors and hallway junctions as edges.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

_EXPORTS = {name: module for module, names in {
    ".graph": ("HALLWAY_TYPES", "TOPOLOGY_RULES", "TopologyOptions", "Edge", "IsolatedRoomsWarning", "Node",
                    "TopoMap", "apply_given_topology", "build_topology", "cloud_gap", "door_gap_default",
                    "hall_gap_default", "min_passage_default", "topology_from_maps", "topomap_from_bundle"),
    ".io": ("load_topology", "parse_topology", "save_topology", "topology_dict"),
}.items() for name in names}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)

if TYPE_CHECKING:  # for type checkers and IDEs: the same names, imported eagerly
    from .graph import (HALLWAY_TYPES, TOPOLOGY_RULES, TopologyOptions, Edge, IsolatedRoomsWarning, Node, TopoMap, apply_given_topology,
        build_topology, cloud_gap, door_gap_default, hall_gap_default, min_passage_default, topology_from_maps,
        topomap_from_bundle)
    from .io import load_topology, parse_topology, save_topology, topology_dict

"""Stage 3, topological map: rooms as nodes, doors and hallway junctions as edges."""
from .graph import (HALLWAY_TYPES, Edge, IsolatedRoomsWarning, Node, TopoMap, apply_given_topology, build_topology,
                    cloud_gap, door_gap_default, hall_gap_default, min_passage_default, topology_from_maps,
                    topomap_from_bundle)
from .io import load_topology, parse_topology, save_topology, topology_dict

__all__ = ["HALLWAY_TYPES", "Edge", "IsolatedRoomsWarning", "Node", "TopoMap", "apply_given_topology",
           "build_topology", "cloud_gap", "door_gap_default", "hall_gap_default", "load_topology", "parse_topology",
           "min_passage_default", "save_topology", "topology_dict", "topology_from_maps", "topomap_from_bundle"]

"""Topology files: ``nodes`` [{name, type, optional x, y}] and ``edges`` [[a, b], ...] (JSON or YAML).

This is the form of the S3DIS room graphs in ``panav/data/s3dis_topology/*.json`` and of
a graph marked by hand (the paper's real-office experiment).
"""
from __future__ import annotations

import math
import os
import warnings

from .._io import load_structured, to_json, write_text_atomic
from ..errors import DataFormatError, PanavWarning
from ..ingest.scene import ROOM_TYPES, room_type_from_name
from .graph import Edge, Node, TopoMap


def parse_topology(data, *, source: str = "topology") -> TopoMap:
    """A :class:`TopoMap` from the parsed content of a topology file."""
    if not isinstance(data, dict) or not isinstance(data.get("nodes"), list) or not isinstance(data.get("edges"), list):
        raise DataFormatError(f"{source}: expected 'nodes' and 'edges' lists")
    nodes, names = [], set()
    for i, n in enumerate(data["nodes"]):
        if isinstance(n, str):
            n = {"name": n}
        if not isinstance(n, dict) or not isinstance(n.get("name"), str) or not n["name"].strip():
            raise DataFormatError(f"{source}: node #{i + 1} needs a name (a word like office_3)")
        name = n["name"]
        if name in names:
            raise DataFormatError(f"{source}: node {name} is listed twice")
        names.add(name)
        pos = None
        if n.get("x") is not None and n.get("y") is not None:
            try:
                pos = (float(n["x"]), float(n["y"]))
            except (TypeError, ValueError):
                raise DataFormatError(f"{source}: node {name}: x, y must be numbers [m]") from None
            if not all(math.isfinite(v) and abs(v) < 1e7 for v in pos):
                raise DataFormatError(f"{source}: node {name}: x, y must be finite metres under 1e7")
        rtype = n.get("type") or room_type_from_name(name)
        if not isinstance(rtype, str):
            raise DataFormatError(f"{source}: node {name}: type must be a word, got {rtype!r}")
        if rtype not in ROOM_TYPES:
            warnings.warn(f"{source}: room {name} has the type '{rtype}', not an S3DIS type; kept as given",
                          PanavWarning, stacklevel=2)
        nodes.append(Node(name, rtype, pos))
    edges, seen = [], set()
    for i, e in enumerate(data["edges"]):
        try:
            edge = Edge.from_dict(e)
        except (KeyError, TypeError, IndexError):
            raise DataFormatError(f"{source}: edge #{i + 1} is not [a, b]: {e!r}") from None
        for end in (edge.a, edge.b):
            if end not in names:
                raise DataFormatError(f"{source}: edge #{i + 1} names unknown room '{end}'")
        if edge.a == edge.b:
            raise DataFormatError(f"{source}: edge #{i + 1} joins {edge.a} to itself")
        if (edge.a, edge.b) not in seen:
            seen.add((edge.a, edge.b))
            edges.append(edge)
    return TopoMap(tuple(nodes), tuple(sorted(edges, key=lambda e: (e.a, e.b))))


def load_topology(path: str | os.PathLike) -> TopoMap:
    """Read a topology file (JSON or YAML)."""
    return parse_topology(load_structured(path), source=str(path))


def topology_dict(topo: TopoMap) -> dict:
    nodes = []
    for n in topo.nodes:
        d = {"name": n.name, "type": n.type}
        if n.center_m is not None:
            d["x"], d["y"] = round(n.center_m[0], 3), round(n.center_m[1], 3)
        nodes.append(d)
    return {"nodes": nodes, "edges": [[e.a, e.b] for e in topo.edges]}


def save_topology(topo: TopoMap, path: str | os.PathLike) -> None:
    write_text_atomic(path, to_json(topology_dict(topo)))

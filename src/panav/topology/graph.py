"""The topological map: rooms as nodes, doors and hallway junctions as edges.

Paper, METHOD, "Topological Map": a non-hallway room is joined to a hallway when their
point clouds come within ``door_gap_m``; two hallways are joined within ``hall_gap_m``.
Only pairs whose bounding boxes, grown by the gap, overlap are tested; each test
voxel-downsamples the two clouds near each other and asks a KD-tree (scipy).
"""
from __future__ import annotations

import os
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from ..errors import PanavWarning
from ..ingest.scene import Scene
from ..maps.bundle import Edge  # noqa: F401  (the bundle stores the graph's edges; re-exported here)
from .._arrays import column_max, column_min
from .._lazy import lazy_module

nx = lazy_module("networkx")  # imported on first use
_spatial = lazy_module("scipy.spatial")
_kernels = lazy_module(__package__ + "._kernels")  # numba-compiled; imported on first use

door_gap_default = 0.1  # [m] room-hallway clouds closer than this share a door
hall_gap_default = 3.5  # [m] hallway clouds closer than this meet at a junction
voxel_default = 0.05  # [m] voxel side of the downsampling before the distance test
HALLWAY_TYPES = ("hallway",)


TOPOLOGY_RULES = ("auto", "clouds", "free-space")  #: how edges are found: ``auto`` picks by source


@dataclass(frozen=True)
class TopologyOptions:
    """How the room graph is found: ``rule`` (``clouds``: the paper's point-cloud proximity, the S3DIS
    default; ``free-space``: rooms whose free cells touch, the default for own scans; ``auto``: by
    source), the door and junction gaps of the cloud rule [m], the shortest shared free boundary of
    the free-space rule [m]."""

    rule: str = "auto"
    door_gap_m: float = door_gap_default
    hall_gap_m: float = hall_gap_default
    min_passage_m: float = 0.3  # [m]

    def validate(self) -> None:
        from ..errors import InputError, check_number

        if self.rule not in TOPOLOGY_RULES:
            raise InputError(f"--topology-rule must be auto, clouds or free-space, got '{self.rule}'")
        check_number("--door-gap", self.door_gap_m, lo=0.0, hi=10.0, lo_open=True, unit="m")
        check_number("--hall-gap", self.hall_gap_m, lo=0.0, hi=100.0, lo_open=True, unit="m")
        check_number("--min-passage", self.min_passage_m, lo=0.0, hi=10.0, unit="m")

    def rule_for(self, source: str, *, auto_rooms: bool) -> str:
        """The rule used for a scene of ``source`` (``format:path``): ``auto`` is free-space for own scans and
        2-D maps, the paper's point-cloud rule for S3DIS and 2D-3D-S."""
        if self.rule != "auto":
            return self.rule
        return "free-space" if auto_rooms or source.split(":", 1)[0] not in ("s3dis", "mat") else "clouds"


class IsolatedRoomsWarning(PanavWarning):
    """Rooms with no edge: left out of routing."""


@dataclass(frozen=True)
class Node:
    """A room of the topological map (``center_m`` [m] map frame, or None if unknown)."""

    name: str
    type: str
    center_m: tuple[float, float] | None = None


@dataclass(frozen=True)
class TopoMap:
    """Rooms and their connections."""

    nodes: tuple[Node, ...]
    edges: tuple[Edge, ...]

    def graph(self) -> nx.Graph:
        """A networkx graph; node attributes ``type`` and ``pos`` ((x, y) [m] or None)."""
        g = nx.Graph()
        for n in self.nodes:
            g.add_node(n.name, type=n.type, pos=n.center_m)
        for e in self.edges:
            g.add_edge(e.a, e.b, kind=e.kind, portal=e.portal_m)
        return g

    def isolated(self) -> list[str]:
        used = {e.a for e in self.edges} | {e.b for e in self.edges}
        return [n.name for n in self.nodes if n.name not in used]

    def neighbours(self, name: str) -> list[str]:
        return sorted({e.b for e in self.edges if e.a == name} | {e.a for e in self.edges if e.b == name})


def voxel_down(points: np.ndarray, voxel_m: float) -> np.ndarray:
    """One point per occupied voxel (the first), float64 (M, 3) [m]."""
    if len(points) == 0:
        return np.empty((0, 3))
    lo = column_min(points).astype(np.float64)
    dims = (np.floor((column_max(points) - lo) / voxel_m).astype(np.int64) + 1)
    if int(np.prod(dims)) <= _kernels.MAX_VOXELS:
        keep = _kernels.voxel_first(np.ascontiguousarray(points), float(voxel_m), lo, dims)
    else:  # a huge room: sort instead of a dense bitmap
        q = np.floor((points - lo) / voxel_m).astype(np.int64)
        _, keep = np.unique((q[:, 0] * dims[1] + q[:, 1]) * dims[2] + q[:, 2], return_index=True)
    return points[np.sort(keep)].astype(np.float64)


def _near_box(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    xy = points[:, :2]
    return points[(xy[:, 0] >= lo[0]) & (xy[:, 0] <= hi[0]) & (xy[:, 1] >= lo[1]) & (xy[:, 1] <= hi[1])]


class _Cloud:
    """A room's downsampled cloud with its 2-D box; coarser copies made on demand."""

    def __init__(self, points: np.ndarray, voxel_m: float):
        self.pts = voxel_down(points, voxel_m)
        self.voxel_m = voxel_m
        self.lo = column_min(self.pts[:, :2]) if len(self.pts) else np.full(2, np.inf)
        self.hi = column_max(self.pts[:, :2]) if len(self.pts) else np.full(2, -np.inf)
        self._coarse: dict[float, np.ndarray] = {}

    def at(self, voxel_m: float) -> np.ndarray:
        """The cloud downsampled to ``voxel_m`` [m] (>= the base voxel)."""
        if voxel_m <= self.voxel_m:
            return self.pts
        if voxel_m not in self._coarse:
            self._coarse[voxel_m] = voxel_down(self.pts, voxel_m)
        return self._coarse[voxel_m]


def _gap(a: _Cloud, b: _Cloud, within_m: float):
    """(gap_m, portal (x, y)) of two clouds closer than ``within_m`` [m], else None.

    Distances are exact to about ``max(voxel, within_m / 20)``: a 3.5 m junction test
    needs no 5 cm precision.
    """
    voxel = max(a.voxel_m, within_m / 20)
    qa = _near_box(a.at(voxel), b.lo - within_m, b.hi + within_m)
    qb = _near_box(b.at(voxel), a.lo - within_m, a.hi + within_m)
    if len(qa) == 0 or len(qb) == 0:
        return None
    small, big = (qa, qb) if len(qa) <= len(qb) else (qb, qa)
    d, idx = _spatial.cKDTree(small).query(big, k=1, distance_upper_bound=within_m)
    i = int(np.argmin(d))
    if not np.isfinite(d[i]) or d[i] >= within_m:
        return None
    mid = (big[i, :2] + small[idx[i], :2]) / 2
    return float(d[i]), (float(mid[0]), float(mid[1]))


def cloud_gap(a: np.ndarray, b: np.ndarray, *, within_m: float, voxel_m: float = voxel_default):
    """Smallest distance [m] between clouds a and b (float (N, 3) [m]) if below ``within_m``.

    Both clouds are voxel-downsampled (``voxel_m``), so the distance is exact to about
    a voxel. Returns (gap_m, (x, y) midway between the closest pair) or None.
    """
    return _gap(_Cloud(a, voxel_m), _Cloud(b, voxel_m), within_m)


def build_topology(scene: Scene, *, door_gap_m: float = door_gap_default, hall_gap_m: float = hall_gap_default,
                   voxel_m: float = voxel_default, hallway_types: tuple[str, ...] = HALLWAY_TYPES,
                   centers: dict[str, tuple[float, float]] | None = None, progress=None) -> TopoMap:
    """The topological map of a scene from point-cloud proximity.

    Parameters
    ----------
    scene : Scene
    door_gap_m : float, keyword-only
        A non-hallway room and a hallway whose clouds come within this [m] are joined.
    hall_gap_m : float, keyword-only
        Two hallways whose clouds come within this [m] are joined.
    voxel_m : float, keyword-only
        Voxel side of the downsampling [m] (distances are exact to about this).
    hallway_types : tuple of str, keyword-only
        Room types that count as hallways.
    centers : dict, optional, keyword-only
        Room name -> (x, y) [m] node positions (from the metric maps).

    Returns
    -------
    TopoMap
        Edges sorted by name; rooms with no edge trigger an :class:`IsolatedRoomsWarning`.
    """
    from ..errors import check_number

    check_number("--door-gap", door_gap_m, lo=0.0, hi=10.0, lo_open=True, unit="m")
    check_number("--hall-gap", hall_gap_m, lo=0.0, hi=100.0, lo_open=True, unit="m")
    rooms = scene.rooms
    hall = np.array([r.type in hallway_types for r in rooms])
    with ThreadPoolExecutor(max(1, min(4, os.cpu_count() or 1))) as pool:  # the kernel releases the GIL
        clouds = list(pool.map(lambda r: _Cloud(r.points, voxel_m), rooms))
    lo = np.array([c.lo for c in clouds])
    hi = np.array([c.hi for c in clouds])
    pairs = []
    for i in range(len(rooms)):  # loop over room pairs (not points); boxes prune most of them
        for j in range(i + 1, len(rooms)):
            if not (hall[i] or hall[j]):
                continue
            gap = hall_gap_m if (hall[i] and hall[j]) else door_gap_m
            if (lo[i] - gap <= hi[j]).all() and (lo[j] - gap <= hi[i]).all():
                pairs.append((i, j, gap))
    edges = []
    for n, (i, j, gap) in enumerate(pairs):
        hit = _gap(clouds[i], clouds[j], gap)
        if hit is not None:
            a, b = sorted((rooms[i].name, rooms[j].name))
            edges.append(Edge(a, b, "junction" if hall[i] and hall[j] else "door", hit[0], hit[1]))
        if progress:
            progress("topology", n + 1, len(pairs))
    centers = centers or {}
    topo = TopoMap(tuple(Node(r.name, r.type, centers.get(r.name)) for r in rooms),
                   tuple(sorted(edges, key=lambda e: (e.a, e.b))))
    lonely = topo.isolated()
    if lonely:
        warnings.warn(IsolatedRoomsWarning(
            f"{len(lonely)} room(s) with no door or junction are left out of routing: {', '.join(lonely)}"),
            stacklevel=2)
    return topo


min_passage_default = TopologyOptions.min_passage_m  # [m] free boundary two rooms must share to be joined (free-space rule)


def topology_from_maps(maps, *, min_passage_m: float = min_passage_default,
                       hallway_types: tuple[str, ...] = HALLWAY_TYPES) -> TopoMap:
    """The topological map from the metric maps: rooms joined where their free cells touch.

    The free-space rule (for own scans and ``--rooms auto``): two regions, whatever their
    types, are joined when traversable cells of one are 4-adjacent to traversable cells of
    the other along at least ``min_passage_m`` [m]; the portal is the boundary cell nearest to
    the middle of the shared boundary. Unlike the cloud rule it needs no wall thickness and
    joins no two hallways across a room. A room-room passage (a suite's inner door, an office
    open to its neighbour) is a ``door`` as a room-hallway one is, as the paper's real-world
    graph joins every pair of neighbouring nodes; routes still pass only through transit rooms,
    but a room whose doors all open into other rooms is reached through them
    (:func:`panav.planning.routes.transit_graph`), not left out of routing.

    Parameters
    ----------
    maps : MetricMaps
    min_passage_m : float, keyword-only
        Shortest shared free boundary [m].
    hallway_types : tuple of str, keyword-only

    Returns
    -------
    TopoMap
    """
    from ..errors import check_number

    check_number("--min-passage", min_passage_m, lo=0.0, hi=10.0, unit="m")
    rid, free = maps.room_id, maps.traversable
    n = len(maps.rooms)
    hall = np.array([r.type in hallway_types for r in maps.rooms] + [False])
    keys, rows, cols = [], [], []
    for dr, dc in ((0, 1), (1, 0)):  # 4-neighbours: east and south cover every pair once
        a, b = rid[: rid.shape[0] - dr, : rid.shape[1] - dc], rid[dr:, dc:]
        fa, fb = free[: rid.shape[0] - dr, : rid.shape[1] - dc], free[dr:, dc:]
        m = fa & fb & (a != b) & (a >= 0) & (b >= 0)
        r, c = np.nonzero(m)
        lo, hi = np.minimum(a[m], b[m]).astype(np.int64), np.maximum(a[m], b[m]).astype(np.int64)
        keys.append(lo * (n + 1) + hi)
        rows.append(r + dr / 2)
        cols.append(c + dc / 2)
    key = np.concatenate(keys)
    edges = []
    if key.size:
        rows, cols = np.concatenate(rows), np.concatenate(cols)
        uniq, inv = np.unique(key, return_inverse=True)
        count = np.bincount(inv)
        mr, mc = np.bincount(inv, rows) / count, np.bincount(inv, cols) / count
        d2 = (rows - mr[inv]) ** 2 + (cols - mc[inv]) ** 2
        order = np.lexsort((d2, inv))  # per pair, the boundary cell nearest the middle first
        first = order[np.searchsorted(inv[order], np.arange(len(uniq)))]
        res = maps.grid.resolution
        for k, u in enumerate(uniq.tolist()):  # loop over room pairs
            if count[k] * res < min_passage_m:
                continue
            i, j = divmod(u, n + 1)
            x, y = maps.grid.cell_to_world(rows[first[k]], cols[first[k]])
            a, b = sorted((maps.rooms[i].name, maps.rooms[j].name))
            edges.append(Edge(a, b, "junction" if hall[i] and hall[j] else "door", 0.0, (float(x), float(y))))
    topo = TopoMap(tuple(Node(r.name, r.type, tuple(r.center_m)) for r in maps.rooms),
                   tuple(sorted(edges, key=lambda e: (e.a, e.b))))
    lonely = topo.isolated()
    if lonely:
        warnings.warn(IsolatedRoomsWarning(
            f"{len(lonely)} room(s) with no door or junction are left out of routing: {', '.join(lonely)}"),
            stacklevel=2)
    return topo


def topomap_from_bundle(rooms, edges) -> TopoMap:
    """The topological map stored in a map bundle (``RoomInfo`` rooms, :class:`Edge` records or their dicts)."""
    return TopoMap(tuple(Node(r.name, r.type, tuple(r.center_m)) for r in rooms),
                   tuple(sorted((e if isinstance(e, Edge) else Edge.from_dict(e) for e in edges),
                                key=lambda e: (e.a, e.b))))


def apply_given_topology(scene_rooms: list[str], given: TopoMap) -> TopoMap:
    """Check a hand-made topology against a scene's room names; keep its edges.

    Raises
    ------
    DataFormatError
        The file names a room the scene does not have.
    """
    from ..errors import DataFormatError

    names = set(scene_rooms)
    unknown = sorted({n.name for n in given.nodes} - names)
    if unknown:
        raise DataFormatError(f"topology names room(s) not in the scan: {', '.join(unknown[:5])}",
                              hint="node names must match the room names (see `panav rooms`)")
    return given

"""Candidate routes: genuinely different ways through the building's transit rooms.

Paper, METHOD, "Path Generation": simple paths of rooms from start to goal whose
intermediate rooms are all hallways; "if one path is a subpath of another, the longer
one is removed"; the k shortest are kept. The paper enumerates every simple path by
DFS, which is exponential; here routes are generated lazily in increasing length
(Yen's k-shortest simple paths, ``networkx.shortest_simple_paths``) on the transit
subgraph, and each is accepted unless it is a *detour* of a route already accepted.

Detour rules (``rule``):

``"paper"``
    Q is a detour of an accepted P when P's rooms are a subset of Q's rooms (Q visits
    everything P does, and more).
``"combined"`` (default)
    Q is a detour of P when P's rooms are a subset of Q's rooms **and** Q overlaps P by
    more than ``overlap`` (default 0.7). With metric paths, the overlap is the fraction
    of Q's path cells lying within ``overlap_tol_m`` (0.3 m) of P's path; without them,
    the fraction of Q's rooms that P also visits. So on a ring corridor both directions
    are kept (the long way shares few cells with the short way), while a route that only
    adds a loop through a junction's corner (its path runs along P's) is dropped.
``"overlap"``
    Q is a detour of P when the overlap alone exceeds ``overlap``.

No two candidates are the same room sequence. The work is bounded by
``max_examined`` routes and ``time_limit_s``; the result says when a bound was hit.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Iterator, Sequence

import networkx as nx
import numpy as np
from scipy.spatial import cKDTree

from ..errors import InputError, NoRouteError, NoTransitRouteError, UnknownRoomError, UnrealisedRouteError

RULES = ("combined", "paper", "overlap")
overlap_default = 0.7  # fraction of a route's path shared with an accepted one that makes it a detour
overlap_tol_default = 0.3  # [m] cells this close to an accepted path count as shared
max_examined_default = 400  # routes examined at most per query
time_limit_default = 5.0  # [s] per query


@dataclass(frozen=True)
class Route:
    """A room sequence from start to goal.

    Attributes
    ----------
    rooms : tuple of str
    weight : float
        Its length in the search: metres through the portals where positions are
        known, else hops.
    """

    rooms: tuple[str, ...]
    weight: float

    @property
    def hops(self) -> int:
        return len(self.rooms) - 1


@dataclass
class RouteSearch:
    """The outcome of a candidate search."""

    routes: list[Route]
    examined: int
    rule: str
    bound: str | None = None  # which bound stopped the search early, if any
    seconds: float = 0.0
    rejected: list[tuple[tuple[str, ...], tuple[str, ...]]] = field(default_factory=list)  # (detour, of route)
    metric: bool = False  # True when the overlap test used metric paths
    unrealised: list[tuple[tuple[str, ...], str]] = field(default_factory=list)  # (route, why it cannot be walked)
    fallback: str | None = None  # why the routes are not the usual ones (no route through the transit rooms)
    through: tuple[str, ...] = ()  # rooms of other types the routes may also pass (no transit route connects)
    walk: bool = False  # the one candidate is the A* path over the whole map (no route of the graph realised)
    entry: tuple[str, ...] = ()  # rooms every route walks to reach an endpoint whose doors open into rooms (a suite)


def close_names(name: str, names: Sequence[str]) -> str:
    import difflib

    close = difflib.get_close_matches(name, list(names), n=3, cutoff=0.5)
    return f"did you mean {' or '.join(close)}?" if close else "see `panav rooms`"


def _entry_chain(graph: nx.Graph, end: str, other: str, transit: Sequence[str]) -> list[str] | None:
    """The rooms from ``end`` to the nearest room with a transit neighbour, through rooms only (a suite's office
    reached through its anteroom): ``[end, ..., last]``; None when ``end`` has a transit neighbour (or the other
    endpoint) itself, or no transit room can be reached."""
    def is_transit(n):
        return graph.nodes[n].get("type") in transit

    if any(is_transit(n) or n == other for n in graph.neighbors(end)):
        return None
    prev: dict[str, str | None] = {end: None}
    todo = [end]
    while todo:  # breadth first over rooms (a suite has a few)
        nxt = []
        for u in todo:
            for v in sorted(graph.neighbors(u)):
                if v in prev or v == other:
                    continue
                if is_transit(v):
                    chain, x = [], u
                    while x is not None:
                        chain.append(x)
                        x = prev[x]
                    return chain[::-1]
                prev[v] = u
                nxt.append(v)
        todo = nxt
    return None


def _weight(graph: nx.Graph, a: str, b: str, positioned: bool) -> float:
    """Metres centre -> portal -> centre of the edge (a, b) (a hop's 1 without positions)."""
    if not positioned:
        return 1.0
    d = graph.edges[a, b]
    pa, pb = np.asarray(graph.nodes[a]["pos"]), np.asarray(graph.nodes[b]["pos"])
    portal = d.get("portal")
    w = (float(np.linalg.norm(pa - np.asarray(portal)) + np.linalg.norm(np.asarray(portal) - pb))
         if portal is not None else float(np.linalg.norm(pa - pb)))
    return max(w, 1e-6)


def _entry_chains(graph: nx.Graph, start: str, goal: str, transit: Sequence[str]) -> dict[str, list[str]]:
    """Each endpoint whose doors all open into other rooms, with the rooms from it to a transit room
    (:func:`_entry_chain`)."""
    return {e: c for e, c in ((start, _entry_chain(graph, start, goal, transit)),
                              (goal, _entry_chain(graph, goal, start, transit))) if c is not None}


def transit_graph(graph: nx.Graph, start: str, goal: str, *, transit: Sequence[str] = ("hallway",),
                  through: Sequence[str] = ()) -> nx.Graph:
    """The subgraph a route may use: transit rooms (and the rooms named in ``through``) plus the two endpoints.

    Edge weight ``w``: metres centre -> portal -> centre where the nodes have a ``pos``
    (and the edge a ``portal``), else 1 (a hop). An endpoint whose doors all open into other rooms (an office of
    a suite, reached through its anteroom) is joined to the transit rooms its nearest such room opens onto; the
    rooms on the way are in ``graph["chains"][endpoint]`` and every route walks them (:func:`iter_routes`).

    Raises
    ------
    UnknownRoomError, InputError
        Unknown rooms, start == goal, or an endpoint left out of routing (no edge).
    """
    for role, name in (("start", start), ("goal", goal)):
        if name not in graph:
            raise UnknownRoomError(f"unknown {role} room '{name}'", hint=close_names(name, graph.nodes))
    if start == goal:
        raise InputError(f"start and goal are the same room ({start})")
    for name in (start, goal):
        if graph.degree(name) == 0:
            raise NoRouteError(f"{name} has no door or junction: it is left out of routing",
                               hint="check the topology (`panav rooms`) or give one with --topology")
    keep = {n for n, d in graph.nodes(data=True) if d.get("type") in transit} | {start, goal} \
        | (set(through) & set(graph.nodes))
    chains = _entry_chains(graph, start, goal, transit)
    positioned = all(graph.nodes[n].get("pos") is not None for n in keep | {r for c in chains.values() for r in c})
    sub = nx.Graph()
    sub.add_nodes_from((n, graph.nodes[n]) for n in keep)
    for a, b, d in graph.edges(data=True):
        if a in keep and b in keep and not ({a, b} & set(chains)):
            sub.add_edge(a, b, **d, w=_weight(graph, a, b, positioned))
    for end in (start, goal):
        chain = chains.get(end)
        if chain is None:  # its own doors
            for n in graph.neighbors(end):
                if n in keep:
                    sub.add_edge(end, n, **graph.edges[end, n], w=_weight(graph, end, n, positioned))
            continue
        walk = sum(_weight(graph, a, b, positioned) for a, b in zip(chain, chain[1:]))
        last = chain[-1]
        for n in graph.neighbors(last):
            if n in keep and n not in chains:
                sub.add_edge(end, n, **graph.edges[last, n], w=walk + _weight(graph, last, n, positioned))
    sub.graph["metric"] = positioned
    sub.graph["chains"] = chains
    return sub


def iter_routes(graph: nx.Graph, start: str, goal: str, *, transit: Sequence[str] = ("hallway",),
                through: Sequence[str] = ()) -> Iterator[Route]:
    """Every transit route from ``start`` to ``goal`` (through transit rooms and the rooms named in ``through``),
    lazily, in increasing length.

    A generator (Yen's algorithm): the first routes cost about one shortest-path search
    each, so callers take what they need and stop. An endpoint reached through other rooms (a suite) has them
    at its end of every route (:func:`transit_graph`).
    """
    sub = transit_graph(graph, start, goal, transit=transit, through=through)
    chains = sub.graph["chains"]
    head = tuple(chains.get(start, (start,)))
    tail = tuple(reversed(chains.get(goal, (goal,))))
    try:
        for path in nx.shortest_simple_paths(sub, start, goal, weight="w"):
            # endpoints appear only at the ends of a path, so intermediates are transit (or through) rooms
            yield Route(head + tuple(path[1:-1]) + tail,
                        float(sum(sub.edges[a, b]["w"] for a, b in zip(path, path[1:]))))
    except nx.NetworkXNoPath:
        return


def path_overlap(q_cells: np.ndarray, p_cells: np.ndarray, *, resolution: float,
                 tol_m: float = overlap_tol_default) -> float:
    """Fraction of path Q's cells (K, 2) within ``tol_m`` [m] of path P's cells."""
    if len(q_cells) == 0:
        return 1.0
    d, _ = cKDTree(p_cells).query(q_cells, k=1, distance_upper_bound=tol_m / resolution + 1e-9)
    return float(np.isfinite(d).mean())


def room_overlap(q: Sequence[str], p: Sequence[str]) -> float:
    """Fraction of Q's rooms that P also visits."""
    ps = set(p)
    return sum(1 for r in q if r in ps) / len(q)


def candidate_routes(graph: nx.Graph, start: str, goal: str, *, k: int = 5, transit: Sequence[str] = ("hallway",),
                     through: Sequence[str] = (), rule: str = "combined", overlap: float = overlap_default,
                     path_cells: Callable[[tuple[str, ...]], np.ndarray | None] | None = None,
                     resolution: float = 0.02, overlap_tol_m: float = overlap_tol_default,
                     max_examined: int = max_examined_default,
                     time_limit_s: float = time_limit_default) -> RouteSearch:
    """Up to ``k`` candidate routes that are not detours of each other.

    Parameters
    ----------
    graph : networkx.Graph
        Rooms with a ``type`` (and optional ``pos``); see :meth:`TopoMap.graph`.
    start, goal : str
    k : int, keyword-only
    transit : sequence of str, keyword-only
        Room types a route may pass through.
    through : sequence of str, keyword-only
        Room names a route may also pass through, whatever their type (what :func:`panav.planning.plan_routes`
        allows when no route connects the rooms through transit rooms alone).
    rule : {'combined', 'paper', 'overlap'}, keyword-only
        The detour rule (see the module docstring).
    overlap : float, keyword-only
        Overlap fraction above which a route is a detour.
    path_cells : callable, optional, keyword-only
        rooms -> (K, 2) metric path cells; None or a NoRouteError (its message the reason) when it cannot be
        realised. With it the overlap is measured on metric paths, and routes that cannot be realised are
        left out of the candidates and listed, with their reason, in ``unrealised``.
    resolution : float, keyword-only
        Cell side [m] of those paths.
    max_examined, time_limit_s : keyword-only
        Bounds on the work.

    Raises
    ------
    NoRouteError
        No route at all between the rooms.
    """
    if rule not in RULES:
        raise InputError(f"unknown detour rule '{rule}'", hint=f"one of {', '.join(RULES)}")
    if k < 1:
        raise InputError(f"k must be >= 1, got {k}")
    if not 0 < overlap <= 1:
        raise InputError(f"overlap must be in (0, 1], got {overlap}")
    t0 = time.perf_counter()
    accepted: list[Route] = []
    cells: dict[tuple[str, ...], np.ndarray] = {}
    out = RouteSearch([], 0, rule, metric=path_cells is not None)
    seen: set[tuple[str, ...]] = set()
    why: dict[tuple[str, ...], str] = {}

    def cells_of(r: tuple[str, ...]):
        if r not in cells:
            try:
                cells[r] = path_cells(r)
            except NoRouteError as exc:  # the reason is listed with the route
                cells[r] = None
                why[r] = exc.message
        return cells[r]

    out.through = tuple(through)
    for route in iter_routes(graph, start, goal, transit=transit, through=through):
        out.examined += 1
        if route.rooms in seen:
            continue
        seen.add(route.rooms)
        if path_cells is not None and cells_of(route.rooms) is None:  # cannot be realised: listed with its reason
            out.unrealised.append((route.rooms, why.get(route.rooms, "cannot be realised on the map")))
        else:
            detour_of = None
            for p in accepted:
                subset = set(p.rooms) <= set(route.rooms)
                if rule == "paper":
                    is_detour = subset
                else:
                    if rule == "combined" and not subset:
                        continue
                    if path_cells is not None:
                        ov = path_overlap(cells_of(route.rooms), cells_of(p.rooms), resolution=resolution,
                                          tol_m=overlap_tol_m)
                    else:
                        ov = room_overlap(route.rooms, p.rooms)
                    is_detour = ov > overlap
                if is_detour:
                    detour_of = p
                    break
            if detour_of is None:
                accepted.append(route)
            else:
                out.rejected.append((route.rooms, detour_of.rooms))
        if len(accepted) >= k:
            break
        if out.examined >= max_examined:
            out.bound = f"examined {max_examined} routes"
            break
        if time.perf_counter() - t0 > time_limit_s:
            out.bound = f"time limit {time_limit_s:g} s"
            break
    out.seconds = time.perf_counter() - t0
    if not accepted:
        if out.examined == 0:
            raise NoTransitRouteError(f"no route from {start} to {goal} through {', '.join(transit)} rooms"
                                      + (f" and {', '.join(through)}" if through else ""),
                                      hint="widen --transit (e.g. hallway,lobby) or check the topology")
        err = UnrealisedRouteError(f"no route from {start} to {goal} can be realised on the map "
                           f"({out.examined} examined)", hint="try a smaller --robot-radius")
        err.search = out  # what was examined, and why each was left out
        raise err
    out.routes = accepted
    out.entry = tuple(dict.fromkeys(r for c in _entry_chains(graph, start, goal, transit).values() for r in c[1:]))
    return out

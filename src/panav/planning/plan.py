"""``panav plan``: candidate routes realised as metric paths, plus the A* baseline."""
from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field, replace

import networkx as nx

from ..maps.grid import Grid
from ..maps.metric import MetricMaps
from .costmap import Costmap, build_costmap, centre_range_default, centre_weight_default, robot_radius_default
from .paths import MetricPath, PathPlanner
from .routes import Route, RouteSearch, candidate_routes, overlap_default
from ..errors import NoRouteError, NoTransitRouteError, PanavWarning, UnrealisedRouteError
from ..records import PLAN_VERSION, plan_dict_v2



ROUTE, PRIVACY_PATH, FRONTIER = "route", "privacy-path", "frontier"  #: candidate kinds
SHOWN = (ROUTE, FRONTIER)  #: the kinds a VLM is shown and the oracle chooses among


class UnroutedWarning(PanavWarning):
    """The candidates are not routes through transit rooms alone: none joins start and goal, and the routes also
    pass the other rooms the A* path crosses (``search.through``); or no route of the rooms' graph can be realised
    on the map, but the robot can walk from start to goal (round a room cut in two, through a room the graph has no
    passage for), and the plan's one candidate is that A* path."""


@dataclass(frozen=True)
class Candidate:
    """A candidate: its id (0 = shortest) and metric path.

    ``kind``: ``"route"`` for the k candidate routes of the topological map (the paper's
    candidates), ``"frontier"`` for the privacy frontier's paths added to them (``--frontier``:
    least-cost paths for several prices of privacy; both are what a VLM is shown and the oracle
    chooses among), ``"privacy-path"`` for the least-cost path a privacy-path selector adds.
    """

    id: int
    path: MetricPath
    kind: str = ROUTE

    @property
    def rooms(self) -> tuple[str, ...]:
        return self.path.rooms

    def to_dict(self) -> dict:
        return {"id": self.id, "kind": self.kind, **self.path.to_dict()}

    @classmethod
    def from_dict(cls, d: dict) -> "Candidate":
        import numpy as np

        path = MetricPath(tuple(d.get("rooms", ())), np.asarray(d["cells"], np.int32).reshape(-1, 2),
                          np.asarray(d.get("waypoints_m", []), np.float64).reshape(-1, 2), float(d["length_m"]),
                          float(d.get("start_moved_m", 0.0)), float(d.get("goal_moved_m", 0.0)))
        return cls(int(d["id"]), path, str(d.get("kind", ROUTE)))


@dataclass
class Plan:
    """The candidates of one episode and everything needed to choose and draw them."""

    start: str
    goal: str
    instruction: str
    grid: Grid
    candidates: list[Candidate]
    baseline: MetricPath | None
    search: RouteSearch
    params: dict
    timings: dict = field(default_factory=dict)
    selector: str | None = None
    selected: int | None = None
    selection: dict = field(default_factory=dict)  # selector-specific record (votes, scores, ...)

    def candidate(self, cid: int) -> Candidate:
        for c in self.candidates:
            if c.id == cid:
                return c
        raise KeyError(cid)

    @property
    def routes(self) -> list[Candidate]:
        """The candidates to choose among (kinds ``route`` and ``frontier``): what a VLM is shown and the oracle
        chooses among."""
        return [c for c in self.candidates if c.kind in SHOWN]

    def with_selection(self, selection) -> "Plan":
        """A new plan that records ``selection`` (a :class:`panav.selection.Selection`); this one is unchanged.

        A candidate the selector added (privacy-path) joins the candidates.
        """
        cands = list(self.candidates)
        if selection.candidate is not None and all(c.id != selection.candidate.id for c in cands):
            cands.append(selection.candidate)
        record = dict(selection.record)
        if selection.fallback is not None:
            record["fallback"] = dict(selection.fallback)
        return replace(self, candidates=cands, selector=selection.selector, selected=selection.selected,
                       selection=record, timings=dict(self.timings))

    @property
    def through_rooms(self) -> tuple[str, ...]:
        """Rooms of other types than the transit ones that the candidates may pass (names): the rooms every route
        walks to reach an endpoint whose doors all open into other rooms (``search.entry``: a suite's anteroom),
        those of ``search.through`` where no route joins start and goal through transit rooms alone, and the A*
        walk's rooms where it is the one candidate. What the privacy path and the frontier may pass too."""
        walk = tuple(self.search.routes[0].rooms) if self.search.walk and self.search.routes else ()
        return tuple(dict.fromkeys(tuple(self.search.through) + walk + tuple(self.search.entry)))

    def examined_routes(self) -> list[dict]:
        """Every route the search examined, shortest by the room graph first, and what became of it: ``candidate``
        (with its id; ``astar_walk`` when no route of the graph realised and the plan's one candidate is the A*
        path over the whole map), ``detour`` (of which route) or ``not realised`` (why: the passage that is
        blocked, or the rooms that do not connect on the map)."""
        ids = {c.rooms: c.id for c in self.candidates if c.kind == ROUTE}
        out = [{"route": list(r.rooms), "status": "candidate", "candidate": ids.get(r.rooms),
                **({"astar_walk": True} if self.search.walk else {})} for r in self.search.routes]
        out += [{"route": list(a), "status": "detour", "detour_of": list(b)} for a, b in self.search.rejected]
        out += [{"route": list(a), "status": "not realised", "reason": why} for a, why in self.search.unrealised]
        return out

    def to_dict(self) -> dict:
        """plan.json (version 2): the plan, with the selector's record under ``selection``."""
        d = {"version": PLAN_VERSION, "start": self.start, "goal": self.goal, "instruction": self.instruction,
             "selector": self.selector, "selected": self.selected,
             "candidates": [c.to_dict() for c in self.candidates],
             "baseline_astar": (None if self.baseline is None else
                                {k: v for k, v in self.baseline.to_dict().items() if k != "rooms"}),
             "grid": self.grid.to_dict(),
             "search": {"rule": self.search.rule, "examined": self.search.examined, "bound": self.search.bound,
                        "metric_overlap": self.search.metric,
                        "rejected_detours": [{"route": list(a), "detour_of": list(b)}
                                             for a, b in self.search.rejected],
                        "unrealised": [{"route": list(a), "reason": why} for a, why in self.search.unrealised],
                        "fallback": self.search.fallback, "through": list(self.search.through),
                        "entry": list(self.search.entry), "routes": self.examined_routes()},
             "params": self.params, "timings": {k: round(v, 4) for k, v in self.timings.items()},
             "selection": dict(self.selection)}
        return d


def plan_routes(maps: MetricMaps, graph: nx.Graph, start: str, goal: str, *, instruction: str = "", k: int = 5,
                transit: tuple[str, ...] = ("hallway",), rule: str = "combined", overlap: float = overlap_default,
                robot_radius_m: float = robot_radius_default, centre_weight: float = centre_weight_default,
                centre_range_m: float = centre_range_default, costmap: Costmap | None = None,
                max_examined: int = 400, time_limit_s: float = 20.0, baseline: bool = True,
                strict_transit: bool = False) -> Plan:
    """Candidate routes from ``start`` to ``goal`` as metric paths, and the A* baseline.

    Parameters
    ----------
    maps : MetricMaps
    graph : networkx.Graph
        The topological map (:meth:`TopoMap.graph`).
    start, goal : str
        Room names.
    k : int, keyword-only
        At most this many candidates.
    transit, rule, overlap, max_examined, time_limit_s : keyword-only
        See :func:`~panav.planning.routes.candidate_routes`.
    robot_radius_m, centre_weight, centre_range_m : keyword-only
        See :func:`~panav.planning.costmap.build_costmap`.
    strict_transit : bool, keyword-only
        Routes pass ``transit`` rooms only, always: no fallback (below), a NoRouteError instead.

    Returns
    -------
    Plan
        Candidates ranked by metric length (id 0 the shortest).

    Raises
    ------
    UnknownRoomError, InputError, NoRouteError

    Warns
    -----
    UnroutedWarning
        No route connects the rooms through ``transit`` rooms alone, and the candidates also pass the rooms of
        other types that the A* path from start to goal crosses (``search.through``); or no route of the graph
        can be realised but A* walks from start to goal over the whole map, and that walk is the one candidate
        (``search.fallback`` says why, in either case).
    """
    t0 = time.perf_counter()
    cm = costmap or build_costmap(maps.traversable, maps.grid.resolution, robot_radius_m=robot_radius_m,
                                  centre_weight=centre_weight, centre_range_m=centre_range_m)
    planner = PathPlanner(maps, cm)
    t1 = time.perf_counter()
    realised: dict[tuple[str, ...], MetricPath | None] = {}

    def cells_of(rooms):
        if rooms not in realised:
            realised[rooms] = planner.realise(rooms)  # a NoRouteError's message is listed with the route
        return realised[rooms].cells

    for end in (start, goal):  # a room with no passage at all: say which and where, not "widen --transit"
        planner.room(end)
        if end in graph and graph.degree(end) == 0:
            from .paths import isolated_room_text

            raise NoRouteError(isolated_room_text(maps, planner.room(end)),
                               hint="scan it with its door open, or give the rooms' graph with --topology")

    def _blocked(exc: NoRouteError, *, through=None, what: str = "") -> NoRouteError:
        """The error to give: the first blocked passage of the shortest route by the rooms' graph (through
        ``through`` rooms too; default those the search allowed), where known."""
        from .paths import passage_hint, passage_text
        from .routes import iter_routes

        through = getattr(getattr(exc, "search", None), "through", ()) if through is None else through
        first = next(iter_routes(graph, start, goal, transit=transit, through=through), None)
        blocked = planner.blocked_passage(first.rooms) if first is not None else None
        return exc if blocked is None else type(exc)(
            (what or f"no route from {start} to {goal} can be realised on the map") + f": {passage_text(blocked)}",
            hint=passage_hint(cm.params.robot_radius_m))

    def _walk_instead(exc: NoRouteError, walk: MetricPath) -> RouteSearch:
        """No route of the graph realises, but the robot can walk from start to goal on the map (round a room cut
        in two, through a room the graph has no passage for): that walk is the one candidate, and the plan says
        why."""
        err = _blocked(exc) if isinstance(exc, UnrealisedRouteError) else exc
        walk = MetricPath(planner.rooms_along(walk.cells), walk.cells, walk.waypoints_m, walk.length_m,
                          walk.start_moved_m, walk.goal_moved_m)
        search = getattr(exc, "search", None) or RouteSearch([], 0, rule)
        search.routes = [Route(walk.rooms, walk.length_m)]
        search.examined += 1  # the walk is a route examined too
        search.walk = True
        search.fallback = f"{err.message}; the A* path over the whole map is the only candidate"
        realised[walk.rooms] = walk
        warnings.warn(f"{err.message}: the only candidate is the A* path over the whole map "
                      f"({' -> '.join(walk.rooms)}, {walk.length_m:.1f} m)", UnroutedWarning, stacklevel=4)
        return search

    astar_path = None  # the A* baseline, when a fallback already found it

    def search_routes(through=()):
        return candidate_routes(graph, start, goal, k=k, transit=transit, through=through, rule=rule,
                                overlap=overlap, path_cells=cells_of, resolution=maps.grid.resolution,
                                max_examined=max_examined, time_limit_s=time_limit_s)

    def the_walk():
        nonlocal astar_path
        if astar_path is None:
            astar_path = planner.baseline(start, goal)
        return astar_path

    def other_rooms(exc: NoTransitRouteError) -> RouteSearch:
        """The rooms connect only through rooms of other types (an open-plan office joining two corridors, a
        corridor typed a room): the routes may also pass the rooms the robot's own walk from start to goal
        crosses; when none realises, that walk is the one candidate."""
        try:
            walk = the_walk()
        except NoRouteError:  # nor any other way: say where the shortest way through any rooms is blocked
            raise _blocked(exc, through=tuple(graph.nodes), what=f"{exc.message}, nor any way on the map") from None
        types = nx.get_node_attributes(graph, "type")
        through = tuple(dict.fromkeys(r for r in planner.rooms_along(walk.cells)
                                      if r in graph and r not in (start, goal) and types.get(r) not in transit))
        if not through:  # the walk crosses transit rooms only: the graph lacks a passage the map has
            return _walk_instead(exc, walk)
        try:
            search = search_routes(through)
        except NoRouteError as again:
            return _walk_instead(again, walk)
        search.fallback = f"{exc.message}; the routes may pass {', '.join(through)}, as the A* path does"
        warnings.warn(f"{exc.message}: the candidates pass {', '.join(through)} too, as the A* path from start to "
                      "goal does", UnroutedWarning, stacklevel=3)
        return search

    def unrealised(exc: NoRouteError) -> RouteSearch:
        """No route of the graph realises: the A* walk from start to goal is the one candidate, if there is one."""
        try:
            walk = the_walk()
        except NoRouteError:
            raise _blocked(exc) from None
        return _walk_instead(exc, walk)

    try:
        search = search_routes()
    except NoTransitRouteError as exc:
        if strict_transit:
            raise
        search = other_rooms(exc)
    except UnrealisedRouteError as exc:
        if strict_transit:
            raise _blocked(exc) from None
        search = unrealised(exc)
    t2 = time.perf_counter()
    paths = sorted((realised[r.rooms] for r in search.routes), key=lambda p: (p.length_m, p.rooms))
    candidates = [Candidate(i, p) for i, p in enumerate(paths)]
    base = (astar_path if astar_path is not None else planner.baseline(start, goal)) if baseline else None
    t3 = time.perf_counter()
    params = {"k": k, "transit": list(transit), "detour_rule": rule, "overlap": overlap,
              "robot_radius_m": cm.params.robot_radius_m, "centre_weight": cm.params.centre_weight,
              "centre_range_m": cm.params.centre_range_m}
    return Plan(start, goal, instruction, maps.grid, candidates, base, search, params,
                {"costmap_s": t1 - t0, "routes_s": t2 - t1, "baseline_s": t3 - t2, "total_s": t3 - t0})


def save_plan(plan: Plan, path, *, map_dir=None) -> None:
    """Write ``plan.json`` atomically (``map_dir``: the map folder it was planned on, recorded as ``map_dir``)."""
    from pathlib import Path

    from .._io import write_json_atomic

    d = plan.to_dict()
    if map_dir is not None:
        d["map_dir"] = str(Path(map_dir).resolve())
    write_json_atomic(path, d, indent=None)


def load_plan(path) -> Plan:
    """Read a ``plan.json`` written by :func:`save_plan` (or its folder) back into a :class:`Plan`.

    Every version is read (0.1's plan.json had the selector's record at the top level).

    Raises
    ------
    InputError
        The file is not a panav plan (or names no selected candidate that exists).
    """
    import json
    from pathlib import Path

    import numpy as np

    from ..errors import InputError

    path = Path(path)
    if path.is_dir():  # a plan folder: its plan.json
        path = path / "plan.json"
    if not path.is_file():
        raise InputError(f"no such plan: {path}", hint="give a plan.json or the folder `panav plan -o` wrote")
    try:
        d = plan_dict_v2(json.loads(path.read_text(encoding="utf-8")))
        if int(d["version"]) > PLAN_VERSION:
            raise InputError(f"{path}: plan.json version {d['version']} is newer than this panav reads "
                             f"({PLAN_VERSION})", hint="upgrade panav")
        grid = Grid.from_dict(d["grid"])
        cands = [Candidate.from_dict(c) for c in d["candidates"]]
        b = d.get("baseline_astar")
        base = None if b is None else MetricPath((), np.asarray(b["cells"], np.int32).reshape(-1, 2),
                                                  np.asarray(b.get("waypoints_m", []), np.float64).reshape(-1, 2),
                                                  float(b["length_m"]))
        s = d.get("search") or {}
        search = RouteSearch([Route(c.rooms, c.path.length_m) for c in cands if c.kind == ROUTE], int(s.get("examined", 0)),
                             str(s.get("rule", "")), s.get("bound"),
                             rejected=[(tuple(r["route"]), tuple(r["detour_of"])) for r in s.get("rejected_detours", [])],
                             metric=bool(s.get("metric_overlap", False)),
                             unrealised=[(tuple(r["route"]), str(r["reason"])) for r in s.get("unrealised", [])],
                             fallback=s.get("fallback"), through=tuple(s.get("through") or ()),
                             walk=any(r.get("astar_walk") for r in s.get("routes") or ()),
                             entry=tuple(s.get("entry") or ()))
        plan = Plan(str(d["start"]), str(d["goal"]), str(d.get("instruction", "")), grid, cands, base, search,
                    dict(d.get("params", {})), dict(d.get("timings", {})), d.get("selector"),
                    None if d.get("selected") is None else int(d["selected"]),
                    dict(d.get("selection") or {}))
    except FileNotFoundError:
        raise InputError(f"plan file not found: {path}") from None
    except (ValueError, KeyError, TypeError, IndexError) as exc:
        raise InputError(f"{path} is not a panav plan.json ({type(exc).__name__}: {exc})") from None
    if plan.selected is not None and all(c.id != plan.selected for c in cands):
        raise InputError(f"{path}: the selected candidate {plan.selected} is not among its candidates")
    return plan

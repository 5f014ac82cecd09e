"""``panav plan``: candidate routes realised as metric paths, plus the A* baseline."""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import networkx as nx

from ..maps.grid import Grid
from ..maps.metric import MetricMaps
from .costmap import Costmap, build_costmap, centre_range_default, centre_weight_default, robot_radius_default
from .paths import MetricPath, PathPlanner
from .routes import RouteSearch, candidate_routes, overlap_default

PLAN_VERSION = 1


@dataclass(frozen=True)
class Candidate:
    """A candidate: its id (0 = shortest) and metric path."""

    id: int
    path: MetricPath

    @property
    def rooms(self) -> tuple[str, ...]:
        return self.path.rooms

    def to_dict(self) -> dict:
        return {"id": self.id, **self.path.to_dict()}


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

    def to_dict(self) -> dict:
        d = {"version": PLAN_VERSION, "start": self.start, "goal": self.goal, "instruction": self.instruction,
             "selector": self.selector, "selected": self.selected,
             "candidates": [c.to_dict() for c in self.candidates],
             "baseline_astar": (None if self.baseline is None else
                                {k: v for k, v in self.baseline.to_dict().items() if k != "rooms"}),
             "grid": self.grid.to_dict(),
             "search": {"rule": self.search.rule, "examined": self.search.examined, "bound": self.search.bound,
                        "metric_overlap": self.search.metric,
                        "rejected_detours": [{"route": list(a), "detour_of": list(b)}
                                             for a, b in self.search.rejected]},
             "params": self.params, "timings": {k: round(v, 4) for k, v in self.timings.items()}}
        d.update(self.selection)
        return d


def plan_routes(maps: MetricMaps, graph: nx.Graph, start: str, goal: str, *, instruction: str = "", k: int = 5,
                transit: tuple[str, ...] = ("hallway",), rule: str = "combined", overlap: float = overlap_default,
                robot_radius_m: float = robot_radius_default, centre_weight: float = centre_weight_default,
                centre_range_m: float = centre_range_default, costmap: Costmap | None = None,
                max_examined: int = 400, time_limit_s: float = 20.0, baseline: bool = True) -> Plan:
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

    Returns
    -------
    Plan
        Candidates ranked by metric length (id 0 the shortest).

    Raises
    ------
    UnknownRoomError, InputError, NoRouteError
    """
    t0 = time.perf_counter()
    cm = costmap or build_costmap(maps.traversable, maps.grid.resolution, robot_radius_m=robot_radius_m,
                                  centre_weight=centre_weight, centre_range_m=centre_range_m)
    planner = PathPlanner(maps, cm)
    t1 = time.perf_counter()
    realised: dict[tuple[str, ...], MetricPath | None] = {}

    def cells_of(rooms):
        if rooms not in realised:
            from ..errors import NoRouteError

            try:
                realised[rooms] = planner.realise(rooms)
            except NoRouteError:
                realised[rooms] = None
        p = realised[rooms]
        return None if p is None else p.cells

    search = candidate_routes(graph, start, goal, k=k, transit=transit, rule=rule, overlap=overlap,
                              path_cells=cells_of, resolution=maps.grid.resolution, max_examined=max_examined,
                              time_limit_s=time_limit_s)
    t2 = time.perf_counter()
    paths = sorted((realised[r.rooms] for r in search.routes), key=lambda p: (p.length_m, p.rooms))
    candidates = [Candidate(i, p) for i, p in enumerate(paths)]
    base = planner.baseline(start, goal) if baseline else None
    t3 = time.perf_counter()
    params = {"k": k, "transit": list(transit), "detour_rule": rule, "overlap": overlap,
              "robot_radius_m": cm.params.robot_radius_m, "centre_weight": cm.params.centre_weight,
              "centre_range_m": cm.params.centre_range_m}
    return Plan(start, goal, instruction, maps.grid, candidates, base, search, params,
                {"costmap_s": t1 - t0, "routes_s": t2 - t1, "baseline_s": t3 - t2, "total_s": t3 - t0})


def save_plan(plan: Plan, path) -> None:
    """Write ``plan.json`` atomically."""
    from .._io import write_json_atomic

    write_json_atomic(path, plan.to_dict(), indent=None)

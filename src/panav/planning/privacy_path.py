"""``privacy-path``: one least-cost path on step length + lambda x exposure.

Where the candidate routes only choose among room sequences, this path also chooses
*where* to walk: it keeps to the far side of a corridor from an occupied room's door, or
takes a longer corridor when that is worth it. The cost of a path is

    J = L + lambda * integral of E along the path        [m]

with L its length on the planning costmap [m] (centre-of-corridor and inflation layers
included), E the exposure layer (:mod:`.exposure`) and lambda (``--privacy-weight``) the
metres of detour accepted to avoid walking one metre at exposure 1. lambda = 0 gives
the costmap's shortest path through the same rooms. The path stays in the start room,
the goal room and transit rooms (hallways by default: the candidates' rule), never
passing through another office. A* on the cost grid costmap.cost + lambda * E (>= 1, so
the octile heuristic stays admissible) finds it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .costmap import Costmap
from .paths import MetricPath, PathPlanner

privacy_weight_default = 4.0  # [m of detour per m walked at exposure 1]


def privacy_path(planner: PathPlanner, start: str, goal: str, exposure: np.ndarray, *,
                 privacy_weight: float = privacy_weight_default, transit: tuple[str, ...] = ("hallway",),
                 through: tuple[str, ...] = (), costmap: Costmap | None = None) -> MetricPath:
    """The least-cost path from ``start`` to ``goal`` on length + ``privacy_weight`` x exposure.

    Parameters
    ----------
    planner : PathPlanner
        The map's planner (its costmap is the step cost).
    start, goal : str
        Room names.
    exposure : ndarray of float32, shape (H, W)
        The exposure layer (dimensionless).
    privacy_weight : float, keyword-only
        lambda [m of detour per m at exposure 1], >= 0.
    transit : tuple of str, keyword-only
        Room types the path may pass through besides its start and goal rooms.
    through : tuple of str, keyword-only
        Rooms (names) it may pass too, whatever their type: the plan's (:attr:`panav.planning.Plan.through_rooms`,
        where no route joins the rooms through transit rooms alone).

    Returns
    -------
    MetricPath
        Its ``rooms`` are read off its cells.

    Raises
    ------
    InputError, UnknownRoomError, NoRouteError
    """
    if not (np.isfinite(privacy_weight) and privacy_weight >= 0):
        raise InputError(f"--privacy-weight must be a number >= 0, got {privacy_weight}")
    cm = costmap or planner.costmap
    if exposure.shape != cm.cost.shape:
        raise InputError("exposure layer and costmap differ in shape")
    cost = (cm.cost + np.float32(privacy_weight) * exposure).astype(np.float32)
    allowed = [r.name for r in planner.maps.rooms if r.type in transit or r.name in through]
    return planner.least_cost(start, goal, cost, allowed)


max_detour_searches = 8  #: A* runs a detour-budget search makes at most (lambda = 0 included)
#: privacy-path's default detour budget R (no --privacy-weight, no --max-detour): chosen from the privacy benchmark
#: (README, "Privacy at a price")
max_detour_default = 3.0
lambda_max = 1024.0  # [m per m at exposure 1] beyond this more weight changes no path on a floor


@dataclass(frozen=True)
class BudgetedPath:
    """The least-exposed path of the lambda search within a detour budget.

    ``path``: the path returned (its length never exceeds ``max_detour`` x ``shortest_m``);
    ``privacy_weight``: the lambda [m per m at exposure 1] that gave it; ``shortest_m``: the
    length [m] of the shortest feasible path through the same start, goal and transit rooms
    (lambda = 0); ``searches``: the A* runs made; ``tried``: every (lambda, path) met, in the
    order searched (the privacy frontier's raw points).
    """

    path: MetricPath
    privacy_weight: float
    max_detour: float
    shortest_m: float
    searches: int
    tried: tuple[tuple[float, MetricPath], ...]

    @property
    def length_ratio(self) -> float:
        """The path's length over the shortest feasible one's (<= ``max_detour``)."""
        return self.path.length_m / self.shortest_m if self.shortest_m > 0 else 1.0


def budgeted_privacy_path(planner: PathPlanner, start: str, goal: str, exposure: np.ndarray, *, max_detour: float,
                          transit: tuple[str, ...] = ("hallway",), through: tuple[str, ...] = (),
                          costmap: Costmap | None = None, max_searches: int = max_detour_searches, resolution_m: float | None = None) -> BudgetedPath:
    """The least-exposed privacy path whose length is within ``max_detour`` x the shortest feasible one.

    The constrained shortest path by its Lagrangian: for a weight lambda, :func:`privacy_path`
    minimises length + lambda x exposure, so its exposure does not increase and its length does
    not decrease with lambda. The search first brackets the largest lambda within budget by
    factors of 4 from the default (4, 16, 64, ... or 1, 0.25, ...), then halves the bracket in
    log-space; it makes at most ``max_searches`` A* runs (lambda = 0, the shortest path, among
    them). Of the paths met within budget it returns the least exposed one: the budget is a hard
    constraint (the lambda = 0 path always meets it).

    Parameters
    ----------
    max_detour : float, keyword-only
        R >= 1: the longest path accepted, as a ratio to the shortest feasible one.
    transit, through : keyword-only
        See :func:`privacy_path`.
    max_searches : int, keyword-only
        A* runs at most (>= 2).

    Raises
    ------
    InputError, UnknownRoomError, NoRouteError
    """
    from .exposure import path_exposure

    if not (np.isfinite(max_detour) and 1.0 <= max_detour <= 100.0):
        raise InputError(f"--max-detour must be a ratio from 1 to 100, got {max_detour}")
    res = resolution_m or planner.grid.resolution
    tried: list[tuple[float, MetricPath]] = []

    def run(lam: float) -> MetricPath:
        p = privacy_path(planner, start, goal, exposure, privacy_weight=lam, transit=transit, through=through,
                         costmap=costmap)
        tried.append((lam, p))
        return p

    shortest = run(0.0)
    budget = max_detour * shortest.length_m + 1e-9
    ok, bad = 0.0, None  # the largest lambda known within budget, the smallest known over it
    lam = privacy_weight_default
    while len(tried) < max_searches:
        p = run(lam)
        if p.length_m <= budget:
            ok = lam
            if bad is None:
                if lam >= lambda_max:
                    break
                lam = min(lam * 4.0, lambda_max)
                continue
        else:
            bad = lam
        if bad is None:
            continue
        lo = ok if ok > 0 else bad / 64.0
        if bad / lo < 1.2:  # the bracket is narrow: nothing more to gain
            break
        lam = float(np.sqrt(lo * bad))  # the middle of the bracket in log-space
    within = [(lam_, p) for lam_, p in tried if p.length_m <= budget]
    best_lam, best = min(within, key=lambda t: (round(path_exposure(exposure, t[1].cells, res), 9), t[1].length_m))
    return BudgetedPath(best, best_lam, float(max_detour), shortest.length_m, len(tried), tuple(tried))


frontier_lambdas = (1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0)  # [m per m at exposure 1] the weights the frontier tries
frontier_max_default = 4  # frontier paths kept at most
frontier_overlap = 0.8  # a path with this share of its cells within 0.3 m of another candidate's is that candidate


def privacy_frontier(planner: PathPlanner, start: str, goal: str, exposure: np.ndarray, *,
                     transit: tuple[str, ...] = ("hallway",), through: tuple[str, ...] = (),
                     costmap: Costmap | None = None, lambdas: tuple[float, ...] = frontier_lambdas, max_paths: int = frontier_max_default,
                     against: tuple[np.ndarray, ...] = (), overlap: float = frontier_overlap):
    """The privacy frontier: distinct Pareto-optimal paths of length against exposure, met along lambda.

    For each lambda of ``lambdas`` (rising), :func:`privacy_path` minimises length + lambda x
    exposure; every such path is optimal for its price. The paths that no other one beats on
    both length and exposure integral are kept, less those that are the same path as one of
    ``against`` (the candidate routes' cells, (K, 2) each) or as a path kept before (a share
    ``overlap`` of its cells within 0.3 m), at most ``max_paths``, shortest first.

    Yields
    ------
    (lambda, MetricPath, exposure integral [exposure x m])
        Shortest first (a generator: stop when you have enough).
    """
    from .exposure import path_exposure
    from .routes import path_overlap

    res = planner.grid.resolution
    met = []
    for lam in sorted(lambdas):  # one A* per weight
        p = privacy_path(planner, start, goal, exposure, privacy_weight=lam, transit=transit, through=through,
                         costmap=costmap)
        met.append((lam, p, path_exposure(exposure, p.cells, res)))
    front = [m for m in met if not any(o[1].length_m <= m[1].length_m and o[2] <= m[2]
                                       and (o[1].length_m < m[1].length_m or o[2] < m[2]) for o in met)]
    front.sort(key=lambda m: (m[1].length_m, m[2]))
    kept: list[np.ndarray] = list(against)
    n = 0
    for lam, p, e in front:
        if n >= max_paths:
            return
        if any(path_overlap(p.cells, q, resolution=res) >= overlap and path_overlap(q, p.cells, resolution=res)
               >= overlap for q in kept):
            continue
        kept.append(p.cells)
        n += 1
        yield lam, p, e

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

import numpy as np

from ..errors import InputError
from .costmap import Costmap
from .paths import MetricPath, PathPlanner

privacy_weight_default = 4.0  # [m of detour per m walked at exposure 1]


def privacy_path(planner: PathPlanner, start: str, goal: str, exposure: np.ndarray, *,
                 privacy_weight: float = privacy_weight_default, transit: tuple[str, ...] = ("hallway",),
                 costmap: Costmap | None = None) -> MetricPath:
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
    allowed = [r.name for r in planner.maps.rooms if r.type in transit]
    return planner.least_cost(start, goal, cost, allowed)

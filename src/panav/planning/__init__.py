"""Stage 4, planning: candidate routes (k-shortest, detours removed) realised by compiled A*.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

_EXPORTS = {name: module for module, names in {
    ".astar": ("FREE_COST", "astar"),
    ".costmap": ("LETHAL", "Costmap", "CostmapParams", "build_costmap", "clearance_layer"),
    ".exposure": ("exposure_layer", "exposure_range_default", "path_exposure"),
    ".paths": ("MetricPath", "PathPlanner", "cell_path_length_m", "simplify"),
    ".plan": ("FRONTIER", "PRIVACY_PATH", "ROUTE", "Candidate", "Plan", "UnroutedWarning", "load_plan", "plan_routes",
              "save_plan"),
    ".privacy_path": ("BudgetedPath", "budgeted_privacy_path", "max_detour_default", "max_detour_searches",
                      "privacy_frontier", "privacy_path",
                      "privacy_weight_default"),
    ".routes": ("RULES", "Route", "RouteSearch", "candidate_routes", "iter_routes", "path_overlap", "transit_graph"),
}.items() for name in names}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)

# these two functions share their module's name: bound now, so that panav.planning.astar is the function
# whatever imports the module first (a lazy name would be shadowed by the submodule)
from .astar import astar  # noqa: E402
from .privacy_path import privacy_path  # noqa: E402

if TYPE_CHECKING:  # for type checkers and IDEs: the same names, imported eagerly
    from .astar import FREE_COST, astar
    from .costmap import LETHAL, Costmap, CostmapParams, build_costmap, clearance_layer
    from .exposure import exposure_layer, exposure_range_default, path_exposure
    from .paths import MetricPath, PathPlanner, cell_path_length_m, simplify
    from .plan import (FRONTIER, PRIVACY_PATH, ROUTE, Candidate, Plan, UnroutedWarning, load_plan, plan_routes,
                       save_plan)
    from .privacy_path import (BudgetedPath, budgeted_privacy_path, max_detour_default, max_detour_searches,
                               privacy_frontier, privacy_path, privacy_weight_default)
    from .routes import RULES, Route, RouteSearch, candidate_routes, iter_routes, path_overlap, transit_graph

"""Stage 4, planning: candidate routes (k-shortest, detours removed) realised by compiled A*."""
from .astar import FREE_COST, astar
from .costmap import LETHAL, Costmap, CostmapParams, build_costmap, clearance_layer
from .exposure import exposure_layer, exposure_range_default, path_exposure
from .paths import MetricPath, PathPlanner, cell_path_length_m, simplify
from .plan import PRIVACY_PATH, ROUTE, Candidate, Plan, load_plan, plan_routes, save_plan
from .privacy_path import privacy_path, privacy_weight_default
from .routes import RULES, Route, RouteSearch, candidate_routes, iter_routes, path_overlap, transit_graph

__all__ = ["FREE_COST", "LETHAL", "PRIVACY_PATH", "ROUTE", "RULES", "Candidate", "Costmap", "CostmapParams", "MetricPath", "PathPlanner",
           "Plan", "Route", "RouteSearch", "astar", "build_costmap", "candidate_routes", "cell_path_length_m",
           "clearance_layer", "exposure_layer", "exposure_range_default", "iter_routes", "load_plan", "path_exposure",
           "path_overlap", "plan_routes", "privacy_path", "privacy_weight_default", "save_plan", "simplify",
           "transit_graph"]

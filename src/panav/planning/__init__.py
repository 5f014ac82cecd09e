"""Stage 4, planning: candidate routes (k-shortest, detours removed) realised by compiled A*."""
from .astar import FREE_COST, astar
from .costmap import LETHAL, Costmap, CostmapParams, build_costmap, clearance_layer
from .paths import MetricPath, PathPlanner, cell_path_length_m, simplify
from .plan import Candidate, Plan, plan_routes, save_plan
from .routes import RULES, Route, RouteSearch, candidate_routes, iter_routes, path_overlap, transit_graph

__all__ = ["FREE_COST", "LETHAL", "RULES", "Candidate", "Costmap", "CostmapParams", "MetricPath", "PathPlanner",
           "Plan", "Route", "RouteSearch", "astar", "build_costmap", "candidate_routes", "cell_path_length_m",
           "clearance_layer", "iter_routes", "path_overlap", "plan_routes", "save_plan", "simplify", "transit_graph"]

"""Privacy among moving people: a floor in JuPedSim, people on their trips, the robot among them.

:func:`sim_world` (the walkable area and sight), :func:`simulate_segment` (one JuPedSim run),
:func:`trip_cost` (encounters, exposure, P_risk in time), the policies of
:mod:`panav.simulation.policies`, and :func:`simulate` (``panav simulate``: policies over
scenarios and runs, with 95 % intervals). Needs ``panav[sim]`` (JuPedSim, icalendar).
"""
from .episode import SimRun, SimulationError, simulate_segment
from .metrics import TripCost, trip_cost
from .policies import POLICIES
from .runner import SCENARIOS, SimEpisode, SimOptions, plan_episode, results_markdown, simulate
from .world import SimWorld, sim_world

__all__ = ["POLICIES", "SCENARIOS", "SimEpisode", "SimOptions", "SimRun", "SimWorld", "SimulationError", "TripCost",
           "plan_episode", "results_markdown", "sim_world", "simulate", "simulate_segment", "trip_cost"]

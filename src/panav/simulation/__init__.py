"""Privacy among moving people: a floor in JuPedSim, people on their trips, the robot among them.

:func:`sim_world` (the walkable area and sight), :func:`simulate_segment` (one JuPedSim run),
:func:`trip_cost` (encounters, exposure, P_risk in time), the policies of
:mod:`panav.simulation.policies`, and :func:`simulate` (``panav simulate``: policies over
scenarios and runs, with 95 % intervals). Needs ``panav[sim]`` (JuPedSim, icalendar).
"""
from .episode import SimRun, SimulationError, simulate_segment
from .metrics import TripCost, trip_cost
from .policies import POLICIES
from .runner import SCENARIOS, SimEpisode, SimOptions, results_markdown, simulate
from ..occupancy.world import SimWorld, sim_world  # noqa: F401 (re-exported)

__all__ = ["POLICIES", "SCENARIOS", "SimEpisode", "SimOptions", "SimRun", "SimWorld", "SimulationError", "TripCost",
           "results_markdown", "sim_world", "simulate", "simulate_segment", "trip_cost"]

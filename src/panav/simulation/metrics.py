"""What a robot's trip cost in privacy among moving people: encounters, exposure, P_risk in time.

Definitions (the docs' Simulation page gives them too), over the frames of a
:class:`~panav.simulation.episode.SimRun` while the robot is on its way:

The people seated in the trip's start and goal rooms (the sender, the receiver) are left out.

* **encounter**: a walking person within :data:`encounter_m` of the robot with line of sight,
  counted once per approach: an approach is a run of frames in which the person stays within
  :data:`exposure_m` with line of sight (so passing, stopping and passing on again is one);
  seated people count too when the robot comes that close;
* **exposure** [person-seconds]: the walking people within :data:`exposure_m` with line of sight,
  summed over time, plus the people inside a room while one of its doors is within
  :data:`exposure_m` of the robot with line of sight;
* **p_risk_dynamic**: the paper's Gaussian-modulated field with people as its sources,
  G = sum over the people in sight of exp(-d^2 / (2 sigma^2)) (d the distance [m]), integrated over
  the robot's trajectory in time and scaled as the static P_risk (one term per map cell travelled
  at the robot's speed): sum over frames of G * v * dt / cell;
* **travel_time_s**: from the request (the segment's start) to the arrival, waiting included;
  **wait_s**: the departure delay plus the time the robot stood still (slower than
  :data:`still_m_s`) on its way.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..live import encounter_m, exposure_m, room_exposure
from ..occupancy.world import SimWorld
from .episode import SimRun, robot_speed_m_s

still_m_s = 0.1  # [m/s]
sigma_default_m = 2.0  # [m] the people field's sigma when none is given
reach_sigmas = 3.0  # people farther than this many sigma add nothing to the field


@dataclass(frozen=True)
class TripCost:
    """The privacy cost of one simulated trip (see the module docstring)."""

    encounters: int
    exposure_person_s: float
    p_risk_dynamic: float
    travel_time_s: float
    wait_s: float
    arrived: bool
    length_m: float

    def to_dict(self) -> dict:
        return {"encounters": self.encounters, "exposure_person_s": round(self.exposure_person_s, 3),
                "p_risk_dynamic": round(self.p_risk_dynamic, 4), "travel_time_s": round(self.travel_time_s, 2),
                "wait_s": round(self.wait_s, 2), "arrived": self.arrived, "length_m": round(self.length_m, 2)}


def _approaches(near: np.ndarray, close: np.ndarray) -> int:
    """Runs of ``near`` (F, P) along frames that hold a ``close`` frame: the encounters."""
    if not near.size:
        return 0
    start = near & ~np.vstack([np.zeros((1, near.shape[1]), bool), near[:-1]])
    run = np.cumsum(start, axis=0)
    hit = close & near
    f, p = np.nonzero(hit)
    return int(len(np.unique(p.astype(np.int64) * (near.shape[0] + 1) + run[f, p])))


def trip_cost(run: SimRun, world: SimWorld, *, sigma_m: float = sigma_default_m, cell_m: float = 0.05,
              t_request_s: float | None = None, exclude: tuple[str, ...] = ()) -> TripCost:
    """The :class:`TripCost` of the robot's trip in ``run``.

    ``sigma_m`` [m]: the field's sigma (the static field's, in metres, for the episode); ``cell_m`` [m]: the
    map cell the static P_risk counts by; ``t_request_s``: when the trip was asked for (default the run's start);
    ``exclude``: rooms whose seated people do not count (the trip's start and goal: the sender and the receiver).
    """
    t = run.t_s
    on = np.isfinite(run.robot_xy[:, 0])
    t_req = float(t[0]) if t_request_s is None else float(t_request_s)
    if not on.any():
        return TripCost(0, 0.0, 0.0, float("nan"), float("nan"), False, 0.0)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.2
    R = run.robot_xy[on]
    steps = np.linalg.norm(np.diff(R, axis=0), axis=1)
    still = float((steps < still_m_s * dt).sum() * dt)
    walkers = run.people_xy[on].astype(np.float64)  # (F, P, 2)
    keep = ~np.isin(run.seated_room, [world.rooms.index(r) for r in exclude if r in world.rooms])
    seated_room = run.seated_room[keep]
    seated = run.seated_tracks(t[on])[:, keep]  # NaN while they are away from their seat
    who = np.concatenate([walkers, seated], axis=1) if seated.shape[1] else walkers
    P = walkers.shape[1]
    d = np.linalg.norm(who - R[:, None, :], axis=2)  # NaN where absent
    reach = max(exposure_m, reach_sigmas * sigma_m)
    cand = np.isfinite(d) & (d <= reach)
    f, p = np.nonzero(cand)
    sight = np.zeros_like(cand)
    if len(f):
        sight[f, p] = world.line_of_sight(R[f], who[f, p])
    near = sight & (d <= exposure_m)
    close = sight & (d <= encounter_m)
    encounters = _approaches(near, close)
    exposure = float(near[:, :P].sum() * dt)
    # people inside rooms: counted while one of their room's doors is in view within the exposure distance
    if len(seated_room):
        counts = run.seated_counts(t[on], len(world.rooms), keep)  # (F, rooms): who is in each room, frame by frame
        exposure += room_exposure(world, R, [(world.doors.get(world.rooms[i], np.zeros((0, 2))), counts[:, i])
                                             for i in np.nonzero(counts.any(axis=0))[0]], dt)
    G = np.where(sight, np.exp(-np.nan_to_num(d) ** 2 / (2 * sigma_m ** 2)), 0.0).sum(axis=1)
    p_dyn = float(G.sum() * robot_speed_m_s * dt / cell_m)
    end = run.arrive_s if run.arrived else float(t[-1])
    return TripCost(encounters, exposure, p_dyn, float(end - t_req),
                    float(max(0.0, run.depart_s - t_req) + still), run.arrived, float(steps.sum()))

"""How the robot chooses its route (and its moment) among moving people: the policies ``panav simulate`` compares.

* ``shortest``: the A* path, now.
* ``privacy-path``: panav's static choice (the ``privacy-path`` selector within its detour
  budget, the room types standing for the people), now.
* ``timed``: the schedule only: :class:`panav.live.Navigator`'s choice at the request among
  every candidate route, the A* and the privacy path, each leaving now or after a wait of up to
  ``depart_within`` (the expected cost, :func:`panav.live.objective`), then followed as chosen.
* ``replan``: the schedule and what the robot sees: the same first choice, then every
  :data:`control_s` on the way the people in sight within the sensor range are given to the
  navigator (:meth:`~panav.live.Navigator.observe`) and the route is chosen again from where the
  robot is (:meth:`~panav.live.Navigator.next_waypoints`).
* ``oracle``: the same options as ``timed``, scored on the simulated future itself (a run of the
  same people without the robot): the bound.
"""
from __future__ import annotations

import numpy as np

from ..live import Option, Predictor
from ..occupancy.world import SimWorld
from .episode import SimRun, robot_speed_m_s

POLICIES = ("shortest", "privacy-path", "timed", "replan", "oracle")
control_s = 1.0  # [s] the replanning robot observes and chooses again this often


def oracle_predictor(world: SimWorld, future: SimRun, t_request_s: float, *,
                     exclude: tuple[str, ...] = ()) -> Predictor:
    """The oracle's scorer: a ``strict`` :class:`panav.live.Predictor` on a recorded future of the same people (a
    :class:`SimRun` without the robot), every walker and seated person (none of the ``exclude`` rooms) weighing 1."""
    keep = future.t_s >= t_request_s
    times = future.t_s[keep]
    out = np.isin(future.seated_room, [world.rooms.index(r) for r in exclude if r in world.rooms])
    walkers = future.people_xy[keep].astype(np.float64)
    sitting = future.seated_tracks(times)[:, ~out]  # NaN while away from their seat
    who = np.concatenate([walkers, sitting], axis=1)
    counts = future.seated_counts(times, len(world.rooms), ~out)  # (T, rooms)
    rooms = [(world.doors.get(r, np.zeros((0, 2))), counts[:, i]) for i, r in enumerate(world.rooms)
             if r not in exclude]
    dt = float(np.median(np.diff(times))) if len(times) > 1 else 0.2
    return Predictor(world, t_request_s, times, who, np.ones(who.shape[1]), rooms, speed_m_s=robot_speed_m_s,
                     dt_s=dt, strict=True)


def choose(options: list[Option], scorer) -> tuple[Option, float]:
    """The option of least cost under ``scorer`` (ties: the earlier option), and its cost."""
    costs = [scorer.cost(o) for o in options]
    i = int(np.argmin(costs))
    return options[i], float(costs[i])


sampled_futures = 12  # people-only futures drawn from the schedule for the sampled predictor
sample_seed_offset = 7_700_000  # its draws are seeded apart from the runs it is judged on


def sampled_predictor(world: SimWorld, occupancy, t_request_s: float, horizon_s: float, *,
                      exclude: tuple[str, ...] = (), futures: int = sampled_futures, seed: int = 0,
                      warm_up_s: float = 90.0):
    """A :class:`panav.live.Predictor` whose expected people are ``futures`` people-only JuPedSim runs drawn from the
    schedule (:meth:`~panav.occupancy.Occupancy.trips` with seeds of its own, never the run's), each person weighted
    1 / futures: the schedule's distribution, walked by the simulator, instead of its weighted mean walks. What the
    ``timed`` and ``replan`` policies expect."""
    from ..live import predict_step_s
    from .episode import simulate_segment

    times = np.arange(t_request_s, t_request_s + horizon_s, predict_step_s)
    tracks, weights, counts = [], [], np.zeros((len(times), len(world.rooms)))
    keep = [i for i, r in enumerate(world.rooms) if r not in exclude]
    for k in range(futures):  # loop over sampled futures (a dozen), each a vector resampling
        s = seed + sample_seed_offset + k
        trips = occupancy.trips(t_request_s - warm_up_s, t_request_s + horizon_s, seed=s)
        run = simulate_segment(world, trips, occupancy.seated(t_request_s, seed=s), t0_s=t_request_s - warm_up_s,
                               t_end_s=t_request_s + horizon_s, seed=s)
        f = np.clip(np.searchsorted(run.t_s, times), 0, len(run.t_s) - 1)
        tracks.append(run.people_xy[f].astype(np.float64))
        weights.append(np.full(run.people_xy.shape[1], 1.0 / futures))
        sit = ~np.isin(run.seated_room, [world.rooms.index(r) for r in exclude if r in world.rooms])
        tracks.append(run.seated_tracks(times)[:, sit])
        weights.append(np.full(int(sit.sum()), 1.0 / futures))
        counts += run.seated_counts(times, len(world.rooms), sit) / futures
    return Predictor(world, t_request_s, times, np.concatenate(tracks, axis=1), np.concatenate(weights),
                     [(world.doors.get(world.rooms[i], np.zeros((0, 2))), counts[:, i]) for i in keep],
                     speed_m_s=robot_speed_m_s)

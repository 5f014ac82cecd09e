"""How the robot chooses its route (and its moment) among moving people: the policies ``panav simulate`` compares.

* ``shortest``: the A* path, now.
* ``privacy-path``: panav's static choice (the ``privacy-path`` selector within its detour
  budget, the room types standing for the people), now.
* ``timed``: the schedule only: :class:`panav.live.Navigator`'s choice at the request among
  every candidate route, the A* and the privacy path, each leaving now or after a wait of up to
  ``depart_within`` (the expected cost, :func:`panav.live.objective`), then followed as chosen. What it
  expects is the schedule's weighted walks (``mean``), futures drawn from the schedule and walked by the
  people alone (``sampled``), or each option itself walked by the robot among futures drawn from the schedule
  (``rollout``: :func:`rollout_choice`).
* ``replan``: the schedule and what the robot sees: the same first choice, then every
  :data:`control_s` on the way the people in sight within the sensor range are given to the
  navigator (:meth:`~panav.live.Navigator.observe`) and the route is chosen again from where the
  robot is (:meth:`~panav.live.Navigator.next_waypoints`).
* ``oracle``: the same options as ``timed``, scored on the simulated future itself (a run of the
  same people without the robot): the bound.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..live import EpisodeOptions, Option, Predictor, objective, prefer_static_margin, with_waits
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


rollout_futures = 12  # futures drawn from the schedule in which the rollout chooser walks every option
rollout_se = 1.0  # another option replaces the static path only when better by this many standard errors
rollout_seed_base = 2_000_000_000  # its draws: seed rollout_seed_base + 1000 x the simulation's seed + k, apart from
#                                    the runs' (seed x 100_003 + k) for every seed below 20,000


@dataclass(frozen=True)
class RolloutChoice:
    """What :func:`rollout_choice` chose: the option, its mean cost (:func:`panav.live.objective`) over the
    futures, and per option (``"ORIGIN +WAIT s"``) the mean encounters, exposure [person-s], travel time [s] and
    cost."""

    option: Option
    cost: float
    options: dict

    def to_dict(self) -> dict:
        return {"chosen": self.option.label, "cost": round(self.cost, 4), "options": self.options}


def walk_options(world: SimWorld, occupancy, plan: EpisodeOptions, options: list[Option], t_request_s: float,
                 horizon_s: float, *, seed: int, exclude: tuple[str, ...] = (), warm_up_s: float = 90.0) -> np.ndarray:
    """Every option walked by the robot in JuPedSim among one draw of the people (``occupancy``'s trips and seated
    people of ``seed``, from ``warm_up_s`` [s] before the request to ``horizon_s`` [s] after it) and costed as the
    runs are (:func:`panav.simulation.metrics.trip_cost`): float64 (options, 3) of encounters, exposure
    [person-s] and travel time [s]."""
    from .episode import simulate_segment
    from .metrics import trip_cost

    t0 = float(t_request_s)
    trips = occupancy.trips(t0 - warm_up_s, t0 + horizon_s, seed=seed)
    seated = occupancy.seated(t0, seed=seed)
    row = np.zeros((len(options), 3))
    for i, o in enumerate(options):  # loop over the options (a few routes x waits), each a simulation
        run = simulate_segment(world, trips, seated, t0_s=t0 - warm_up_s, t_end_s=t0 + horizon_s,
                               robot_path_xy=o.path_xy, depart_s=t0 + o.wait_s, seed=seed)
        c = trip_cost(run, world, sigma_m=plan.sigma_m, cell_m=plan.cell_m, t_request_s=t0, exclude=exclude)
        row[i] = (c.encounters, c.exposure_person_s, c.travel_time_s)
    return row


def rollout_choice(world: SimWorld, occupancy, plan: EpisodeOptions, t_request_s: float, horizon_s: float, *,
                   depart_within_s: float, exclude: tuple[str, ...] = (), futures: int = rollout_futures,
                   seed: int = 0, warm_up_s: float = 90.0, workers: int = 1) -> RolloutChoice:
    """Choose the route and the moment by walking each: every option (the candidates, A* and the privacy path,
    each leaving now or after each wait up to ``depart_within_s`` [s]) is walked by the robot in JuPedSim among
    the people of ``futures`` draws of the schedule (:meth:`~panav.occupancy.Occupancy.trips` with seeds of its
    own, never the runs'), the people giving way to it and it waiting when blocked, and costed as the runs are
    (:func:`panav.simulation.metrics.trip_cost`, :func:`panav.live.objective`). The static privacy path leaving
    now stands unless another option is cheaper, future by future (the same people), by
    :data:`panav.live.prefer_static_margin` on average and by more than :data:`rollout_se` standard errors of
    that mean: encounters are rare, and a dozen futures are noisy. Of the options that are, the one of least mean
    cost is chosen.

    What the schedule alone can tell, at the price of futures x options simulations (about 0.2 s each on the
    benchmark floors: a minute for 20 options and 12 futures on one core): the people's reactions to the robot
    and their crowding at doors, which the weighted walks of :class:`panav.live.Predictor` leave out. ``workers``:
    futures simulated at once (threads; JuPedSim holds the interpreter, so they gain little: a caller with many
    trips spreads them over processes, as ``bench_dynamic`` spreads its floors)."""
    from concurrent.futures import ThreadPoolExecutor

    options = with_waits(plan.all, depart_within_s)

    def walk(k: int) -> np.ndarray:  # one future: every option walked among its people
        return walk_options(world, occupancy, plan, options, t_request_s, horizon_s,
                            seed=rollout_seed_base + 1000 * int(seed) + k, exclude=exclude, warm_up_s=warm_up_s)

    with ThreadPoolExecutor(max(1, workers)) as pool:
        grid = np.stack(list(pool.map(walk, range(max(1, futures)))))  # (futures, options, 3)
    mean = grid.mean(axis=0)
    per = np.array([[objective(*x) for x in row] for row in grid])  # (futures, options): each future's costs
    cost = per.mean(axis=0)
    static = next(i for i, o in enumerate(options) if o.origin == plan.privacy.origin and o.wait_s == 0.0)
    diff = per - per[:, static:static + 1]  # paired: the same people in each future
    se = diff.std(axis=0, ddof=1) / np.sqrt(len(per)) if len(per) > 1 else np.zeros(len(options))
    better = (diff.mean(axis=0) < -prefer_static_margin) & (diff.mean(axis=0) + rollout_se * se < 0)
    better[static] = False
    best = int(np.flatnonzero(better)[np.argmin(cost[better])]) if better.any() else static  # ties: the earlier
    table = {o.label: {"encounters": round(float(m[0]), 3),
                       "exposure_person_s": round(float(m[1]), 2), "travel_time_s": round(float(m[2]), 1),
                       "cost": round(float(c), 4)}
             for o, m, c in zip(options, mean, cost)}
    return RolloutChoice(options[best], float(cost[best]), table)

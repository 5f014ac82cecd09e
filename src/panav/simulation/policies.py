"""How the robot chooses its route (and its moment) among moving people: the policies ``panav simulate`` compares.

* ``shortest``: the A* path, now.
* ``privacy-path``: panav's static choice (the ``privacy-path`` selector within its detour
  budget, the room types standing for the people), now.
* ``timed``: the schedule only: among the options (every candidate route, the A* and the
  privacy path, each leaving now or after a wait of up to ``depart_within`` in steps of
  :data:`wait_step_s`, within the detour budget), the one whose **expected** cost is least: the
  meetings' walks at their expected moments and the background trips as rates
  (:meth:`panav.occupancy.Occupancy.expected_trips`), each walked along JuPedSim's own route
  at a walking speed, the robot along its path at its speed.
* ``oracle``: the same options scored on the simulated future itself (a run of the same people
  without the robot): the bound.

The cost a choice minimises (:func:`objective`): encounters + exposure / :data:`exposure_per_encounter_s`
+ travel time x :data:`time_weight`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .episode import SimRun, robot_speed_m_s
from .metrics import encounter_m, exposure_m
from .world import SimWorld

POLICIES = ("shortest", "privacy-path", "timed", "oracle")
wait_step_s = 30.0  # [s] departure delays tried
predict_step_s = 1.0  # [s] time step of the predictions
walk_speed_m_s = 1.25  # [m/s] the expected walker
exposure_per_encounter_s = 30.0  # [person-s] of exposure weigh as much as one encounter
time_weight = 1.0 / 600.0  # encounters per second of travel time: ten minutes weigh one encounter


@dataclass(frozen=True)
class Option:
    """A route and a moment: the path (float64 (N, 2) [m]), its length [m], the wait before leaving [s] and
    where it came from (``astar``, ``privacy-path``, ``route:ID``)."""

    path_xy: np.ndarray
    length_m: float
    wait_s: float
    origin: str


def objective(encounters: float, exposure_s: float, travel_s: float) -> float:
    """What ``timed`` and ``oracle`` minimise (see the module docstring)."""
    return float(encounters + exposure_s / exposure_per_encounter_s + travel_s * time_weight)


def _along(path_xy: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points at arc lengths ``s`` [m] along a polyline (NaN beyond either end): float64 (len(s), 2)."""
    p = np.asarray(path_xy, np.float64)
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    out = np.column_stack([np.interp(s, cum, p[:, 0]), np.interp(s, cum, p[:, 1])])
    out[(s < 0) | (s > cum[-1])] = np.nan
    return out


def robot_track(option: Option, t_request_s: float, times: np.ndarray) -> np.ndarray:
    """Where the robot of ``option`` is at ``times`` [s] moving at its speed (NaN before it leaves, after it
    arrives): float64 (T, 2)."""
    return _along(option.path_xy, (times - t_request_s - option.wait_s) * robot_speed_m_s)


def _score(world: SimWorld, R: np.ndarray, who: np.ndarray, weight: np.ndarray, rooms_present, dt: float) -> tuple:
    """Expected (encounters, exposure [person-s]) of a robot track R (T, 2) among tracks ``who`` (T, K, 2) of
    weights (K,), and people in rooms ``rooms_present`` ((door points (D, 2), people) pairs)."""
    on = np.isfinite(R[:, 0])
    R = R[on]
    who = who[on]
    enc = exp = 0.0
    if who.shape[1] and len(R):
        d = np.linalg.norm(who - R[:, None, :], axis=2)
        f, k = np.nonzero(np.isfinite(d) & (d <= exposure_m))
        sight = np.zeros(d.shape, bool)
        if len(f):
            sight[f, k] = world.line_of_sight(R[f], who[f, k])
        near = sight & (d <= exposure_m)
        met = (sight & (d <= encounter_m)).any(axis=0)
        enc = float((weight * met).sum())
        exp = float((near * weight[None]).sum() * dt)
    for doors, n in rooms_present:
        if n <= 0 or not len(doors) or not len(R):
            continue
        dd = np.linalg.norm(R[:, None, :] - doors[None], axis=2)
        ff, kk = np.nonzero(dd <= exposure_m)
        if len(ff):
            seen = np.zeros(len(R), bool)
            seen[ff[world.line_of_sight(R[ff], doors[kk])]] = True
            exp += float(n * seen.sum() * dt)
    return enc, exp


class Predictor:
    """Scores options against what the schedule lets the robot expect (the ``timed`` policy)."""

    def __init__(self, world: SimWorld, occupancy, t_request_s: float, horizon_s: float, *,
                 exclude: tuple[str, ...] = ()):
        from jupedsim import RoutingEngine

        self.world = world
        self.t0 = t_request_s
        self.times = np.arange(t_request_s, t_request_s + horizon_s, predict_step_s)
        trips = occupancy.expected_trips(t_request_s - 120.0, t_request_s + horizon_s)
        engine = RoutingEngine(world.walkable)
        routes: dict = {}
        tracks, weights = [], []
        for tr in trips:  # loop over expected trips (a few hundred), each a vector evaluation
            key = (tr.origin, tr.destination)
            if key not in routes:
                a, b = world.anchors.get(tr.origin), world.anchors.get(tr.destination)
                if a is None or b is None or not len(a) or not len(b):
                    routes[key] = None
                else:
                    try:
                        routes[key] = np.asarray(engine.compute_waypoints(tuple(a[0]), tuple(b[0])), np.float64)
                    except Exception:  # a room the routing mesh does not reach
                        routes[key] = None
            line = routes[key]
            if line is None or len(line) < 2:
                continue
            tracks.append(_along(line, (self.times - tr.depart_s) * walk_speed_m_s))
            weights.append(tr.weight)
        self.who = np.stack(tracks, axis=1) if tracks else np.zeros((len(self.times), 0, 2))
        self.weight = np.asarray(weights, np.float64)
        t_mid = t_request_s + horizon_s / 2
        self.rooms = [(world.doors.get(r, np.zeros((0, 2))), occupancy.present(r, t_mid)) for r in world.rooms
                      if r not in exclude]

    def cost(self, option: Option) -> float:
        R = robot_track(option, self.t0, self.times)
        enc, exp = _score(self.world, R, self.who, self.weight, self.rooms, predict_step_s)
        return objective(enc, exp, option.wait_s + option.length_m / robot_speed_m_s)


class Oracle:
    """Scores options on a recorded future of the same people (a :class:`SimRun` without the robot)."""

    def __init__(self, world: SimWorld, future: SimRun, t_request_s: float, *, exclude: tuple[str, ...] = ()):
        self.world = world
        self.t0 = t_request_s
        keep = future.t_s >= t_request_s
        self.times = future.t_s[keep]
        self.who = future.people_xy[keep].astype(np.float64)
        self.weight = np.ones(self.who.shape[1])
        counts = np.bincount(future.seated_room, minlength=len(world.rooms)) if len(future.seated_room) else \
            np.zeros(len(world.rooms), np.int64)
        self.rooms = [(world.doors.get(r, np.zeros((0, 2))), int(counts[i])) for i, r in enumerate(world.rooms)
                      if r not in exclude]
        self.dt = float(np.median(np.diff(self.times))) if len(self.times) > 1 else 0.2

    def cost(self, option: Option) -> float:
        R = robot_track(option, self.t0, self.times)
        if np.isfinite(R[-1, 0]):  # the robot would still be on its way when the record ends: unknown, penalised
            return float("inf")
        enc, exp = _score(self.world, R, self.who, self.weight, self.rooms, self.dt)
        return objective(enc, exp, option.wait_s + option.length_m / robot_speed_m_s)


def choose(options: list[Option], scorer) -> tuple[Option, float]:
    """The option of least cost under ``scorer`` (ties: the earlier option), and its cost."""
    costs = [scorer.cost(o) for o in options]
    i = int(np.argmin(costs))
    return options[i], float(costs[i])

"""A running robot's route among moving people: choose when to leave and which way, and choose again from what it sees.

The library side of a robot that replans for privacy at about 1 Hz (``examples/ros2_privacy_navigator.py``
is a ROS 2 node around it)::

    nav = Navigator(bundle, "office_6", "office_3", t_s=clock("10:55"))   # the schedule's choice at the request
    nav.decision.wait_s, nav.decision.waypoints_m                          # leave after this wait, along these
    nav.observe(people_xy, t_s)                                            # a tracker's people [m], map frame
    d = nav.next_waypoints(robot_xy, t_s)                                  # the route re-chosen from here
    if d.changed: send(d.waypoints_m)

**Options** are every candidate route of the episode (:func:`panav.planning.plan_routes`), its A* path and
panav's static privacy path (the ``privacy-path`` selector within the detour budget), each leaving now or after
a wait (steps of :data:`wait_step_s`, up to ``depart_within_s``). An option's **cost** (:func:`objective`) is its
expected encounters + exposure / :data:`exposure_per_encounter_s` + travel time x :data:`time_weight`, against
(i) what the schedule lets the robot expect (:meth:`panav.occupancy.Occupancy.expected_trips`: the meetings'
walks at their expected moments, the background trips as rates, each walked along the walkable area's shortest
route at :data:`walk_speed_m_s`; the people in rooms spread over the room's anchor points, and seen through its
doors) and (ii) the people it has seen, each carried on at the velocity it was last seen with for
:data:`seen_horizon_s`. At the request the static privacy path leaving now is kept unless another option's
expected cost is lower by :data:`prefer_static_margin`. On the way, the options are the routes the robot is
still on (within :data:`join_m` of its pose), from where it is, going on now or, while it is still in a room
(never in a corridor), after holding :data:`hold_steps_s` (the holds of a trip within ``depart_within_s`` in
all); a new route is taken only when it is cheaper by :data:`switch_margin`.

Encounter and exposure distances are the simulation's (:mod:`panav.simulation.metrics`).
"""
from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field

import numpy as np

from .errors import InputError
from .occupancy import Occupancy, SimWorld, bundle_rooms, sim_world, typical_day

encounter_m = 2.0  # [m] a person this close, in sight, is an encounter
exposure_m = 3.0  # [m] a person this close, in sight, is exposure
robot_speed_default_m_s = 0.8  # [m/s]
wait_step_s = 30.0  # [s] departure delays tried
predict_step_s = 1.0  # [s] time step of the predictions
walk_speed_m_s = 1.25  # [m/s] the expected walker
exposure_per_encounter_s = 30.0  # [person-s] of exposure weigh as much as one encounter
time_weight = 1.0 / 600.0  # encounters per second of travel time: ten minutes weigh one encounter
join_m = 1.0  # [m] the robot is on a route when this close to it
switch_margin = 0.15  # a route replaces the current one only when its cost is lower by this much
prefer_static_margin = 0.1  # at the request, another option replaces the static privacy path, leaving now, only
#                             when its expected cost is lower by this much (the predictions are noisy)
seen_horizon_s = 20.0  # [s] a person seen is carried on at its velocity this long
match_m = 1.5  # [m] a person seen now and one seen at the last observation within this are the same
hold_steps_s = (10.0, 20.0)  # [s] on the way, the robot may also hold where it is this long (within depart_within_s)
horizon_factor = 3.0  # the predictions reach this many times the longest option's travel time
presence_step = 5  # [rows of predict_step_s] the expected people in each room are read off the schedule this often


@dataclass(frozen=True)
class Option:
    """A route and a moment: the path (float64 (N, 2) [m], map frame), its length [m], the wait before leaving [s]
    and where it came from (``astar``, ``privacy-path``, ``route:ID``)."""

    path_xy: np.ndarray
    length_m: float
    wait_s: float
    origin: str

    def waiting(self, wait_s: float) -> "Option":
        return Option(self.path_xy, self.length_m, float(wait_s), self.origin)

    @property
    def label(self) -> str:
        """The route and the wait, e.g. ``privacy-path +30 s``."""
        return f"{self.origin} +{self.wait_s:g} s"


@dataclass
class EpisodeOptions:
    """The options of one trip: the A* path, the static privacy path, the candidate routes within the budget; the
    paper's field sigma [m] and the map cell [m] for its P_risk."""

    astar: Option
    privacy: Option
    routes: list[Option]
    sigma_m: float
    cell_m: float
    shortest_m: float

    @property
    def all(self) -> list[Option]:
        return [self.astar, self.privacy, *self.routes]


def objective(encounters: float, exposure_s: float, travel_s: float) -> float:
    """What the choice minimises (see the module docstring)."""
    return float(encounters + exposure_s / exposure_per_encounter_s + travel_s * time_weight)


def along(path_xy: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points at arc lengths ``s`` [m] along a polyline (NaN beyond either end): float64 (len(s), 2)."""
    p = np.asarray(path_xy, np.float64)
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    s = np.asarray(s, np.float64)
    out = np.column_stack([np.interp(s, cum, p[:, 0]), np.interp(s, cum, p[:, 1])])
    out[(s < 0) | (s > cum[-1])] = np.nan
    return out


def plan_options(bundle, start: str, goal: str, *, instruction: str = "send a classified file",
                 max_detour: float = 3.0) -> EpisodeOptions:
    """Plan a trip once: candidates and A* (:func:`panav.planning.plan_routes`), the privacy path (the
    ``privacy-path`` selector within ``max_detour``), the paper's sigma for the trip [m]."""
    from .evaluation.risk import risk_field
    from .pipeline.plan import PlanOptions, apply_selector, selection_input
    from .planning import plan_routes
    from .topology import topomap_from_bundle

    graph = topomap_from_bundle(bundle.rooms, bundle.edges).graph()
    plan = plan_routes(bundle.maps, graph, start, goal, instruction=instruction)
    if plan.baseline is None:
        raise InputError(f"no path from {start} to {goal}")
    opts = PlanOptions(selector="privacy-path", max_detour=max_detour)
    inp = selection_input(plan, bundle, [], "image/jpeg", opts)
    chosen = apply_selector(plan, "privacy-path", bundle, [], "image/jpeg", opts, inp=inp)
    pp = chosen.candidate(chosen.selected).path
    base = plan.baseline

    def opt(path, origin):
        return Option(np.asarray(path.waypoints_m, np.float64), float(path.length_m), 0.0, origin)

    rooms = {r.name: r for r in bundle.rooms}
    f = risk_field(bundle.maps.room_id, [r.type for r in bundle.maps.rooms], rooms[start].id, rooms[goal].id)
    res = bundle.grid.resolution
    routes = [opt(c.path, f"route:{c.id}") for c in plan.routes if c.path.length_m <= max_detour * base.length_m]
    return EpisodeOptions(opt(base, "astar"), opt(pp, "privacy-path"), routes, float(f.sigma * res), res,
                          float(base.length_m))


def prediction_horizon_s(plan: EpisodeOptions, options: "LiveOptions") -> float:
    """How far ahead a trip's predictions reach [s]: the longest wait and :data:`horizon_factor` x the longest
    option's travel time, and a minute."""
    longest = max(o.length_m for o in plan.all) / options.speed_m_s
    return options.depart_within_s + horizon_factor * longest + 60.0


def with_waits(options: list[Option], within_s: float) -> list[Option]:
    """Each option leaving now and after every :data:`wait_step_s` up to ``within_s`` [s]."""
    waits = np.arange(0.0, within_s + 1e-9, wait_step_s) if within_s > 0 else np.zeros(1)
    return [o.waiting(float(w)) for o in options for w in waits]


def score(world: SimWorld, R: np.ndarray, who: np.ndarray, weight: np.ndarray, rooms_present,
          dt: float) -> tuple[float, float]:
    """Expected (encounters, exposure [person-s]) of a robot track ``R`` (float64 (T, 2) [m], NaN off the way)
    among people tracks ``who`` (float64 (T, K, 2) [m], NaN when absent) of weights (K,), and people in rooms
    ``rooms_present`` ((door points float64 (D, 2) [m], people) pairs); ``dt`` [s] between rows."""
    on = np.isfinite(R[:, 0])
    R = R[on]
    who = who[on]
    rooms_present = [(doors, n[on] if np.ndim(n) else n) for doors, n in rooms_present]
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
    return enc, exp + room_exposure(world, R, rooms_present, dt)


def room_exposure(world: SimWorld, R: np.ndarray, rooms_present, dt: float) -> float:
    """Person-seconds of the people inside rooms (``rooms_present``: (door points float64 (D, 2) [m], people)
    pairs; people a number, or float (T,) one per row of ``R`` when they come and go), each room's counted while
    one of its doors is within :data:`exposure_m` of the robot (``R``: float64 (T, 2) [m], one row per ``dt`` [s])
    in sight."""
    out = 0.0
    for doors, n in rooms_present:  # loop over rooms with people
        n = np.asarray(n, np.float64)
        if not (n > 0).any() or not len(doors) or not len(R):
            continue
        dd = np.linalg.norm(R[:, None, :] - doors[None], axis=2)
        ff, kk = np.nonzero(dd <= exposure_m)
        if len(ff):
            seen = np.zeros(len(R), bool)
            seen[ff[world.line_of_sight(R[ff], doors[kk])]] = True
            out += float((np.broadcast_to(n, seen.shape) * seen).sum() * dt)
    return out


class Predictor:
    """People a robot expects on a time grid, and what an option costs among them.

    ``times`` (float64 (T,) [s since midnight], from the request ``t_request_s``), ``who`` (float64 (T, K, 2) [m],
    NaN when absent) and ``weight`` (K,) are the people (a weight: the chance or share a track stands for);
    ``rooms`` the (door points, people) of the rooms; ``dt_s`` [s] between rows. ``strict``: an option still on
    its way when the times end costs infinity (a recorded future ends there). :meth:`from_schedule` builds what a
    schedule lets the robot expect.
    """

    def __init__(self, world: SimWorld, t_request_s: float, times: np.ndarray, who: np.ndarray, weight: np.ndarray,
                 rooms: list, *, speed_m_s: float = robot_speed_default_m_s, dt_s: float = predict_step_s,
                 strict: bool = False):
        self.world = world
        self.t0 = float(t_request_s)
        self.times = np.asarray(times, np.float64)
        self.who = who
        self.weight = np.asarray(weight, np.float64)
        self.rooms = rooms
        self.speed = float(speed_m_s)
        self.dt = float(dt_s)
        self.strict = strict

    @classmethod
    def from_schedule(cls, world: SimWorld, occupancy: Occupancy, t_request_s: float, horizon_s: float, *,
                      exclude: tuple[str, ...] = (), speed_m_s: float = robot_speed_default_m_s) -> "Predictor":
        """What the schedule lets the robot expect from ``t_request_s`` over ``horizon_s`` [s]: the expected walks
        (:meth:`~panav.occupancy.Occupancy.expected_trips`) along the walkable area's shortest routes, the people
        in rooms spread over each room's anchor points, none in the ``exclude`` rooms."""
        from jupedsim import RoutingEngine

        t0 = float(t_request_s)
        times = np.arange(t0, t0 + horizon_s, predict_step_s)
        engine = RoutingEngine(world.walkable)
        routes: dict = {}
        tracks, weights = [], []
        for tr in occupancy.expected_trips(t0 - 120.0, t0 + horizon_s):  # a few hundred, each a vector evaluation
            key = (tr.origin, tr.destination)
            if key not in routes:
                a, b = world.anchors.get(tr.origin), world.anchors.get(tr.destination)
                routes[key] = None
                if a is not None and b is not None and len(a) and len(b):
                    try:
                        routes[key] = np.asarray(engine.compute_waypoints(tuple(a[0]), tuple(b[0])), np.float64)
                    except Exception:  # a room the routing mesh does not reach
                        routes[key] = None
            line = routes[key]
            if line is None or len(line) < 2:
                continue
            tracks.append(along(line, (times - tr.depart_s) * walk_speed_m_s))
            weights.append(tr.weight)
        t_mid = t0 + horizon_s / 2
        for r in world.rooms:  # the seated: each of a room's anchor points holds its share of the expected people
            pts = world.anchors.get(r)
            n = occupancy.present(r, t_mid) if r not in exclude else 0.0
            if n > 0 and pts is not None and len(pts):
                tracks += [np.broadcast_to(p, (len(times), 2)) for p in pts]
                weights += [n / len(pts)] * len(pts)
        who = np.stack(tracks, axis=1) if tracks else np.zeros((len(times), 0, 2))
        # the people in each room as the robot passes its door (a meeting's until it lets out), read off the schedule
        # every presence_step rows and held in between
        coarse = times[::presence_step]
        at = np.minimum(np.arange(len(times)) // presence_step, len(coarse) - 1)
        rooms = [(world.doors.get(r, np.zeros((0, 2))),
                  np.array([occupancy.present(r, float(c)) for c in coarse])[at]) for r in world.rooms
                 if r not in exclude]
        return cls(world, t0, times, who, np.asarray(weights, np.float64), rooms, speed_m_s=speed_m_s)

    def expected(self, option: Option, *, t_s: float | None = None, extra=None) -> tuple[float, float, float]:
        """(encounters, exposure [person-s], travel time [s] from the request) of ``option`` leaving (after its
        wait) from ``t_s`` (default the request) [s]; encounters are infinite when the prediction is ``strict`` and
        ends before the robot arrives. ``extra``: (tracks float64 (T, K2, 2), weights (K2,)) on the same times,
        added (the people seen)."""
        t = self.t0 if t_s is None else float(t_s)
        R = along(option.path_xy, (self.times - t - option.wait_s) * self.speed)
        travel = (t - self.t0) + option.wait_s + option.length_m / self.speed
        if self.strict and np.isfinite(R[-1, 0]):
            return float("inf"), float("inf"), travel
        who, w = self.who, self.weight
        if extra is not None and extra[0].shape[1]:
            who = np.concatenate([who, extra[0]], axis=1)
            w = np.concatenate([w, extra[1]])
        enc, exp = score(self.world, R, who, w, self.rooms, self.dt)
        return enc, exp, travel

    def cost(self, option: Option, *, t_s: float | None = None, extra=None) -> float:
        """:func:`objective` of :meth:`expected`."""
        return objective(*self.expected(option, t_s=t_s, extra=extra))


@dataclass(frozen=True)
class LiveOptions:
    """The navigator's settings: ``depart_within_s`` [s] the longest wait before leaving; ``max_detour`` the
    detour budget; ``sensor_range_m`` [m] (the simulation's robot sees people this far, in sight);
    ``speed_m_s`` [m/s] the robot's."""

    depart_within_s: float = 120.0
    max_detour: float = 3.0
    sensor_range_m: float = 8.0
    speed_m_s: float = robot_speed_default_m_s


@dataclass(frozen=True)
class Decision:
    """What the navigator chose: the waypoints from here (float64 (K, 2) [m], map frame), the wait before going on
    [s] (before leaving, or a hold where the robot is), the route (``astar``, ``privacy-path``, ``route:ID``), its
    cost, whether it changed, and the update's time [s]."""

    waypoints_m: np.ndarray
    wait_s: float
    route: str
    cost: float
    changed: bool
    seconds: float = 0.0


@dataclass
class _Seen:
    t_s: float = float("nan")
    xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    v: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))


class Navigator:
    """Chooses a trip's route and moment, and chooses again from what the robot sees (see the module docstring).

    Parameters
    ----------
    bundle : MapBundle
    start, goal : str
        Room names.
    t_s : float, keyword-only
        The request's time [s since midnight].
    occupancy : Occupancy, optional, keyword-only
        Default: the typical day of the bundle's rooms (seed 0).
    options : LiveOptions, keyword-only
    robot_frame : bool, keyword-only
        Poses, people and waypoints in the robot's map frame (the transform ``panav align`` stored, and a
        georeferenced scan's shift), not the bundle's.
    world, plan, predictor : optional, keyword-only
        A :class:`~panav.occupancy.SimWorld`, :class:`EpisodeOptions` and :class:`Predictor` made before for
        the same trip and request (else made here; a predictor is read only, navigators may share one).
    first : (Option, float), optional, keyword-only
        The choice at the request and its cost, made elsewhere (e.g. by walking every option among sampled
        futures: :func:`panav.simulation.policies.rollout_choice`); the predictor then serves the choices on the
        way only.
    """

    def __init__(self, bundle, start: str, goal: str, *, t_s: float, occupancy: Occupancy | None = None,
                 options: LiveOptions = LiveOptions(), instruction: str = "send a classified file",
                 world: SimWorld | None = None, plan: EpisodeOptions | None = None,
                 predictor: Predictor | None = None, robot_frame: bool = False,
                 first: tuple[Option, float] | None = None):
        self.frame = _robot_frame(bundle) if robot_frame else None
        self.world = world if world is not None else sim_world(bundle)
        self.plan = plan if plan is not None else plan_options(bundle, start, goal, instruction=instruction,
                                                                 max_detour=options.max_detour)
        self.occupancy = occupancy if occupancy is not None else typical_day(bundle_rooms(bundle))
        self.opts = options
        horizon = prediction_horizon_s(self.plan, options)
        self.predictor = predictor if predictor is not None else Predictor.from_schedule(
            self.world, self.occupancy, t_s, horizon, exclude=(start, goal), speed_m_s=options.speed_m_s)
        self.seen = _Seen()
        self.held_s = 0.0  # [s] the robot has held on its way so far
        if first is not None:
            best, c = first
        else:
            costs = [(self.predictor.cost(o), i, o) for i, o in
                     enumerate(with_waits(self.plan.all, options.depart_within_s))]
            c, _, best = min(costs, key=lambda x: (x[0], x[1]))
            static = next(x for x in costs if x[2].origin == "privacy-path" and x[2].wait_s == 0.0)
            if c > static[0] - prefer_static_margin:  # the static privacy path unless the schedule clearly beats it
                c, _, best = static
        self.current = self.first = best
        self.decision = self.first_decision = self._out(Decision(best.path_xy.copy(), best.wait_s, best.origin, c,
                                                                 True))

    def _out(self, d: Decision) -> Decision:
        if self.frame is None:
            return d
        return Decision(self.frame.apply(d.waypoints_m), d.wait_s, d.route, d.cost, d.changed, d.seconds)

    def _in(self, xy) -> np.ndarray:
        xy = np.asarray(xy, np.float64).reshape(-1, 2)
        return xy if self.frame is None else self.frame.inverse(xy)

    def fresh(self) -> "Navigator":
        """A navigator of the same trip at its request: the same first decision, nothing seen, nothing held (what
        was built once, the world, the options and the predictor, shared)."""
        nav = copy.copy(self)
        nav.seen, nav.held_s, nav.current = _Seen(), 0.0, self.first
        nav.decision = self.first_decision
        return nav

    def observe(self, people_xy, t_s: float) -> None:
        """People a tracker sees now (float (P, 2) [m], map frame) at ``t_s`` [s]: each is matched to the nearest
        person of the last observation (within :data:`match_m`) for its velocity."""
        xy = self._in(people_xy)
        xy = xy[np.isfinite(xy).all(axis=1)]
        v = np.zeros_like(xy)
        if len(xy) and len(self.seen.xy) and t_s > self.seen.t_s:
            d = np.linalg.norm(xy[:, None] - self.seen.xy[None], axis=2)
            j = d.argmin(axis=1)
            ok = d[np.arange(len(xy)), j] <= match_m
            v[ok] = (xy[ok] - self.seen.xy[j[ok]]) / (t_s - self.seen.t_s)
        self.seen = _Seen(float(t_s), xy, v)

    def _seen_tracks(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        T = self.predictor.times
        if not len(self.seen.xy):
            return np.zeros((len(T), 0, 2)), np.zeros(0)
        dt = (T - self.seen.t_s)[:, None, None]
        tracks = self.seen.xy[None] + self.seen.v[None] * np.clip(dt, 0, None)
        tracks[(T < t_s) | (T > self.seen.t_s + seen_horizon_s)] = np.nan
        return tracks, np.ones(len(self.seen.xy))

    def next_waypoints(self, pose_xy, t_s: float) -> Decision:
        """The route from ``pose_xy`` ((x, y) [m], map frame) at ``t_s`` [s], re-chosen among the routes the robot is
        on, from what the schedule expects and what it has seen (see the module docstring)."""
        t0 = time.perf_counter()
        pose = self._in(pose_xy).reshape(2)
        extra = self._seen_tracks(t_s)
        scored = []  # (cost less the margin for the current route, cost, option from here)
        budget = max(0.0, self.opts.depart_within_s - self.held_s)
        room = int(self.world.room_at(pose))
        in_room = room >= 0 and self.world.types[room] != "hallway"  # a corridor is no place to stand and wait
        holds = [0.0] + ([h for h in hold_steps_s if h <= budget] if in_room else [])
        for o in self.plan.all:
            rest = _from_pose(o.path_xy, pose)
            if rest is None:
                continue
            cand = Option(rest, float(np.linalg.norm(np.diff(rest, axis=0), axis=1).sum()), 0.0, o.origin)
            for h in holds:
                c = self.predictor.cost(cand.waiting(h), t_s=t_s, extra=extra)
                mine = o.origin == self.current.origin and h == 0.0
                scored.append((c - (switch_margin if mine else 0.0), c, cand.waiting(h)))
        if scored:
            _, c, best = min(scored, key=lambda x: x[0])
        else:  # off every route (pushed aside): carry on along the current one's rest
            rest = _from_pose(self.current.path_xy, pose, join=np.inf)
            c, best = float("nan"), Option(rest, 0.0, 0.0, self.current.origin)
        changed = best.origin != self.current.origin
        if changed:
            self.current = best.waiting(0.0)
        self.held_s += best.wait_s
        self.decision = self._out(Decision(best.path_xy, best.wait_s, best.origin, float(c), changed,
                                           time.perf_counter() - t0))
        return self.decision


def _robot_frame(bundle):
    """The bundle-frame -> robot-map-frame transform (:class:`panav.export.frames.Alignment`)."""
    from .export.frames import Alignment

    off = tuple((bundle.frame_offset_m or (0.0, 0.0, 0.0))[:2])
    return Alignment.from_dict(bundle.alignment).after_shift(off)


def _from_pose(path_xy: np.ndarray, pose: np.ndarray, *, join: float = join_m) -> np.ndarray | None:
    """The rest of a path from the point nearest ``pose`` on it, starting at ``pose``; None when farther than
    ``join`` [m]. float64 (K, 2) [m]."""
    p = np.asarray(path_xy, np.float64)
    a, b = p[:-1], p[1:]
    ab = b - a
    t = np.clip(((pose - a) * ab).sum(axis=1) / np.maximum((ab * ab).sum(axis=1), 1e-12), 0.0, 1.0)
    q = a + ab * t[:, None]
    d = np.linalg.norm(q - pose, axis=1)
    i = int(d.argmin())
    if d[i] > join:
        return None
    return np.vstack([pose, q[i], p[i + 1:]])


def timed_choice(bundle, plan, *, t_s: float, depart_within_s: float = 0.0, occupancy: Occupancy | None = None,
                 speed_m_s: float = robot_speed_default_m_s, world: SimWorld | None = None) -> dict:
    """``panav plan --at``: among a plan's candidates, each leaving at ``t_s`` [s since midnight] or after a wait up to
    ``depart_within_s`` [s], the one of least expected cost under the schedule (see the module docstring).

    Returns the record plan.json keeps under ``params.time``: the time, the candidate chosen (``selected``) and
    its wait, the selector's own choice, each candidate's best wait and expected encounters, exposure and cost,
    and the meetings running at the departure. ``world``: the bundle's :func:`~panav.occupancy.sim_world`, when
    made before.
    """
    from .occupancy import hhmm

    occ = occupancy if occupancy is not None else typical_day(bundle_rooms(bundle))
    world = world if world is not None else sim_world(bundle)
    opts = [Option(np.asarray(c.path.waypoints_m, np.float64), float(c.path.length_m), 0.0, str(c.id))
            for c in plan.candidates]
    if not opts:
        raise InputError("no candidate to time")
    longest = max(o.length_m for o in opts) / speed_m_s
    pred = Predictor.from_schedule(world, occ, t_s, depart_within_s + horizon_factor * longest + 60.0,
                                   exclude=(plan.start, plan.goal), speed_m_s=speed_m_s)
    rows = []
    for o in opts:  # loop over candidates (a handful) and their waits
        best = None
        for w in with_waits([o], depart_within_s):
            enc, exp, travel = pred.expected(w)
            c = objective(enc, exp, travel)
            if best is None or c < best["cost"] - 1e-12:
                best = {"id": int(o.origin), "wait_s": w.wait_s, "expected_encounters": round(enc, 4),
                        "expected_exposure_person_s": round(exp, 3), "cost": round(c, 5)}
        rows.append(best)
    pick = min(rows, key=lambda r: (r["cost"], r["id"]))
    depart = t_s + pick["wait_s"]
    return {"at": hhmm(t_s), "depart_within_s": depart_within_s, "selected": pick["id"], "wait_s": pick["wait_s"],
            "depart": hhmm(depart), "selector_choice": plan.selected, "candidates": rows,
            "meetings_running": [m.to_dict() for m in occ.meetings_at(depart)],
            "people_expected": round(sum(occ.present(r, depart) for r in world.rooms
                                         if r not in (plan.start, plan.goal)), 2),
            "occupancy": occ.source}


def time_context(rec: dict) -> str:
    """What a VLM is told of the moment (:func:`timed_choice`'s record): the time, the wait allowed, the meetings
    running and the people expected along each candidate."""
    meet = "; ".join(f"{m['room']} until {m['end']} ({m['people']} people)" for m in rec["meetings_running"])
    per = "; ".join(f"path_{c['id']}: {c['expected_encounters']:.2f} people met, {c['expected_exposure_person_s']:.0f} "
                    f"person-seconds near" for c in rec["candidates"])
    wait = f" or within {rec['depart_within_s']:.0f} s" if rec["depart_within_s"] else ""
    return (f"It is {rec['at']}; the robot leaves now{wait}. Meetings running: {meet or 'none'}. About "
            f"{rec['people_expected']:.0f} people are in the rooms. Expected along each path if it leaves now "
            f"(people met within 2 m, person-seconds within 3 m): {per}. Choose the most discreet path for this "
            f"moment.")


def plan_at(bundle, start: str, goal: str, instruction: str, opts, *, t_s: float, depart_within_s: float = 0.0,
            occupancy: Occupancy | None = None, backend=None, cache=None, world: SimWorld | None = None):
    """``panav plan --at``: the candidates, timed (:func:`timed_choice`), then the selector with the moment in view.

    A VLM selector reads the moment in its prompt (:func:`time_context`) and its choice stands, leaving after that
    candidate's best wait; an offline selector's choice is replaced by the candidate of least expected cost (its own
    choice kept as ``selector_choice``). Returns (plan, pictures) as :func:`panav.pipeline.make_plan`; the record is
    ``plan.params['time']``.
    """
    from dataclasses import replace

    from .pipeline.plan import apply_selector, costmap_for, plan_candidates
    from .selection.registry import get_selector

    opts.validate()
    costmap = costmap_for(bundle, opts)  # one costmap for the routes and the selectors
    plan, pics = plan_candidates(bundle, start, goal, instruction, opts, costmap=costmap)
    rec = timed_choice(bundle, plan, t_s=t_s, depart_within_s=depart_within_s, occupancy=occupancy, world=world)
    t = time.perf_counter()
    chosen = apply_selector(plan, opts.selector, bundle, pics.payload, pics.mime,
                            replace(opts, context=time_context(rec)), backend=backend, cache=cache, costmap=costmap)
    chosen.timings["selection_s"] = time.perf_counter() - t
    rec["selector_choice"] = chosen.selected
    if get_selector(opts.selector).needs_vlm and chosen.selected in {c["id"] for c in rec["candidates"]}:
        mine = next(c for c in rec["candidates"] if c["id"] == chosen.selected)
        rec.update(selected=chosen.selected, wait_s=mine["wait_s"], how="the VLM chose, seeing the moment")
        from .occupancy import hhmm

        rec["depart"] = hhmm(t_s + mine["wait_s"])
    else:
        rec["how"] = "least expected cost"
    return replace(chosen, selected=rec["selected"], params={**chosen.params, "time": rec}), pics

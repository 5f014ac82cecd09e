"""One simulated segment: people walking their trips and the robot on its path, in JuPedSim.

The pedestrians move by JuPedSim's collision-free speed model (Tordeux et al.) in the floor's
walkable area (:mod:`panav.occupancy.world`). Each :class:`~panav.occupancy.Trip` becomes an agent
at its departure, set down at an anchor point of its origin room and removed on reaching a
0.6 m square around an anchor of its destination; after a WC, pantry, lobby or copy-room
trip the person stays a while (:data:`panav.occupancy.model.dwell_s`) and walks back. The robot
is an agent of the same model (so people give way to it, and it waits when blocked), slower
than people, following waypoints along its metric path from its departure until it reaches its
goal. Positions are recorded every :data:`record_s`.

Seated people (desks, meetings, someone at the WC) are not agents: they are points in their rooms, counted by
the metrics (:mod:`panav.simulation.metrics`) through their room's door while they are there. A walk that sets off
from a room takes one of its seated people with it (a meeting letting out empties its room), and a walk that ends
in a room seats its walker there until they walk on.
"""
from __future__ import annotations

import heapq
import itertools
from dataclasses import dataclass

import numpy as np

from ..errors import PanavError
from ..live import robot_speed_default_m_s
from ..occupancy.model import dwell_s as DWELL
from ..occupancy.world import SimWorld, inside_m
from ..planning.costmap import robot_radius_default

dt_s = 0.02  # [s] JuPedSim's time step
record_s = 0.2  # [s] positions recorded this often
robot_speed_m_s = robot_speed_default_m_s  # [m/s] the robot's desired speed
#: [m] the simulated robot: the planner's (panav.planning.costmap, 0.2 m) less half the simulated floor's 10 cm cell.
#: The walkable area's edges lie up to that far off the map's cells, and a robot of the planner's own size stuck in
#: the gaps the planner took it through. Robot-alone trips arrived, at 0.3 / 0.2 / 0.15 m: 2 / 14 / 16 of 16 on a
#: simulated lidar map (ring), 4 / 12 / 14 of 16 on the Willow Garage SLAM map, 0 / 4 / 4 of 4 on the real FAST-LIO
#: office map; 16 of 16 at each on a dense scan's floor and on an ipa office map.
robot_radius_m = robot_radius_default - 0.05
person_radius_m = 0.2  # [m]
person_speed_m_s = (1.1, 1.4)  # [m/s] desired walking speeds (uniform)
waypoint_every_m = 1.0  # [m] the robot's waypoints along its path
waypoint_reach_m = 0.5  # [m] a waypoint counts as reached this close
goal_box_m = 0.6  # [m] side of the square that ends a walk
robot_goal_box_m = 0.4  # [m] side of the square that ends the robot's trip
spawn_clear_m = 0.5  # [m] a person is set down only this far from every agent (else a moment later)
robot_wall_gap_m = 0.05  # [m] the robot is set down this much more than its radius from the walkable area's edge
RETURNS = ("WC", "pantry", "lobby", "copyRoom", "office")  #: trip purposes whose people walk back


class SimulationError(PanavError):
    """The simulator refused the floor or an agent (a geometry it cannot mesh, a path outside the walkable area)."""


@dataclass
class SimRun:
    """What one segment recorded.

    Attributes
    ----------
    t_s : ndarray of float64, shape (F,)
        Frame times [s since midnight].
    robot_xy : ndarray of float64, shape (F, 2)
        The robot [m]; NaN before its departure and after its arrival.
    people_xy : ndarray of float32, shape (F, P, 2)
        Every walking person [m] (one column per walk); NaN when not walking.
    seated_xy : ndarray of float64, shape (S, 2)
        Seated people [m]: those in their rooms at the segment's start, and the walkers who sat down in the room
        a walk ended in.
    seated_room : ndarray of int32, shape (S,)
        Their room (index into the world's rooms).
    depart_s, arrive_s : float
        The robot's departure and arrival [s since midnight]; ``arrive_s`` NaN when it did not arrive.
    walks : int
        Walks simulated (trips and returns).
    switches : int
        Times a controller changed the robot's route.
    seated_from_s, seated_until_s : ndarray of float64, shape (S,), optional
        When each seated person sat down and got up [s since midnight] (-inf: seated from the start; inf: still
        seated at the end). None: seated throughout.
    """

    t_s: np.ndarray
    robot_xy: np.ndarray
    people_xy: np.ndarray
    seated_xy: np.ndarray
    seated_room: np.ndarray
    depart_s: float
    arrive_s: float
    walks: int
    switches: int = 0
    seated_from_s: np.ndarray | None = None
    seated_until_s: np.ndarray | None = None

    @property
    def arrived(self) -> bool:
        return bool(np.isfinite(self.arrive_s))

    def seated_present(self, times_s: np.ndarray) -> np.ndarray:
        """Whether each seated person is in their room at each of ``times_s`` ([s since midnight], shape (T,)):
        bool (T, S)."""
        t = np.asarray(times_s, np.float64)[:, None]
        S = len(self.seated_room)
        if self.seated_from_s is None:
            return np.ones((len(t), S), bool)
        return (t >= self.seated_from_s[None]) & (t < self.seated_until_s[None])

    def seated_at(self, t_s: float) -> np.ndarray:
        """Where the people in their rooms at ``t_s`` [s since midnight] sit: float64 (K, 2) [m] (NaN ``t_s``: at
        the segment's start)."""
        t = float(t_s) if np.isfinite(t_s) else float(self.t_s[0]) if len(self.t_s) else 0.0
        return self.seated_xy[self.seated_present(np.array([t]))[0]]

    def seated_tracks(self, times_s: np.ndarray) -> np.ndarray:
        """The seated people at ``times_s`` (shape (T,)) as tracks: float64 (T, S, 2) [m], NaN while away."""
        here = self.seated_present(times_s)
        out = np.broadcast_to(self.seated_xy[None].astype(np.float64), (len(here), len(self.seated_room), 2)).copy()
        out[~here] = np.nan
        return out

    def seated_counts(self, times_s: np.ndarray, n_rooms: int, keep: np.ndarray | None = None) -> np.ndarray:
        """People seated in each room at ``times_s`` (shape (T,)): float64 (T, n_rooms); ``keep`` (bool (S,)): only
        these seated people."""
        here = self.seated_present(times_s)
        room = self.seated_room
        if keep is not None:
            here, room = here[:, keep], room[keep]
        return here.astype(np.float64) @ np.eye(n_rooms)[room]  # (T, S) @ (S, rooms): each person to their room


def path_waypoints(path_xy: np.ndarray, *, every_m: float = waypoint_every_m) -> np.ndarray:
    """Points every ``every_m`` [m] along a polyline (N, 2) [m], its end included: float64 (K, 2)."""
    p = np.asarray(path_xy, np.float64)
    if len(p) < 2:
        return p.copy()
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    at = np.append(np.arange(every_m, s[-1], every_m), s[-1])
    return np.column_stack([np.interp(at, s, p[:, 0]), np.interp(at, s, p[:, 1])])


def _inside(world: SimWorld, xy, inner=None) -> tuple[float, float]:
    """``xy`` moved into ``inner`` (default: the walkable area at least :data:`panav.occupancy.world.inside_m`
    inside) when it is not there already."""
    import shapely
    from shapely.ops import nearest_points

    inner = world.inner if inner is None else inner
    pt = shapely.Point(float(xy[0]), float(xy[1]))
    if inner.contains(pt):
        return float(xy[0]), float(xy[1])
    q = nearest_points(inner, pt)[0]
    return float(q.x), float(q.y)


def _robot_room(world: SimWorld):
    """The walkable area more than the robot's radius (and :data:`robot_wall_gap_m`) in from its edges, where the
    simulator accepts the robot (prepared); the whole area where that leaves nothing."""
    import shapely

    room = shapely.buffer(world.walkable, -(robot_radius_m + robot_wall_gap_m))
    room = world.inner if room.is_empty else room
    shapely.prepare(room)
    return room


def simulate_segment(world: SimWorld, trips, seated: dict, *, t0_s: float, t_end_s: float,
                     robot_path_xy: np.ndarray | None = None, depart_s: float | None = None, seed: int = 0,
                     dt: float = dt_s, controller=None, control_s: float = 1.0,
                     sensor_range_m: float = 8.0) -> SimRun:
    """Simulate from ``t0_s`` to ``t_end_s`` [s since midnight] (or until the robot arrives).

    Parameters
    ----------
    world : SimWorld
    trips : list of Trip
        The walks that set off in the segment (:meth:`panav.occupancy.Occupancy.trips`).
    seated : mapping of str to int
        People sitting in each room at ``t0_s`` (:meth:`panav.occupancy.Occupancy.seated`).
    robot_path_xy : ndarray of float64, shape (N, 2), optional, keyword-only
        The robot's path [m]; None: people only (what the oracle knows).
    depart_s : float, keyword-only
        When the robot sets off [s since midnight] (default ``t0_s``).
    seed : int, keyword-only
        Where people are set down and their speeds.
    controller : callable, optional, keyword-only
        ``controller(t_s, robot_xy, seen_xy) -> (waypoints or None, hold_s)``, called every ``control_s`` [s] on the
        way with the walkers within ``sensor_range_m`` [m] in sight (float64 (S, 2) [m]); waypoints (float64 (K, 2)
        [m]) replace the robot's route from where it is, and the robot stands still for ``hold_s`` [s] first (a
        replanning robot, :class:`panav.live.Navigator`).
    """
    import jupedsim as jps
    import shapely

    rng = np.random.default_rng(seed)
    try:
        sim = jps.Simulation(model=jps.CollisionFreeSpeedModel(), geometry=world.walkable, dt=dt)
    except Exception as exc:  # the simulator's own error types
        raise SimulationError(f"JuPedSim refused the walkable area: {exc}") from None
    journeys: dict[tuple[str, int], tuple[int, int]] = {}

    def anchor(room: str) -> tuple[int, np.ndarray] | None:
        pts = world.anchors.get(room)
        if pts is None or not len(pts):
            return None
        i = int(rng.integers(len(pts)))
        return i, pts[i]

    def journey_to(room: str, i: int) -> tuple[int, int]:
        key = (room, i)
        if key not in journeys:
            x, y = world.anchors[room][i]
            h = goal_box_m / 2
            stage = sim.add_exit_stage(shapely.box(x - h, y - h, x + h, y + h))  # anchors keep clear of walls
            journeys[key] = (sim.add_journey(jps.JourneyDescription([stage])), stage)
        return journeys[key]

    # the walks waiting to start, a heap of (time, order, origin, destination, purpose): equal times keep their order
    order = itertools.count()
    pending = [(tr.depart_s, next(order), tr.origin, tr.destination, tr.purpose)
               for tr in sorted(trips, key=lambda tr: tr.depart_s)]
    heapq.heapify(pending)
    walk_of: dict[int, int] = {}  # agent id -> walk column
    walk_info: list[tuple[str, str, str]] = []
    robot_id = None
    robot_wps = None
    if robot_path_xy is not None:
        depart_s = t0_s if depart_s is None else float(depart_s)
        robot_wps = [_inside(world, p) for p in path_waypoints(robot_path_xy)]
        if robot_radius_m + robot_wall_gap_m > inside_m:  # wider than the people's margin: set down clear of walls
            robot_wps[0] = _inside(world, robot_wps[0], _robot_room(world))
    arrive_s = float("nan")
    next_control = float("inf")
    hold_until, held = -float("inf"), False
    switches = 0

    def robot_journey(wps):
        """A journey through ``wps`` (the robot's waypoints [m]) ending in a small square at the last: (id, first)."""
        jd = jps.JourneyDescription()
        stages = [sim.add_waypoint_stage(p, waypoint_reach_m) for p in wps[1:-1]]
        x, y = wps[-1]
        h = robot_goal_box_m / 2  # the goal is at least 0.25 m inside the walkable area
        stages.append(sim.add_exit_stage(shapely.box(x - h, y - h, x + h, y + h)))
        for st in stages:
            jd.add(st)
        for st, nxt in zip(stages[:-1], stages[1:]):
            jd.set_transition_for_stage(st, jps.Transition.create_fixed_transition(nxt))
        return sim.add_journey(jd), stages[0]

    # who sits in each room: (from [s], until [s], anchor point or None) per person; positions of those seated at the
    # start drawn after the run (as before), a walker who sits down where the walk ended at its anchor
    seats: dict[str, list[list]] = {room: [[-np.inf, np.inf, None] for _ in range(int(seated.get(room, 0)))]
                                    for room in world.rooms}
    walk_end: dict[int, np.ndarray] = {}  # walk column -> the anchor point it walks to

    def get_up(room: str, when: float) -> None:
        for seat in seats.get(room, ()):
            if seat[1] == np.inf and seat[0] <= when:
                seat[1] = when
                return

    frames_t, frames_robot, frames_people = [], [], []
    steps = max(1, int(round(record_s / dt)))
    t = t0_s
    try:
        while t < t_end_s:
            # set down the walks due by now
            due = []
            while pending and pending[0][0] <= t:
                due.append(heapq.heappop(pending))
            for _, _, origin, dest, purpose in due:
                a, b = anchor(origin), anchor(dest)
                if a is None or b is None:
                    continue
                pos = _inside(world, a[1])
                near = list(sim.agents_in_range(pos, spawn_clear_m))
                if near:
                    heapq.heappush(pending, (t + 1.0, next(order), origin, dest, purpose))  # a moment later
                    continue
                jid, sid = journey_to(dest, b[0])
                v0 = float(rng.uniform(*person_speed_m_s))
                try:
                    aid = sim.add_agent(jps.CollisionFreeSpeedModelAgentParameters(
                        position=pos, journey_id=jid, stage_id=sid, desired_speed=v0, radius=person_radius_m))
                except Exception:  # a spot the simulator will not take: skip this walk
                    continue
                walk_of[aid] = len(walk_info)
                walk_end[len(walk_info)] = np.asarray(b[1], np.float64)
                walk_info.append((origin, dest, purpose))
                get_up(origin, t)
            if robot_wps is not None and robot_id is None and np.isnan(arrive_s) and t >= depart_s:
                pos = robot_wps[0]
                if not list(sim.agents_in_range(pos, robot_radius_m + person_radius_m + 0.05)):
                    jid, first = robot_journey(robot_wps)
                    robot_id = sim.add_agent(jps.CollisionFreeSpeedModelAgentParameters(
                        position=pos, journey_id=jid, stage_id=first, desired_speed=robot_speed_m_s,
                        radius=robot_radius_m))
                    next_control = t + control_s
            sim.iterate(steps)
            t = t0_s + sim.elapsed_time()
            rxy = (np.nan, np.nan)
            cols, xy, present = [], [], set()
            for ag in sim.agents():
                present.add(ag.id)
                if ag.id == robot_id:
                    rxy = ag.position
                elif ag.id in walk_of:
                    cols.append(walk_of[ag.id])
                    xy.append(ag.position)
            if robot_id is not None and robot_id not in present:  # it reached its goal in this step
                arrive_s = t
                robot_id = None
            for aid in [a for a in walk_of if a not in present]:  # the walks that ended in this step
                col = walk_of.pop(aid)
                origin, dest, purpose = walk_info[col]
                if dest in seats:  # sat down where the walk ended, until a walk from there takes them on
                    seats[dest].append([t, np.inf, walk_end[col]])
                if purpose in RETURNS:
                    lo, hi = DWELL.get(purpose, (60.0, 240.0))
                    heapq.heappush(pending, (t + float(rng.uniform(lo, hi)), next(order), dest, origin, "back"))
            if controller is not None and robot_id is not None and t >= next_control:
                next_control = t + control_s
                here = np.asarray(rxy, np.float64)
                pts = np.asarray(xy, np.float64).reshape(-1, 2)
                if len(pts):
                    near = np.linalg.norm(pts - here, axis=1) <= sensor_range_m
                    pts = pts[near]
                    if len(pts):
                        pts = pts[world.line_of_sight(np.broadcast_to(here, pts.shape), pts)]
                if t >= hold_until:
                    if held:
                        sim.agent(robot_id).model.desired_speed = robot_speed_m_s
                        held = False
                    new, hold = controller(t, here, pts)
                    if new is not None and len(new) >= 2:
                        wps = [_inside(world, p) for p in path_waypoints(new)]
                        if len(wps) >= 2:
                            jid, first = robot_journey(wps)
                            sim.switch_agent_journey(robot_id, jid, first)
                            switches += 1
                    if hold > 0:
                        sim.agent(robot_id).model.desired_speed = 0.0
                        hold_until, held = t + hold, True
            frames_t.append(t)
            frames_robot.append(rxy)
            frames_people.append((np.asarray(cols, np.int64), np.asarray(xy, np.float64).reshape(-1, 2)))
            if robot_wps is not None and np.isfinite(arrive_s):
                break
    except PanavError:
        raise
    except Exception as exc:  # JuPedSim's errors: name them as ours
        raise SimulationError(f"the simulation failed at {t:.0f} s: {str(exc).splitlines()[0][:200]}") from None
    F, P = len(frames_t), len(walk_info)
    people = np.full((F, P, 2), np.nan, np.float32)
    for f, (cols, xy) in enumerate(frames_people):  # loop over frames (each a vector write)
        if len(cols):
            people[f, cols] = xy
    seated_xy, seated_room, sat, got_up = [], [], [], []
    for i, room in enumerate(world.rooms):  # loop over rooms
        n = int(seated.get(room, 0))
        pts = world.anchors.get(room)
        if not (pts is not None and len(pts)):
            continue
        first = pts[rng.choice(len(pts), size=n, replace=n > len(pts))] if n else np.zeros((0, 2))
        arrived = np.asarray([seat[2] for seat in seats[room][n:]], np.float64).reshape(-1, 2)  # sat down later
        seated_xy.append(np.concatenate([first, arrived]))
        seated_room += [i] * len(seats[room])
        sat += [s_[0] for s_ in seats[room]]
        got_up += [s_[1] for s_ in seats[room]]
    return SimRun(np.asarray(frames_t), np.asarray(frames_robot, np.float64).reshape(-1, 2), people,
                  np.concatenate(seated_xy) if seated_xy else np.zeros((0, 2)), np.asarray(seated_room, np.int32),
                  float(depart_s) if depart_s is not None else float("nan"), arrive_s, P, switches,
                  np.asarray(sat, np.float64), np.asarray(got_up, np.float64))

"""Metric paths: a room route realised as one 8-connected cell path on the costmap.

A route (r0, r1, ..., rn) is realised by one A* over the cells of its rooms, where a
move may stay in its room or enter the next room of the route (``order`` grid): the
path visits the rooms in order, never enters another room, and crosses each portal
(door or junction) where it is cheapest. It does not pass through room centroids on
the way. Start and goal are the centres of r0 and rn, moved to the nearest cell the
route can reach when the centre is blocked (clutter, inflation); the path says so.

When the rooms alone do not connect (the robot's inflation splits a corridor segment whose
way round clips a neighbouring room's corner), the route is realised again over its rooms
and the cells within ``clip_m`` of them, with no order: the path is kept when it visits the
route's rooms in the route's order (:data:`clip_m`), so that a route the A* baseline can walk
is never lost.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..errors import NoRouteError, UnknownRoomError
from ..maps.grid import Grid
from ..maps.metric import MetricMaps
from .astar import SQRT2, astar
from .costmap import Costmap
from .routes import close_names
from .._geometry import simplify, simplify_tol_default  # noqa: F401  (re-exported: panav.planning.simplify)
crop_margin = 4  # [cells] around the rooms of a route
excursion_max_m = 1.0  # [m] a path inside another room for less than this, between two stretches in one room, clips
                       # its corner: not a visit
clip_m = 0.6  # [m] a route's path may clip other rooms' cells this close to its own rooms when its rooms alone
              # do not connect


@dataclass(frozen=True)
class MetricPath:
    """A realised path.

    Attributes
    ----------
    rooms : tuple of str
        The route (empty for the plain A* baseline).
    cells : ndarray of int32, shape (K, 2)
        (row, col) per cell, start to goal, 8-connected.
    waypoints_m : ndarray of float64, shape (M, 2)
        Simplified polyline (x, y) [m] map frame.
    length_m : float
        Length of the cell path [m].
    start_moved_m, goal_moved_m : float
        How far start and goal were moved from the room centres [m] (0 when not).
    """

    rooms: tuple[str, ...]
    cells: np.ndarray
    waypoints_m: np.ndarray
    length_m: float
    start_moved_m: float = 0.0
    goal_moved_m: float = 0.0

    @property
    def length_cells(self) -> int:
        """Number of path cells (the paper's distance unit)."""
        return int(len(self.cells))

    def to_dict(self) -> dict:
        return {"rooms": list(self.rooms), "cells": self.cells.tolist(),
                "waypoints_m": np.round(self.waypoints_m, 3).tolist(), "length_m": round(self.length_m, 3),
                "length_cells": self.length_cells, "start_moved_m": round(self.start_moved_m, 3),
                "goal_moved_m": round(self.goal_moved_m, 3)}


def cell_path_length_m(cells: np.ndarray, resolution: float) -> float:
    """Length [m] of an 8-connected cell path."""
    if len(cells) < 2:
        return 0.0
    d = np.abs(np.diff(cells.astype(np.int64), axis=0)).sum(axis=1)
    return float((np.count_nonzero(d == 1) + SQRT2 * np.count_nonzero(d == 2)) * resolution)


def _shift_views(arr: np.ndarray, dr: int, dc: int):
    """Views (src, dst) so that dst[i, j] is the neighbour (i + dr, j + dc) of src[i, j]; dr >= 0."""
    H, W = arr.shape
    if dc >= 0:
        return arr[:H - dr, :W - dc], arr[dr:, dc:]
    return arr[:H - dr, -dc:], arr[dr:, :W + dc]


def portal_pairs(room_id: np.ndarray, free: np.ndarray) -> set[tuple[int, int]]:
    """Pairs (a, b), a < b, of rooms with 8-adjacent free cells: where a path can cross."""
    pairs: set[tuple[int, int]] = set()
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):  # four shifts cover all 8 neighbours
        a, b = _shift_views(room_id, dr, dc)
        fa, fb = _shift_views(free, dr, dc)
        m = fa & fb & (a != b) & (a >= 0) & (b >= 0)
        if m.any():
            lo = np.minimum(a[m], b[m]).astype(np.int64)
            hi = np.maximum(a[m], b[m]).astype(np.int64)
            pairs.update((int(k >> 32), int(k & 0xFFFFFFFF)) for k in np.unique((lo << 32) | hi))
    return pairs


def _to_world(grid: Grid, cells: np.ndarray) -> np.ndarray:
    x, y = grid.cell_to_world(cells[:, 0], cells[:, 1])
    return np.column_stack([x, y])


opening_min_m = 0.3  # [m] free cells where two rooms meet narrower than this are no opening (a sliver, speckle)
meet_band_cells = 3  # [cells] two rooms meet where cells this close to both lie (a wall or a shut door between them)


def passage_text(blocked: tuple[str, str, tuple[float, float] | None, str]) -> str:
    """One clause naming a blocked passage and, where known, what blocks it (:meth:`PathPlanner.blocked_passage`)."""
    a, b, xy, why = blocked
    where = f" near ({xy[0]:.2f}, {xy[1]:.2f}) m" if xy is not None else " (the rooms do not touch on the map)"
    return f"the passage between {a} and {b}{where} is blocked on the map" + (f": {why}" if why else "")


def isolated_room_text(maps: MetricMaps, room) -> str:
    """One line naming a room with no passage to any other and where its way out should be: the nearest free
    cell of another room (a closed door or a glass wall there?)."""
    rid = maps.room_id
    own = rid == room.id
    other = (rid >= 0) & ~own & maps.traversable
    if not own.any() or not other.any():
        return f"{room.name} has no passage to any other room on the map"
    dist, (ir, ic) = ndimage.distance_transform_edt(~other, return_indices=True)
    d = np.where(own & maps.traversable, dist, np.inf)
    if not np.isfinite(d).any():
        d = np.where(own, dist, np.inf)
    r, c = np.unravel_index(int(np.argmin(d)), d.shape)
    near = maps.rooms[int(rid[ir[r, c], ic[r, c]])].name
    x, y = maps.grid.cell_to_world(r, c)
    gap = float(d[r, c]) * maps.grid.resolution
    return (f"{room.name} has no passage to any other room on the map: the nearest way out is towards {near}, "
            f"{gap:.2f} m away at ({float(x):.2f}, {float(y):.2f}) m (a closed door?)")


def passage_hint(robot_radius_m: float) -> str:
    return (f"a closed door, clutter or a doorway narrower than the robot ({2 * robot_radius_m:.2f} m with "
            f"--robot-radius {robot_radius_m:g}) blocks it: scan it open, clear it, or draw the rooms' graph "
            "with --topology")


class PathPlanner:
    """Realises routes on one map and costmap (holds the arrays; no copies per route)."""

    def __init__(self, maps: MetricMaps, costmap: Costmap, *, simplify_tol_m: float = simplify_tol_default):
        self.maps = maps
        self.grid = maps.grid
        self.costmap = costmap
        self.simplify_tol_m = simplify_tol_m
        self.room_index = {r.name: r for r in maps.rooms}
        # room bounding boxes in cells, from the room map (one pass)
        objs = ndimage.find_objects(maps.room_id + 1, max_label=len(maps.rooms))
        self.boxes = [None if o is None else (o[0].start, o[0].stop, o[1].start, o[1].stop) for o in objs]
        self.portals = portal_pairs(maps.room_id, costmap.free)

    def blocked_passage(self, rooms: tuple[str, ...]) -> tuple[str, str, tuple[float, float] | None, str] | None:
        """The first pair of consecutive rooms of ``rooms`` with no free crossing on the costmap (a closed door,
        clutter, or a doorway narrower than the robot): (a, b, where the two rooms meet (x, y) [m] or None
        when they do not touch on the map, what blocks it in words); None when every passage is open.

        A pair also counts as blocked when its rooms do meet on free cells, but only in a part of ``a`` the route
        cannot reach from its start (the free cells of its rooms, in order: a room cut in two by clutter)."""
        for na, nb in zip(rooms, rooms[1:]):
            a, b = self.room(na).id, self.room(nb).id
            if (min(a, b), max(a, b)) not in self.portals:
                return self._meeting(na, nb)
        ids = [self.room(n).id for n in rooms]
        rs, cs = self._crop(ids)
        rid = self.maps.room_id[rs, cs]
        inroute = np.isin(rid, ids)  # the cells a realised route may use (as :meth:`_clipping` allows them)
        near = ndimage.distance_transform_edt(~inroute) * self.grid.resolution <= clip_m
        lab, _ = ndimage.label(self.costmap.free[rs, cs] & (inroute | near), structure=np.ones((3, 3), bool))
        entered = np.unique(lab[(rid == ids[0]) & (lab > 0)])  # the pieces of free space the start room holds
        for i in range(1, len(rooms)):
            onward = np.intersect1d(entered, np.unique(lab[(rid == ids[i]) & (lab > 0)]))
            if onward.size == 0:
                na, nb = rooms[i - 1], rooms[i]
                mine = (rid == ids[i - 1]) & (lab > 0)
                got = np.isin(lab, entered)
                reached, rest = mine & got, mine & ~got
                if not rest.any() or not reached.any():
                    return self._meeting(na, nb)
                # where the cut is: the reached cell nearest the rest of the room, halfway to it
                d, (ir, ic) = ndimage.distance_transform_edt(~rest, return_indices=True)
                r0, c0 = np.unravel_index(np.argmin(np.where(reached, d, np.inf)), d.shape)
                x, y = self.grid.cell_to_world((r0 + ir[r0, c0]) / 2 + rs.start, (c0 + ic[r0, c0]) / 2 + cs.start)
                part = f"the part {rooms[i - 2]} opens onto" if i >= 2 else f"the part {na} starts in"
                return na, nb, (round(float(x), 2), round(float(y), 2)), (
                    f"{na} is cut in two there (clutter or an opening narrower than the robot): {part} does not "
                    f"lead to {nb}")
            entered = onward
        return None

    def _meeting(self, na: str, nb: str) -> tuple[str, str, tuple[float, float] | None, str]:
        """Where rooms ``na`` and ``nb`` meet on the map ((x, y) [m], None when they do not touch) and what closes
        it, in words (see :meth:`blocked_passage`)."""
        a, b = self.room(na).id, self.room(nb).id
        rs, cs = self._crop([a, b])
        rid = self.maps.room_id[rs, cs]
        where = np.zeros(rid.shape, bool)
        for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
            x, y = _shift_views(rid, dr, dc)
            w = ((x == a) & (y == b)) | ((x == b) & (y == a))
            _shift_views(where, dr, dc)[0][...] |= w
        # the band between them (a wall, a door painted shut or never observed: cells of neither room)
        band = (ndimage.binary_dilation(rid == a, iterations=meet_band_cells)
                & ndimage.binary_dilation(rid == b, iterations=meet_band_cells))
        if not where.any():
            if not band.any():
                return na, nb, None, ""
            where = band
        free = where & self.maps.traversable[rs, cs]
        if free.any():  # where they meet on free floor (an opening too narrow), not along the wall between them
            where = free
        r, c = np.nonzero(where)
        x, y = self.grid.cell_to_world(r.mean() + rs.start, c.mean() + cs.start)
        br, bc = np.nonzero(band | where)
        width = self._crossing_width(rs, cs, a, b, band | where)
        return na, nb, (round(float(x), 2), round(float(y), 2)), self._what_blocks(br + rs.start, bc + cs.start,
                                                                                   width)

    def _crossing_width(self, rs: slice, cs: slice, a: int, b: int, band: np.ndarray) -> float:
        """The widest way across from room ``a`` to room ``b`` [m] on the traversable cells of the crop (``rs``,
        ``cs``) of the two rooms and the ``band`` between them: twice the largest clearance every cell of some
        crossing keeps (the bottleneck, found by bisection over the clearance; 0 when none crosses)."""
        rid = self.maps.room_id[rs, cs]
        inside = self.maps.traversable[rs, cs] & ((rid == a) | (rid == b) | band)
        clear = self.costmap.clearance_m[rs, cs]
        eight = np.ones((3, 3), bool)

        def crosses(t: float) -> bool:
            lab, _ = ndimage.label(inside & (clear >= t), structure=eight)
            return np.intersect1d(lab[(rid == a) & (lab > 0)], lab[(rid == b) & (lab > 0)]).size > 0

        lo, hi = 0.0, float(clear[inside].max()) if inside.any() else 0.0
        if hi <= 0.0 or not crosses(self.grid.resolution / 2):
            return 0.0
        for _ in range(12):  # to well under a cell
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if crosses(mid) else (lo, mid)
        return 2.0 * lo

    def _what_blocks(self, rows: np.ndarray, cols: np.ndarray, width: float) -> str:
        """What closes the cells where two rooms meet (int arrays [cells]; ``width`` [m] the widest way across,
        :meth:`_crossing_width`), in words: an opening narrower than the robot (with both widths), or no opening
        (its cells occupied or never observed)."""
        trav = self.maps.traversable[rows, cols]
        if width >= opening_min_m:  # free on the map, closed by the robot's size
            need = 2.0 * self.costmap.params.robot_radius_m
            return f"its opening is {width:.2f} m wide, narrower than the robot ({need:.2f} m)"
        shut = ~trav
        unknown = int(np.isnan(self.maps.height[rows, cols])[shut].sum())
        seen = int(shut.sum()) - unknown
        parts = ([f"{seen} occupied"] if seen else []) + ([f"{unknown} never observed (unknown)"] if unknown else [])
        return f"no opening where the rooms meet ({', '.join(parts)} cells)"

    def room(self, name: str):
        try:
            return self.room_index[name]
        except KeyError:
            raise UnknownRoomError(f"unknown room '{name}'", hint=close_names(name, list(self.room_index))) from None

    def _crop(self, ids: list[int]) -> tuple[slice, slice]:
        H, W = self.grid.shape
        boxes = [self.boxes[i] for i in ids if self.boxes[i] is not None]
        if len(boxes) < len(ids):
            missing = [self.maps.rooms[i].name for i in ids if self.boxes[i] is None]
            raise NoRouteError(f"room(s) {', '.join(missing)} have no cells on the map")
        r0 = max(0, min(b[0] for b in boxes) - crop_margin)
        r1 = min(H, max(b[1] for b in boxes) + crop_margin)
        c0 = max(0, min(b[2] for b in boxes) - crop_margin)
        c1 = min(W, max(b[3] for b in boxes) + crop_margin)
        return slice(r0, r1), slice(c0, c1)

    @staticmethod
    def _nearest(cells: np.ndarray, target: tuple[float, float]) -> tuple[int, int] | None:
        if len(cells) == 0:
            return None
        d = (cells[:, 0] - target[0]) ** 2 + (cells[:, 1] - target[1]) ** 2
        i = int(np.argmin(d))
        return int(cells[i, 0]), int(cells[i, 1])

    def _endpoints(self, allowed, first_mask, last_mask, start_rc, goal_rc):
        """Start/goal cells: the centres if possible, else the nearest cells of their rooms
        that lie in a connected piece of ``allowed`` holding both ends (None if none does)."""
        labels, n = ndimage.label(allowed, structure=np.ones((3, 3), bool))
        first, last = labels[first_mask], labels[last_mask]  # row-major, as np.argwhere lists the cells
        common = np.intersect1d(first, last)
        common = common[common > 0]
        if common.size == 0:
            return None
        ok = np.zeros(n + 1, bool)  # a lookup of the pieces holding both ends
        ok[common] = True
        return (self._nearest(np.argwhere(first_mask)[ok[first]], start_rc),
                self._nearest(np.argwhere(last_mask)[ok[last]], goal_rc))

    def realise(self, rooms: tuple[str, ...]) -> MetricPath:
        """Realise a room route (start room first) as a metric path.

        Raises
        ------
        NoRouteError
            The route cannot be realised on this map (its rooms do not connect there).
        """
        infos = [self.room(n) for n in rooms]
        ids = [r.id for r in infos]
        for a, b in zip(infos, infos[1:]):  # cheap test first: consecutive rooms must share free cells
            if (min(a.id, b.id), max(a.id, b.id)) not in self.portals:
                raise NoRouteError(f"route {' -> '.join(rooms)} cannot be realised: no free passage between "
                                   f"{a.name} and {b.name} on the map")
        rs, cs = self._crop(ids)
        lut = np.full(len(self.maps.rooms) + 1, -1, np.int16)
        lut[np.asarray(ids) + 1] = np.arange(len(ids), dtype=np.int16)
        cost = self.costmap.cost[rs, cs]
        order = lut[self.maps.room_id[rs, cs] + 1]
        order[~np.isfinite(cost)] = -1
        try:
            return self._run(rooms, cost, order, rs, cs, infos[0], infos[-1], order == 0, order == len(ids) - 1,
                             use_order=True)
        except NoRouteError as strict:
            if len(set(rooms)) < len(rooms):  # a room twice: the order grid cannot say which visit a cell is
                raise
            path = self._clipping(rooms, cost, order, rs, cs, infos)
            if path is None:
                raise strict from None
            return path

    def _with_clip(self, cells: np.ndarray) -> np.ndarray:
        """``cells`` (bool, a crop of the map) and the cells within :data:`clip_m` of them."""
        return cells | (ndimage.distance_transform_edt(~cells) * self.grid.resolution <= clip_m)

    def _clipping(self, rooms, cost, order, rs, cs, infos) -> MetricPath | None:
        """The route over its rooms' cells and those within :data:`clip_m` of them, in no fixed order; kept when it
        visits the route's rooms in order (None otherwise)."""
        allowed = self._with_clip(order >= 0) & np.isfinite(cost)
        sub = np.where(allowed, cost, np.inf).astype(np.float32)
        try:
            path = self._run(rooms, sub, allowed, rs, cs, infos[0], infos[-1], allowed & (order == 0),
                             allowed & (order == len(rooms) - 1), use_order=False)
        except NoRouteError:
            return None
        seen = [n for n in self.rooms_along(path.cells) if n in rooms]
        visits = tuple(n for i, n in enumerate(seen) if i == 0 or n != seen[i - 1])
        return path if visits == tuple(rooms) else None

    def baseline(self, start: str, goal: str) -> MetricPath:
        """The paper's A* baseline: start centre to goal centre, ignoring rooms."""
        a, b = self.room(start), self.room(goal)
        cost = self.costmap.cost
        free = np.isfinite(cost)
        whole = (slice(0, self.grid.height), slice(0, self.grid.width))
        return self._run((), cost, free, *whole, a, b, free & (self.maps.room_id == a.id),
                         free & (self.maps.room_id == b.id), use_order=False)

    def least_cost(self, start: str, goal: str, cost: np.ndarray, rooms_allowed: list[str]) -> MetricPath:
        """The cheapest path from ``start``'s centre to ``goal``'s on ``cost`` (float32 (H, W), >= 1),
        inside the cells of ``rooms_allowed`` (start and goal included); its route is read off its cells. Where
        those rooms alone do not connect on the map, the path may clip the cells within :data:`clip_m` of them, as
        a route's realisation does (a passage that cuts a room's corner, a gap the segmentation left unlabelled).

        Raises
        ------
        NoRouteError
            The allowed rooms do not connect start and goal on the map, nor with those cells.
        """
        a, b = self.room(start), self.room(goal)
        ids = sorted({self.room(n).id for n in rooms_allowed} | {a.id, b.id})
        rs, cs = self._crop(ids)
        rid = self.maps.room_id[rs, cs]
        inside = np.isin(rid, ids)

        def within(allowed: np.ndarray) -> MetricPath:
            sub = np.where(allowed, cost[rs, cs], np.inf).astype(np.float32)
            free = np.isfinite(sub)
            return self._run((), sub, free, rs, cs, a, b, free & (rid == a.id), free & (rid == b.id), use_order=False)

        try:
            path = within(inside)
        except NoRouteError:
            path = within(self._with_clip(inside))
        return MetricPath(self.rooms_along(path.cells), path.cells, path.waypoints_m, path.length_m,
                          path.start_moved_m, path.goal_moved_m)

    def rooms_along(self, cells: np.ndarray) -> tuple[str, ...]:
        """The rooms a cell path (K, 2) passes through, in order (consecutive repeats merged); a corner of a room
        clipped for less than :data:`excursion_max_m` on the way through another (A -> B -> A) is not a visit."""
        rid = self.maps.room_id[cells[:, 0], cells[:, 1]]
        rid = rid[rid >= 0]
        if rid.size == 0:
            return ()
        start = np.flatnonzero(np.concatenate([[True], rid[1:] != rid[:-1]]))
        runs = rid[start]
        length = np.diff(np.append(start, rid.size)) * self.grid.resolution
        short = np.zeros(len(runs), bool)
        short[1:-1] = (length[1:-1] < excursion_max_m) & (runs[:-2] == runs[2:])
        runs = runs[~short]
        keep = np.concatenate([[True], runs[1:] != runs[:-1]])
        return tuple(self.maps.rooms[int(i)].name for i in runs[keep])

    def _run(self, rooms, cost, order, rs, cs, a, b, first_mask, last_mask, *, use_order) -> MetricPath:
        """A* between the (moved) centres of rooms a and b on a crop (rs, cs) of the map."""
        off = np.array([rs.start, cs.start])
        srel = (a.center_cell[0] - off[0], a.center_cell[1] - off[1])
        grel = (b.center_cell[0] - off[0], b.center_cell[1] - off[1])
        allowed = order >= 0 if use_order else order
        ends = self._endpoints(allowed, first_mask, last_mask, srel, grel)
        what = " -> ".join(rooms) if rooms else f"{a.name} -> {b.name}"
        if ends is None or ends[0] is None or ends[1] is None:
            blocked = self.blocked_passage(tuple(rooms) if rooms else (a.name, b.name))
            if blocked is not None:
                raise NoRouteError(f"route {what} cannot be realised: {passage_text(blocked)}",
                                   hint=passage_hint(self.costmap.params.robot_radius_m))
            raise NoRouteError(f"route {what} cannot be realised: its rooms do not connect on the map",
                               hint="check the traversability map")
        s, g = ends
        cells, total = astar(cost, s, g, order=order if use_order else None)
        if len(cells) == 0:
            raise NoRouteError(f"route {what} cannot be realised on the map")
        cells = cells + off.astype(np.int32)
        res = self.grid.resolution
        moved_s = float(np.hypot(s[0] - srel[0], s[1] - srel[1]) * res)
        moved_g = float(np.hypot(g[0] - grel[0], g[1] - grel[1]) * res)
        world = _to_world(self.grid, cells)
        return MetricPath(tuple(rooms), cells, simplify(world, self.simplify_tol_m),
                          cell_path_length_m(cells, res), moved_s, moved_g)

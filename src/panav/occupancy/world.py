"""The simulated floor: a map bundle's walkable area as a polygon, what can be seen from where, and where people sit.

:func:`sim_world` turns a bundle into a :class:`SimWorld` once per floor:

* the **walkable area** (a shapely polygon, JuPedSim's geometry): the traversable cells at
  :data:`cell_m`, a coarse cell walkable when most of its fine cells are, the largest connected
  piece (a floor's islands hold no route);
* the **sight grid**: a coarse cell is see-through when it lies in a room or is traversable (walls
  block sight, furniture and people do not); :meth:`SimWorld.line_of_sight` samples the segments
  between many pairs of points at once;
* each room's **anchor points** in the walkable area (where a trip starts and ends, where people
  sit: inside the room, clear of its walls) and its **door points** (the bundle's passages).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

cell_m = 0.1  # [m] the simulation's cell (walkable area and sight): the bundle's cells joined k x k, k the whole
# number nearest cell_m / resolution, so the cell actually used is k x the bundle's resolution (SimWorld.cell_m)
walkable_share = 0.5  # a coarse cell is walkable when this share of its fine cells is traversable
clear_of_walls_m = 0.35  # [m] anchors and seats keep this far from a wall
inside_m = 0.25  # [m] where agents are set down and the robot's waypoints lie: at least this far inside
sight_step_m = 0.1  # [m] samples along a line of sight
anchors_per_room = 24  # points drawn per room for trip ends and seats


@dataclass(frozen=True)
class SimWorld:
    """One floor, ready to simulate.

    Attributes
    ----------
    walkable : shapely.Polygon
        Walkable area (x, y) [m] in the bundle's map frame.
    see : ndarray of bool, shape (H, W)
        See-through coarse cells, row 0 the north edge (the bundle's convention).
    origin_m : tuple of float
        (x, y) [m] of the coarse grid's lower-left corner.
    room_of : ndarray of int32, shape (H, W)
        Room index (into ``rooms``) of each coarse cell, -1 none.
    rooms : tuple of str
    types : tuple of str
    anchors : dict of str to ndarray of float64, shape (K, 2)
        Points [m] inside each room, in the walkable area, clear of walls (K may be 0).
    doors : dict of str to ndarray of float64, shape (D, 2)
        Each room's passage points [m].
    inner : shapely.Polygon
        The walkable area :data:`inside_m` in from its edges (the whole area where that leaves nothing), prepared.
    cell_m : float
        Side [m] of the coarse cells of ``see`` and ``room_of``: a whole number of the bundle's cells, the nearest to
        the module's :data:`cell_m` (0.1 m on a 2 cm or 5 cm grid, 0.08 m on a 4 cm one).
    """

    walkable: object
    see: np.ndarray
    origin_m: tuple
    room_of: np.ndarray
    rooms: tuple
    types: tuple
    anchors: dict
    doors: dict
    inner: object
    cell_m: float = cell_m

    def cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(row, col) int64 of points (…, 2) [m], clipped to the grid."""
        H, W = self.see.shape
        col = np.clip(np.floor((xy[..., 0] - self.origin_m[0]) / self.cell_m).astype(np.int64), 0, W - 1)
        row = np.clip(H - 1 - np.floor((xy[..., 1] - self.origin_m[1]) / self.cell_m).astype(np.int64), 0, H - 1)
        return row, col

    def room_at(self, xy: np.ndarray) -> np.ndarray:
        """Room index (int32 (…,), -1 none) of points (…, 2) [m]."""
        r, c = self.cells(np.asarray(xy, np.float64))
        return self.room_of[r, c]

    def line_of_sight(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """True where the segment a[i] -> b[i] crosses only see-through cells: bool (N,) of points (N, 2) [m]."""
        a = np.asarray(a, np.float64).reshape(-1, 2)
        b = np.asarray(b, np.float64).reshape(-1, 2)
        if not len(a):
            return np.zeros(0, bool)
        length = np.linalg.norm(b - a, axis=1)
        n = int(np.ceil(max(float(length.max()), sight_step_m) / sight_step_m)) + 1
        t = np.linspace(0.0, 1.0, n)
        pts = a[:, None, :] + (b - a)[:, None, :] * t[None, :, None]
        r, c = self.cells(pts)
        return self.see[r, c].all(axis=1)


def _polygon(mask: np.ndarray, origin: tuple[float, float], cell: float):
    """The union of a coarse mask's cells (row 0 north, ``cell`` [m] square) as shapely geometry [m]: one box per
    run of a row."""
    import shapely

    H, W = mask.shape
    padded = np.zeros((H, W + 2), np.int8)
    padded[:, 1:-1] = mask
    d = np.diff(padded, axis=1)
    rows, starts = np.nonzero(d == 1)
    _, ends = np.nonzero(d == -1)  # same row order: each run's start then its end
    x0 = origin[0] + starts * cell
    x1 = origin[0] + ends * cell
    y1 = origin[1] + (H - rows) * cell
    y0 = origin[1] + (H - rows - 1) * cell  # the same expression as the next row's top: the rows share edges
    boxes = shapely.box(x0, y0, x1, y1)
    return shapely.union_all(boxes).buffer(0)


def sim_world(bundle, *, seed: int = 0) -> SimWorld:
    """The :class:`SimWorld` of a map bundle (see the module docstring). Raises InputError when nothing is walkable."""
    import shapely

    maps = bundle.maps
    res = bundle.grid.resolution
    k = max(1, int(round(cell_m / res)))
    cell = k * res  # [m] the coarse cell actually used
    T = maps.traversable
    H, W = T.shape[0] // k, T.shape[1] // k
    if H < 2 or W < 2:
        raise InputError("the map is too small to simulate people on")
    # the coarse grid covers the fine one from its north-west corner; its origin is the south-west corner of that
    top = T.shape[0] - H * k  # fine rows dropped at the south edge
    Tc = T[: H * k, : W * k].reshape(H, k, W, k).mean(axis=(1, 3)) >= walkable_share
    rid = maps.room_id[: H * k, : W * k].reshape(H, k, W, k)
    room_c = rid[:, k // 2, :, k // 2].astype(np.int32)
    ox = bundle.grid.origin_m[0]
    oy = bundle.grid.origin_m[1] + top * res
    see = (room_c >= 0) | Tc
    geom = _polygon(Tc, (ox, oy), cell)
    if geom.is_empty:
        raise InputError("no walkable area on this map to simulate people on")
    parts = list(getattr(geom, "geoms", [geom]))
    walk = max(parts, key=lambda p: p.area).simplify(cell / 4)
    rooms = tuple(r.name for r in maps.rooms)
    types = tuple(r.type for r in maps.rooms)
    index = {r.id: i for i, r in enumerate(maps.rooms)}
    lut = np.full(int(max(index, default=0)) + 2, -1, np.int32)
    for rid_, i in index.items():
        lut[rid_] = i
    room_of = np.where(room_c >= 0, lut[np.clip(room_c, 0, len(lut) - 1)], -1).astype(np.int32)
    clear = shapely.buffer(walk, -clear_of_walls_m)
    rng = np.random.default_rng(seed)
    rr, cc = np.nonzero(Tc & (room_of >= 0))
    centres = np.column_stack([ox + (cc + 0.5) * cell, oy + (H - rr - 0.5) * cell])
    inside = shapely.contains_xy(clear, centres[:, 0], centres[:, 1]) if len(centres) else np.zeros(0, bool)
    anchors = {}
    owner = room_of[rr, cc]
    for i, name in enumerate(rooms):  # loop over rooms
        pts = centres[(owner == i) & inside]
        if len(pts) > anchors_per_room:
            pts = pts[rng.choice(len(pts), anchors_per_room, replace=False)]
        anchors[name] = pts
    doors: dict[str, list] = {n: [] for n in rooms}
    for e in bundle.edges:
        if e.portal_m is not None:
            for n in (e.a, e.b):
                if n in doors:
                    doors[n].append(e.portal_m)
    near_edge = shapely.buffer(walk, -inside_m)
    near_edge = walk if near_edge.is_empty else near_edge
    shapely.prepare(near_edge)
    return SimWorld(walk, see, (float(ox), float(oy)), room_of, rooms, types, anchors,
                    {n: np.asarray(v, np.float64).reshape(-1, 2) for n, v in doors.items()}, near_edge, float(cell))

"""Metric maps from a scene: top-view colour map, traversability map, room map.

Paper, METHOD, "Metric Map": the top view keeps the highest point per cell after the
ceiling is removed; traversable cells are where the floor was seen and no structure
stands in a high band (walls reach it; open doors and furniture do not).

Every step is vectorised over points (``np.maximum.at``, ``np.bincount``) and cells
(scipy.ndimage); the only Python loops run over rooms.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy import ndimage

from ..errors import EmptyDataError, InputError
from ..ingest.scene import CLASS_INDEX, Scene
from .grid import Grid

resolution_default = 0.02  # [m] cell side, as the paper
ceiling_cut_default = 1.5  # [m] above the floor: points above are left out of top view and room map
obstacle_band_default = (1.8, 2.0)  # [m] above the floor: structure here blocks a cell
floor_band_default = 0.08  # [m] |height| below this counts as floor
close_holes_default = 0.06  # [m] radius of the morphological closing of floor and obstacles
margin_default = 0.2  # [m] empty border around the scene
NO_ROOM = -1  #: room_id of a cell that belongs to no room

Progress = Callable[[str, int, int], None]


@dataclass(frozen=True)
class MapParams:
    """How the metric maps were built (all heights above the floor)."""

    resolution: float = resolution_default  # [m]
    ceiling_cut_m: float = ceiling_cut_default  # [m]
    obstacle_band_m: tuple[float, float] = obstacle_band_default  # [m]
    furniture_band_m: tuple[float, float] | None = None  # [m] optional low obstacle band
    floor_band_m: float = floor_band_default  # [m]
    close_holes_m: float = close_holes_default  # [m]
    margin_m: float = margin_default  # [m]

    def validate(self) -> None:
        if not (self.resolution > 0 and np.isfinite(self.resolution)):
            raise InputError(f"resolution must be > 0 m, got {self.resolution}")
        lo, hi = self.obstacle_band_m
        if not lo < hi:
            raise InputError(f"obstacle band must be low < high, got {self.obstacle_band_m}")
        if self.furniture_band_m is not None and not self.furniture_band_m[0] < self.furniture_band_m[1]:
            raise InputError(f"furniture band must be low < high, got {self.furniture_band_m}")
        if self.ceiling_cut_m <= 0:
            raise InputError(f"ceiling cut must be > 0 m, got {self.ceiling_cut_m}")


@dataclass(frozen=True)
class RoomInfo:
    """A room on the map.

    Attributes
    ----------
    name, type : str
    id : int
        Its value in ``room_id``.
    center_m : tuple of float
        (x, y) [m] map frame: the centroid of its cells, moved to the nearest free
        cell of the room when the centroid is not free.
    center_cell : tuple of int
        (row, col) of ``center_m``.
    bbox_m : tuple of float
        (xmin, ymin, xmax, ymax) of its points [m].
    n_points, n_cells : int
    center_free : bool
        False when the room has no traversable cell (its centre is the raw centroid).
    """

    name: str
    type: str
    id: int
    center_m: tuple[float, float]
    center_cell: tuple[int, int]
    bbox_m: tuple[float, float, float, float]
    n_points: int
    n_cells: int
    center_free: bool = True

    def to_dict(self) -> dict:
        return {"name": self.name, "type": self.type, "id": self.id,
                "center_m": [round(float(v), 4) for v in self.center_m],
                "center_cell": [int(v) for v in self.center_cell],
                "bbox_m": [round(float(v), 4) for v in self.bbox_m],
                "n_points": self.n_points, "n_cells": self.n_cells, "center_free": self.center_free}

    @classmethod
    def from_dict(cls, d: dict) -> "RoomInfo":
        return cls(str(d["name"]), str(d["type"]), int(d["id"]), tuple(d["center_m"]), tuple(d["center_cell"]),
                   tuple(d["bbox_m"]), int(d.get("n_points", 0)), int(d.get("n_cells", 0)),
                   bool(d.get("center_free", True)))


@dataclass(frozen=True)
class MetricMaps:
    """The metric maps of one scene on one :class:`Grid`.

    Attributes
    ----------
    grid : Grid
    top_view : ndarray of uint8, shape (H, W, 3)
        Colour of the highest point below the ceiling cut per cell (0 where unobserved).
    traversable : ndarray of bool, shape (H, W)
    room_id : ndarray of int32, shape (H, W)
        Index into ``rooms`` per cell, -1 for none.
    height : ndarray of float32, shape (H, W)
        Height of that highest point above the floor [m], NaN where unobserved.
    rooms : tuple of RoomInfo
    floor_z : float
        Floor height in the scan's frame [m].
    params : MapParams
    """

    grid: Grid
    top_view: np.ndarray
    traversable: np.ndarray
    room_id: np.ndarray
    height: np.ndarray
    rooms: tuple[RoomInfo, ...]
    floor_z: float
    params: MapParams

    def room(self, name: str) -> RoomInfo:
        for r in self.rooms:
            if r.name == name:
                return r
        from ..errors import UnknownRoomError
        import difflib

        close = difflib.get_close_matches(name, [r.name for r in self.rooms], n=3)
        raise UnknownRoomError(f"unknown room '{name}'",
                               hint=f"did you mean {' or '.join(close)}?" if close else "see `panav rooms MAPDIR`")


def estimate_floor_z(scene: Scene) -> float:
    """Floor height [m] in the scan's frame.

    The median z of floor-class points where the scene has object classes; else the
    lowest strong peak of the z histogram (2 cm bins), refined by the median of the
    points within 5 cm of it.
    """
    floor_cls = CLASS_INDEX["floor"]
    zs = [r.points[r.labels == floor_cls, 2] for r in scene.rooms if r.labels is not None]
    zs = [z for z in zs if z.size]
    if zs:
        return float(np.median(np.concatenate(zs)))
    z = np.concatenate([r.points[:, 2] for r in scene.rooms])
    lo, hi = float(z.min()), float(z.max())
    bins = max(1, int(np.ceil((hi - lo) / 0.02)))
    hist, edges = np.histogram(z, bins=bins, range=(lo, lo + bins * 0.02))
    strong = np.flatnonzero(hist >= 0.3 * hist.max())
    peak = 0.5 * (edges[strong[0]] + edges[strong[0] + 1])
    near = z[np.abs(z - peak) < 0.05]
    return float(np.median(near)) if near.size else float(peak)


def _disk(radius_cells: int) -> np.ndarray:
    r = max(0, int(radius_cells))
    yy, xx = np.mgrid[-r:r + 1, -r:r + 1]
    return (xx * xx + yy * yy) <= r * r + r  # a slightly full disk (3x3 for r = 1)


def build_maps(scene: Scene, *, resolution: float = resolution_default, ceiling_cut_m: float = ceiling_cut_default,
               obstacle_band_m: tuple[float, float] = obstacle_band_default,
               furniture_band_m: tuple[float, float] | None = None, floor_band_m: float = floor_band_default,
               close_holes_m: float = close_holes_default, margin_m: float = margin_default,
               floor_z: float | None = None, progress: Progress | None = None) -> MetricMaps:
    """Build the top-view, traversability and room maps of a scene.

    Parameters
    ----------
    scene : Scene
    resolution : float, keyword-only
        Cell side [m] (default 0.02, as the paper).
    ceiling_cut_m : float, keyword-only
        Points higher than this above the floor are dropped from the top view, the
        height map and the room map [m].
    obstacle_band_m : (float, float), keyword-only
        A cell with a point in this height band [m] is blocked (walls reach it; open
        doors and furniture do not).
    furniture_band_m : (float, float), optional, keyword-only
        A second, low obstacle band [m] that blocks furniture too (e.g. (0.1, 1.2)).
    floor_band_m : float, keyword-only
        Points within this height of the floor [m] show the floor.
    close_holes_m : float, keyword-only
        Radius [m] of the morphological closing that fills small holes of the scan in
        the floor, obstacle and room masks.
    margin_m : float, keyword-only
        Empty border around the scene [m].
    floor_z : float, optional, keyword-only
        Floor height [m]; estimated when not given (:func:`estimate_floor_z`).

    Returns
    -------
    MetricMaps
    """
    params = MapParams(resolution, ceiling_cut_m, tuple(obstacle_band_m),
                       tuple(furniture_band_m) if furniture_band_m else None, floor_band_m, close_holes_m, margin_m)
    params.validate()
    if not scene.rooms or scene.n_points == 0:
        raise EmptyDataError(f"scene {scene.name} has no points")
    if floor_z is None:
        floor_z = estimate_floor_z(scene)
    res = float(resolution)
    lo = np.min([r.points[:, :2].min(axis=0) for r in scene.rooms], axis=0).astype(np.float64)
    hi = np.max([r.points[:, :2].max(axis=0) for r in scene.rooms], axis=0).astype(np.float64)
    origin = (round(float(np.floor((lo[0] - margin_m) / res) * res), 9),
              round(float(np.floor((lo[1] - margin_m) / res) * res), 9))
    W = int(np.ceil((hi[0] + margin_m - origin[0]) / res)) + 1
    H = int(np.ceil((hi[1] + margin_m - origin[1]) / res)) + 1
    if H * W > 400_000_000:
        raise InputError(f"grid of {H} x {W} cells is too large", hint="use a coarser --resolution")
    grid = Grid(res, origin, (H, W))
    n_cells = H * W
    zmax = np.full(n_cells, -np.inf, dtype=np.float32)
    floor_hit = np.zeros(n_cells, dtype=bool)
    obst_hit = np.zeros(n_cells, dtype=bool)
    seen = np.zeros(n_cells, dtype=bool)
    best_count = np.zeros(n_cells, dtype=np.int32)
    room_of = np.full(n_cells, NO_ROOM, dtype=np.int32)
    bboxes = []
    n_rooms = len(scene.rooms)
    oband = params.obstacle_band_m
    fz = np.float32(floor_z)
    for k, room in enumerate(scene.rooms):  # loop over rooms; each step vectorised over its points
        p = room.points
        row, col, cell, h = _project(p, grid, fz)
        below = h < ceiling_cut_m
        cb, hb = cell[below], h[below]
        np.maximum.at(zmax, cb, hb)
        seen[cb] = True
        floor_hit[cell[np.abs(h) < floor_band_m]] = True
        band = (h >= oband[0]) & (h < oband[1])
        if params.furniture_band_m:
            band |= (h >= params.furniture_band_m[0]) & (h < params.furniture_band_m[1])
        obst_hit[cell[band]] = True
        # room vote: most points below the cut wins the cell; ties go to the lower room id
        if cb.size:
            rb, cbc = row[below], col[below]
            r0, c0 = int(rb.min()), int(cbc.min())
            w = int(cbc.max()) - c0 + 1
            local = (rb - r0) * w + (cbc - c0)
            cnt = np.bincount(local, minlength=(int(rb.max()) - r0 + 1) * w).astype(np.int32)
            nz = np.flatnonzero(cnt)
            gcell = (nz // w + r0) * W + (nz % w + c0)
            win = cnt[nz] > best_count[gcell]
            best_count[gcell[win]] = cnt[nz][win]
            room_of[gcell[win]] = k
        bboxes.append((float(p[:, 0].min()), float(p[:, 1].min()), float(p[:, 0].max()), float(p[:, 1].max())))
        if progress:
            progress("project points", k + 1, n_rooms)
    # top view: colour of the highest point below the cut (exact ties: any of the tied points)
    top = np.zeros((n_cells, 3), dtype=np.uint8)
    for room in scene.rooms:  # second pass: recomputing the cells is cheaper than keeping them
        _, _, cell, h = _project(room.points, grid, fz)
        is_top = (h < ceiling_cut_m) & (h == zmax[cell])
        top[cell[is_top]] = room.colors[is_top]
    rad = int(round(close_holes_m / res))
    disk = _disk(rad)
    shape = (H, W)
    floor_m = ndimage.binary_closing(floor_hit.reshape(shape), structure=disk) if rad else floor_hit.reshape(shape)
    obst_m = ndimage.binary_closing(obst_hit.reshape(shape), structure=disk) if rad else obst_hit.reshape(shape)
    obst_m |= obst_hit.reshape(shape)
    traversable = floor_m & ~obst_m
    seen_m = seen.reshape(shape)
    room_id = room_of.reshape(shape)
    height = zmax.reshape(shape)
    top = top.reshape(H, W, 3)
    if rad:  # holes closed above take room, colour and height of the nearest observed cell
        closed = ndimage.binary_closing(seen_m, structure=disk) | seen_m
        fill = closed & ~seen_m
        if fill.any():
            _, (ri, ci) = ndimage.distance_transform_edt(~seen_m, return_indices=True)
            fr, fc = np.nonzero(fill)
            sr, sc = ri[fr, fc], ci[fr, fc]
            room_id[fr, fc] = room_id[sr, sc]
            top[fr, fc] = top[sr, sc]
            height[fr, fc] = height[sr, sc]
        traversable &= room_id != NO_ROOM
    height = np.where(np.isfinite(height), height, np.nan).astype(np.float32)
    rooms = _room_infos(scene, grid, room_id, traversable, bboxes)
    return MetricMaps(grid, top, traversable, room_id, height, rooms, float(floor_z), params)


def _project(p: np.ndarray, grid: Grid, floor_z: np.float32):
    """Row, col, flat cell (int32) and height above the floor (float32 [m]) of points (N, 3)."""
    H, W = grid.shape
    col = ((p[:, 0] - np.float32(grid.origin_m[0])) / np.float32(grid.resolution)).astype(np.int32)
    row = (H - 1) - ((p[:, 1] - np.float32(grid.origin_m[1])) / np.float32(grid.resolution)).astype(np.int32)
    return row, col, row * W + col, p[:, 2] - floor_z


def _room_infos(scene: Scene, grid: Grid, room_id: np.ndarray, traversable: np.ndarray, bboxes) -> tuple[RoomInfo, ...]:
    H, W = grid.shape
    n = len(scene.rooms)
    flat = room_id.ravel()
    valid = flat >= 0
    ids = flat[valid]
    rr, cc = np.divmod(np.flatnonzero(valid), W)
    counts = np.bincount(ids, minlength=n)
    with np.errstate(invalid="ignore", divide="ignore"):
        mr = np.bincount(ids, weights=rr, minlength=n) / counts
        mc = np.bincount(ids, weights=cc, minlength=n) / counts
    slices = ndimage.find_objects(room_id + 1, max_label=n)
    infos = []
    for k, room in enumerate(scene.rooms):  # loop over rooms, each within its bounding box
        free = True
        if counts[k] == 0 or slices[k] is None:
            r0, c0 = grid.world_to_cell((bboxes[k][0] + bboxes[k][2]) / 2, (bboxes[k][1] + bboxes[k][3]) / 2)
            r, c, free = int(np.clip(r0, 0, H - 1)), int(np.clip(c0, 0, W - 1)), False
        else:
            r, c = int(round(mr[k])), int(round(mc[k]))
            if not (room_id[r, c] == k and traversable[r, c]):
                sl = slices[k]
                mask = (room_id[sl] == k) & traversable[sl]
                if mask.any():
                    pr, pc = np.nonzero(mask)
                    pr = pr + sl[0].start
                    pc = pc + sl[1].start
                    j = int(np.argmin((pr - mr[k]) ** 2 + (pc - mc[k]) ** 2))
                    r, c = int(pr[j]), int(pc[j])
                else:
                    free = False
        x, y = grid.cell_to_world(r, c)
        infos.append(RoomInfo(room.name, room.type, k, (float(x), float(y)), (r, c), bboxes[k],
                              room.n_points, int(counts[k]), free))
    return tuple(infos)

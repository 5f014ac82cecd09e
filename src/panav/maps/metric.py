"""Metric maps from a scene: top-view colour map, traversability map, room map.

Paper, METHOD, "Metric Map": the top view keeps the highest point per cell after the
ceiling is removed; traversable cells are where the floor was seen and no structure
stands in a high band (walls reach it; open doors and furniture do not).

The per-point pass is one compiled kernel per room (:mod:`._kernels`: highest point,
floor and obstacle hits and the room vote in one read of the points, rooms split over
threads); grid-level steps (closing, hole filling, room statistics) are compiled passes
over the cells. The only Python loops run over rooms.
"""
from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import EmptyDataError, InputError, PanavWarning
from ..ingest.scene import CLASS_INDEX, Scene
from .._lazy import lazy_module

_kernels = lazy_module(__package__ + "._kernels")  # numba-compiled; imported on first use
from .grid import Grid, floor_under, height_bulk

resolution_default = 0.02  # [m] cell side, as the paper
ceiling_cut_default = 1.5  # [m] above the floor: points above are left out of top view and room map
obstacle_band_default = (1.8, 2.0)  # [m] above the floor: structure here blocks a cell
floor_band_default = 0.08  # [m] |height| below this counts as floor
close_holes_default = 0.06  # [m] radius of the morphological closing of floor and obstacles
margin_default = 0.2  # [m] empty border around the scene
FREE_MODELS = ("floor", "lidar")  #: how free space is told: floor points, or a lidar map's evidence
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
    free_model: str = "floor"  # 'floor' (floor points, a scanner's cloud) or 'lidar' (:mod:`panav.maps.lidar`)

    @classmethod
    def from_dict(cls, d: dict, *, resolution: float | None = None) -> "MapParams":
        """The parameters scene.json records; a missing one takes this class's default (``resolution``: the grid's)."""
        base = cls() if resolution is None else cls(resolution=float(resolution))
        band = d.get("furniture_band_m")
        return cls(float(d.get("resolution", base.resolution)), float(d.get("ceiling_cut_m", base.ceiling_cut_m)),
                   tuple(float(v) for v in d.get("obstacle_band_m", base.obstacle_band_m)),
                   tuple(float(v) for v in band) if band else None,
                   float(d.get("floor_band_m", base.floor_band_m)), float(d.get("close_holes_m", base.close_holes_m)),
                   float(d.get("margin_m", base.margin_m)), str(d.get("free_model", base.free_model)))

    def validate(self) -> None:
        from ..errors import check_number

        check_number("--resolution", self.resolution, lo=0.001, hi=10.0, unit="m")
        check_number("--ceiling-cut", self.ceiling_cut_m, lo=0.0, hi=100.0, lo_open=True, unit="m")
        check_number("--close-holes", self.close_holes_m, lo=0.0, hi=5.0, unit="m")
        check_number("floor band", self.floor_band_m, lo=0.0, hi=5.0, lo_open=True, unit="m")
        check_number("margin", self.margin_m, lo=0.0, hi=100.0, unit="m")
        if self.free_model not in FREE_MODELS:
            raise InputError(f"free-space model must be one of {', '.join(FREE_MODELS)}, got {self.free_model!r}")
        for name, band in (("--obstacle-band", self.obstacle_band_m), ("--furniture-band", self.furniture_band_m)):
            if band is None:
                continue
            lo, hi = (check_number(name, v, lo=-100.0, hi=100.0, unit="m") for v in band)
            if not lo < hi:
                raise InputError(f"{name} must be LOW,HIGH with low < high [m], got {band}")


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
    lidar : LidarFreeSpace or None
        A lidar map's inferred free space (``params.free_model == 'lidar'``), with the room space the
        segmentation divides; None otherwise and for a loaded bundle.
    """

    grid: Grid
    top_view: np.ndarray
    traversable: np.ndarray
    room_id: np.ndarray
    height: np.ndarray
    rooms: tuple[RoomInfo, ...]
    floor_z: float
    params: MapParams
    lidar: object | None = None  #: the :class:`~panav.maps.lidar.LidarFreeSpace` of a lidar map (not saved)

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
    points within 5 cm of it, or the bottom of the walls under it when it is a ceiling
    (:func:`~panav.maps.grid.floor_under`).
    """
    floor_cls = CLASS_INDEX["floor"]
    step = max(1, scene.n_points // 500_000)  # a strided subsample is plenty for a median
    zs = [r.points[::step][r.labels[::step] == floor_cls, 2] for r in scene.rooms if r.labels is not None]
    zs = [z for z in zs if z.size]
    if zs:
        return float(np.median(np.concatenate(zs)))
    z = np.concatenate([r.points[::step, 2] for r in scene.rooms])
    blo, bhi = height_bulk(z)  # (a corrupt file's far points draw no histogram of kilometres)
    z = z[(z >= blo) & (z <= bhi)]
    lo, hi = float(z.min()), float(z.max())
    bins = max(1, int(np.ceil((hi - lo) / 0.02)))
    hist, edges = np.histogram(z, bins=bins, range=(lo, lo + bins * 0.02))
    strong = np.flatnonzero(hist >= 0.3 * hist.max())
    peak = 0.5 * (edges[strong[0]] + edges[strong[0] + 1])
    near = z[np.abs(z - peak) < 0.05]
    return floor_under(z, float(np.median(near)) if near.size else float(peak))  # (not a ceiling seen better)


outlier_quantile = 0.0005  # the bulk of a building: between these quantiles of x and y, per axis
outlier_margin_m = 5.0  # [m] and this much beyond them (or 10 % of the bulk's extent, if more)
bytes_per_cell = 40  # [bytes] final maps, morphology and room statistics, per cell
bytes_per_cell_thread = 23  # [bytes] the per-point pass's accumulators, per cell and thread


class OutliersWarning(PanavWarning):
    """Points far from the building's bulk were left out of the maps."""


def _drop_outliers(scene: Scene, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The x, y extent [m] of the building's bulk; warns how many points lie beyond it (they are skipped).

    The bulk: the 0.05 %-99.95 % quantiles of x and y over a strided sample of every
    room's points, grown by max(5 m, 10 % of its extent). A lone point kilometres away no
    longer sizes the grid.
    """
    step = max(1, scene.n_points // 400_000)
    sample = np.concatenate([r.points[::step, :2] for r in scene.rooms]).astype(np.float64)
    qlo, qhi = np.quantile(sample, [outlier_quantile, 1 - outlier_quantile], axis=0)
    grow = np.maximum(outlier_margin_m, 0.1 * (qhi - qlo))
    blo, bhi = np.maximum(lo, qlo - grow), np.minimum(hi, qhi + grow)
    if np.all(blo <= lo) and np.all(bhi >= hi):
        return lo, hi
    n_out, far, where = 0, 0.0, None
    tlo, thi = np.full(2, np.inf), np.full(2, -np.inf)  # the inliers' own extent
    for r in scene.rooms:  # loop over rooms, vectorised over their points
        xy = r.points[:, :2]
        out = ((xy < blo) | (xy > bhi)).any(axis=1)
        k = int(out.sum())
        if k < len(xy):
            keep = xy[~out] if k else xy
            tlo, thi = np.minimum(tlo, keep.min(axis=0)), np.maximum(thi, keep.max(axis=0))
        if k:
            n_out += k
            d = np.hypot(*np.maximum(np.maximum(blo - xy[out], xy[out] - bhi), 0).T)
            if d.max() > far:
                far, where = float(d.max()), xy[out][int(np.argmax(d))]
    if n_out:
        import warnings

        warnings.warn(OutliersWarning(
            f"left out {n_out:,} point(s) beyond the building's bulk (up to {far:,.0f} m away, e.g. at "
            f"x={where[0]:.1f}, y={where[1]:.1f} m); the maps cover x {tlo[0]:.1f}..{thi[0]:.1f}, "
            f"y {tlo[1]:.1f}..{thi[1]:.1f} m"), stacklevel=3)
    return tlo.astype(np.float64), thi.astype(np.float64)


def _check_memory(H: int, W: int, res: float, threads: int) -> None:
    """Refuse a grid whose maps would not fit in the memory left (the machine's, the process's limit, its
    cgroup's), naming a resolution that would."""
    from .._limits import headroom, memory_left, require_memory, unknown_memory_bytes

    cells = H * W
    need = cells * (bytes_per_cell + bytes_per_cell_thread * threads)
    left = memory_left()[0]
    limit = headroom * (left if left is not None else unknown_memory_bytes)
    fit = res * float(np.sqrt(max(need / limit, cells / 2e9)))
    fit = float(np.ceil(fit * 1000) / 1000)
    if cells > 2_000_000_000:
        raise InputError(f"a {H:,} x {W:,} grid at {res:g} m has more than 2e9 cells",
                         hint=f"use --resolution {fit:g} or coarser")
    require_memory(need, what=f"a {H:,} x {W:,} grid at {res:g} m", hint=f"use --resolution {fit:g} or coarser")


@dataclass
class _Acc:
    """Per-cell accumulators of the per-point pass (flat arrays of n_cells)."""

    key: np.ndarray
    floor_hit: np.ndarray
    obst_hit: np.ndarray
    seen: np.ndarray
    count: np.ndarray
    best_count: np.ndarray
    room_of: np.ndarray

    @classmethod
    def empty(cls, n: int) -> "_Acc":
        # zeroed arrays are allocated lazily by the OS; NO_KEY is 0 for that reason
        return cls(np.zeros(n, np.int64), np.zeros(n, bool), np.zeros(n, bool), np.zeros(n, bool),
                   np.zeros(n, np.int32), np.zeros(n, np.int32), np.full(n, NO_ROOM, np.int32))

    def merge(self, o: "_Acc") -> None:
        """Combine with another thread's rooms exactly as one sequential pass would."""
        _kernels.merge_accumulators(self.key, self.floor_hit, self.obst_hit, self.seen, self.best_count,
                                    self.room_of, o.key, o.floor_hit, o.obst_hit, o.seen, o.best_count, o.room_of)


def _balance(sizes: list[int], workers: int | None) -> list[list[int]]:
    """Split room indices into groups of about equal point counts (largest first)."""
    n = max(1, min(workers or os.cpu_count() or 1, len(sizes)))
    groups: list[list[int]] = [[] for _ in range(n)]
    load = [0] * n
    for k in sorted(range(len(sizes)), key=lambda k: -sizes[k]):
        g = load.index(min(load))
        groups[g].append(k)
        load[g] += sizes[k]
    return [sorted(g) for g in groups if g]


def _close(mask: np.ndarray, radius_cells: int) -> np.ndarray:
    """Morphological closing by a (2r+1)-square, OR-ed with the mask (fills scan gaps < ~2r cells)."""
    return _kernels.close_square(mask, int(radius_cells)) if radius_cells > 0 else mask


def build_maps(scene: Scene, *, resolution: float = resolution_default, ceiling_cut_m: float = ceiling_cut_default,
               obstacle_band_m: tuple[float, float] = obstacle_band_default,
               furniture_band_m: tuple[float, float] | None = None, floor_band_m: float = floor_band_default,
               close_holes_m: float = close_holes_default, margin_m: float = margin_default,
               floor_z: float | None = None, workers: int | None = None, free_model: str = "floor",
               poses_xy: np.ndarray | None = None, free_space=None, progress: Progress | None = None) -> MetricMaps:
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
    workers : int, optional, keyword-only
        Threads for the per-point pass (default: the number of CPUs).
    free_model : {'floor', 'lidar'}, keyword-only
        'floor': a cell is free where floor points are and no structure is in the obstacle band (a scanner's
        cloud). 'lidar': the free space a lidar SLAM map implies (:func:`panav.maps.lidar.lidar_free_space`):
        every return from :data:`panav.maps.lidar.obstacle_low_m` to the band's top blocks, floor evidence
        spreads to the walls and fills what they enclose.
    poses_xy : ndarray of float, shape (P, 2), optional, keyword-only
        With ``free_model='lidar'``: the sensor's positions [m] in the scene's frame, to carve free space
        along its rays.
    free_space : (LidarFreeSpace, Grid), optional, keyword-only
        With ``free_model='lidar'``: a free space inferred before, on its grid, placed on this one instead of
        inferred again (:func:`panav.maps.lidar.onto_grid`): the routes' map of rooms cut from it, whose points
        leave out the returns no room reached.

    Returns
    -------
    MetricMaps
    """
    params = MapParams(resolution, ceiling_cut_m, tuple(obstacle_band_m),
                       tuple(furniture_band_m) if furniture_band_m else None, floor_band_m, close_holes_m, margin_m,
                       free_model)
    params.validate()
    if not scene.rooms or scene.n_points == 0:
        raise EmptyDataError(f"scene {scene.name} has no points")
    if floor_z is None:
        floor_z = estimate_floor_z(scene)
    res = float(resolution)
    workers = max(1, min(workers or os.cpu_count() or 1, len(scene.rooms)))
    with ThreadPoolExecutor(workers) as pool:  # (R, 6): xmin ymin zmin xmax ymax zmax per room
        bounds = np.array(list(pool.map(lambda r: _kernels.bounds(np.ascontiguousarray(r.points)), scene.rooms)))
    lo, hi = bounds[:, :2].min(axis=0), bounds[:, 3:5].max(axis=0)
    lo, hi = _drop_outliers(scene, lo, hi)
    origin = (round(float(np.floor((lo[0] - margin_m) / res) * res), 9),
              round(float(np.floor((lo[1] - margin_m) / res) * res), 9))
    W = int(np.ceil((hi[0] + margin_m - origin[0]) / res)) + 1
    H = int(np.ceil((hi[1] + margin_m - origin[1]) / res)) + 1
    _check_memory(H, W, res, min(workers, 2))
    grid = Grid(res, origin, (H, W))
    n_cells = H * W
    ob_lo, ob_hi = params.obstacle_band_m
    fb_lo, fb_hi = params.furniture_band_m or (np.inf, -np.inf)
    lidar = free_model == "lidar"
    if lidar:  # everything from just above the floor to the band's bottom blocks (furniture too); not the band
        # itself, whose top a lintel's noisy returns reach
        from .lidar import obstacle_low_m

        fb_lo, fb_hi = min(fb_lo, obstacle_low_m), max(fb_hi, ob_lo) if params.furniture_band_m else ob_lo
        ob_lo, ob_hi = np.inf, -np.inf
    offsets = np.concatenate([[0], np.cumsum([r.n_points for r in scene.rooms])])
    if offsets[-1] >= 1 << _kernels.INDEX_BITS:
        raise InputError(f"{offsets[-1]} points: more than panav's 2**32 per scene")
    n_rooms = len(scene.rooms)
    done = [0]
    lock = threading.Lock()

    def project(group: list[int]) -> _Acc:
        acc = _Acc.empty(n_cells)
        for k in group:  # loop over rooms; the kernel runs over the room's points
            _kernels.project_room(np.ascontiguousarray(scene.rooms[k].points), origin[0], origin[1], res, H, W,
                                  float(floor_z), float(ceiling_cut_m), float(floor_band_m), float(ob_lo),
                                  float(ob_hi), float(fb_lo), float(fb_hi), int(offsets[k]), k, acc.key,
                                  acc.floor_hit, acc.obst_hit, acc.seen, acc.count, acc.best_count, acc.room_of)
            if progress:
                with lock:
                    done[0] += 1
                    progress("project points", done[0], n_rooms)
        return acc

    groups = _balance([r.n_points for r in scene.rooms], workers)
    if len(groups) == 1:
        acc = project(groups[0])
    else:  # the kernels release the GIL: one private set of accumulators per thread, merged after
        with ThreadPoolExecutor(len(groups)) as pool:
            accs = list(pool.map(project, groups))
        acc = accs[0]
        for other in accs[1:]:
            acc.merge(other)
    key, floor_hit, obst_hit, seen, room_of = acc.key, acc.floor_hit, acc.obst_hit, acc.seen, acc.room_of
    del acc
    colors = np.concatenate([r.colors for r in scene.rooms])
    top = np.zeros((n_cells, 3), dtype=np.uint8)
    height = np.full(n_cells, np.nan, dtype=np.float32)
    _kernels.decode_keys(key, colors, top, height)
    del key, colors
    bboxes = [(float(b[0]), float(b[1]), float(b[3]), float(b[4])) for b in bounds]
    shape = (H, W)
    rad = int(round(close_holes_m / res))
    given, free_space = free_space, None
    if lidar:
        from .lidar import height_bands, lidar_free_space, onto_grid, wall_gap_m

        if given is not None:
            free_space = onto_grid(*given, grid)
        if free_space is None:
            free_space = lidar_free_space(floor_hit.reshape(shape), obst_hit.reshape(shape), grid=grid,
                                          bands=height_bands(scene, grid, float(floor_z)), poses_xy=poses_xy,
                                          gap=wall_gap_m(scene.all_points()))
        traversable = free_space.traversable.copy()
    else:
        traversable = _close(floor_hit.reshape(shape), rad) & ~_close(obst_hit.reshape(shape), rad)
    seen_m = seen.reshape(shape)
    room_id = room_of.reshape(shape)
    height = height.reshape(shape)
    top = top.reshape(H, W, 3)
    if rad:  # holes closed above take room, colour and height of the nearest observed cell
        fill = _close(seen_m, rad) & ~seen_m
        _kernels.fill_nearest(fill, seen_m, rad, room_id, top, height)
    if lidar:  # the inferred floor holds few points: each free cell takes the room of its nearest seen cell
        from scipy import ndimage

        far = room_id == NO_ROOM
        if far.any() and not far.all():
            near = ndimage.distance_transform_edt(far, return_distances=False, return_indices=True)
            room_id = np.where(traversable & far, room_id[near[0], near[1]], room_id)
    if rad or lidar:
        traversable &= room_id != NO_ROOM
    rooms = _room_infos(scene, grid, room_id, traversable, bboxes)
    return MetricMaps(grid, top, traversable, room_id, height, rooms, float(floor_z), params, free_space)


def _room_infos(scene: Scene, grid: Grid, room_id: np.ndarray, traversable: np.ndarray, bboxes) -> tuple[RoomInfo, ...]:
    H, W = grid.shape
    n = len(scene.rooms)
    counts, sum_r, sum_c, box = _kernels.room_stats(room_id, n)
    with np.errstate(invalid="ignore", divide="ignore"):
        mr, mc = sum_r / counts, sum_c / counts
    infos = []
    for k, room in enumerate(scene.rooms):  # loop over rooms, each within its bounding box
        free = True
        if counts[k] == 0:
            r0, c0 = grid.world_to_cell((bboxes[k][0] + bboxes[k][2]) / 2, (bboxes[k][1] + bboxes[k][3]) / 2)
            r, c, free = int(np.clip(r0, 0, H - 1)), int(np.clip(c0, 0, W - 1)), False
        else:
            r, c = int(round(mr[k])), int(round(mc[k]))
            if not (room_id[r, c] == k and traversable[r, c]):
                sl = (slice(int(box[k, 0]), int(box[k, 1]) + 1), slice(int(box[k, 2]), int(box[k, 3]) + 1))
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


#: (height above the floor [m], r, g, b) of the colourless top view: the floor light, furniture mid, walls dark
HEIGHT_RAMP = ((0.0, 232, 228, 214), (0.15, 214, 206, 186), (0.5, 150, 170, 196), (1.0, 82, 110, 160),
               (1.5, 36, 48, 84))
hillshade_strength = 0.35  # share of the brightness that the relief's shading takes


def shade_heights(height: np.ndarray, *, ceiling_cut_m: float = ceiling_cut_default,
                  resolution: float = resolution_default) -> np.ndarray:
    """The top view of a scan with neither colour nor intensity: its heights, coloured and shaded.

    Parameters
    ----------
    height : ndarray of float32, shape (H, W)
        Height of the highest point above the floor per cell [m], NaN where unobserved.
    ceiling_cut_m : float, keyword-only
        The maps' ceiling cut [m]: the ramp (:data:`HEIGHT_RAMP`) is stretched to end there.
    resolution : float, keyword-only
        Cell side [m], for the slopes of the relief shading.

    Returns
    -------
    ndarray of uint8, shape (H, W, 3)
        Floor light, furniture mid-blue, walls dark, lit from the north-west; unobserved cells 0.
    """
    h = np.asarray(height, np.float32)
    seen = np.isfinite(h)
    hv = np.where(seen, h, 0.0).astype(np.float32)
    stops = np.array([s[0] for s in HEIGHT_RAMP], np.float32) * (ceiling_cut_m / HEIGHT_RAMP[-1][0])
    rgb = np.stack([np.interp(hv, stops, [s[k] for s in HEIGHT_RAMP]).astype(np.float32) for k in (1, 2, 3)], axis=-1)
    gy, gx = np.gradient(hv, resolution)  # rows run south, so +gy is a slope down to the north
    lx, ly, lz = -0.5, 0.5, 0.7071  # light from the north-west, 45 deg up
    norm = np.sqrt(gx * gx + gy * gy + 1.0)
    lambert = np.clip((-gx * lx + gy * ly + lz) / norm, 0.0, 1.0)
    shade = (1.0 - hillshade_strength) + hillshade_strength * lambert / lz
    out = np.clip(rgb * shade[..., None], 0, 255).astype(np.uint8)
    out[~seen] = 0
    return out

"""Metric maps of a robot's own 2-D map (map_server), on that map's grid cell for cell.

The traversability map is the map's free cells, the height layer says which cells were
observed (0 m free, the obstacle band's top for occupied, NaN unknown), so that
``export nav2`` writes back the input's free, occupied and unknown cells. The top view is
the map itself: occupied dark, free light, unknown grey. Rooms come from
:func:`panav.maps.segment_free_space` (``rooms="auto"``) or from polygons (a cell centre
inside a polygon belongs to that room, as a scan's points do).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError, PanavWarning
from ..ingest.gridmap import GridMap
from ..ingest.scan import RoomPolygon, assign_rooms
from .grid import Grid, disk, edge_labels, label_depths, label_extents
from .metric import NO_ROOM, MapParams, MetricMaps, RoomInfo
from .segment import Segmentation, segment_free_space

FREE_SHADE = (236, 236, 236)  #: top-view colour of a free cell (light)
OCCUPIED_SHADE = (40, 40, 48)  #: top-view colour of an occupied cell (dark)
UNKNOWN_SHADE = (150, 150, 150)  #: top-view colour of an unknown cell (grey)


class MapYawWarning(PanavWarning):
    """The robot map's origin has a yaw: the bundle works on the image's grid and the exports apply the yaw."""


@dataclass(frozen=True)
class GridMapMaps:
    """What :func:`maps_from_grid_map` made.

    Attributes
    ----------
    maps : MetricMaps
        On the input map's grid (same shape, resolution and origin x, y).
    segmentation : Segmentation or None
        With ``rooms="auto"``.
    polygons : list of RoomPolygon
        The rooms' outlines [m] in the map's frame (found or given).
    """

    maps: MetricMaps
    segmentation: Segmentation | None
    polygons: list[RoomPolygon]


def grid_of(gm: GridMap) -> Grid:
    """The bundle grid of a map_server map: its resolution, its origin's x, y [m], its image's shape."""
    return Grid(float(gm.resolution), (float(gm.origin[0]), float(gm.origin[1])), tuple(gm.values.shape))


def _room_infos(names: list[tuple[str, str]], grid: Grid, room_id: np.ndarray, free: np.ndarray) -> tuple:
    H, W = grid.shape
    n = len(names)
    flat = room_id.ravel()
    ok = flat >= 0
    rows, cols = np.divmod(np.flatnonzero(ok), W)
    ids = flat[ok]
    counts = np.bincount(ids, minlength=n)
    with np.errstate(invalid="ignore", divide="ignore"):
        mr = np.bincount(ids, rows, minlength=n) / counts
        mc = np.bincount(ids, cols, minlength=n) / counts
    rmin = np.full(n, H, np.int64)
    rmax = np.full(n, -1, np.int64)
    cmin = np.full(n, W, np.int64)
    cmax = np.full(n, -1, np.int64)
    np.minimum.at(rmin, ids, rows)
    np.maximum.at(rmax, ids, rows)
    np.minimum.at(cmin, ids, cols)
    np.maximum.at(cmax, ids, cols)
    res = grid.resolution
    out = []
    for k, (name, rtype) in enumerate(names):  # loop over rooms, each within its bounding box
        if counts[k] == 0:
            continue
        sl = (slice(int(rmin[k]), int(rmax[k]) + 1), slice(int(cmin[k]), int(cmax[k]) + 1))
        mask = (room_id[sl] == k) & free[sl]
        r, c = int(round(mr[k])), int(round(mc[k]))
        centre_free = bool(mask.any())
        if centre_free and not (room_id[r, c] == k and free[r, c]):
            pr, pc = np.nonzero(mask)
            j = int(np.argmin((pr + sl[0].start - mr[k]) ** 2 + (pc + sl[1].start - mc[k]) ** 2))
            r, c = int(pr[j] + sl[0].start), int(pc[j] + sl[1].start)
        x, y = grid.cell_to_world(r, c)
        x0, y1 = grid.cell_to_world(rmin[k], cmin[k])
        x1, y0 = grid.cell_to_world(rmax[k], cmax[k])
        bbox = (float(x0 - res / 2), float(y0 - res / 2), float(x1 + res / 2), float(y1 + res / 2))
        out.append(RoomInfo(name, rtype, len(out), (float(x), float(y)), (r, c), bbox, 0, int(counts[k]),
                            centre_free))
    return tuple(out)


def _renumber(room_id: np.ndarray, names: list[tuple[str, str]], infos: tuple) -> np.ndarray:
    """room_id with the ids of the rooms kept (rooms with no cell are dropped from ``infos``)."""
    keep = {info.name: info.id for info in infos}
    table = np.full(len(names) + 1, NO_ROOM, np.int32)
    for k, (name, _) in enumerate(names):
        if name in keep:
            table[k] = keep[name]
    return np.where(room_id >= 0, table[np.maximum(room_id, 0)], NO_ROOM).astype(np.int32)


speckle_max_m2 = 0.1  # [m2] an unknown patch inside the floor up to this size, touching no obstacle, is speckle


def unknown_speckle(free: np.ndarray, occupied: np.ndarray, unknown: np.ndarray, *, resolution: float,
                    max_m2: float = speckle_max_m2) -> np.ndarray:
    """The speckle of a SLAM map (bool (H, W)): unknown patches of at most ``max_m2`` [m2] that touch free cells
    only (not an obstacle, not the map's edge). Nav2 reads unknown as no information; panav reads these as the
    floor they lie in, so that single unseen pixels, grown by the robot's radius, block no corridor.

    Parameters
    ----------
    free, occupied, unknown : ndarray of bool, shape (H, W)
        The map's cells.
    resolution : float, keyword-only
        Cell side [m].
    """
    from scipy import ndimage

    lab, n = ndimage.label(unknown)  # 4-connected patches
    if n == 0:
        return np.zeros_like(unknown)
    size = np.bincount(lab.ravel(), minlength=n + 1)
    small = size * resolution ** 2 <= max_m2
    near = ndimage.binary_dilation(occupied, structure=np.ones((3, 3), bool))
    small[np.unique(lab[near & unknown])] = False  # touching an obstacle: a wall's shadow, not speckle
    small[edge_labels(lab)] = False
    small[0] = False
    return small[lab]


# A laser SLAM map's room space (what the rooms are found on; the traversability map stays the map's free cells)
shadow_seal_m = 0.15  # [m] obstacles grown by this close the gaps between a wall's laser hits (a far wall's hits
                      # lie 10 cm apart at a 0.5 deg step), so that a shadow behind furniture is told from the outside
shadow_max_m2 = 5.0  # [m2] an enclosed unknown patch up to this size can be a shadow (a desk's, a cabinet's; a larger
                     # one is an unseen room or wing)
shadow_free_share = 0.25  # share of a shadow's rim on free cells at least: the floor seen on either side of it
shadow_obstacle_share = 0.1  # share of its rim by an obstacle at least: the furniture that casts it
shadow_depth_min_m = 0.2  # [m] its deepest cell this far from its rim at least: a thin grey line is a drawn wall
shadow_compactness = 4.0  # its cells at most this x (2 x depth)^2: a wedge or a block, not a long line of wall
wall_bridge_m = 2.0  # [m] a wall line's unseen stretch up to this long (behind a cabinet) is closed for the shadows
island_max_m2 = 2.0  # [m2] a patch of obstacle and unknown standing free of the walls up to this size is furniture
island_long_m = 2.0  # [m] ... no longer than this (a desk, a table; a shaft or a closet never entered is larger) ...
island_half_width_m = 0.25  # [m] ... its middle this far from its rim at least (a wall's piece is thinner) ...
island_unknown_share = 0.25  # ... with this share of it unknown at least: the inside the laser never saw (a drawn
                             # map's furniture is black through, a wall line's piece has no inside)
wall_piece_m = 0.3  # [m] a straight run of hits this long at least is a piece of wall that such a bridge joins
spray_width_m = 0.1  # [m] free space no disc of this radius fits in (a ray's cells), away from the floor, is spray


def _within(mask: np.ndarray, radius_cells: int) -> np.ndarray:
    """The cells within ``radius_cells`` of ``mask`` (bool (H, W)): a dilation by :func:`~panav.maps.grid.disk`,
    cell for cell, from one distance transform (half the time of a 6-cell disc's dilation on 3.5 M cells)."""
    from scipy import ndimage

    if not mask.any():
        return np.zeros_like(mask)
    return ndimage.distance_transform_edt(~mask) <= max(1, int(radius_cells))


def _ends(mask: np.ndarray, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """Per cell, the index (int32) along ``axis`` of the last cell of ``mask`` (bool (H, W)) at or before it (-1:
    none) and of the first at or after it (the axis's length: none)."""
    n = mask.shape[axis]
    idx = np.arange(n, dtype=np.int32).reshape((-1, 1) if axis == 0 else (1, -1))
    before = np.maximum.accumulate(np.where(mask, idx, np.int32(-1)), axis=axis)
    flip = (slice(None, None, -1), slice(None)) if axis == 0 else (slice(None), slice(None, None, -1))
    after = np.minimum.accumulate(np.where(mask, idx, np.int32(n))[flip], axis=axis)[flip]
    return before, after


def _runs_at_least(mask: np.ndarray, cells: int, axis: int) -> np.ndarray:
    """The runs of ``mask`` (bool (H, W)) along ``axis`` at least ``cells`` long, whole (as an opening by a line of
    ``cells``), in time independent of ``cells``."""
    before, after = _ends(~mask, axis)  # the cells out of the mask either side
    return mask & (after - before - 1 >= cells)


def _gaps_closed(mask: np.ndarray, span: int, axis: int) -> np.ndarray:
    """The cells a closing by a line of ``span`` along ``axis`` adds to ``mask`` (bool (H, W)): gaps between two of
    its cells at most ``span`` apart, but those the closing's zero border takes (scipy's, kept cell for cell)."""
    n = mask.shape[axis]
    before, after = _ends(mask, axis)
    fill = ~mask & (before >= 0) & (after < n) & (after - before <= span)
    lo, hi = span // 2, span - 1 - span // 2  # [cells] the margins the zero border clears
    edge = np.zeros(n, bool)
    edge[:lo] = True
    edge[n - hi:] = hi > 0
    fill &= ~(edge[:, None] if axis == 0 else edge[None, :])
    return fill


def _wall_bridges(occupied: np.ndarray, *, resolution: float) -> np.ndarray:
    """The unseen stretches of straight wall lines (bool (H, W)): the cells between two pieces of one row's (or one
    column's) wall, each a run of hits at least :data:`wall_piece_m` long, at most :data:`wall_bridge_m` apart."""
    piece = max(2, int(round(wall_piece_m / resolution)))
    span = max(3, int(round(wall_bridge_m / resolution)) + 1)
    return (_gaps_closed(_runs_at_least(occupied, piece, 1), span, 1)
            | _gaps_closed(_runs_at_least(occupied, piece, 0), span, 0))


def _rim_counts(lab: np.ndarray, n: int, *masks: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
    """Per patch of ``lab`` (labels 0..n, 0 none): the cells of its rim (8-neighbours in no patch; one between two
    patches counts for the higher label), at least 1, and how many of them lie in each of ``masks``."""
    from scipy import ndimage

    near = ndimage.grey_dilation(lab, footprint=np.ones((3, 3), bool))
    rim = (near > 0) & (lab == 0)
    total = np.maximum(np.bincount(near[rim], minlength=n + 1), 1)
    return total, [np.bincount(near[rim & m], minlength=n + 1) for m in masks]


def laser_room_space(free: np.ndarray, occupied: np.ndarray, unknown: np.ndarray, *,
                     resolution: float) -> tuple[np.ndarray, np.ndarray]:
    """The space a laser SLAM map's rooms fill, for finding them: its free cells with the shadows furniture casts
    filled in, and without the laser spray that fans out through a wall's gaps into unseen space.

    A planar lidar sees a room's floor round its desks and cabinets, not behind them: each leaves an unknown
    shadow, bounded by the furniture, the floor seen on either side and the wall behind. Shadows cut rooms into
    pieces that the segmentation would take for rooms of their own. And rays fan through windows, open doors and a
    wall's gaps into space the robot never entered.

    First the spray, given back as unknown: the free cells no disc of radius :data:`spray_width_m` fits in (a ray's
    line of cells) but those beside the floor kept, and the wider free patches such lines lead to whose rim is
    mostly unknown; the largest free area, the floor the robot walked, is always kept. Then the shadows, on what is
    left (so that a shadow is rimmed by floor, not by the rays crossing an unseen room): an unknown patch enclosed by
    the map (its gaps between a wall's hits closed by :data:`shadow_seal_m`, and a straight wall's stretch hidden
    behind the furniture, up to :data:`wall_bridge_m` between two pieces of it in line, closed too; never one joined
    to the map's edge) of at most :data:`shadow_max_m2`, whose rim is floor and an obstacle for the shares
    :data:`shadow_free_share` and :data:`shadow_obstacle_share`, at least :data:`shadow_depth_min_m` deep and compact
    (:data:`shadow_compactness`; a drawn map's grey walls are lines, not shadows). Last the furniture the robot saw
    all round, a table or a desk in the middle of a room (its edges hit, its inside unknown): a patch of obstacle
    and unknown standing free of the walls, of at most :data:`island_max_m2` and :data:`island_long_m`, at least
    twice :data:`island_half_width_m` across and unknown for :data:`island_unknown_share` of it, is its room's
    floor, as a dense scan's clutter is (a closet or a shaft never entered is larger; a drawn map's furniture is
    black through).

    Parameters
    ----------
    free, occupied, unknown : ndarray of bool, shape (H, W)
        The map's cells.
    resolution : float, keyword-only
        Cell side [m].

    Returns
    -------
    room_free, room_unknown : ndarray of bool, shape (H, W)
        The cells the segmentation takes as free and as unobserved (an obstacle is in neither unless it is such
        furniture's).
    """
    from scipy import ndimage

    free = np.asarray(free, bool)
    unknown = np.asarray(unknown, bool)
    k = max(1, int(round(spray_width_m / resolution)))  # first the spray: a shadow is rimmed by floor, not by rays
    wide = ndimage.binary_opening(free, disk(k))
    lab, n = ndimage.label(wide, structure=np.ones((3, 3), bool))
    keep = wide
    if n > 1:
        size = np.bincount(lab.ravel(), minlength=n + 1)
        total, (on_unknown,) = _rim_counts(lab, n, unknown)
        spray = on_unknown >= 0.5 * total
        spray[0] = False
        spray[int(np.argmax(size[1:])) + 1] = False  # the floor the robot walked
        keep = wide & ~spray[lab]
    room_free = free & _within(keep, k + 1)  # the corners the disc missed, beside kept floor
    room_unknown = unknown | (free & ~room_free)
    seal = max(1, int(round(shadow_seal_m / resolution)))  # [cells]
    sealed = _within(np.asarray(occupied, bool), seal)
    if wall_bridge_m > 0:  # a wall's stretch hidden behind a cabinet: its shadow is the room's, not the outside
        sealed |= _wall_bridges(np.asarray(occupied, bool), resolution=resolution) & room_unknown
    lab, n = ndimage.label(room_unknown & ~sealed)  # 4-connected: no leak through a diagonal gap of a wall line
    if n:
        size = np.bincount(lab.ravel(), minlength=n + 1)
        fill = size * resolution ** 2 <= shadow_max_m2
        fill[edge_labels(lab)] = False  # the outside
        fill[0] = False
        total, (on_floor, on_obstacle) = _rim_counts(lab, n, room_free, sealed)
        fill &= (on_floor >= shadow_free_share * total) & (on_obstacle >= shadow_obstacle_share * total)
        depth = label_depths(lab, n, fill[lab])  # [cells] of the patches left: the deepest cell's to the rim
        fill &= (depth * resolution >= shadow_depth_min_m) & (size <= shadow_compactness * (2 * depth) ** 2)
        shadow = fill[lab]
        room_free = room_free | shadow
        room_unknown = room_unknown & ~shadow
    lab, n = ndimage.label(~room_free, structure=np.ones((3, 3), bool))  # then the furniture seen all round
    if n:
        size = np.bincount(lab.ravel(), minlength=n + 1)
        unseen = np.bincount(lab[room_unknown], minlength=n + 1)
        isle = (size * resolution ** 2 <= island_max_m2) & (unseen >= island_unknown_share * size)
        isle[1:] &= label_extents(lab, n) * resolution <= island_long_m
        isle[edge_labels(lab)] = False
        isle[0] = False
        isle &= label_depths(lab, n, isle[lab]) * resolution >= island_half_width_m
        furniture = isle[lab]
        room_free = room_free | furniture
        room_unknown = room_unknown & ~furniture
    return room_free, room_unknown


def maps_from_grid_map(gm: GridMap, *, rooms: str | list[RoomPolygon] = "auto", segment_options: dict | None = None,
                       params: MapParams | None = None, tolerance_m: float = 0.25) -> GridMapMaps:
    """The metric maps (and rooms) of a robot's 2-D map, on its own grid.

    Parameters
    ----------
    gm : GridMap
        From :func:`panav.ingest.gridmap.load_map`.
    rooms : 'auto' or list of RoomPolygon, keyword-only
        Find the rooms (:func:`panav.maps.segment_free_space` on the map's room space,
        :func:`laser_room_space`; its cell side at least the map's, the obstacles grown to it when
        it is coarser) or take these outlines [m] (map frame).
    segment_options : dict, optional, keyword-only
        Keywords of :func:`panav.maps.segment_free_space`.
    params : MapParams, optional, keyword-only
        Recorded with the maps (the resolution is the map's).
    tolerance_m : float, keyword-only
        Observed cells this close [m] to a polygon join it (walls).

    Returns
    -------
    GridMapMaps

    Raises
    ------
    EmptyDataError
        No free space large enough for a room.
    InputError
        No cell falls in any given room.
    """
    grid = grid_of(gm)
    base = params or MapParams()
    p = MapParams(grid.resolution, base.ceiling_cut_m, base.obstacle_band_m, base.furniture_band_m, base.floor_band_m,
                  0.0, 0.0)
    free, occupied, unknown = gm.free, gm.occupied, gm.unknown
    speckle = unknown_speckle(free, occupied, unknown, resolution=grid.resolution)
    if speckle.any():  # a SLAM map's unseen pixels inside the floor: no information, not a wall (as Nav2 reads them)
        free, unknown = free | speckle, unknown & ~speckle
    height = np.full(grid.shape, np.nan, np.float32)
    height[free] = 0.0
    height[occupied] = float(p.obstacle_band_m[1])
    top = np.empty((*grid.shape, 3), np.uint8)
    top[...] = UNKNOWN_SHADE
    top[free] = FREE_SHADE
    top[occupied] = OCCUPIED_SHADE
    seg = None
    if isinstance(rooms, str):
        opts = dict(segment_options or {})
        opts["resolution_m"] = max(float(opts.get("resolution_m", 0.05)), grid.resolution)
        opts.setdefault("wall_gaps", True)  # no lintels on a 2-D map: the gaps thin walls leave close rooms
        room_free, room_unknown = laser_room_space(free, occupied, unknown, resolution=grid.resolution)
        # segmented on cells k times coarser, where a cell is free when half of it is: a wall one fine cell thin
        # would vanish, so the obstacles are grown by k - 1 cells for the segmentation (not for the routes)
        k = int(round(opts["resolution_m"] / grid.resolution))
        if k > 1:
            from scipy import ndimage

            grown = ndimage.binary_dilation(occupied, np.ones((2 * k - 1, 2 * k - 1), bool))
            room_free, room_unknown = room_free & ~grown, room_unknown & ~grown
        seg = segment_free_space(room_free, grid=grid, overhead=None, unobserved=room_unknown, **opts)
        room_id = seg.labels.astype(np.int32)
        names = [(r.name, r.type) for r in seg.regions]
        polys = [RoomPolygon(r.name, r.type, np.round(r.polygon_m, 3)) for r in seg.regions]
    else:
        polys = list(rooms)
        names = [(q.name, q.type) for q in polys]
        observed = np.flatnonzero((free | occupied).ravel())
        rr, cc = np.divmod(observed, grid.shape[1])
        x, y = grid.cell_to_world(rr, cc)
        label = assign_rooms(np.column_stack([x, y]), polys, tolerance_m=tolerance_m)
        room_id = np.full(grid.shape[0] * grid.shape[1], NO_ROOM, np.int32)
        room_id[observed] = label
        room_id = room_id.reshape(grid.shape)
        if not (room_id >= 0).any():
            raise InputError("no cell of the map falls in any room of the rooms file",
                             hint="the polygons must be in the map's frame (metres, as map.yaml's origin)")
    infos = _room_infos(names, grid, room_id, free)
    if len(infos) < len(names):
        import warnings

        gone = sorted({n for n, _ in names} - {i.name for i in infos})
        warnings.warn(PanavWarning(f"rooms with no cell on the map: {', '.join(gone)}"), stacklevel=2)
    room_id = _renumber(room_id, names, infos)
    maps = MetricMaps(grid, top, free.copy(), room_id, height, infos, 0.0, p)
    return GridMapMaps(maps, seg, polys)

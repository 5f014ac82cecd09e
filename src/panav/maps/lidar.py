"""Free space of a lidar SLAM map: what a FAST-LIO or LIO-SAM map says about the floor it never saw.

A scanner-grade cloud (S3DIS, a phone or terrestrial scan) shows the floor itself: a cell is free where
floor points are and no structure blocks it (:func:`panav.maps.build_maps`). A lidar SLAM map does not:
its voxel filter keeps a point every 10-20 cm, the floor is seen only at grazing angles near the
sensor's path, furniture casts shadows, and there is often no ceiling. This module infers the floor from
what such a map does hold, in four steps on the map's grid:

1. **Obstacles.** Every return between ``obstacle_low_m`` and the obstacle band's bottom (1.8 m: a lintel's
   noisy returns reach its top) blocks its cell; the gaps the voxel filter leaves along a wall (``gap_m``, more in
   proportion for a map filtered coarser than 12 cm: :func:`wall_gap_m`) are closed.
2. **Walls.** Obstacle blobs that stand free (smaller than ``furniture_m2`` and
   ``furniture_extent_m`` across: tables, chairs, clutter) are furniture, unless they are a thin piece of wall
   between two doors (seen tall, or both low and high; such a piece keeps its cells when the gap closing joined
   it to a chair beside it); obstacles thicker than ``furniture_thick_m`` never seen in the tall band are
   furniture even against a wall, and so are returns seen only at a desk's height (never at a wall's foot nor in
   the tall band); but what of the furniture lines up into long thin runs seen at their foot and not above
   (a glass front's frame, a low partition: ``dash_wall_min_m``) is a wall, and so is a thin straight line of
   dashes longer than a door that carries a wall on along the line of the building's walls (a frameless glass
   front, which returns only where the sensor passed square to it: ``infill_min_m``). The rest are walls.
3. **Floor evidence.** Cells with floor returns, spread up to ``reach_m`` without crossing a wall nor slipping
   through its gaps narrower than ``slip_m`` (into the void behind it; the strips
   narrower than ``seam_m`` that two spreads leave between them, along either axis, closed; a stretch the walls
   part from all others that holds only a handful of returns, sparser than the map's own floor, is stray
   returns, behind a wall's far face or through a window: ``stray_floor_returns``),
   and, when the sensor's path is known (``poses_xy``), every cell a horizontal ray from a pose crosses
   before it meets an obstacle (up to ``carve_range_m``; seen free itself, not spread).
4. **Enclosure.** Unseen pockets the evidence and the walls close in are inside when they are shadows
   (behind furniture, under a table, along a wall: no cell farther than ``pocket_depth_m`` from seen floor
   or a wall); a deeper pocket (a shaft, a void the sensor never looked into) and what reaches the map's
   edge stay outside.

The outcome has three masks: ``room_space`` (the enclosed floor with the furniture's footprints: what the
room segmentation divides, so that a desk does not cut a room in two), ``traversable`` (``room_space``
without any obstacle: where the robot may drive) and ``partitions`` (the furniture that lines up into a thin
straight run that parts two spaces, which the wall rules of step 2 left as furniture: a glass front's frame seen
at its foot, longer than a door, ``partition_min_m``, or a screen of dashes seen above a person's head, longer than
a room's door and its jambs, ``screen_min_m``; the segmentation divides ``room_space`` without them and never takes
them for clutter, so that a room whose front the map holds only as such a line is not joined to the corridor
before it, while the robot's and the floor's masks stay as they are).

Which model a cloud needs is told by :func:`cloud_kind`: a voxel-filtered lidar map has its points
about 7 cm apart or more and floor returns on part of its floor only.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from .._arrays import column_max, column_min
from .._lazy import lazy_module
from .grid import Grid, disk, distinct, label_depths, label_extents

_kernels = lazy_module(__package__ + "._lidar_kernels")  # numba-compiled; imported on first use

obstacle_low_m = 0.12  # [m] above the floor: returns higher than this (up to the band's top) are obstacles
gap_m = 0.15  # [m] gaps between a wall's returns this wide are closed (the map's voxel filter) ...
gap_voxel_m = 0.14  # [m] ... in a map filtered this coarse or finer (voxel_size_m of a 12 cm filter's map: 0.13-0.14);
                    # a coarser map's gaps are closed in proportion (a 20 cm filter's measures 0.22)
voxel_ppv = 1.6  # a map's voxel filter: the smallest cube with this many of its points per occupied one ...
voxel_step_m = 0.01  # [m] ... among cubes from 5 cm up in these steps
voxel_window_points = 200_000  # measured on a slab of about this many points across the map's middle
reach_m = 1.2  # [m] floor evidence spreads this far without crossing a wall
pocket_depth_m = 0.8  # [m] unseen pockets the walls enclose are floor (shadows) when no cell lies farther than this
                     # from seen floor or a wall; deeper ones stay unknown
furniture_m2 = 2.5  # [m2] free-standing obstacle blobs smaller than this are furniture, not walls
furniture_extent_m = 2.6  # [m] ... and no longer than this across
wall_piece_min_m = 0.9  # [m] a free-standing obstacle this long ...
wall_piece_thick_m = 0.5  # [m] ... and at most this thick is a piece of wall (between two doors), not furniture
wall_piece_tall_share = 0.1  # ... and has returns in the tall band on at least this share of its cells (or the low
                             # and upper bands on wall_piece_span_share of them)
dash_wall_min_m = 2.5  # [m] a line of dashes this long and at most dash_thick_m across is a wall ...
dash_gap_m = 0.6  # [m] ... its gaps up to this wide (narrower than a door) closed ...
dash_reach_m = 1.0  # [m] ... and followed across gaps up to this wide (left open: doors) ...
dash_count_min = 4  # ... when it holds this many dashes at least
dash_thick_m = 0.3  # [m] ...
dash_low_share = 0.6  # ... when this share of its returns' cells were seen at a wall's foot (low_band_m) ...
dash_middle_share = 0.1  # ... and at most this share in middle_band_m (a glass front's frame has nothing above it)
partition_min_m = 1.0  # [m] furniture in a straight run this long (a door's width) and at most dash_thick_m thick
# parts the rooms: the segmentation divides room_space without it (the real FAST-LIO office map's west office,
# whose front toward the corridor is a frame 1.5 m long either side of its doorway)
screen_min_m = 2.5  # [m] a line of dashes this long (the real FAST-LIO map's partition south of its west corridor:
# 4.5 m of returns scattered from 0.6 to 2.3 m, none at the ceiling the walls reach) ...
screen_thick_m = 0.3  # [m] ... this thick on average, the cell round it included (a bookcase, 0.35 m deep, is 0.45) ...
screen_tall_share = 0.5  # ... seen in tall_band_m on this share of its cells (a desk or a chair never is) parts rooms
partition_side_m = 1.35  # [m] ... with room space this far out on either side (the real map's corridor past the
# west office's front is 1.45 m; an alcove before a wall is narrower)
infill_min_m = 1.2  # [m] a straight line of dashes at least this long (longer than a door and its jambs) ...
infill_thick_m = 0.25  # [m] ... at most this thick, joined to a wall across gaps narrower than a door (dash_gap_m) ...
wall_line_min_m = 0.4  # [m] ... on the line of the building's walls: stretches of wall this long along an axis ...
wall_line_span_m = 6.0  # [m] ... collinear across up to this (a room's front) is a wall: a glass front is specular,
                        # returns only where the sensor passed square to it (short dashes at the sensor's height)
wall_line_cell_m = 0.2  # [m] the wall lines are drawn on cells this coarse (a 6 m line on 5 cm cells is slow to close)
furniture_thick_m = 0.45  # [m] obstacles at least this thick (a desk, a cabinet) ...
tall_band_m = (1.3, 2.0)  # [m] ... with no return in this band above the floor are furniture, not a wall
low_band_m = (0.12, 0.55)  # [m] a wall's foot (a table's top is higher) ...
upper_band_m = (0.9, 2.0)  # [m] ... and its upper part (a table's top is lower): a wall is seen in both
middle_band_m = (0.6, 1.3)  # [m] above a glass front's frame and below its head: a chair's back, a desk's top
wall_piece_span_share = 0.2  # ... on at least this share of its cells
slip_m = 0.35  # [m] floor evidence does not spread through gaps in a wall this narrow (no one walks through them)
seam_m = 0.6  # [m] an unseen strip this narrow between two stretches of seen floor, no wall in it, is floor
stray_floor_returns = 30  # a stretch of floor evidence apart from all others holding fewer cells with floor returns
                          # than this, and fewer per m2 than stray_density_share of the map's own, is stray returns
                          # (behind a wall's far face, through a window), not floor
stray_density_share = 0.25  # ... of the map's floor returns per cell of seen floor (the real FAST-LIO map has
                            # 1.4 per m2: a count alone would drop its sparse rooms)
carve_range_m = 3.0  # [m] reach of a horizontal ray carved from a pose of the trajectory
carve_rays = 720  # rays per pose, one every 0.5 deg
lidar_points_per_voxel = 2.0  # fewer points per occupied 10 cm voxel: a voxel-filtered map (about 7 cm apart)
lidar_floor_share = 0.85  # ... whose floor returns cover less than this share of its 20 cm floor cells
voxel_filtered_per_voxel = 1.45  # fewer: a map's voxel filter (one point per 10-20 cm voxel), whatever its floor
bare_floor_share = 0.25  # floor returns on less than this share: a lidar map whatever its spacing
lidar_resolution_m = 0.05  # [m] the grid a lidar map is built on unless the user names one


@dataclass(frozen=True)
class LidarFreeSpace:
    """The free space inferred from a lidar map (every mask bool (H, W), row 0 north, on the map's grid).

    Attributes
    ----------
    traversable : ndarray of bool
        Floor the robot may drive on: enclosed, no obstacle.
    room_space : ndarray of bool
        The enclosed floor with the free-standing furniture's footprints: what the rooms divide.
    walls : ndarray of bool
        Obstacles that are not free-standing furniture.
    evidence : ndarray of bool
        Cells seen free: floor returns, their spread, and the carved rays.
    carved : bool
        Whether the sensor's path carved free space.
    partitions : ndarray of bool
        Cells of ``room_space`` (furniture and the cell around it, a screen's gaps between its dashes) in thin
        straight runs of furniture that part two spaces (:func:`partition_lines`): the room segmentation divides
        ``room_space`` without them (``segment_free_space(barriers=...)``). Neither a wall nor floor: the robot's
        map keeps them as the furniture they are.
    """

    traversable: np.ndarray
    room_space: np.ndarray
    walls: np.ndarray
    evidence: np.ndarray
    carved: bool
    partitions: np.ndarray


@dataclass(frozen=True)
class HeightBands:
    """Cells (bool (H, W)) holding returns in height bands above the floor: ``low`` (:data:`low_band_m`),
    ``upper`` (:data:`upper_band_m`), ``tall`` (:data:`tall_band_m`) and ``middle`` (:data:`middle_band_m`; None
    when not measured)."""

    low: np.ndarray
    upper: np.ndarray
    tall: np.ndarray
    middle: np.ndarray | None = None


def height_bands(scene, grid: Grid, floor_z: float) -> HeightBands:
    """The :class:`HeightBands` of a scene's points on ``grid`` (``floor_z`` [m])."""
    from .glass import band_map

    return HeightBands(*(band_map(scene, grid, floor_z, b) for b in (low_band_m, upper_band_m, tall_band_m,
                                                                      middle_band_m)))


def lidar_free_space(floor_hit: np.ndarray, obstacle_hit: np.ndarray, *, grid: Grid, bands: HeightBands | None = None,
                     poses_xy: np.ndarray | None = None, gap: float = gap_m, reach: float = reach_m,
                     furniture_area_m2: float = furniture_m2, carve_range: float = carve_range_m) -> LidarFreeSpace:
    """Infer the free space of a lidar SLAM map (see the module's description).

    Parameters
    ----------
    floor_hit : ndarray of bool, shape (H, W)
        Cells holding a floor return.
    obstacle_hit : ndarray of bool, shape (H, W)
        Cells holding a return between ``obstacle_low_m`` and the top of the robot-height band.
    grid : Grid, keyword-only
        The map's grid [m].
    bands : HeightBands, optional, keyword-only
        Where returns were seen low, upper and tall (:func:`height_bands`). A wall is seen tall from afar, a
        desk never is: with the bands, thick obstacles (:data:`furniture_thick_m` across) never seen tall are
        furniture even against a wall, and a thin free-standing piece is a wall only when seen tall or both
        low and upper.
    poses_xy : ndarray of float, shape (P, 2), optional, keyword-only
        The sensor's positions [m] in the map frame (the trajectory), for ray carving.
    gap, reach : float, keyword-only
        Wall gaps closed [m]; how far floor evidence spreads [m].
    furniture_area_m2 : float, keyword-only
        Free-standing blobs smaller than this [m2] are furniture.
    carve_range : float, keyword-only
        Reach of a carved ray [m].

    Returns
    -------
    LidarFreeSpace
    """
    from .segment import _dominant_angle

    res = grid.resolution
    occ = ndimage.binary_closing(obstacle_hit, structure=disk(round(gap / res)), border_value=0) | obstacle_hit
    theta = -_dominant_angle(occ)  # [rad] the building's axis from +x (_dominant_angle measures with rows down)
    furniture = _free_standing(occ, bands, res, furniture_area_m2)
    if bands is not None:  # furniture against a wall: obstacle thick as a desk or a cabinet, never seen tall
        rt = max(1, int(round(furniture_thick_m / 2 / res)))
        thick = ndimage.binary_opening(occ & ~furniture, structure=disk(rt))
        tall = ndimage.binary_dilation(bands.tall, structure=disk(round(gap / res)))
        furniture |= thick & ~tall
        # a return only at a table's height (never at a wall's foot nor above a person's head): a desk's top
        foot = ndimage.binary_dilation(bands.low | bands.tall, structure=disk(round(gap / res)))
        furniture |= occ & ~foot
        # ... but what of it lines up into a long thin wall seen at its foot is a wall
        dashed = _dashed_walls(furniture, ndimage.binary_dilation(bands.low, structure=disk(1)), res,
                               theta, None if bands.middle is None else
                               ndimage.binary_dilation(bands.middle, structure=disk(1)), walls=occ & ~furniture)
        dashed |= _wall_infill(furniture & ~dashed, (occ & ~furniture) | dashed, res, theta)
        furniture &= ~dashed
        occ = occ | dashed
    walls = occ & ~furniture
    evidence = floor_hit & ~occ
    carved = poses_xy is not None and len(poses_xy) > 0
    if carved:
        rows, cols = grid.world_to_cell(poses_xy[:, 0], poses_xy[:, 1])
        ok = grid.contains(rows, cols)
        out = np.zeros(occ.shape, np.bool_)
        # a ray stops a cell short of an obstacle: it does not slip through the gaps a wall's returns leave
        stop = ndimage.binary_dilation(occ, structure=np.ones((3, 3), bool))
        _kernels.carve(stop, np.ascontiguousarray(rows[ok], np.int64), np.ascontiguousarray(cols[ok], np.int64),
                       int(round(carve_range / res)), carve_rays, out)
    steps = max(1, int(round(reach / res)))
    # the spread does not slip through a wall's gaps narrower than a person (into the void behind it): the walls
    # closed along the building's two axes across such gaps
    tight = walls.copy()
    for a in (theta, theta + np.pi / 2):
        tight |= ndimage.binary_closing(walls, structure=_line(a, slip_m / res + 2), border_value=0)
    spread = ndimage.binary_dilation(evidence, structure=np.ones((3, 3), bool), iterations=steps,
                                     mask=~tight) if evidence.any() else evidence
    # a stretch of evidence the walls part from all others, made of a handful of returns, is no floor the sensor
    # saw: a return a wall's far face scattered (range noise behind a thin wall) or the floor seen through a window
    slab, sn = ndimage.label(spread, structure=np.ones((3, 3), bool))
    if sn:
        returns = np.bincount(slab[evidence], minlength=sn + 1)
        area = np.bincount(slab.ravel(), minlength=sn + 1)  # [cells]
        density = returns.sum() / max(int(spread.sum()), 1)  # the map's floor returns per cell of seen floor
        stray = (returns < stray_floor_returns) & (returns < stray_density_share * density * area)
        stray[0] = False
        spread &= ~stray[slab]
    if carved:  # the rays saw these cells free themselves: no spreading from them
        spread = spread | (out & ~occ)
    # where two spreads stop short of each other (their floor returns more than twice the reach apart) they leave a
    # seam of unknown cells that would cut a corridor in two: closed, but never across a wall
    half = max(1, int(round(seam_m / 2 / res)))
    seam = np.zeros_like(spread)
    for line in (np.ones((1, 2 * half + 1), bool), np.ones((2 * half + 1, 1), bool)):  # seen floor either side
        seam |= ndimage.binary_closing(spread, structure=line, border_value=0)
    spread = spread | (seam & ~walls)
    inside = ndimage.binary_fill_holes(spread | walls) & ~walls
    # a pocket that only the walls' own outline closes (the space between two parallel walls' faces, a
    # wall's hollow) holds no evidence: keep the pockets that touch evidence
    # (a void joined to the floor only through a gap in a wall narrower than a person is no such pocket either)
    plab, pn = ndimage.label(inside & ~tight)
    if pn:
        keep = np.zeros(pn + 1, bool)
        keep[np.unique(plab[spread])] = True
        keep[0] = False
        # the narrow gaps themselves stay floor (a doorway the map shows narrow still joins the rooms it is seen
        # from), but no void beyond them
        inside = keep[plab] | (inside & tight & ~walls)
    # an unseen pocket is a shadow (behind furniture, under a table, along a wall) when every cell of it lies near
    # the evidence; one the sensor never looked into (a shaft, a void between rooms) reaches far from it and stays
    # unknown
    unseen = inside & ~spread
    ulab, un = ndimage.label(unseen)
    if un:
        depth = ndimage.distance_transform_edt(unseen) * res
        deep = np.asarray(ndimage.maximum(depth, ulab, np.arange(un + 1))) > pocket_depth_m
        deep[0] = False
        inside &= ~deep[ulab]
    room_space = inside
    traversable = room_space & ~occ
    partitions = (partition_lines(room_space & furniture, res, theta, walls=walls, room_space=room_space,
                                  low=ndimage.binary_dilation(bands.low, structure=disk(1)),
                                  middle=None if bands.middle is None else
                                  ndimage.binary_dilation(bands.middle, structure=disk(1)),
                                  tall=ndimage.binary_dilation(bands.tall, structure=disk(1)))
                  & room_space if bands is not None else np.zeros_like(room_space))
    return LidarFreeSpace(traversable, room_space, walls, spread, carved, partitions)


def onto_grid(free_space: LidarFreeSpace, source: Grid, target: Grid) -> LidarFreeSpace | None:
    """``free_space`` (on ``source``) placed on ``target``, a grid of the same cells shifted by whole cells: its masks
    cropped or padded with False (None when the grids' cells do not line up). The routes' map of a lidar map built
    with ``--rooms auto`` is the free space its rooms were cut from (``build_maps(free_space=...)``): the second
    pass reads only the points the rooms kept, and the returns of walls no room reached would be lost."""
    res = source.resolution
    if abs(target.resolution - res) > 1e-9:
        return None
    dc = (target.origin_m[0] - source.origin_m[0]) / res
    dr = ((source.origin_m[1] + source.shape[0] * res) - (target.origin_m[1] + target.shape[0] * res)) / res
    if abs(dc - round(dc)) > 1e-6 or abs(dr - round(dr)) > 1e-6:
        return None
    dr, dc = int(round(dr)), int(round(dc))
    H, W = target.shape
    r0, c0 = max(dr, 0), max(dc, 0)
    r1, c1 = min(dr + H, source.shape[0]), min(dc + W, source.shape[1])

    def place(mask: np.ndarray) -> np.ndarray:
        out = np.zeros((H, W), bool)
        if r1 > r0 and c1 > c0:
            out[r0 - dr:r1 - dr, c0 - dc:c1 - dc] = mask[r0:r1, c0:c1]
        return out

    return LidarFreeSpace(place(free_space.traversable), place(free_space.room_space), place(free_space.walls),
                          place(free_space.evidence), free_space.carved, place(free_space.partitions))


def partition_lines(furniture: np.ndarray, res: float, theta: float, *, walls: np.ndarray, room_space: np.ndarray,
                    low: np.ndarray, middle: np.ndarray | None = None, tall: np.ndarray | None = None) -> np.ndarray:
    """The thin straight runs of the furniture (``furniture``, bool (H, W), cells ``res`` [m]) along the building's
    two axes (``theta`` [rad] from +x, north up) that part rooms, with the cell around them (bool (H, W)). Two kinds:

    - **a frame**: at least :data:`partition_min_m` long and at most :data:`dash_thick_m` thick on average, seen at
      a wall's foot (``low``, bool (H, W): :data:`low_band_m`) on at least :data:`dash_low_share` of its cells and,
      when ``middle`` (bool (H, W): :data:`middle_band_m`) is given, in that band on at most
      :data:`dash_middle_share`: a glass front's frame or a low partition too short for a wall
      (:func:`_dashed_walls`);
    - **a screen**, when ``tall`` (bool (H, W): :data:`tall_band_m`) is given: dashes in a line across gaps up to
      :data:`dash_gap_m` (the gaps closed), at least :data:`screen_min_m` long and :data:`screen_thick_m` thick on
      average, seen above a person's head on at least :data:`screen_tall_share` of their cells: a partition wall or
      a glass wall the map holds only as scattered returns at every height.

    Either kind has an end within :data:`dash_gap_m` of the ``walls`` (bool (H, W)), every piece of it thin across
    (:data:`dash_thick_m`), and ``room_space`` (bool (H, W)) clear for :data:`partition_side_m` straight out on
    either side of most of it. A desk, a cabinet or a row of chairs is thicker, shorter or never seen tall; a
    bookcase is thicker than a screen; a table's edge is one side of an outline that is not thin across; a line
    that ends in the open on both sides parts nothing; and one that stands before a wall (a bench, a shelf's foot)
    parts no more than an alcove off."""
    grown = ndimage.binary_dilation(furniture, structure=np.ones((3, 3), bool))
    out = np.zeros_like(furniture)
    pieces, m = ndimage.label(furniture, structure=np.ones((3, 3), bool))
    rr, cc = np.nonzero(furniture)  # the pieces' cells
    of = pieces[rr, cc]
    by_wall = ndimage.distance_transform_edt(~walls) * res <= dash_gap_m if walls.any() else np.zeros_like(walls)
    for a in (theta, theta + np.pi / 2):
        # each piece of furniture thin across the axis too (a table's or a box's edge is part of its outline)
        across = cc * np.cos(a + np.pi / 2) - rr * np.sin(a + np.pi / 2)
        hi, lo = np.full(m + 1, -np.inf), np.full(m + 1, np.inf)
        np.maximum.at(hi, of, across)
        np.minimum.at(lo, of, across)
        depth = hi - lo + 1  # [cells] per piece
        kinds = [("frame", grown)]
        if tall is not None:  # a screen's dashes joined across the gaps narrower than a door
            kinds.append(("screen",
                          ndimage.binary_closing(grown, structure=_line(a, dash_gap_m / res), border_value=0) | grown))
        for kind, line in kinds:
            min_m = partition_min_m if kind == "frame" else screen_min_m
            lab, n, length, cells = _runs_along(ndimage.binary_opening(line, structure=_line(a, min_m / res)), a)
            if not n:
                continue
            on = furniture & (lab > 0)
            widest = np.zeros(n + 1)
            np.maximum.at(widest, lab[on], depth[pieces[on]])
            if kind == "frame":
                keep = _frame_like(lab, n, length, cells, furniture, low, middle, res, min_m)
            else:
                furn = _per_run(lab, n, furniture)
                keep = ((length * res >= min_m) & (cells / np.maximum(length, 1) * res <= screen_thick_m)
                        & (_per_run(lab, n, furniture & tall) / np.maximum(furn, 1) >= screen_tall_share))
            keep &= (widest * res <= dash_thick_m + 2 * res) & (_per_run(lab, n, by_wall) > 0)  # it starts at a wall
            if keep[1:].any():
                keep &= _room_either_side(lab, n, a, furniture, room_space, res)
            keep[0] = False
            out |= keep[lab] & line
    return out


def _room_either_side(lab: np.ndarray, n: int, angle: float, furniture: np.ndarray, room_space: np.ndarray,
                      res: float) -> np.ndarray:
    """Which runs 0..n of ``lab`` (along ``angle`` [rad]) have ``room_space`` (bool (H, W)) clear for
    :data:`partition_side_m` straight out on both sides of at least half their furniture's cells (bool (n + 1,))."""
    furn = np.maximum(_per_run(lab, n, furniture), 1)
    steps = int(round(partition_side_m / res))
    du, dv = -np.sin(angle + np.pi / 2), np.cos(angle + np.pi / 2)  # (rows, cols) per cell across the line
    ok = np.ones(n + 1, bool)
    t = np.arange(steps + 1)
    for sign in (1, -1):  # a one-sided line: erosion keeps the cells whose whole line is room
        foot = np.zeros((2 * steps + 1, 2 * steps + 1), bool)
        foot[np.round(steps + sign * t * du).astype(int), np.round(steps + sign * t * dv).astype(int)] = True
        clear = ndimage.binary_erosion(room_space, structure=foot, border_value=0)
        ok &= _per_run(lab, n, furniture & clear) / furn >= 0.5
    return ok


def _runs_along(mask: np.ndarray, angle: float) -> tuple[np.ndarray, int, np.ndarray, np.ndarray]:
    """The 8-connected runs of ``mask`` (bool (H, W)): labels, count, and per label 0..n its length along
    ``angle`` [rad] from +x [cells] and its cell count."""
    lab, n = ndimage.label(mask, structure=np.ones((3, 3), bool))
    if not n:
        return lab, 0, np.zeros(1), np.zeros(1)
    rr, cc = np.nonzero(lab)  # the runs' cells only (a label's maximum over the whole grid sorts all of it)
    of = lab[rr, cc]
    along = cc * np.cos(angle) - rr * np.sin(angle)
    hi, lo = np.zeros(n + 1), np.zeros(n + 1)  # label 0 (no run): length 1 (every caller leaves it out)
    hi[1:], lo[1:] = -np.inf, np.inf
    np.maximum.at(hi, of, along)
    np.minimum.at(lo, of, along)
    return lab, n, hi - lo + 1, np.bincount(lab.ravel(), minlength=n + 1)


def _per_run(lab: np.ndarray, n: int, mask: np.ndarray) -> np.ndarray:
    """The cells of ``mask`` (bool (H, W)) in each run 0..n of ``lab``."""
    return np.bincount(lab.ravel(), weights=mask.ravel(), minlength=n + 1)


def _frame_like(lab: np.ndarray, n: int, length: np.ndarray, cells: np.ndarray, furniture: np.ndarray,
                low: np.ndarray, middle: np.ndarray | None, res: float, min_m: float) -> np.ndarray:
    """Which runs 0..n of ``lab`` (their ``length`` along the axis and ``cells``, from :func:`_runs_along`) look like
    a glass front's frame (bool (n + 1,)): at least ``min_m`` [m] long, :data:`dash_thick_m` thick on average (a
    cell's slack either side), holding furniture (``furniture``, bool (H, W)) seen at a wall's foot (``low``) on at
    least :data:`dash_low_share` of its cells and, when ``middle`` is given, in that band on at most
    :data:`dash_middle_share` (no chair's back, no desk)."""
    furn = _per_run(lab, n, furniture)
    keep = ((length * res >= min_m) & (cells / np.maximum(length, 1) * res <= dash_thick_m + 2 * res) & (furn > 0)
            & (_per_run(lab, n, furniture & low) / np.maximum(furn, 1) >= dash_low_share))
    if middle is not None:
        keep &= _per_run(lab, n, furniture & middle) / np.maximum(furn, 1) <= dash_middle_share
    return keep


def _dashed_walls(furniture: np.ndarray, low: np.ndarray, res: float, theta: float,
                  middle: np.ndarray | None = None, walls: np.ndarray | None = None) -> np.ndarray:
    """The walls a sparse map holds as dashes (bool (H, W)) among the obstacles taken for furniture
    (``furniture``, bool (H, W)): runs of them along the building's two axes (``theta`` [rad] from +x, north up),
    across gaps up to :data:`dash_gap_m`, at least :data:`dash_wall_min_m` long and :data:`dash_thick_m` thick on
    average, seen at a wall's foot (``low``, bool (H, W): :data:`low_band_m`) on at least :data:`dash_low_share` of
    their cells and, when ``middle`` (bool (H, W): :data:`middle_band_m`) is given, in that band on at most
    :data:`dash_middle_share`: a glass front's frame, a low partition. Each dash alone is a small blob that would
    pass for furniture; a table's edge is never seen low, a sofa's or a row of chairs' backs are seen above it. A
    cell's slack either side lets a map's drift bend the line. Only the furniture's own runs count (joined to the
    walls they end on, a row of clutter along a wall would pass too); the gaps up to :data:`dash_gap_m` between a
    run's ends and the ``walls`` (bool (H, W)) it points at are closed with it.

    A front whose frame a desk hid, or that a door parts, is broken by gaps wider than that: a second pass follows
    the runs across gaps up to :data:`dash_reach_m`, on the same terms and of at least :data:`dash_count_min`
    dashes (two or three pieces of furniture in a line are no front); of such a run the gaps up to
    :data:`dash_gap_m` are closed, the wider ones left open (doorways)."""
    grown = ndimage.binary_dilation(furniture, structure=np.ones((3, 3), bool))
    out = np.zeros_like(furniture)
    passes = [(dash_gap_m, False)] + ([(dash_reach_m, True)] if dash_reach_m > dash_gap_m else [])
    pieces = ndimage.label(furniture, structure=np.ones((3, 3), bool))[0] if len(passes) > 1 else None
    for a in (theta, theta + np.pi / 2):  # the building's two axes
        close = _line(a, dash_gap_m / res)
        for reach, wide in passes:  # the door-narrow gaps, then the wider ones
            line = ndimage.binary_closing(grown, structure=_line(a, reach / res), border_value=0) | grown
            straight = ndimage.binary_opening(line, structure=_line(a, dash_wall_min_m / 2 / res))
            lab, n, length, cells = _runs_along(straight, a)
            if not n:
                continue
            keep = _frame_like(lab, n, length, cells, furniture, low, middle, res, dash_wall_min_m)
            if wide:  # the dashes in each run: distinct pieces of furniture
                on = furniture & (lab > 0)
                pairs = np.unique(np.stack([lab[on], pieces[on]]), axis=1)
                keep &= np.bincount(pairs[0], minlength=n + 1) >= dash_count_min
            keep[0] = False
            run = keep[lab]
            if wide and run.any():  # the run's dashes, their gaps narrower than a door closed
                dashes = grown & run
                run = (ndimage.binary_closing(dashes, structure=close, border_value=0) | dashes) & run
            if walls is not None and run.any():  # the gaps from the run's ends to the walls it ends on
                run |= (ndimage.binary_closing(run | walls, structure=close, border_value=0)
                        & ~ndimage.binary_closing(walls, structure=close, border_value=0) & ~walls)
            out |= run
    return out


def _wall_infill(furniture: np.ndarray, walls: np.ndarray, res: float, theta: float) -> np.ndarray:
    """The dashes among the obstacles taken for furniture (``furniture``, bool (H, W)) that carry on a wall's line
    (``walls``, bool (H, W)) from its end, with the gaps between them (bool (H, W)): along either of the building's
    axes (``theta`` [rad] from +x, north up), joined to the wall across gaps up to :data:`dash_gap_m` (narrower than a
    door), straight for at least :data:`infill_min_m` and at most :data:`infill_thick_m` thick. A glass front is
    specular: the map holds it as a few short dashes where the sensor passed square to it, between the solid walls
    and jambs it runs between. A desk or a cabinet against a wall is thicker; a row of dashes that no wall's line
    runs into is left to :func:`_dashed_walls`."""
    both = walls | ndimage.binary_dilation(furniture, structure=np.ones((3, 3), bool))
    touch = ndimage.binary_dilation(walls, structure=np.ones((3, 3), bool))
    out = np.zeros_like(furniture)
    for a in (theta, theta + np.pi / 2):  # the building's two axes
        along_walls = ndimage.binary_opening(walls, structure=_line(a, wall_line_min_m / res))
        wall_line = _closed_along_coarse(along_walls, a, wall_line_span_m, res)
        line = ndimage.binary_closing(both, structure=_line(a, dash_gap_m / res), border_value=0) | both
        straight = ndimage.binary_opening(line, structure=_line(a, infill_min_m / res))
        lab, n, length, cells = _runs_along(straight & ~walls, a)
        if not n:
            continue
        on_line = _per_run(lab, n, wall_line) / np.maximum(cells, 1)
        keep = ((length * res >= infill_min_m) & (cells / np.maximum(length, 1) * res <= infill_thick_m + 2 * res)
                & (_per_run(lab, n, furniture) > 0) & (_per_run(lab, n, touch) > 0) & (on_line >= 0.8))
        keep[0] = False
        out |= keep[lab]
    return out


def _closed_along_coarse(mask: np.ndarray, angle: float, length_m: float, res: float) -> np.ndarray:
    """``mask`` (bool (H, W), cells ``res`` [m]) closed along ``angle`` [rad] across gaps up to ``length_m`` [m], on
    cells of :data:`wall_line_cell_m` (a cell is set when any of its fine cells is; the result is as coarse)."""
    from .segment import _downsample_any

    k = max(1, int(round(wall_line_cell_m / res)))
    H, W = mask.shape
    coarse = _downsample_any(mask, k)
    closed = ndimage.binary_closing(coarse, structure=_line(angle, length_m / (res * k)), border_value=0) | coarse
    return np.repeat(np.repeat(closed, k, axis=0), k, axis=1)[:H, :W]


def _line(angle: float, length_cells: float) -> np.ndarray:
    """A structuring element (bool, square): a line of about ``length_cells`` cells at ``angle`` [rad] from +x
    (row 0 north: rows run against +y)."""
    half = max(1, int(round(length_cells / 2)))
    t = np.arange(-half, half + 1)
    foot = np.zeros((2 * half + 1, 2 * half + 1), bool)
    foot[np.round(half - t * np.sin(angle)).astype(int), np.round(half + t * np.cos(angle)).astype(int)] = True
    return foot


def _blobs(mask: np.ndarray, res: float) -> tuple[np.ndarray, int, np.ndarray, np.ndarray]:
    """The 8-connected blobs of ``mask`` (bool (H, W), cells ``res`` [m]): labels, count, and per label 0..n the
    longer side of its bounding box [m] and its half thickness (deepest cell's distance to its edge) [m]."""
    lab, n = ndimage.label(mask, structure=np.ones((3, 3), bool))
    if not n:
        return lab, 0, np.zeros(1), np.zeros(1)
    ext = np.concatenate([[0.0], label_extents(lab, n) * res])
    return lab, n, ext, label_depths(lab, n, mask) * res


def _free_standing(occ: np.ndarray, bands: HeightBands | None, res: float, area_m2: float) -> np.ndarray:
    """The obstacle blobs of ``occ`` (bool (H, W), cells ``res`` [m]) that stand free as furniture: smaller than
    ``area_m2`` [m2] and :data:`furniture_extent_m` across, and no piece of wall between two doors (thin,
    at least :data:`wall_piece_min_m` long, seen tall or both low and upper when ``bands`` are given)."""
    lab, n, ext, half = _blobs(occ, res)
    if not n:
        return np.zeros_like(occ)
    area = np.bincount(lab.ravel(), minlength=n + 1) * res * res
    small = (area < area_m2) & (ext < furniture_extent_m)
    small[0] = False
    # a thin straight piece between two doors is a wall when it was seen tall (a table's edge never is)
    wall_piece = small & (ext >= wall_piece_min_m) & (2 * half <= wall_piece_thick_m)
    if bands is not None:  # ... or seen both low and high (a table's edge is seen at its top's height only)
        cells = np.maximum(np.bincount(lab.ravel(), minlength=n + 1), 1)

        def share(m):
            return np.bincount(lab.ravel(), weights=m.ravel(), minlength=n + 1) / cells

        wall_piece &= (share(bands.tall) >= wall_piece_tall_share) | (
            (share(bands.low) >= wall_piece_span_share) & (share(bands.upper) >= wall_piece_span_share))
    furniture = (small & ~wall_piece)[lab]
    if bands is not None:  # a piece of wall seen tall that the closing joined to a desk or chair beside it: the
        # blob's furniture, not the wall
        furniture &= ~_tall_pieces(occ, bands.tall, res)
    return furniture


def _tall_pieces(occ: np.ndarray, tall: np.ndarray, res: float) -> np.ndarray:
    """The cells of ``occ`` (bool (H, W)) on thin straight pieces seen tall (``tall``, bool (H, W)): at least
    :data:`wall_piece_min_m` long and at most :data:`wall_piece_thick_m` thick, grown back to the obstacle's
    faces by the filter's gap (:data:`gap_m`)."""
    seen = occ & ndimage.binary_closing(tall, structure=disk(round(gap_m / res)), border_value=0)
    lab, n, ext, half = _blobs(seen, res)
    if not n:
        return seen
    piece = (ext >= wall_piece_min_m) & (2 * half <= wall_piece_thick_m)
    piece[0] = False
    return occ & ndimage.binary_dilation(piece[lab], structure=disk(round(gap_m / res)))


@dataclass(frozen=True)
class CloudKind:
    """What kind of cloud a scan is: ``kind`` 'dense' (a scanner's) or 'lidar-map' (a voxel-filtered SLAM map),
    with the spacing between points on a surface [m] and the share of the floor's extent (20 cm cells) holding
    floor returns."""

    kind: str
    spacing_m: float
    floor_coverage: float

    def to_dict(self) -> dict:
        return {"kind": self.kind, "spacing_m": round(self.spacing_m, 4), "floor_coverage": round(self.floor_coverage, 3)}


def _middle_slab(pts: np.ndarray, window_points: int) -> np.ndarray:
    """The points of ``pts`` (N, 3) whose x lies in a slab about the median x holding about ``window_points`` of
    them (all of them when there are no more)."""
    if len(pts) <= window_points:
        return pts
    x = np.asarray(pts[:: max(1, len(pts) // 100_000), 0], np.float64)
    q = 0.5 * window_points / len(pts)
    lo_x, hi_x = np.quantile(x, [0.5 - q, 0.5 + q])
    return pts[(pts[:, 0] >= lo_x) & (pts[:, 0] <= hi_x)]


def voxel_size_m(points: np.ndarray) -> float:
    """The voxel filter a lidar map of ``points`` (float (N, 3) [m]) was saved through, about [m]: the smallest cube
    (from 5 cm up, in :data:`voxel_step_m`) holding :data:`voxel_ppv` of its points per occupied cube. A filter keeps
    one point per voxel, whichever it keeps (the first, the centroid, the one nearest the centre), so cubes smaller
    than its voxel hold about one point each; this reads about 1.1x the filter's size."""
    win = _middle_slab(np.asarray(points), voxel_window_points)  # taken once for every cube size tried
    s = voxel_step_m * 5
    while s < 1.0 and points_per_voxel(win, window_points=len(win), cube_m=s) < voxel_ppv:
        s += voxel_step_m
    return s


def wall_gap_m(points: np.ndarray) -> float:
    """The width [m] of the gaps between a wall's returns that the free space closes in a lidar map of ``points``
    (float (N, 3) [m]): :data:`gap_m`, or more in proportion for a map filtered coarser than 12 cm
    (:func:`voxel_size_m` over :data:`gap_voxel_m`)."""
    return max(gap_m, gap_m * voxel_size_m(points) / gap_voxel_m)


def points_per_voxel(points: np.ndarray, *, window_points: int = 2_000_000, cube_m: float = 0.1) -> float:
    """Points per occupied ``cube_m`` voxel (10 cm; a larger cloud's on a slab of about ``window_points`` around its
    median x): about 1.2-1.4 in a SLAM map's voxel-filtered cloud, 6 in a 4 cm scan. Independent of which way is
    up."""
    win = _middle_slab(np.asarray(points), window_points)
    if len(win) == 0:
        return float("inf")
    k = np.floor(np.asarray(win, np.float64) / cube_m).astype(np.int64)
    k -= column_min(k)
    dims = column_max(k) + 1
    return len(win) / max(1, len(distinct((k[:, 0] * dims[1] + k[:, 1]) * dims[2] + k[:, 2])))


def is_voxel_filtered(points: np.ndarray) -> bool:
    """Whether a cloud holds its points as a SLAM map's voxel filter leaves them (:func:`points_per_voxel` under
    :data:`voxel_filtered_per_voxel`): such a map is gravity-aligned by its IMU, z up."""
    return len(points) >= 10 and points_per_voxel(points) < voxel_filtered_per_voxel


def cloud_kind(points: np.ndarray, floor_z: float, *, window_points: int = 2_000_000,
               ppv: float | None = None) -> CloudKind:
    """Tell a dense scan from a lidar SLAM map.

    Parameters
    ----------
    points : ndarray of float, shape (N, 3)
        The cloud [m], z up.
    floor_z : float
        The floor's height [m].
    window_points : int, keyword-only
        A larger cloud's spacing is measured on a window of about this many points around its middle.
    ppv : float, optional, keyword-only
        :func:`points_per_voxel`, when known.

    Returns
    -------
    CloudKind
        'lidar-map' when its points are as a SLAM map's voxel filter leaves them (fewer than
        :data:`voxel_filtered_per_voxel` per occupied 10 cm voxel: one per 10-20 cm voxel), or sparse (fewer
        than :data:`lidar_points_per_voxel`, about 7 cm apart) with floor returns on less than
        :data:`lidar_floor_share` of the floor's 20 cm cells, or with floor returns on less than
        :data:`bare_floor_share` whatever the spacing. A scanner's cloud thinned at random to 10 cm holds
        about 1.5 points per voxel and shows nearly all its floor: it stays 'dense'.
    """
    pts = np.asarray(points)
    if len(pts) < 10:
        return CloudKind("dense", 0.0, 1.0)
    ppv = points_per_voxel(pts, window_points=window_points) if ppv is None else ppv
    spacing = 0.1 / float(np.sqrt(ppv))  # on a surface, n points per 10 cm square: 10 / sqrt(n) cm apart
    cell = 0.2
    xy = np.asarray(pts[:, :2], np.float64)
    ij = np.floor((xy - column_min(xy)) / cell).astype(np.int64)
    shape = tuple(column_max(ij) + 1)
    if shape[0] * shape[1] > 50_000_000:  # a cloud kilometres across: no one floor to measure
        return CloudKind("dense", spacing, 1.0)
    any_pt = np.zeros(shape, bool)
    any_pt[ij[:, 0], ij[:, 1]] = True
    fl = np.zeros(shape, bool)
    f = np.abs(pts[:, 2] - floor_z) < 0.08
    fl[ij[f, 0], ij[f, 1]] = True
    footprint = ndimage.binary_fill_holes(ndimage.binary_closing(any_pt, structure=np.ones((5, 5), bool)) | any_pt)
    cover = float(fl.sum()) / max(1, int(footprint.sum()))
    lidar = (ppv < voxel_filtered_per_voxel or (ppv < lidar_points_per_voxel and cover < lidar_floor_share)
             or cover < bare_floor_share)
    return CloudKind("lidar-map" if lidar else "dense", spacing, cover)

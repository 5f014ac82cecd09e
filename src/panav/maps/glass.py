"""Glass partitions: a wall the scanner saw through, kept as a wall.

A lidar sees through glass: where a glass partition stands, the obstacle band (1.8-2.0 m)
holds no point and the traversability map shows free floor, so a conference room behind a
glass wall opens onto the corridor along its whole length. Such a partition still has a
frame: a head (a track, or the wall above it up to the ceiling) and a sill (a low wall, a
rail or a bottom frame). A head alone is also what a door's lintel is (no longer than a
door) and what a header over a wide opening or a beam across a corridor is (no sill under
it). So a thin overhead line longer than ``glass_min_m`` over free floor, with structure
between ``sill_band_m`` under at least ``sill_share`` of it, is taken as a glass wall and
made an obstacle.

Failure modes: frameless floor-to-ceiling glass with no sill or rail is not found (the
room opens onto the corridor); a beam over a row of low cabinets is taken for glass.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import PanavWarning
from .grid import Grid

glass_min_m = 1.4  # [m] an overhead line longer than this (a door of 1.3 m, the widest, has a shorter lintel) is glass
glass_max_width_m = 0.3  # [m] ... and no wider than this (a head track, a wall's top; not a beam or a ceiling)
sill_band_m = (0.12, 1.2)  # [m] above the floor: a sill, rail or bottom frame (above the floor band)
sill_share = 0.5  # of the overhead line's cells with sill structure within sill_reach_m
sill_reach_m = 0.06  # [m]
wall_clearance_m = 0.06  # [m] overhead cells this close to a wall are the wall's own (its face's points)


class GlassWallWarning(PanavWarning):
    """Walls seen above door height but not in the obstacle band (glass partitions) were kept as walls."""


@dataclass(frozen=True)
class GlassWalls:
    """Glass walls found: the cells made obstacles (bool (H, W)) and each wall's end points [m] (map frame)."""

    cells: np.ndarray
    segments: tuple[tuple[tuple[float, float], tuple[float, float]], ...]


def band_map(scene, grid: Grid, floor_z: float, band_m: tuple[float, float]) -> np.ndarray:
    """Cells (bool (H, W)) holding a point in the height band [m] above ``floor_z`` (vectorised over points)."""
    H, W = grid.shape
    out = np.zeros(H * W, bool)
    for r in scene.rooms:  # loop over rooms, vectorised over their points
        z = r.points[:, 2] - floor_z
        m = (z > band_m[0]) & (z < band_m[1])
        if m.any():
            row, col = grid.world_to_cell(r.points[m, 0], r.points[m, 1])
            ok = grid.contains(row, col)
            out[row[ok] * W + col[ok]] = True
    return out.reshape(H, W)


def find_glass_walls(overhead: np.ndarray | None, traversable: np.ndarray, *, grid: Grid,
                     sill: np.ndarray | None = None) -> GlassWalls:
    """Glass walls of a map: thin overhead lines over free floor, longer than a door.

    Parameters
    ----------
    overhead : ndarray of bool, shape (H, W), or None
        Cells with structure between door height and the ceiling
        (:func:`panav.maps.segment.overhead_map`); None (no ceiling seen): nothing is found.
    traversable : ndarray of bool, shape (H, W)
    grid : Grid, keyword-only
    sill : ndarray of bool, shape (H, W), optional, keyword-only
        Cells with structure in :data:`sill_band_m` (:func:`band_map`); without it nothing is found.

    Returns
    -------
    GlassWalls
    """
    from scipy import ndimage

    H, W = traversable.shape
    none = GlassWalls(np.zeros((H, W), bool), ())
    if overhead is None or sill is None:
        return none
    res = grid.resolution
    # overhead structure over free floor, clear of the walls (a wall's face points spill into the cells beside it)
    reach = max(1, int(round(wall_clearance_m / res)))
    clear = traversable & ~ndimage.binary_dilation(~traversable, iterations=reach)
    cand = overhead & clear
    if not cand.any():
        return none
    lab, n = ndimage.label(cand, structure=np.ones((3, 3), bool))
    objs = ndimage.find_objects(lab)
    depth = ndimage.distance_transform_edt(cand) * res  # half the width of a line, at its middle
    maxd = ndimage.maximum(depth, lab, index=np.arange(1, n + 1))
    near_sill = ndimage.binary_dilation(sill, iterations=max(1, int(round(sill_reach_m / res))))
    on_sill = ndimage.mean(near_sill, lab, index=np.arange(1, n + 1))
    keep = np.zeros(n + 1, bool)
    segments = []
    for k, sl in enumerate(objs, start=1):  # loop over overhead pieces, each on its bounding box
        if sl is None:
            continue
        hgt, wid = (sl[0].stop - sl[0].start) * res, (sl[1].stop - sl[1].start) * res
        length = float(np.hypot(hgt, wid))
        if length < glass_min_m or 2 * maxd[k - 1] > glass_max_width_m or on_sill[k - 1] < sill_share:
            continue
        rr, cc = np.nonzero(lab[sl] == k)
        rr, cc = rr + sl[0].start, cc + sl[1].start
        area = len(rr) * res * res
        if area / length > glass_max_width_m:  # a blob (a ceiling patch, a lamp row), not a line
            continue
        keep[k] = True
        pts = np.column_stack(grid.cell_to_world(rr, cc))
        axis = np.linalg.svd(pts - pts.mean(axis=0), full_matrices=False)[2][0]
        t = (pts - pts.mean(axis=0)) @ axis
        a, b = pts[np.argmin(t)], pts[np.argmax(t)]
        segments.append(((round(float(a[0]), 2), round(float(a[1]), 2)), (round(float(b[0]), 2), round(float(b[1]), 2))))
    cells = keep[lab]
    if cells.any():  # grown over the free cells by the clearance and a cell: thick as a thin wall, joined to the walls
        cells = ndimage.binary_dilation(cells, iterations=reach + 1) & traversable
    return GlassWalls(cells, tuple(segments))


def warn_glass(segments, *, stacklevel: int = 3) -> None:
    """One :class:`GlassWallWarning` naming where the glass walls are (the first four)."""
    import warnings

    where = "; ".join(f"({a[0]:.1f}, {a[1]:.1f})-({b[0]:.1f}, {b[1]:.1f}) m" for a, b in segments[:4])
    more = f" and {len(segments) - 4} more" if len(segments) > 4 else ""
    warnings.warn(GlassWallWarning(
        f"{len(segments)} wall(s) seen above door height but not in the obstacle band (glass?) kept as "
        f"walls: {where}{more}"), stacklevel=stacklevel)


def close_glass(traversable: np.ndarray, glass: GlassWalls, *, warn: bool = True) -> np.ndarray:
    """``traversable`` with the glass walls blocked (a copy), warning once where they are."""
    if not glass.segments:
        return traversable
    if warn:
        warn_glass(glass.segments, stacklevel=4)
    return traversable & ~glass.cells

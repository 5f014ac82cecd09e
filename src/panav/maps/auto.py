"""``--rooms auto``: rooms and corridors of an unlabelled scan, found on its own maps.

One pass builds the maps of the whole cloud as a single room; :mod:`.segment` splits
its free space; a point on a labelled cell joins that region, and the others are
divided among the traced polygons as a hand-drawn rooms file would divide them
(:func:`panav.ingest.split_scene`), so that ``build --rooms MAP/rooms.yaml`` reproduces
the same rooms (up to the polygons' simplification, one segmentation cell).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import EmptyDataError, PanavWarning, RoomsNotFoundError
from ..ingest.scan import RoomPolygon, merge_rooms, split_scene
from ..ingest.scene import Scene
from .metric import MetricMaps, build_maps
from .segment import Segmentation, overhead_map, segment_free_space
from .segment import resolution_default as seg_default

sparse_share = 0.1  # unseen cells next to the free space, per free cell, above which the scan is too sparse


class SparseScanWarning(PanavWarning):
    """The scan's points are too far apart for the map's resolution: its floor is speckled with unseen cells."""


def _check_density(maps: MetricMaps, whole: Scene, seg_resolution_m) -> str | None:
    """Warn when the free space is riddled with unseen cells (a scan too sparse for the cell size);
    returns the advice (None when the density is fine).

    The advice: a cell side of at least the floor points' mean spacing
    (sqrt(free area / floor points)), from 5, 10, 20 or 50 cm.
    """
    import warnings

    from scipy import ndimage

    t = maps.traversable
    holes = ndimage.binary_dilation(t) & ~t & np.isnan(maps.height)
    share = float(holes.sum()) / max(1, int(t.sum()))
    if share <= sparse_share:
        return None
    res = maps.grid.resolution
    z = whole.rooms[0].points[:, 2]
    n_floor = int(np.count_nonzero(np.abs(z - maps.floor_z) < maps.params.floor_band_m))
    spacing = float(np.sqrt(t.sum() * res * res / max(1, n_floor)))
    want = max(res * 1.5, spacing)
    coarser = next((r for r in (0.05, 0.1, 0.2, 0.5) if r >= want), 0.5)
    # the segmentation's default cell follows --resolution (BuildOptions.resolved): name it only when one was given
    given = seg_resolution_m is not None and seg_resolution_m != seg_default
    seg = f" --seg-resolution {coarser:g}" if given and seg_resolution_m < coarser else ""
    advice = f"try --resolution {coarser:g}{seg} (floor points about {spacing * 100:.0f} cm apart)"
    warnings.warn(SparseScanWarning(
        f"the scan is sparse for --resolution {res:g} m: {share:.0%} as many unseen cells as free ones line "
        f"the free space, so walls and doors may be lost; {advice}"), stacklevel=3)
    return advice


@dataclass(frozen=True)
class AutoRooms:
    """The outcome of :func:`auto_rooms`.

    Attributes
    ----------
    scene : Scene
        The points split into the found rooms.
    segmentation : Segmentation
        Regions and passages on the first pass's grid (map frame).
    polygons : list of RoomPolygon
        The regions' outlines in the scan's frame [m] (map frame + ``scene.offset_m``).
    first_pass : MetricMaps
        The maps of the unsegmented cloud.
    glass : GlassWalls or None
        Glass walls closed before the segmentation (:func:`panav.maps.glass.find_glass_walls`).
    """

    scene: Scene
    segmentation: Segmentation
    polygons: list[RoomPolygon]
    first_pass: MetricMaps
    glass: object | None = None


def auto_rooms(scene: Scene, *, map_options: dict | None = None, segment_options: dict | None = None,
               tolerance_m: float = 0.25, progress=None, glass: bool = True) -> AutoRooms:
    """Find the rooms and corridor segments of ``scene`` (whatever rooms it has).

    Parameters
    ----------
    scene : Scene
    map_options : dict, optional, keyword-only
        Keywords of :func:`panav.maps.build_maps` (resolution, bands, ...).
    segment_options : dict, optional, keyword-only
        Keywords of :func:`panav.maps.segment_free_space`.
    tolerance_m : float, keyword-only
        Points this close [m] to a polygon join it (wall points, see
        :func:`panav.ingest.assign_rooms`).
    glass : bool, keyword-only
        Keep glass partitions as walls (:func:`panav.maps.glass.find_glass_walls`) before segmenting.

    Returns
    -------
    AutoRooms

    Warns
    -----
    SparseScanWarning
        The points are too far apart for the cell size (the advice names a coarser one).

    Raises
    ------
    RoomsNotFoundError
        No region large enough for a room (with the sparse-scan advice when it applies); it holds the maps
        looked at.
    """
    whole = merge_rooms(scene)
    maps = build_maps(whole, progress=progress, **(map_options or {}))
    if progress:
        progress("segment rooms", 0, 1)
    if maps.lidar is not None:  # a lidar map: the room space its walls enclose, furniture included but for its
        # thin straight runs that part spaces (a front's frame, a screen: panav.maps.lidar.partition_lines), never
        # freed as clutter; no lintel is seen by a sensor under door height, so openings are told from doors by their
        # width alone
        try:
            seg = segment_free_space(maps.lidar.room_space, grid=maps.grid, barriers=maps.lidar.partitions,
                                     **(segment_options or {}))
        except EmptyDataError as exc:
            raise _not_found(f"{exc.message} in the lidar map's enclosed floor", exc.hint, maps) from exc
        return _finish(scene, whole, maps, seg, None, tolerance_m)
    advice = _check_density(maps, whole, (segment_options or {}).get("resolution_m"))
    over = overhead_map(whole, maps.grid, maps.floor_z)
    trav = maps.traversable
    found_glass = None
    if glass:
        from .glass import band_map, close_glass, find_glass_walls, sill_band_m

        sill = band_map(whole, maps.grid, maps.floor_z, sill_band_m)
        found_glass = find_glass_walls(over, trav, grid=maps.grid, sill=sill)
        trav = close_glass(trav, found_glass, warn=False)
    try:
        seg = segment_free_space(trav, grid=maps.grid, overhead=over, unobserved=np.isnan(maps.height),
                                 **(segment_options or {}))
    except EmptyDataError as exc:
        if advice is None:
            raise _not_found(exc.message, exc.hint, maps) from exc
        raise _not_found(f"{exc.message}: the scan is too sparse for this resolution", advice, maps) from exc
    if progress:
        progress("segment rooms", 1, 1)
    return _finish(scene, whole, maps, seg, found_glass, tolerance_m)


def _not_found(message: str, hint: str | None, maps: MetricMaps) -> RoomsNotFoundError:
    err = RoomsNotFoundError(message, hint=hint)
    err.maps = maps
    return err


def _finish(scene: Scene, whole: Scene, maps: MetricMaps, seg: Segmentation, found_glass, tolerance_m: float):
    """The scene split into the segmentation's regions: a point on a labelled cell takes its region (vectorised),
    the rest (wall cores, outer faces) the polygon rule."""
    off = np.asarray(scene.offset_m[:2], np.float64)
    polys = [RoomPolygon(r.name, r.type, np.round(r.polygon_m + off, 3)) for r in seg.regions]
    pts = whole.rooms[0].points
    row, col = maps.grid.world_to_cell(pts[:, 0], pts[:, 1])
    ok = maps.grid.contains(row, col)
    known = np.full(len(pts), -1, np.int32)
    known[ok] = seg.labels[row[ok], col[ok]]
    split = split_scene(whole, polys, tolerance_m=tolerance_m, name=scene.name, known=known)
    return AutoRooms(split, seg, polys, maps, found_glass)

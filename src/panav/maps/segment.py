"""Automatic room and corridor segmentation of a traversability map (``--rooms auto``).

The method, in the family of the distance-transform segmentations of
ipa_room_segmentation (Bormann et al., ICRA 2016), on a coarse copy of the
traversability map (``resolution_m``, 5 cm):

1. **Clean.** Unobserved patches no longer than ``unseen_fill_m`` (a sparse scan's
   speckle; a wall's unseen core is longer) are free. Obstacles enclosed by free space and no longer than ``furniture_max_m``
   (clutter, columns, not a wall between two doors) count as free; free specks smaller than
   ``speck_max_m2`` are dropped.
2. **Depth.** D = Euclidean distance [m] from every free cell to the nearest obstacle.
3. **Cores.** The free space is thresholded at rising levels D > t, t = 0.25 m ...
   ``door_width_max_m`` / 2 in 5 cm steps. A door of width w is where a room's core
   comes apart from the corridor's (at t = w / 2). Each maximal core that never splits
   again into two significant parts (>= ``min_core_m2``) before the top level becomes
   the seed of one region, taken at the lowest level at which it stands alone.
4. **Flooding.** Seeds grow over the free space deepest first (a marker watershed on
   -D, compiled), so neighbouring regions meet in the doorway between them.
5. **Merging.** Two regions that meet over an opening wider than ``door_width_max_m``
   (an alcove, an open-plan corner, a corridor broken by clutter) become one; so do two
   that meet only through gaps with no wall over them: a door has a lintel, seen in the
   cloud's points between ``door_top_m`` and the ceiling (``overhead``), while the gaps
   either side of a free-standing cabinet do not. Without a ceiling in the scan, no
   lintel can be seen: then enclosed obstacles up to ``cabinet_max_m`` long count as
   free space in step 1 instead (a longer cabinet can split a room; two doors less than
   that apart join their room to the corridor); regions
   under ``min_region_m2`` join the neighbour they share most boundary with.
   On a robot's 2-D map (``wall_gaps``), which shows no lintel, a room open to a region
   through the gap thin walls leave (a cubicle's mouth, a room open to the corridor, an alcove
   between two walls) is cut off along a straight line from a wall's tip. A tip is the end of a
   wall at most ``wall_tip_thick_max_m`` thick that runs ``wall_tip_min_m`` on behind it. From
   each, rays fan out ``tip_fan_deg`` either side of the wall's axis to the first obstacle; a ray
   that is the shortest of its neighbours is a cut when it ends on another wall's tip within
   ``tip_gap_max_m`` and runs within ``cut_axis_deg`` of the building's axes (or along its own
   wall), or when it goes on along its wall's line (within ``wall_line_deg``) to a wall across it
   within ``wall_gap_max_m`` (not a blob of clutter). A cut is taken, smallest room first, when
   the part it closes off is a dead end (it touches no other region) of at least
   ``tip_room_min_m2`` that reaches ``tip_room_depth`` x the cut's length behind it.
6. **Corridors.** A region is a hallway when it is narrow (width, 2 x the 95th
   percentile of D, at most ``hall_width_max_m``), long (area / width^2 >=
   ``hall_elongation``) and joins at least two others; so is a region of any shape that is
   the only way into ``hub_rooms_min`` rooms or more, or opens onto ``hub_degree_min``
   regions or more (a corridor joined to a hall, an open-plan floor: where people walk;
   one wider than ``hall_width_max_m`` is kept whole). Hallways are split into
   segments, as S3DIS does, at junctions and corners: every hallway cell is an arm
   cell of the building's first or second axis (by its longer free run along the axes,
   inside its region; the axes are the peak of the free space's edge orientations, so a
   scan turned in its frame is handled) or a junction cell (both runs longer than
   ``junction_factor`` x the corridor's width). Connected arm pieces are segments;
   junction squares and pieces under ``hall_segment_min_m2`` join their neighbour;
   arms longer than ``hall_segment_max_m`` are cut across into about equal segments,
   each cut ``cut_clearance_m`` clear of any doorway (so that a room's door opens onto
   one segment, and a loop of corridors offers two ways round).
   On a 2-D map (``unobserved`` given), free space joined by no passage to the floor the
   robot walked whose cells lie next to unknown ones for ``spray_unknown_share`` or more
   (laser spray: rays fanned through a wall's gaps into unknown space) is no region.
7. **Types.** Every other region is a ``room``, or ``storage`` when smaller than
   ``storage_max_m2``. Names follow S3DIS (``hallway_3``, ``room_7``), numbered in
   reading order (north to south, west to east).
8. **Outlines.** Regions grow ``grow_m`` into the walls (half a thin wall) and are
   traced into polygons (contourpy, simplified to ``resolution_m``), in the map frame.

Failure modes: double doors and openings wider than ``door_width_max_m`` join the
rooms on both sides (on 2-D maps, unless thin walls' tips line the opening up: a room open
through a gap wider than ``tip_gap_max_m``, or one that also opens onto a second region, stays
joined), and so does a door that reaches the ceiling (no lintel); rooms
narrower than 0.5 m vanish; corridors at an angle to the building's main axes (a
diagonal wing) are split by runs along the main axes, which over-splits them;
a long narrow room (a 1.5 x 6 m storeroom with two doors) may be typed hallway. See
the README's segmentation benchmark for how often these happen on synthetic floors.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import EmptyDataError
from .._lazy import lazy_module

ndimage = lazy_module("scipy.ndimage")  # imported on first use (panav info and --help never pay for it)
_kernels = lazy_module(__package__ + "._kernels")  # numba-compiled; imported on first use
from .grid import Grid, edge_labels, height_bulk, label_extents

resolution_default = 0.05  # [m] cell side of the segmentation
door_width_max_default = 1.3  # [m] passages up to this wide are doors; wider openings join regions
door_width_min = 0.5  # [m] passages narrower than this are ignored (the lowest core level is half of it)
level_step = 0.05  # [m] between core levels
min_core_m2 = 0.5  # [m2] a core smaller than this is noise, not a room
min_region_default = 1.0  # [m2] smaller regions join a neighbour
furniture_max_m = 0.6  # [m] enclosed obstacles no longer than this count as free space (not a wall between doors)
cabinet_max_m = 1.2  # [m] the same when the scan shows no ceiling (no lintels tell doors from gaps round furniture)
stair_step_max_m = 0.5  # [m] a straight one-cell piece along the grid longer than this is a stub, not a step of a
                        # wall drawn at an angle
speck_max_m2 = 0.25  # [m2] free specks up to this size are dropped
grow_m = 0.1  # [m] regions grow this far into walls before they are traced
hall_width_max_default = 3.0  # [m] widest corridor
hall_elongation_default = 3.0  # area / width^2 of a corridor, at least
type_width_band = 0.25  # a region within this share of the width limit of it is near the corridor rule ...
type_elongation_band = 0.5  # ... within this share of the elongation limit ...
type_uncertain_below = 0.5  # ... and a type whose confidence is under this is reported uncertain
hall_segment_min_m2 = 2.0  # [m2] smaller corridor pieces join a neighbour
hall_segment_max_m = 10.0  # [m] longer corridor arms are cut into segments (S3DIS-like), clear of doors
cut_clearance_m = 0.5  # [m] a cut keeps this far from any doorway onto the arm
axis_tolerance_deg = 1.0  # [deg] a building turned less than this from the grid is taken as aligned
junction_factor = 1.5  # a corridor cell with both free runs longer than this x the corridor's width is a junction
storage_max_m2 = 4.0  # [m2] rooms smaller than this are typed storage
hub_rooms_min = 3  # a region that is the only way into this many rooms or more is a hallway (a corridor joined to a hall)
hub_degree_min = 6  # ... and so is one that opens onto this many regions or more (no office has that many doors)
spray_unknown_share = 0.4  # free space joined by no passage to the floor, this share of its cells next to unknown ones,
                           # is laser spray: thin rays (a room behind a closed door, or one the map leaves open onto
                           # unknown space, is a solid patch)
min_passage_m = 0.3  # [m] shortest shared boundary that counts as a passage
lintel_share = 0.5  # a passage is a door when structure overhead (a lintel) covers this share of its boundary
lintel_reach_m = 0.1  # [m] a boundary cell this close to overhead structure is under a lintel
wall_tip_min_m = 0.5  # [m] a wall's tip is told in a disc of this radius round it (the wall runs this far behind) ...
wall_tip_thick_max_m = 0.35  # [m] ... where the wall is at most this thick
tip_offset_min = 0.4  # ... and its cells' centroid lies this x the radius behind the tip (0.5 for a straight end)
tip_near_m = 0.15  # [m] a cut ending this close to a wall's tip ends on the tip
tip_gap_max_m = 4.5  # [m] the longest cut between two walls' tips (2-D maps: a room's open front, an alcove)
wall_gap_max_m = 4.5  # [m] the longest cut from a wall's tip straight on along its line to a wall across it
wall_line_deg = 20.0  # [deg] ... within this of the wall's axis
cut_axis_deg = 25.0  # [deg] a cut between two tips runs within this of the building's axes, or along its wall
tip_fan_deg = 135.0  # [deg] rays from a tip fan out this far either side of the wall's axis ...
tip_ray_step_deg = 4.0  # [deg] ... this far apart
tip_room_min_m2 = 2.0  # [m2] a part a cut closes off is a room of its own from this size ...
tip_room_depth = 0.75  # ... and when it reaches at least this x the cut's length away from the cut (not a strip)
NO_REGION = -1  #: label of a cell in no region

HALLWAY, ROOM, STORAGE = "hallway", "room", "storage"


@dataclass(frozen=True)
class Region:
    """One segmented region.

    Attributes
    ----------
    name, type : str
        S3DIS-style name (``hallway_3``) and type (``hallway``, ``room`` or ``storage``).
    area_m2 : float
        Free area [m2].
    width_m : float
        Typical width [m]: twice the 95th percentile of the distance to the walls.
    center_m : tuple of float
        (x, y) [m] map frame: centroid of its cells.
    polygon_m : ndarray of float64, shape (K, 2)
        Outline (x, y) [m] map frame, open ring.
    corridor : str
        For a hallway segment, the corridor it is a segment of (``corridor_1``): the connected
        corridor region before it was split at junctions and every ``hall_segment_max_m``, as
        hand-drawn ground truths (ipa's) draw a corridor; empty for rooms.
    type_confidence : float
        How clearly its region met or missed the corridor rules, 0-1 (:func:`type_confidence`): under
        :data:`type_uncertain_below` the type may be wrong either way, and ``type_doubt`` says why.
    type_doubt : str
        The rule it nearly met or nearly missed (``width 2.8 m, near the 3.0 m corridor limit``); empty when sure.
    """

    name: str
    type: str
    area_m2: float
    width_m: float
    center_m: tuple[float, float]
    polygon_m: np.ndarray
    corridor: str = ""
    type_confidence: float = 1.0
    type_doubt: str = ""

    @property
    def type_uncertain(self) -> bool:
        return self.type_confidence < type_uncertain_below


@dataclass(frozen=True)
class Passage:
    """Where two regions meet.

    Attributes
    ----------
    a, b : str
        Region names, a < b.
    kind : str
        'door' (a room and a hallway, or two rooms) or 'junction' (two hallways).
    center_m : tuple of float
        (x, y) [m] map frame: the middle of the shared boundary.
    width_m : float
        Width of the passage [m] (twice the largest distance to the walls on the boundary).
    """

    a: str
    b: str
    kind: str
    center_m: tuple[float, float]
    width_m: float


@dataclass(frozen=True)
class Segmentation:
    """Regions and passages of a traversability map.

    Attributes
    ----------
    grid : Grid
        The map grid the labels are on.
    labels : ndarray of int32, shape (H, W)
        Region index per cell (into ``regions``), :data:`NO_REGION` for none; regions
        reach ``grow_m`` into the walls.
    regions : tuple of Region
    passages : tuple of Passage
    """

    grid: Grid
    labels: np.ndarray
    regions: tuple[Region, ...]
    passages: tuple[Passage, ...]


# --------------------------------------------------------------------------- helpers


def _blocks(mask: np.ndarray, k: int) -> np.ndarray:
    """``mask`` (H, W) as k x k blocks, shape (ceil(H/k), k, ceil(W/k), k); cells past the edge are False."""
    H, W = mask.shape
    Hc, Wc = -(-H // k), -(-W // k)
    pad = np.zeros((Hc * k, Wc * k), bool)
    pad[:H, :W] = mask
    return pad.reshape(Hc, k, Wc, k)


def _downsample(free: np.ndarray, k: int) -> np.ndarray:
    """Free where at least half of each k x k block is free (blocks past the edge count as blocked)."""
    return _blocks(free, k).mean(axis=(1, 3)) >= 0.5


def _downsample_any(mask: np.ndarray, k: int) -> np.ndarray:
    """Set where any cell of each k x k block is set."""
    return _blocks(mask, k).any(axis=(1, 3))


def _clean(free: np.ndarray, res: float, longest_m: float, barriers: np.ndarray | None = None) -> np.ndarray:
    cell_m2 = res * res
    obst, n = ndimage.label(~free)
    border = edge_labels(obst)
    if barriers is not None and barriers.any():  # obstacles that hold a barrier's cells are never clutter
        border = np.union1d(border, obst[barriers])
    _, _, _, box = _kernels.room_stats((obst - 1).astype(np.int32), n)
    rows, cols = box[:, 1] - box[:, 0] + 1, box[:, 3] - box[:, 2] + 1
    long_side = np.concatenate([[0], np.maximum(rows, cols)])  # [cells] per obstacle 0..n
    short_side = np.concatenate([[0], np.minimum(rows, cols)])
    small = long_side * res <= longest_m
    small[0] = False
    small[border] = False
    # a wall drawn one cell thick at an angle is a chain of pieces that touch at their corners (the free space is
    # flooded 4-connected, so it does part rooms), each small enough to pass for clutter: its steps (thin, no cell
    # inside them, short) chained 8-connected with each other or with a wall are measured whole; a blob of clutter
    # (thick) or a stub of wall (long) stays what it was even where it touches a wall at a corner
    depth = np.asarray(ndimage.maximum(ndimage.distance_transform_cdt(~free, metric="taxicab"), obst,
                                       np.arange(n + 1)))
    stub = (short_side == 1) & (long_side * res > stair_step_max_m)  # a straight stub along the grid: no step
    thin = small & (depth <= 1) & ~stub
    chain, m = ndimage.label((~free) & (~small | thin)[obst], structure=np.ones((3, 3), bool))
    if m:
        whole = np.concatenate([[False], label_extents(chain, m) * res > longest_m])
        small_cells = small[obst] & ~(thin[obst] & whole[chain])
    else:
        small_cells = small[obst]
    free = free | small_cells
    lab, n = ndimage.label(free)
    size = np.bincount(lab.ravel(), minlength=n + 1) * cell_m2
    keep = size > speck_max_m2
    keep[0] = False
    return keep[lab]


def _seeds(depth: np.ndarray, levels: np.ndarray, cell_m2: float) -> np.ndarray:
    """Seed labels (int32, 0 none): maximal cores that never split again below the top level."""
    labs, sig, parents = [], [], []
    for i, t in enumerate(levels):  # loop over levels (a handful), vectorised over cells
        lab, n = ndimage.label(depth > t)
        area = np.bincount(lab.ravel(), minlength=n + 1) * cell_m2
        s = area >= min_core_m2
        s[0] = False
        labs.append(lab)
        sig.append(s)
        if i:
            par = np.zeros(n + 1, np.int64)
            m = lab > 0
            par[lab[m]] = labs[i - 1][m]  # a core lies inside one core of the level below
            parents.append(par)
    children: list[dict[int, list[int]]] = []
    for i in range(len(levels) - 1):
        kids: dict[int, list[int]] = {}
        for j in np.flatnonzero(sig[i + 1]):
            kids.setdefault(int(parents[i][j]), []).append(int(j))
        children.append(kids)

    def seeds_of(i: int, j: int) -> list[tuple[int, int]]:
        if i == len(levels) - 1:
            return [(i, j)]
        kids = children[i].get(j, [])
        if len(kids) == 1:
            sub = seeds_of(i + 1, kids[0])
            return [(i, j)] if len(sub) == 1 else sub
        if not kids:
            return [(i, j)]
        return [s for k in kids for s in seeds_of(i + 1, k)]

    found = [s for j in np.flatnonzero(sig[0]) for s in seeds_of(0, int(j))]
    markers = np.zeros(depth.shape, np.int32)
    for i in range(len(levels)):  # seeds of different levels never overlap
        table = np.zeros(len(sig[i]), np.int32)
        for n, (li, j) in enumerate(found):
            if li == i:
                table[j] = n + 1
        if table.any():
            markers += table[labs[i]]
    return markers


def _boundary_cells(labels: np.ndarray, depth: np.ndarray, extra: np.ndarray | None = None):
    """Every 4-neighbour pair of cells with different labels (both > 0), sorted by label pair: key (a << 32 | b,
    a < b), row and column [cells] midway between the two, the smaller depth of the two, and (with ``extra``)
    whether ``extra`` is set on either side."""
    keys, rows, cols, ds, ex = [], [], [], [], []
    for (dr, dc) in ((0, 1), (1, 0)):  # east and south neighbours cover every pair once
        H, W = labels.shape
        a, b = labels[:H - dr, :W - dc], labels[dr:, dc:]
        m = (a > 0) & (b > 0) & (a != b)
        r, c = np.nonzero(m)
        lo, hi = np.minimum(a[m], b[m]).astype(np.int64), np.maximum(a[m], b[m]).astype(np.int64)
        keys.append((lo << 32) | hi)
        rows.append(r + 0.5 * dr)
        cols.append(c + 0.5 * dc)
        ds.append(np.minimum(depth[:H - dr, :W - dc][m], depth[dr:, dc:][m]))
        if extra is not None:
            ex.append(extra[:H - dr, :W - dc][m] | extra[dr:, dc:][m])
    key, rows, cols, ds = (np.concatenate(v) for v in (keys, rows, cols, ds))
    order = np.argsort(key, kind="stable")
    return key[order], rows[order], cols[order], ds[order], (np.concatenate(ex)[order] if extra is not None else None)


def _pairs(labels: np.ndarray, depth: np.ndarray, extra: np.ndarray | None = None):
    """Adjacent label pairs (a < b) with their boundary cell count and deepest boundary D (and, with ``extra``,
    the share of the boundary where ``extra`` is set on either side)."""
    key, _, _, ds, ex = _boundary_cells(labels, depth, extra)
    uniq, inv = np.unique(key, return_inverse=True)
    count = np.bincount(inv, minlength=len(uniq)).astype(np.float64)
    dmax = np.zeros(len(uniq))
    np.maximum.at(dmax, inv, ds)
    out = (np.column_stack([uniq >> 32, uniq & 0xFFFFFFFF]), count, dmax)
    return out + ((np.bincount(inv, ex, minlength=len(uniq)) / np.maximum(count, 1),) if extra is not None else ())


def _boundary_pieces(labels: np.ndarray, depth: np.ndarray):
    """Connected pieces of the boundary between each pair of labels (two doors of one room
    onto one corridor are two pieces): yields ((a, b), rows, cols, depth) per piece."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    key, rows, cols, ds, _ = _boundary_cells(labels, depth)
    uniq, start = np.unique(key, return_index=True)
    stop = np.append(start[1:], len(key))
    for u, i0, i1 in zip(uniq.tolist(), start.tolist(), stop.tolist()):  # loop over label pairs
        pts = np.column_stack([rows[i0:i1], cols[i0:i1]])
        pr = cKDTree(pts).query_pairs(1.5, output_type="ndarray")
        n = len(pts)
        g = coo_matrix((np.ones(len(pr)), (pr[:, 0], pr[:, 1])), shape=(n, n)) if len(pr) else coo_matrix((n, n))
        _, comp = connected_components(g, directed=False)
        for c in range(int(comp.max()) + 1):
            sel = comp == c
            yield (u >> 32, u & 0xFFFFFFFF), pts[sel, 0], pts[sel, 1], ds[i0:i1][sel]


class _Union:
    def __init__(self, n: int):
        self.p = list(range(n))

    def find(self, a: int) -> int:
        while self.p[a] != a:
            self.p[a] = self.p[self.p[a]]
            a = self.p[a]
        return a

    def join(self, a: int, b: int) -> None:
        a, b = self.find(a), self.find(b)
        if a != b:
            self.p[max(a, b)] = min(a, b)

    def table(self) -> np.ndarray:
        roots = np.array([self.find(i) for i in range(len(self.p))])
        _, dense = np.unique(roots, return_inverse=True)
        out = dense.astype(np.int32)
        return out - out[0]  # label 0 (none) stays 0


def _best_neighbours(pairs: np.ndarray, count: np.ndarray, may_join=None) -> dict[int, int]:
    """Label -> the neighbour it shares most boundary with (``may_join(x, y)``: whether x may join y)."""
    best: dict[int, tuple[float, int]] = {}
    for (a, b), c in zip(pairs.tolist(), count.tolist()):  # loop over neighbouring pairs
        for x, y in ((a, b), (b, a)):
            if (may_join is None or may_join(x, y)) and c > best.get(x, (0.0, 0))[0]:
                best[x] = (c, y)
    return {x: y for x, (_, y) in best.items()}


def _merge_small(labels: np.ndarray, depth: np.ndarray, min_cells: float) -> np.ndarray:
    """Join every label with fewer than ``min_cells`` cells to the neighbour it shares most boundary with."""
    for _ in range(8):  # a few rounds: a merged region may still be small
        n = int(labels.max())
        size = np.bincount(labels.ravel(), minlength=n + 1)
        small = np.flatnonzero((size < min_cells) & (np.arange(n + 1) > 0))
        if small.size == 0:
            break
        best = _best_neighbours(*_pairs(labels, depth)[:2])
        u = _Union(n + 1)
        changed = False
        for s in sorted(small.tolist(), key=lambda s: size[s]):
            if s in best:
                u.join(s, best[s])
                changed = True
        if not changed:
            break
        labels = u.table()[labels]
    return labels


def _convolve_same(image: np.ndarray, kernels: tuple[np.ndarray, ...]) -> list[np.ndarray]:
    """``image`` convolved with each of ``kernels`` (odd, square, all one size), the output the image's shape (scipy's
    ``fftconvolve(mode="same")``): one forward transform of the image for all the kernels, by ``scipy.fft`` (scipy.signal
    would import scipy.stats, a second per process, for this one call)."""
    from scipy import fft

    H, W = image.shape
    k = kernels[0].shape[0]
    shape = (fft.next_fast_len(H + k - 1, real=True), fft.next_fast_len(W + k - 1, real=True))
    F = fft.rfft2(image, shape)
    h = k // 2
    return [fft.irfft2(F * fft.rfft2(kern, shape), shape)[h:h + H, h:h + W] for kern in kernels]


def _wall_tips(free: np.ndarray, res: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The tips of thin walls: obstacle cells on the free space's edge where a wall at most
    ``wall_tip_thick_max_m`` thick ends, told in a disc of radius ``wall_tip_min_m`` round each cell: few obstacle
    cells, no thick core, their centroid off the cell by ``tip_offset_min`` x the radius, and the wall running on
    behind the cell along its axis for the radius. A box's corner has a thick core, a wall's side or a T-junction a
    near centroid, the corner of two walls free space behind it (diagonally).

    Returns
    -------
    tips : ndarray of int64, shape (T, 2)
        (row, col) of one cell per tip (the one furthest from its disc's centroid).
    axis : ndarray of float64, shape (T, 2)
        Unit (drow, dcol): the wall's axis at the tip (the principal axis of the disc's obstacle cells), pointing out
        of the wall into the free space.
    near : ndarray of bool, shape (H, W)
        Cells within ``tip_near_m`` of a tip-like cell: a cut that ends there ends on a wall's tip.
    """
    occ = ~free
    H, W = occ.shape
    R = max(2, int(round(wall_tip_min_m / res)))
    thick = wall_tip_thick_max_m / res
    yy, xx = np.mgrid[-R:R + 1, -R:R + 1]
    disc = xx * xx + yy * yy <= R * R
    o32, d32 = occ.astype(np.float32), disc.astype(np.float32)
    # the disc's count, and the centroid's offset [cells] from each cell (odd kernels: convolving is minus correlating)
    # (sums of whole numbers: rounded, so that the transform's rounding never moves a cell across a threshold)
    count, sy, sx = (np.rint(a) for a in _convolve_same(o32, (d32, d32 * yy, d32 * xx)))
    with np.errstate(invalid="ignore", divide="ignore"):
        off_grid = np.hypot(sy, sx) / count
    # no thick core within the disc: the nearest obstacle cell deeper than a thin wall's middle is further than R
    deep = ndimage.distance_transform_edt(occ) > thick / 2 + 1
    thin = ndimage.distance_transform_edt(~deep) > R if deep.any() else np.ones(occ.shape, bool)
    edge = occ & ndimage.binary_dilation(free, structure=np.ones((3, 3), bool))
    cand = edge & (count <= 1.2 * R * thick) & (count >= 0.5 * R) & thin & (off_grid >= tip_offset_min * R - 0.5)
    cr, cc = np.nonzero(cand)
    dy, dx = yy[disc], xx[disc]  # (K,) the disc's offsets
    rr, cl = cr[:, None] + dy[None, :], cc[:, None] + dx[None, :]  # (N, K)
    inside = (rr >= 0) & (rr < H) & (cl >= 0) & (cl < W)
    o = np.zeros(rr.shape, bool)
    o[inside] = occ[rr[inside], cl[inside]]
    n = np.maximum(o.sum(axis=1), 1)
    my, mx = (o * dy).sum(axis=1) / n, (o * dx).sum(axis=1) / n  # centroid offset [cells]
    off = np.hypot(my, mx)
    syy = (o * dy * dy).sum(axis=1) / n - my * my
    sxx = (o * dx * dx).sum(axis=1) / n - mx * mx
    sxy = (o * dy * dx).sum(axis=1) / n - my * mx
    ang = 0.5 * np.arctan2(2 * sxy, sxx - syy)  # the principal axis (of the 2x2 covariance), from the col axis
    ay, ax = np.sin(ang), np.cos(ang)
    flip = ay * my + ax * mx > 0  # point away from the wall's cells
    ay, ax = np.where(flip, -ay, ay), np.where(flip, -ax, ax)
    keep = off >= tip_offset_min * R
    # the wall runs on behind its tip, along its axis (a corner of two walls has free space behind it, diagonally)
    back = np.arange(1, R + 1)
    br = np.rint(cr[:, None] - ay[:, None] * back).astype(np.int64)
    bc = np.rint(cc[:, None] - ax[:, None] * back).astype(np.int64)
    ob = np.ones(br.shape, bool)
    inmap = (br >= 0) & (br < H) & (bc >= 0) & (bc < W)
    ob[inmap] = occ[br[inmap], bc[inmap]]
    keep &= ob.mean(axis=1) >= 0.8
    tipmask = np.zeros(occ.shape, bool)
    tipmask[cr[keep], cc[keep]] = True
    near = ndimage.binary_dilation(tipmask, iterations=max(1, int(round(tip_near_m / res))))
    lab, k = ndimage.label(tipmask, structure=np.ones((3, 3), bool))
    if k == 0:
        return np.zeros((0, 2), np.int64), np.zeros((0, 2)), near
    which = lab[cr[keep], cc[keep]]
    order = np.lexsort((-off[keep], which))  # per tip, its cell furthest from the centroid first
    first = order[np.r_[True, which[order][1:] != which[order][:-1]]]
    tips = np.column_stack([cr[keep][first], cc[keep][first]]).astype(np.int64)
    axis = np.column_stack([ay[keep][first], ax[keep][first]])
    return tips, axis, near


def _tip_cuts(free: np.ndarray, res: float) -> list[tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """Straight cuts that close the openings thin walls leave, on a robot's 2-D map: from each wall's tip
    (:func:`_wall_tips`), rays fanned ``tip_fan_deg`` either side of the wall's axis run through the free space to
    the first obstacle. A ray is a cut when it is the shortest of its neighbours (it ends on a corner, a tip or the
    foot of a wall) and either ends on another wall's tip within ``tip_gap_max_m``, running within
    ``cut_axis_deg`` of the building's axes (an opening between two walls' ends), or goes on along its wall's line
    (within ``wall_line_deg``) to a wall across it within ``wall_gap_max_m`` (a partition's open end; obstacle for
    ``wall_tip_min_m`` either side of where it ends, so not a blob of clutter). A ray across a room to a wall's side
    is no cut.

    Returns
    -------
    list of (length, rows, cols, tip, normal)
        Shortest first: the cut's length [cells], its free cells (int64 (L,) each: an 8-connected line, which
        blocks 4-connected paths), the tip (row, col) it starts at and the unit normal (drow, dcol) to the cut.
    """
    tips, axis, near = _wall_tips(free, res)
    if len(tips) == 0:
        return []
    H, W = free.shape
    occ = ~free
    reach = max(wall_gap_max_m, tip_gap_max_m) / res
    fan = np.deg2rad(np.arange(-tip_fan_deg, tip_fan_deg + 1e-9, tip_ray_step_deg))  # (A,)
    along = np.abs(fan)[None, :] <= np.deg2rad(wall_line_deg)
    steps = np.arange(1.0, reach + 1.0, 0.5)  # half a cell: consecutive samples are 8-neighbours
    K = max(2, int(round(wall_tip_min_m / res)))
    side = np.arange(-K, K + 1)
    axis_rad = _dominant_angle(free)
    cuts = []
    for lo in range(0, len(tips), 128):  # tips in blocks: the rays' samples, (T, A, S), stay tens of MB
        tp = tips[lo:lo + 128]
        theta = np.arctan2(axis[lo:lo + 128, 0], axis[lo:lo + 128, 1])[:, None] + fan[None, :]  # (T, A)
        ri = np.rint(tp[:, 0, None, None] + np.sin(theta)[:, :, None] * steps).astype(np.int64)  # (T, A, S)
        ci = np.rint(tp[:, 1, None, None] + np.cos(theta)[:, :, None] * steps).astype(np.int64)
        inside = (ri >= 0) & (ri < H) & (ci >= 0) & (ci < W)
        f = np.zeros(ri.shape, bool)
        f[inside] = free[ri[inside], ci[inside]]
        hit = (np.cumsum(f, axis=2) > 0) & ~f & inside  # an obstacle after the ray has left its own wall
        first = hit.argmax(axis=2)
        dist = np.where(hit.any(axis=2), steps[first], np.inf)  # (T, A) [cells]
        pad = np.pad(dist, ((0, 0), (1, 1)), constant_values=np.inf)
        t_idx, a_idx = np.indices(dist.shape)
        end_r, end_c = ri[t_idx, a_idx, first], ci[t_idx, a_idx, first]
        on_tip = near[np.clip(end_r, 0, H - 1), np.clip(end_c, 0, W - 1)]
        wall = np.zeros(dist.shape)  # the share of obstacle either side of the end, along the cut's normal
        for deeper in (0.0, 1.0):  # at the end's depth, or a cell further in (a one-cell wall's rounding)
            sr = np.rint((end_r + deeper * np.sin(theta))[..., None]
                         + np.cos(theta)[..., None] * side).astype(np.int64)  # (T, A, 2K + 1)
            sc = np.rint((end_c + deeper * np.cos(theta))[..., None]
                         - np.sin(theta)[..., None] * side).astype(np.int64)
            o = np.ones(sr.shape, bool)  # off the map counts as wall
            inmap = (sr >= 0) & (sr < H) & (sc >= 0) & (sc < W)
            o[inmap] = occ[sr[inmap], sc[inmap]]
            wall = np.maximum(wall, o.mean(axis=2))
        dev = np.mod(theta - axis_rad, np.pi / 2)
        dev = np.minimum(dev, np.pi / 2 - dev)  # off the building's nearest axis [rad]
        ok = (np.isfinite(dist) & (dist <= pad[:, :-2]) & (dist <= pad[:, 2:]) & (dist * res >= door_width_min)
              & ((on_tip & (dist * res <= tip_gap_max_m) & ((dev <= np.deg2rad(cut_axis_deg)) | along))
                 | (along & (wall >= 0.8) & (dist * res <= wall_gap_max_m))))
        ok &= ~(np.pad(ok, ((0, 0), (1, 0)))[:, :-1] & (pad[:, :-2] == dist))  # one ray of a plateau of equal ones
        for t, a in zip(*np.nonzero(ok)):  # loop over the cuts (tens to hundreds)
            n = first[t, a]
            keep = f[t, a, :n]
            th = theta[t, a]
            cuts.append((float(dist[t, a]), ri[t, a, :n][keep], ci[t, a, :n][keep], tp[t],
                         np.array([np.cos(th), -np.sin(th)])))
    cuts.sort(key=lambda c: c[0])
    return cuts


def _close_wall_gaps(labels: np.ndarray, free: np.ndarray, res: float) -> np.ndarray:
    """Split off the rooms that open onto a region through a gap thin walls leave (a cubicle's front, a room open
    to the corridor, an alcove between two walls). A cut of :func:`_tip_cuts` inside one region is taken when a
    part it closes off is a dead end (it touches no other region) of at least ``tip_room_min_m2`` that reaches
    ``tip_room_depth`` x the cut's length away from it; the cut's cells stay with the other part. The cuts are
    tried smallest room first (so a cut across a corridor's end, behind which rooms open, finds those rooms split
    off already and is no dead end)."""
    cuts = _tip_cuts(free, res)
    if not cuts:
        return labels
    labels = labels.copy()
    min_cells = tip_room_min_m2 / (res * res)
    cross = ndimage.generate_binary_structure(2, 1)
    H, W = labels.shape
    boxes = {}  # each region's bounding box, grown by a cell (a superset once parts are split off it)
    for j, b in enumerate(ndimage.find_objects(labels), start=1):
        if b is not None:
            boxes[j] = (slice(max(0, b[0].start - 1), min(H, b[0].stop + 1)),
                        slice(max(0, b[1].start - 1), min(W, b[1].stop + 1)))

    def room_behind(cut):
        """(the cut's region, its box, the room's cells in the box) of the room the cut closes off, or None."""
        length, cr, cc, tip, normal = cut
        under = labels[cr, cc]
        under = under[under > 0]
        if under.size == 0:
            return None
        L = int(np.bincount(under).argmax())
        box = boxes[L]
        sub = labels[box]
        r0, c0 = box[0].start, box[1].start
        inbox = (cr >= r0) & (cr < box[0].stop) & (cc >= c0) & (cc < box[1].stop)
        cut_here = np.zeros(sub.shape, bool)
        cut_here[cr[inbox] - r0, cc[inbox] - c0] = True
        parts, k = ndimage.label((sub == L) & ~cut_here, structure=cross)
        if k < 2:
            return None
        size = np.bincount(parts.ravel(), minlength=k + 1)
        for q in np.argsort(size[1:], kind="stable") + 1:  # loop over the parts (two, mostly), smallest first
            if size[q] < min_cells or size[q] > size[1:].sum() - size[q]:
                continue  # too small, or the larger side (the region goes on there)
            part = parts == q
            qr, qc = np.nonzero(part)
            reach = np.abs((qr + r0 - tip[0]) * normal[0] + (qc + c0 - tip[1]) * normal[1]).max()
            if reach + 1 < tip_room_depth * length:
                continue  # a strip along the cut (beside a cabinet), not a room behind its mouth
            rim = ndimage.binary_dilation(part, structure=cross) & ~part & ~cut_here
            if np.any((sub[rim] > 0) & (sub[rim] != L)):
                continue  # it opens onto another region too: a stretch of corridor, not a room
            return L, box, part
        return None

    sized = []
    for i, cut in enumerate(cuts):  # loop over cuts (tens to hundreds): the room each closes off as things are
        found = room_behind(cut)
        if found is not None:
            sized.append((int(found[2].sum()), i))
    nxt = int(labels.max()) + 1
    for _, i in sorted(sized):
        found = room_behind(cuts[i])  # again: an earlier cut may have changed its region
        if found is None:
            continue
        L, box, part = found
        labels[box][part] = nxt
        boxes[nxt] = box
        nxt += 1
    return labels


def _runs(labels: np.ndarray) -> np.ndarray:
    """Length [cells] of the run of equal non-zero labels along each row that holds each cell."""
    H, W = labels.shape
    pad = np.zeros((H, W + 1), labels.dtype)
    pad[:, :W] = labels
    flat = pad.ravel()
    start = np.ones(flat.size, bool)
    start[1:] = flat[1:] != flat[:-1]
    run = np.cumsum(start)
    length = np.bincount(run)
    out = length[run].reshape(H, W + 1)[:, :W]
    return np.where(labels > 0, out, 0)


def _dominant_angle(mask: np.ndarray) -> float:
    """The building's axis [rad] in [-pi/4, pi/4): the peak of the edge orientations of ``mask`` modulo 90 deg."""
    f = ndimage.gaussian_filter(mask.astype(np.float32), 1.0)
    gy, gx = np.gradient(f)
    mag = np.hypot(gx, gy)
    strong = mag > 0.1
    if strong.sum() < 50:
        return 0.0
    ang = np.mod(np.arctan2(gy[strong], gx[strong]), np.pi / 2)
    hist, edges = np.histogram(ang, bins=180, range=(0, np.pi / 2), weights=mag[strong])
    hist = hist + np.roll(hist, 1) + np.roll(hist, -1)  # circular smoothing over 1.5 deg
    peak = (edges[int(np.argmax(hist))] + np.pi / 720) % (np.pi / 2)
    theta = peak if peak < np.pi / 4 else peak - np.pi / 2
    return 0.0 if abs(theta) < np.radians(axis_tolerance_deg) else float(theta)


def _axis_runs(hl: np.ndarray, theta: float):
    """Runs of equal labels along the building's two axes (rotated by ``theta`` [rad] from the
    grid's), and every cell's coordinates (U along the first axis, V along the second) [cells]."""
    H, W = hl.shape
    rr, cc = np.indices((H, W), dtype=np.float64)
    if theta == 0.0:
        return _runs(hl), _runs(hl.T).T, cc, rr
    c, s = np.cos(theta), np.sin(theta)
    # the building frame: u along the rotated x axis, v along the rotated (southward) row axis
    U = cc * c + rr * s  # projections on the axes (c, s) and (-s, c), in (col, row) cells
    V = -cc * s + rr * c
    u0, v0 = U.min(), V.min()
    shape = (int(np.ceil(V.max() - v0)) + 1, int(np.ceil(U.max() - u0)) + 1)
    # sample the labels on the rotated raster (nearest cell), runs there, read back per cell
    ov, ou = np.indices(shape, dtype=np.float64)
    ou, ov = ou + u0, ov + v0
    src_c = np.rint(ou * c - ov * s).astype(np.int64)
    src_r = np.rint(ou * s + ov * c).astype(np.int64)
    ok = (src_r >= 0) & (src_r < H) & (src_c >= 0) & (src_c < W)
    rot = np.zeros(shape, hl.dtype)
    rot[ok] = hl[src_r[ok], src_c[ok]]
    hr, vr = _runs(rot), _runs(rot.T).T
    iv = np.clip(np.rint(V - v0).astype(np.int64), 0, shape[0] - 1)
    iu = np.clip(np.rint(U - u0).astype(np.int64), 0, shape[1] - 1)
    return np.where(hl > 0, hr[iv, iu], 0), np.where(hl > 0, vr[iv, iu], 0), U, V


def _cut_long_arms(piece: np.ndarray, kind: np.ndarray, labels: np.ndarray, is_hall: np.ndarray,
                   max_cells: float, clear_cells: float, U: np.ndarray, V: np.ndarray) -> np.ndarray:
    """Cut corridor arms longer than ``max_cells`` across their axis into about equal
    segments, each cut where no room opens onto the arm within ``cut_clearance_m``
    (``U``, ``V``: every cell's coordinates along the building's axes [cells])."""
    room = (labels > 0) & ~is_hall
    near = np.zeros(labels.shape, bool)  # hallway cells next to a room cell: doorways
    near[:, :-1] |= room[:, 1:]
    near[:, 1:] |= room[:, :-1]
    near[:-1, :] |= room[1:, :]
    near[1:, :] |= room[:-1, :]
    near &= is_hall
    out = piece.copy()
    nxt = int(piece.max()) + 1
    for p, sl in enumerate(ndimage.find_objects(piece), start=1):  # loop over arms, each on its box
        if sl is None or kind[p] not in (1, 2):
            continue
        along = (U if kind[p] == 1 else V)[sl]  # arms of the first axis run along U
        mine = piece[sl] == p
        pos = np.floor(along[mine]).astype(np.int64)
        lo, hi = int(pos.min()), int(pos.max())
        length = hi - lo + 1
        n_seg = int(np.ceil(length / max_cells))
        if n_seg < 2:
            continue
        doors = np.unique(np.floor(along[mine & near[sl]]).astype(np.int64))
        allowed = np.ones(length, bool)
        clear = int(round(clear_cells))
        for d in doors - lo:  # loop over doorway positions (a few per arm)
            allowed[max(0, d - clear):d + clear + 1] = False
        cand = np.flatnonzero(allowed)
        cuts = []
        for i in range(1, n_seg):
            if cand.size == 0:
                break
            ideal = i * length / n_seg
            c = int(cand[np.argmin(np.abs(cand - ideal))])
            if cuts and c <= cuts[-1]:
                continue
            cuts.append(c)
        if not cuts:
            continue
        seg_of = np.searchsorted(np.array(cuts), np.arange(length), side="right")
        sub = out[sl]
        ids = np.concatenate([[p], np.arange(nxt, nxt + len(cuts))])
        sub[mine] = ids[seg_of[pos - lo]]
        nxt += len(cuts)
    return out


def _split_corridors(labels: np.ndarray, hall: np.ndarray, width_cells: np.ndarray, depth: np.ndarray,
                     min_cells: float, max_cells: float, clear_cells: float) -> tuple[np.ndarray, np.ndarray]:
    """Split hallway regions into arms and junctions; returns new labels and which of them are hallways."""
    is_hall = hall[labels] & (labels > 0)
    hl = np.where(is_hall, labels, 0)
    theta = _dominant_angle(labels > 0)
    hrun, vrun, U, V = _axis_runs(hl, theta)
    w = width_cells[hl]
    junction = is_hall & (np.minimum(hrun, vrun) > junction_factor * w)
    cls = np.where(junction, 3, np.where(hrun >= vrun, 1, 2)) * is_hall
    n_reg = int(labels.max())
    seg = np.zeros(labels.shape, np.int64)
    offset = 0
    for c in (1, 2, 3):  # arm pieces and junction squares, each split by region
        lab, n = ndimage.label(cls == c)
        m = lab > 0
        seg[m] = (lab[m] + offset).astype(np.int64) * (n_reg + 1) + hl[m]
        offset += n
    keys, inv = np.unique(seg[is_hall], return_inverse=True)
    piece = np.zeros(labels.shape, np.int32)
    piece[is_hall] = inv + 1
    kind = np.zeros(len(keys) + 1, np.int8)  # 3 for junction pieces
    kind[inv + 1] = cls[is_hall]
    region = np.zeros(len(keys) + 1, np.int64)
    region[inv + 1] = hl[is_hall]
    # junction squares and short pieces join the piece of their region they touch most
    for _ in range(8):
        n = int(piece.max())
        size = np.bincount(piece.ravel(), minlength=n + 1)
        # within a region; an arm never joins a junction square: the square joins the arm
        best = _best_neighbours(*_pairs(piece, depth)[:2],
                                may_join=lambda x, y: region[x] == region[y] and (kind[y] != 3 or kind[x] == 3))
        u = _Union(n + 1)
        changed = False
        for p in range(1, n + 1):
            if (kind[p] == 3 or size[p] < min_cells) and p in best:
                u.join(p, best[p])
                changed = True
        if not changed:
            break
        t = u.table()
        new_kind = np.zeros(int(t.max()) + 1, np.int8)
        new_region = np.zeros(int(t.max()) + 1, np.int64)
        for p in range(1, n + 1):  # a merged piece is an arm if any of its parts was one
            q = t[p]
            new_region[q] = region[p]
            new_kind[q] = kind[p] if new_kind[q] in (0, 3) else new_kind[q]
        piece, kind, region = t[piece], new_kind, new_region
    piece = _cut_long_arms(piece, kind, labels, is_hall, max_cells, clear_cells, U, V)
    out = labels.copy()
    out[is_hall] = piece[is_hall] + n_reg
    out = _compact(out)
    hall_out = np.zeros(int(out.max()) + 1, bool)
    hall_out[np.unique(out[is_hall])] = True
    hall_out[0] = False
    return out, hall_out


def _served_rooms(pairs: np.ndarray, n: int) -> np.ndarray:
    """Per region 0..n, how many other regions open onto it alone (their one passage, ``pairs`` (P, 2), leads to
    it)."""
    degree = np.bincount(pairs.ravel(), minlength=n + 1)
    served = np.zeros(n + 1, np.int64)
    if len(pairs):
        a, b = pairs[:, 0], pairs[:, 1]
        np.add.at(served, a, degree[b] == 1)
        np.add.at(served, b, degree[a] == 1)
    return served


def _widths(labels: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """Typical width [m] of each label 0..n: twice the 95th percentile of its cells' depth (0 for none)."""
    n = int(labels.max())
    order = np.argsort(labels.ravel(), kind="stable")
    bounds = np.searchsorted(labels.ravel()[order], np.arange(n + 2))
    dflat = depth.ravel()[order]
    width = np.zeros(n + 1)
    for j in range(1, n + 1):  # loop over regions (tens)
        dj = dflat[bounds[j]:bounds[j + 1]]
        width[j] = 2 * float(np.percentile(dj, 95)) if dj.size else 0.0
    return width


def _compact(labels: np.ndarray) -> np.ndarray:
    """Renumber the labels > 0 as 1..n (0 stays 0)."""
    used = np.unique(labels[labels > 0])
    table = np.zeros(int(labels.max()) + 1, np.int32)
    table[used] = np.arange(1, len(used) + 1, dtype=np.int32)
    return table[labels]


def _trace(mask: np.ndarray, to_world, tol_m: float) -> np.ndarray | None:
    """The outer outline of the largest 4-connected part of ``mask`` as (K, 2) [m], or None."""
    import contourpy

    from .._geometry import self_intersects, simplify

    lab, n = ndimage.label(mask)
    if n == 0:
        return None
    if n > 1:
        mask = lab == (np.argmax(np.bincount(lab.ravel())[1:]) + 1)
    rs, cs = np.nonzero(mask)
    r0, c0 = rs.min() - 1, cs.min() - 1
    sub = np.zeros((rs.max() - r0 + 2, cs.max() - c0 + 2))
    sub[rs - r0, cs - c0] = 1.0
    lines = contourpy.contour_generator(z=sub).lines(0.5)
    if not lines:
        return None

    def area(l):
        x, y = l[:, 0], l[:, 1]
        return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))

    ring = max(lines, key=area)
    xy = to_world(ring[:, 1] + r0, ring[:, 0] + c0)
    if np.allclose(xy[0], xy[-1]):
        xy = xy[:-1]
    for tol in (tol_m, tol_m / 2, tol_m / 4, 0.0):  # simplify as far as the outline stays simple
        poly = simplify(np.vstack([xy, xy[:1]]), tol)[:-1] if tol > 0 else xy
        if len(poly) >= 3 and not self_intersects(poly):
            return poly
    return None


# --------------------------------------------------------------------------- overhead structure

door_top_m = 2.1  # [m] above the floor: structure between this and the ceiling is over a door (a lintel)
ceiling_gap_m = 0.15  # [m] the ceiling's own points: within this below the ceiling height
overhead_close_spacings = 1.5  # gaps of this many point spacings between overhead points are closed ...
overhead_sparse_m = 0.06  # [m] ... when the points are further apart than this
unseen_fill_m = 0.15  # [m] unobserved patches no longer than this (speckle, not a wall's unseen core) count as free


def overhead_map(scene, grid: Grid, floor_z: float) -> np.ndarray | None:
    """Cells (bool (H, W)) with points above door height and clearly below the ceiling.

    The ceiling height is the densest 5 cm layer of points above door height. Gaps up to
    :data:`overhead_close_spacings` point spacings (the median nearest-neighbour distance
    of those points) are closed, so a sparse scan's lintels stay whole. Returns None
    when the scan has no ceiling above door height (then no lintel can be told).
    """
    zs = np.concatenate([r.points[:: max(1, scene.n_points // 1_000_000), 2] for r in scene.rooms]) - floor_z
    high = zs[zs > door_top_m]
    if high.size < 100:
        return None
    high = high[high <= height_bulk(zs)[1]]  # a corrupt file's far points draw no histogram of kilometres
    if high.size < 100:
        return None
    bins = np.arange(door_top_m, float(high.max()) + 0.1, 0.05)
    hist, edges = np.histogram(high, bins=bins)
    top = float(edges[int(np.argmax(hist))]) - ceiling_gap_m
    if top <= door_top_m + 0.05:
        return None
    H, W = grid.shape
    out = np.zeros(H * W, bool)
    sample = []
    for r in scene.rooms:  # loop over rooms, vectorised over their points
        z = r.points[:, 2] - floor_z
        m = (z > door_top_m) & (z < top)
        if m.any():
            row, col = grid.world_to_cell(r.points[m, 0], r.points[m, 1])
            ok = grid.contains(row, col)
            out[row[ok] * W + col[ok]] = True
            sample.append(r.points[m][:: max(1, int(m.sum()) // 20_000)])
    out = out.reshape(H, W)
    # a sparse scan leaves gaps between its lintel points: close them (radius 1.5 point spacings)
    pts = np.concatenate(sample) if sample else np.empty((0, 3))
    if len(pts) > 10:
        from scipy.spatial import cKDTree

        d, _ = cKDTree(pts).query(pts, k=2)
        spacing = float(np.median(d[:, 1]))
        r_cells = int(np.ceil(overhead_close_spacings * spacing / grid.resolution))
        if spacing > overhead_sparse_m:  # denser scans: the segmentation's own lintel reach bridges the gaps
            out = ndimage.binary_closing(out, structure=np.ones((3, 3), bool), iterations=r_cells, border_value=0)
    return out


# --------------------------------------------------------------------------- main entry


def check_segment_options(*, resolution_m: float, door_width_max_m: float, min_region_m2: float,
                          hall_width_max_m: float, map_resolution: float) -> None:
    """InputError naming the option unless every segmentation option is a finite number in range."""
    from ..errors import check_number

    check_number("--seg-resolution", resolution_m, lo=0.0, hi=0.5, lo_open=True, unit="m")
    if resolution_m < map_resolution:
        from ..errors import InputError

        raise InputError(f"--seg-resolution ({resolution_m:g} m) must not be finer than --resolution "
                         f"({map_resolution:g} m)")
    check_number("--door-width-max", door_width_max_m, lo=door_width_min, hi=5.0, lo_open=True, unit="m")
    check_number("--min-room-area", min_region_m2, lo=0.0, hi=1000.0, unit="m2")
    check_number("--hall-width-max", hall_width_max_m, lo=0.5, hi=20.0, unit="m")


@dataclass(frozen=True)
class SegmentOptions:
    """What ``--rooms auto`` can be told: the segmentation's cell side [m], the widest door [m] (wider
    openings join regions), the smallest room [m2] (smaller regions join a neighbour), the widest
    corridor [m]."""

    resolution_m: float = resolution_default
    door_width_max_m: float = door_width_max_default
    min_region_m2: float = min_region_default
    hall_width_max_m: float = hall_width_max_default

    def validate(self, *, map_resolution: float) -> None:
        """InputError naming the option unless every value is in range (``map_resolution`` [m]: the maps' cell)."""
        check_segment_options(**self.kwargs(), map_resolution=map_resolution)

    def kwargs(self) -> dict:
        """The keywords of :func:`segment_free_space`."""
        return {"resolution_m": self.resolution_m, "door_width_max_m": self.door_width_max_m,
                "min_region_m2": self.min_region_m2, "hall_width_max_m": self.hall_width_max_m}


def segmentation_dict(seg: Segmentation, options: dict | None = None) -> dict:
    """scene.json's record of a segmentation: its options, regions (no outlines) and passages."""
    return {"method": "distance-transform cores + watershed (panav.maps.segment)",
            "options": {k: float(v) for k, v in (options or {}).items()},
            "regions": [{"name": r.name, "type": r.type, "area_m2": round(r.area_m2, 2), "width_m": round(r.width_m, 2),
                         "center_m": [round(v, 3) for v in r.center_m], "type_confidence": r.type_confidence}
                        | ({"corridor": r.corridor} if r.corridor else {})
                        | ({"type_doubt": r.type_doubt} if r.type_doubt else {})
                        for r in seg.regions],
            "passages": [{"a": p.a, "b": p.b, "kind": p.kind, "center_m": [round(v, 3) for v in p.center_m],
                          "width_m": round(p.width_m, 2)} for p in seg.passages]}


def segment_free_space(traversable: np.ndarray, *, grid: Grid, resolution_m: float = resolution_default,
                       door_width_max_m: float = door_width_max_default, min_region_m2: float = min_region_default,
                       hall_width_max_m: float = hall_width_max_default,
                       hall_elongation: float = hall_elongation_default,
                       overhead: np.ndarray | None = None, unobserved: np.ndarray | None = None,
                       wall_gaps: bool = False, barriers: np.ndarray | None = None) -> Segmentation:
    """Split the free space of a traversability map into rooms and corridor segments.

    Parameters
    ----------
    traversable : ndarray of bool, shape (H, W)
        Free cells of the map (row 0 north), on ``grid``.
    grid : Grid, keyword-only
        The map grid [m].
    resolution_m : float, keyword-only
        Cell side of the segmentation [m] (a whole multiple of the map's is used).
    door_width_max_m : float, keyword-only
        Widest passage that is a door [m]; wider openings join the regions on both sides.
    min_region_m2 : float, keyword-only
        Smaller regions join a neighbour [m2].
    hall_width_max_m, hall_elongation : float, keyword-only
        A hallway is at most this wide [m] and at least this long per width (area / width^2).
    overhead : ndarray of bool, shape (H, W), optional, keyword-only
        Cells with structure above door height but below the ceiling (lintels, beams;
        :func:`overhead_map`). Without it, gaps are told from doors by step 1 only.
    unobserved : ndarray of bool, shape (H, W), optional, keyword-only
        Cells no point was seen in (``isnan(maps.height)``): patches of them no longer
        than ``unseen_fill_m`` count as free, so a sparse scan's speckled floor is not
        taken for clutter. Observed obstacles are never filled.
    wall_gaps : bool, keyword-only
        Also split off the rooms that open onto a region through the gap a thin wall leaves
        (cubicles, rooms open to a corridor; :func:`_close_wall_gaps`): for a robot's 2-D map,
        where no lintel tells a wide doorway from an alcove.
    barriers : ndarray of bool, shape (H, W), optional, keyword-only
        Cells that part rooms whatever their size (a lidar map's partitions,
        :attr:`panav.maps.lidar.LidarFreeSpace.partitions`), free in ``traversable`` or not: they are
        blocked, a segmentation cell that holds one however coarse it is, and the obstacles holding them
        are never taken for clutter (step 1 frees obstacles no longer than a cabinet).

    Returns
    -------
    Segmentation

    Raises
    ------
    EmptyDataError
        No region is large enough to be a room.
    """
    check_segment_options(resolution_m=resolution_m, door_width_max_m=door_width_max_m, min_region_m2=min_region_m2,
                          hall_width_max_m=hall_width_max_m, map_resolution=grid.resolution)
    k = max(1, int(round(resolution_m / grid.resolution)))
    res = k * grid.resolution
    cell = res * res
    trav = np.asarray(traversable, bool)
    if unobserved is not None:  # a sparse scan's small unseen patches of floor are floor (not a wall's core)
        lab, n = ndimage.label(np.asarray(unobserved, bool) & ~trav)
        fill = np.concatenate([[False], label_extents(lab, n) <= int(np.ceil(unseen_fill_m / grid.resolution))])
        trav = trav | fill[lab]
    coarse, bar = _downsample(trav, k), None
    if barriers is not None:  # blocked, a barrier thinner than a coarse cell too (a cell is free when half of it is)
        bar = _downsample_any(np.asarray(barriers, bool), k)
        coarse &= ~bar
    free = _clean(coarse, res, furniture_max_m if overhead is not None else cabinet_max_m, bar)
    depth = (ndimage.distance_transform_edt(free) * res).astype(np.float32)
    levels = np.arange(door_width_min / 2, door_width_max_m / 2 + 1e-9, level_step)
    markers = _seeds(depth, levels, cell)
    if not markers.any():
        raise EmptyDataError("no free area large enough for a room was found",
                             hint="check the traversability map (traversable.png) or --obstacle-band")
    labels = markers.copy()
    _kernels.flood_regions(labels, free, depth)
    labels = _compact(labels)
    # openings wider than a door join the regions on both sides; so do gaps with no wall
    # over them (a door has a lintel; the gaps round a cabinet do not). A scan with no
    # ceiling shows no lintels: its cabinets were taken out in step 1 instead.
    over = None if overhead is None else ndimage.binary_dilation(
        _downsample_any(np.asarray(overhead, bool), k), iterations=max(1, int(round(lintel_reach_m / res))))
    pairs, _, dmax, *lintel = _pairs(labels, depth, over)
    no_lintel = lintel[0] < lintel_share if lintel else np.zeros(len(pairs), bool)
    u = _Union(int(labels.max()) + 1)
    for (a, b), d, bare in zip(pairs.tolist(), dmax.tolist(), no_lintel.tolist()):
        if 2 * d > door_width_max_m or bare:
            u.join(a, b)

    labels = u.table()[labels]
    labels = _merge_small(labels, depth, min_region_m2 / cell)
    if wall_gaps:
        labels = _compact(_close_wall_gaps(labels, free, res))
    def passages(labels):  # the pairs of regions sharing a passage, and each region's count of them
        pairs, count, _ = _pairs(labels, depth)
        real = pairs[count * res >= min_passage_m]
        return real, np.bincount(real.ravel(), minlength=int(labels.max()) + 1)

    n = int(labels.max())
    joined, degree = passages(labels)
    if unobserved is not None and n > 1:  # a 2-D map's laser spray: rays of free cells fanned into unknown space
        # through a wall's gaps, joined by no passage to the floor the robot walked; no room
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        unk = ndimage.binary_dilation(_downsample_any(np.asarray(unobserved, bool) & ~trav, k),
                                      structure=np.ones((3, 3), bool))
        _, group = connected_components(coo_matrix((np.ones(len(joined)), (joined[:, 0], joined[:, 1])),
                                                   shape=(n + 1, n + 1)), directed=False)
        size = np.bincount(group[labels[labels > 0]], minlength=n + 1)
        edge = np.bincount(group[labels[unk & (labels > 0)]], minlength=n + 1) / np.maximum(size, 1)
        spray = edge >= spray_unknown_share  # per group of regions joined by passages: thin rays in unknown space
        spray[int(np.argmax(size))] = False  # the floor the robot walked
        drop = spray[group]
        drop[0] = False
        if drop.any():
            labels = _compact(np.where(drop[labels], 0, labels))
            n = int(labels.max())
            joined, degree = passages(labels)
    area = np.bincount(labels.ravel(), minlength=n + 1)[1:] * cell
    width = _widths(labels, depth)
    with np.errstate(divide="ignore", invalid="ignore"):
        elong = np.concatenate([[0.0], area / np.maximum(width[1:], res) ** 2])
    hall = (width <= hall_width_max_m) & (elong >= hall_elongation) & (degree >= 2)
    hall[0] = False
    confidence = type_confidence(width, elong, degree, hall_width_max_m=hall_width_max_m,
                                 hall_elongation=hall_elongation)
    # a region that is the only way into several rooms, or that opens onto many, is where people walk (a corridor
    # joined to a hall, an open-plan floor's aisle), whatever its shape: a hallway
    served = _served_rooms(joined, n)
    hub = ((served >= hub_rooms_min) | (degree >= hub_degree_min)) & ~hall
    hub[0] = False
    if hub.any():
        hall |= hub
        conf, doubt = confidence
        for j in np.flatnonzero(hub).tolist():  # loop over the few such regions
            conf[j] = float(np.clip(max((served[j] - hub_rooms_min + 1) / hub_rooms_min,
                                        (degree[j] - hub_degree_min + 1) / hub_degree_min), 0.0, 1.0))
            doubt[j] = (f"{width[j]:.1f} m wide, typed hallway: the only way into {int(served[j])} rooms, "
                        f"opens onto {int(degree[j])}" if conf[j] < type_uncertain_below else "")
    whole = labels
    hall_wide = hub & (width > hall_width_max_m)  # a hall: no arms to cut it into
    labels, hall = _split_corridors(labels, hall & ~hall_wide, np.maximum(width / res, 1.0), depth,
                                    hall_segment_min_m2 / cell, hall_segment_max_m / res, cut_clearance_m / res)
    parent = np.zeros(int(labels.max()) + 1, np.int64)  # each segment's region before the corridors were split
    parent[labels.ravel()] = whole.ravel()
    hall = hall | hall_wide[parent]
    return _finish(labels, hall, depth, grid, k, res, parent, confidence, hall_width_max_m, by_use=hub)


def type_confidence(width_m: np.ndarray, elongation: np.ndarray, degree: np.ndarray, *, hall_width_max_m: float,
                    hall_elongation: float) -> tuple[np.ndarray, list[str]]:
    """How clearly each region met (a hallway) or missed (a room) the corridor rules, and the rule it came
    nearest to, per region (index 0 unused).

    A region is a hallway when it is narrow (``width_m`` <= ``hall_width_max_m``), long (``elongation`` >=
    ``hall_elongation``) and joins two others or more (``degree``). Each rule's margin is scaled to its own
    band (a quarter of the width limit, half the elongation limit, one neighbour); a hallway's confidence is
    its smallest margin (every rule must hold), a room's the largest (one failed rule is enough), clipped to 0-1.

    Returns
    -------
    confidence : ndarray of float, shape (n + 1,)
    doubt : list of str
        The nearest rule in words where the confidence is under :data:`type_uncertain_below`, else "".
    """
    mw = (hall_width_max_m - width_m) / (type_width_band * hall_width_max_m)
    me = (elongation - hall_elongation) / (type_elongation_band * hall_elongation)
    md = (degree - 1.5) * 2.0
    margins = np.stack([mw, me, md])
    hall = (margins > 0).all(axis=0)
    conf = np.where(hall, margins.min(axis=0), (-margins).max(axis=0))
    conf = np.clip(np.nan_to_num(conf, nan=1.0), 0.0, 1.0)
    doubt = []
    for j in range(len(conf)):  # loop over regions (tens): the words for the rule nearest its limit
        if conf[j] >= type_uncertain_below:
            doubt.append("")
            continue
        k = int(np.argmin(np.abs(margins[:, j])))
        doubt.append([f"width {width_m[j]:.1f} m, near the {hall_width_max_m:g} m corridor limit",
                      f"length {elongation[j]:.1f} widths, near the {hall_elongation:g} a corridor needs",
                      f"joins {int(degree[j])} regions"][k])
    return conf, doubt


def _finish(labels, hall, depth, grid: Grid, k: int, res: float, parent: np.ndarray,
            confidence: tuple[np.ndarray, list[str]] | None = None, hall_width_max_m: float | None = None, *,
            by_use: np.ndarray | None = None) -> Segmentation:
    n = int(labels.max())
    cell = res * res
    # grow into the walls (not into other regions' free cells)
    dist, (ir, ic) = ndimage.distance_transform_edt(labels == 0, return_indices=True)
    grown = np.where((labels == 0) & (dist * res <= grow_m), labels[ir, ic], labels)
    H, W = grid.shape

    def to_world(rows, cols):
        x, y = grid.cell_to_world(np.asarray(rows) * k + (k - 1) / 2, np.asarray(cols) * k + (k - 1) / 2)
        return np.column_stack([x, y])

    count = np.bincount(labels.ravel(), minlength=n + 1)
    rr, cc = np.indices(labels.shape)
    with np.errstate(invalid="ignore", divide="ignore"):
        mr = np.bincount(labels.ravel(), rr.ravel(), minlength=n + 1) / count
        mc = np.bincount(labels.ravel(), cc.ravel(), minlength=n + 1) / count
    width = _widths(labels, depth)
    # names in reading order (north to south, then west to east, by centroid rows of 1 m bands)
    band = np.floor(mr * res / 1.0)
    ids = sorted(range(1, n + 1), key=lambda j: (band[j], mc[j]))
    counters: dict[str, int] = {}
    corridors: dict[int, str] = {}  # region before the split -> corridor name, in reading order
    regions, new_id = [], np.full(n + 1, NO_REGION, np.int32)
    objs = ndimage.find_objects(grown)
    for j in ids:  # loop over regions, each traced on its bounding box
        rtype = HALLWAY if hall[j] else (STORAGE if count[j] * cell < storage_max_m2 else ROOM)
        sl = objs[j - 1]
        if sl is None or count[j] == 0:
            continue
        sub = grown[sl] == j

        def world(r, c, sl=sl):
            return to_world(np.asarray(r) + sl[0].start, np.asarray(c) + sl[1].start)

        poly = _trace(sub, world, res)
        if poly is None:
            continue
        counters[rtype] = counters.get(rtype, 0) + 1
        new_id[j] = len(regions)
        cx, cy = to_world(mr[j], mc[j])[0]
        corridor = corridors.setdefault(int(parent[j]), f"corridor_{len(corridors) + 1}") if hall[j] else ""
        conf, doubt = (1.0, "") if confidence is None else (float(confidence[0][parent[j]]),
                                                              confidence[1][parent[j]])
        if hall[j] and hall_width_max_m and not (by_use is not None and by_use[parent[j]]):  # a segment cut from
            # a corridor may be a room it swallowed: its own width (not a hall typed by its use: wide as it is)
            own = float(np.clip((hall_width_max_m - width[j]) / (type_width_band * hall_width_max_m), 0.0, 1.0))
            if own < conf:
                conf = own
                doubt = (f"a hallway segment {width[j]:.1f} m wide, near or over the {hall_width_max_m:g} m corridor "
                         "limit: a room joined to its corridor?") if own < type_uncertain_below else doubt
        regions.append(Region(f"{rtype}_{counters[rtype]}", rtype, float(count[j] * cell), float(width[j]),
                              (float(cx), float(cy)), poly, corridor, round(conf, 3), doubt))
    final = np.where(grown > 0, new_id[grown], NO_REGION).astype(np.int32)
    passages = []
    for (a, b), r, cl, d in _boundary_pieces(np.where(labels > 0, new_id[labels] + 1, 0), depth):
        if len(r) * res < min_passage_m:
            continue
        ra, rb = regions[a - 1], regions[b - 1]
        kind = "junction" if ra.type == HALLWAY and rb.type == HALLWAY else "door"
        j = int(np.argmin((r - r.mean()) ** 2 + (cl - cl.mean()) ** 2))  # the boundary cell nearest its middle
        x, y = to_world(r[j], cl[j])[0]
        na, nb = sorted((ra.name, rb.name))
        passages.append(Passage(na, nb, kind, (float(x), float(y)), float(2 * d.max())))
    fine = final[np.arange(H)[:, None] // k, np.arange(W)[None, :] // k]
    if not regions:
        raise EmptyDataError("no region could be outlined")
    return Segmentation(grid, fine, tuple(regions), tuple(sorted(passages, key=lambda p: (p.a, p.b))))

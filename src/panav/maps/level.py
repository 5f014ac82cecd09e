"""Real scans are not level and not one storey: level the cloud, find its storeys, keep one.

**Level.** Lidar-inertial SLAM maps carry 0.5-2 degrees of gravity error. The floor is
found as a plane, robustly: the cloud's footprint is cut into ``floor_cell_m`` columns,
each column's floor is a low quantile of its points' heights (clutter, people and
furniture stand on the floor, so they are never the lowest), and a plane is fitted to
those column floors by iteratively reweighted least squares (Tukey's biweight, so walls'
outer faces, pits and a second storey's columns count for nothing). The cloud is turned
about a horizontal axis through the middle of its floor so that the plane becomes
horizontal: floor points keep their x, y to within d * tilt^2 / 2 (7 mm at 20 m from the
middle and 1.5 degrees), so polygons drawn on the scan still fit. A floor that is not one
plane (a ramp, a step of a few cm) is then flattened: each column's residual above the
plane, where larger than ``local_floor_min_m``, is subtracted from its points (bilinear
between columns), so that heights are measured above the *local* floor.

**Storeys.** After levelling, the strong horizontal layers (the footprint share covered by
points within 5 cm of a height, at least ``layer_min_share`` of the lowest floor's) are
read from the bottom up as floor, ceiling, floor, ceiling ... (unless the lowest has most
of the points under it: then it is a ceiling seen better than its floor, and the floor is
the bottom of the walls under it, :func:`~panav.maps.grid.floor_under`): a ceiling is the first
layer at least ``storey_min_m`` above a floor; a layer within ``slab_max_m`` above a
ceiling is the next storey's floor (the slab's top); a layer more than ``storey_min_m``
above a ceiling means that "ceiling" was a floor whose storey had its ceiling left out.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .._arrays import column_min
from ..errors import InputError, PanavWarning
from ..ingest.scene import Scene
from .grid import distinct, floor_under, height_bulk

floor_cell_m = 0.5  # [m] side of the columns whose floors the plane is fitted to
floor_quantile = 0.02  # a column's floor: this quantile of its points' heights (robust to points below the floor)
column_min_points = 20  # columns with fewer points are left out of the fit
fit_sample = 2_000_000  # points sampled for the fit (the turn is applied to every point)
biweight_c_m = 0.10  # [m] Tukey biweight scale: column floors further from the plane than this weigh nothing
level_min_deg = 0.05  # [deg] a smaller tilt is left alone (0.05 deg is 3.5 cm over 40 m: within the floor band)
tilt_warn_deg = 5.0  # [deg] a larger tilt is probably no gravity error (a scan on its side? a ramp building?)
local_floor_min_m = 0.02  # [m] column floors further than this from the plane are flattened to it
local_floor_max_m = 0.30  # [m] ... up to this (beyond: not floor; a pit, a plinth, another storey)
local_floor_min_share = 0.03  # flattening starts when this share of the floor's columns is off the plane (else noise)
layer_bin_m = 0.05  # [m] height bins of the layer search
layer_cell_m = 0.1  # [m] columns of the layer search (fine: a wall covers few of them, a floor all)
layer_min_share = 0.5  # a layer covers at least this share of the lowest floor's footprint
storey_min_m = 2.0  # [m] a ceiling is at least this far above its floor
slab_max_m = 1.5  # [m] the next storey's floor is within this above a ceiling (slab + ceiling void)
storey_margin_m = 0.15  # [m] a storey's points start this far below its floor
level_chunk = 4_000_000  # points turned at a time (bounds the float64 copy to about 100 MB)


class TiltWarning(PanavWarning):
    """The scan was tilted by more than :data:`tilt_warn_deg`: it was levelled, but check that it is the right way up."""


class StoreysWarning(PanavWarning):
    """The scan holds more than one storey: one was built (``--storey``)."""


@dataclass(frozen=True)
class Levelling:
    """What :func:`level_scene` found and did.

    Attributes
    ----------
    tilt_deg : float
        Angle between the floor plane's normal and the z axis [deg].
    axis_deg : float
        Direction of the floor's steepest rise in the x-y plane [deg from +x, counter-clockwise].
    residual_m : float
        RMS distance of the column floors from the plane, after levelling [m] (inliers only).
    applied : bool
        The cloud was turned (tilt above :data:`level_min_deg`).
    flattened_share : float
        Share of the floor's columns whose local floor was flattened to the plane.
    columns : int
        Columns the plane was fitted to.
    """

    tilt_deg: float
    axis_deg: float
    residual_m: float
    applied: bool
    flattened_share: float = 0.0
    columns: int = 0

    def to_dict(self) -> dict:
        return {"tilt_deg": round(self.tilt_deg, 3), "axis_deg": round(self.axis_deg, 1),
                "residual_m": round(self.residual_m, 4), "applied": self.applied,
                "flattened_share": round(self.flattened_share, 3), "columns": self.columns}


@dataclass(frozen=True)
class Storeys:
    """The storeys found (:func:`find_storeys`): floor heights [m] (levelled frame), bottom up, and ceilings
    [m] (None where the scan shows none)."""

    floors_z: tuple[float, ...]
    ceilings_z: tuple[float | None, ...]

    def bounds(self, k: int) -> tuple[float, float]:
        """z range [m] of storey ``k``'s points: from just below its floor to just below the next floor."""
        lo = self.floors_z[k] - storey_margin_m
        hi = self.floors_z[k + 1] - storey_margin_m / 3 if k + 1 < len(self.floors_z) else math.inf
        return lo, hi


def _sample(scene: Scene) -> np.ndarray:
    """A strided sample of the scene's points (float64 (M, 3) [m]) within the building's bulk: x and y within
    their 0.05 %-99.95 % quantiles grown by max(5 m, 10 %), as the maps take them, z within its bulk
    (:func:`panav.maps.grid.height_bulk`): a few far points size no grid here either."""
    n = scene.n_points
    step = max(1, n // fit_sample)
    xyz = np.concatenate([r.points[::step] for r in scene.rooms]).astype(np.float64)
    if len(xyz) == 0:
        return xyz
    qlo, qhi = np.quantile(xyz[:, :2], [0.0005, 0.9995], axis=0)
    grow = np.maximum(5.0, 0.1 * (qhi - qlo))
    zlo, zhi = height_bulk(xyz[:, 2])
    x, y, z = xyz[:, 0], xyz[:, 1], xyz[:, 2]  # column by column: a reduction over each row's values is 3x slower
    keep = (x >= qlo[0] - grow[0]) & (x <= qhi[0] + grow[0]) & (y >= qlo[1] - grow[1]) & (y <= qhi[1] + grow[1]) \
        & (z >= zlo) & (z <= zhi)
    return xyz[keep]


def _columns(xyz: np.ndarray, cell: float) -> np.ndarray:
    """(centre x, y, floor z) [m] (float64 (M, 3)) of the ``cell`` m columns with enough points."""
    lo = column_min(xyz[:, :2])
    ij = np.floor((xyz[:, :2] - lo) / cell).astype(np.int64)
    W = int(ij[:, 0].max()) + 1
    key = ij[:, 1] * W + ij[:, 0]
    z = xyz[:, 2]
    zr = float(np.ptp(z))
    # one argsort of column + z scaled into [0, 1): by column, then by height within it (a lexsort's order, ties
    # aside, in a third of its time); exact while the keys leave float64 bits for z, else the lexsort
    order = np.argsort(key + (z - z.min()) / (zr * 1.000001 + 1e-12)) if key.max(initial=0) < 2 ** 20 else \
        np.lexsort((z, key))
    k, z = key[order], xyz[order, 2]
    starts = np.flatnonzero(np.r_[True, k[1:] != k[:-1]])
    counts = np.diff(np.r_[starts, len(k)])
    ok = counts >= column_min_points
    pick = starts + np.floor(floor_quantile * (counts - 1)).astype(np.int64)  # the quantile within each sorted column
    floor = z[pick][ok]
    keys = k[starts][ok]
    cx = lo[0] + (keys % W + 0.5) * cell
    cy = lo[1] + (keys // W + 0.5) * cell
    return np.column_stack([cx, cy, floor])


def fit_floor_plane(xyz: np.ndarray) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
    """The floor plane z = a x + b y + c of points (float64 (N, 3) [m]), robustly.

    Returns ((a, b, c), RMS residual of the inliers [m], the column floors (M, 3) [m] and their inlier
    weights (M,)). The lowest layer wins: the first fit is seeded on the lowest strong height layer.
    """
    cols = _columns(xyz, floor_cell_m)
    if len(cols) < 10:
        raise InputError("too few points to find the floor", hint="is the scan a building floor?")
    z = cols[:, 2]
    zlo, zhi = height_bulk(z)
    bins = np.arange(max(z.min(), zlo), min(z.max(), zhi) + 2 * layer_bin_m, layer_bin_m)
    hist, edges = np.histogram(z, bins=bins)
    strong = np.flatnonzero(hist >= 0.3 * hist.max())
    seed = 0.5 * (edges[strong[0]] + edges[strong[0] + 1])  # the lowest strong layer of column floors
    w = (np.abs(z - seed) < 0.5).astype(np.float64)  # a tilt of 2 deg over 15 m is 0.5 m: the seed band
    A = np.column_stack([cols[:, 0], cols[:, 1], np.ones(len(cols))])
    coef = np.array([0.0, 0.0, seed])
    for scale in (0.5, 0.3, biweight_c_m, biweight_c_m, biweight_c_m, biweight_c_m):  # IRLS, the scale tightening
        if w.sum() < 3:
            break
        sw = np.sqrt(w)
        coef, *_ = np.linalg.lstsq(A * sw[:, None], z * sw, rcond=None)
        r = z - A @ coef
        u = np.clip(np.abs(r) / scale, 0, 1)
        w = (1 - u ** 2) ** 2  # Tukey's biweight
    r = z - A @ coef
    inl = np.abs(r) < biweight_c_m
    rms = float(np.sqrt(np.mean(r[inl] ** 2))) if inl.any() else float("nan")
    return coef, rms, cols, inl


def _rotation(a: float, b: float) -> np.ndarray:
    """The rotation turning the normal of z = a x + b y + c to +z (Rodrigues)."""
    n = np.array([-a, -b, 1.0])
    n /= np.linalg.norm(n)
    v = np.cross(n, [0.0, 0.0, 1.0])
    s, c = float(np.linalg.norm(v)), float(n[2])
    if s < 1e-12:
        return np.eye(3)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx * ((1 - c) / (s * s))


up_sample = 30_000  # points whose local planes vote for the up direction
up_neighbours = 12  # points of each local plane
planar_max = 0.03  # a neighbourhood is a plane when its smallest eigenvalue is below this share of the sum
up_prior = 0.75  # the file's z stays up unless another direction has 1 / up_prior (a third) more planar area
orient_min_deg = 20.0  # [deg] up further than this from the file's z is turned here; nearer, levelling turns it
flip_ratio = 1.5  # upside down: this many times the horizontal planes in a storey's upper half as in its lower


@dataclass(frozen=True)
class Orientation:
    """Which way is up in a scan (:func:`orient_scene`): the rotation applied (float64 (3, 3), ``R @ p``), the
    planar shares of the three dominant plane directions (up first), and whether it was turned or flipped."""

    rotation: np.ndarray
    shares: tuple[float, float, float]
    turned_deg: float
    flipped: bool

    @property
    def how(self) -> str:
        """How the scan lay: ``upside down``, ``on its side`` or both."""
        return describe_turn(self.turned_deg, self.flipped)

    def to_dict(self) -> dict:
        return {"turned_deg": round(self.turned_deg, 2), "flipped": bool(self.flipped), "how": self.how,
                "plane_shares": [round(v, 3) for v in self.shares]}


def describe_turn(turned_deg: float, flipped: bool) -> str:
    """How a scan turned by ``turned_deg`` [deg] (``flipped``: turned over) lay."""
    if not flipped:
        return "on its side"
    return "upside down" if turned_deg > 135 else "on its side and upside down"


def _turn_to_z(u: np.ndarray) -> np.ndarray:
    """The rotation taking the unit vector ``u`` to +z (any angle, 180 deg included)."""
    u = u / np.linalg.norm(u)
    if u[2] < -1 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    v = np.cross(u, [0.0, 0.0, 1.0])
    c = float(u[2])
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1 + c)


def _normals(xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals (float64 (M, 3), sign free) of the planar neighbourhoods among ``xyz`` (a sample), and which
    points of ``xyz`` they belong to (bool (N,))."""
    from scipy.spatial import cKDTree

    _, idx = cKDTree(xyz).query(xyz, k=min(up_neighbours, len(xyz)))
    nb = xyz[idx]  # (M, k, 3)
    d = nb - nb.mean(axis=1, keepdims=True)
    cov = np.matmul(d.transpose(0, 2, 1), d)  # (M, 3, 3): a batched product, 6x faster than the einsum
    w, v = np.linalg.eigh(cov)  # ascending
    planar = w[:, 0] <= planar_max * np.maximum(w.sum(axis=1), 1e-12)
    return v[planar, :, 0], planar


def orient_scene(scene: Scene) -> tuple[Scene, Orientation]:
    """Find which way is up in a scan and turn it so (gravity from the dominant planes, floor below ceiling).

    The normals of the cloud's planar neighbourhoods (a sample of :data:`up_sample` points) give the dominant
    plane directions (the eigenvectors of their orientation tensor): floors and ceilings share one, each wall
    direction another. A direction whose planes form one strong layer with the cloud on one side of it (a floor
    with no ceiling over it: a walls' direction has two, facing each other) is up; else up is the one nearest the
    file's z unless another holds a third more planar area (a scan saved on its side). Then the floor must lie
    below the ceiling: the tops of furniture (seats, desks, tables) lie in the lower half of a storey (or, with
    no ceiling, the horizontal planes stand on the one layer); a scan the other way round is turned over.

    Returns the scene unchanged (the same object) when z is up already.
    """
    pts = _sample(scene)  # the fit's 2 M points, not fewer: at 300 k a two-storey scan (seed 3) was turned over
    rng = np.random.default_rng(0)
    xyz = pts[rng.choice(len(pts), min(up_sample, len(pts)), replace=False)] if len(pts) > up_sample else pts
    R = np.eye(3)
    u = None
    shares = (1.0, 0.0, 0.0)
    n, planar = np.zeros((0, 3)), np.zeros(len(xyz), bool)
    if len(xyz) >= 100:
        n, planar = _normals(xyz)
        if len(n) >= 50:
            T = n.T @ n / len(n)
            w, v = np.linalg.eigh(T)
            order = np.argsort(w)[::-1]
            w, v = w[order], v[:, order]
            zi = int(np.argmax(np.abs(v[2])))  # the direction nearest the file's z
            up = zi if w[zi] >= up_prior * w[0] else 0
            alone = [i for i in range(3) if _floor_alone(xyz[planar] @ v[:, i], np.abs(n @ v[:, i]) > 0.95,
                                                          xyz @ v[:, i])]
            if len(alone) == 1:  # an open top: its floor is the only one-sided layer
                up = alone[0]
            u = v[:, up] * (1 if v[2, up] >= 0 else -1)
            if abs(u[2]) < math.cos(math.radians(orient_min_deg)):  # far from z: turned; smaller tilts are levelling's
                R = _turn_to_z(u)
            rest = [i for i in range(3) if i != up]
            shares = tuple(float(x) for x in (w[up], w[rest[0]], w[rest[1]]))
    # heights along the floor's own normal (the dominant up direction, not z: a floor tilted by a degree spans
    # 0.7 m over 40 m in z, and its layer would smear into the furniture's)
    axis = R[2] if u is None else u * (1.0 if float(u @ R[2]) >= 0 else -1.0)
    z = xyz @ axis
    flat = np.abs(n @ axis) > 0.95  # horizontal planes, once z is up: floors, ceilings, table and seat tops
    flipped = _upside_down(z[planar][flat])
    if flipped:
        R = np.diag([1.0, -1.0, -1.0]) @ R
    turned = math.degrees(math.acos(float(np.clip(R[2, 2], -1.0, 1.0))))
    o = Orientation(R, shares, turned, flipped)
    if turned < 1e-6:
        return scene, o
    rooms = []
    for r in scene.rooms:  # loop over rooms and chunks of their points, vectorised within
        out = np.empty_like(r.points)
        for i in range(0, len(r.points), level_chunk):
            out[i:i + level_chunk] = r.points[i:i + level_chunk].astype(np.float64) @ R.T
        rooms.append(replace(r, points=out))
    return replace(scene, rooms=tuple(rooms)), o


def _floor_alone(pos: np.ndarray, along: np.ndarray, every: np.ndarray) -> bool:
    """True when the planes facing one direction (their positions ``pos`` [m] along it, ``along`` marking the
    planes that face it) form one strong layer, no other layer half as strong over 1 m away, and 90 % of the
    sample's points (``every``) on one side of it: a floor with nothing over it."""
    p = pos[along]
    if len(p) < 50:
        return False
    try:
        lo, hi = height_bulk(p)
    except InputError:  # planes spread over kilometres: no floor
        return False
    p = p[(p >= lo) & (p <= hi)]
    bins = np.arange(p.min(), p.max() + 2 * layer_bin_m, layer_bin_m)
    hist, edges = np.histogram(p, bins=bins)
    top = int(np.argmax(hist))
    at = 0.5 * (edges[top] + edges[top + 1])
    centres = 0.5 * (edges[:-1] + edges[1:])
    if np.any((hist >= 0.5 * hist[top]) & (np.abs(centres - at) > 1.0)):
        return False
    side = np.count_nonzero(every > at + 0.1), np.count_nonzero(every < at - 0.1)
    return max(side) >= 0.9 * max(1, side[0] + side[1]) and min(side) <= 0.1 * len(every)


def _upside_down(z: np.ndarray) -> bool:
    """True when the heights ``z`` [m] of a sample's horizontal planes put the floor on top: between the bottom
    and the top layer, furniture's tops (seats, desks, tables) lie in the lower half of a storey, and nothing
    but lamps in the upper (each top nearer the layer below it than the one above, storey by storey); with one
    layer only (no ceiling), the planes stand on it, not hang under it."""
    if len(z) < 50:
        return False
    zlo, zhi = height_bulk(z)
    z = z[(z >= zlo) & (z <= zhi)]
    bins = np.arange(z.min(), z.max() + 2 * layer_bin_m, layer_bin_m)
    hist, edges = np.histogram(z, bins=bins)
    strong = np.flatnonzero(hist >= 0.3 * hist.max())
    lo_z, hi_z = edges[strong[0]], edges[strong[-1] + 1]
    if hi_z - lo_z >= storey_min_m:  # floors and ceilings: a piece of furniture's top is nearer its floor
        layers = 0.5 * (edges[strong] + edges[strong + 1])  # the strong layers' heights, bottom up
        inner = z[(z > lo_z + 0.2) & (z < hi_z - 0.2)]
        inner = inner[np.min(np.abs(inner[:, None] - layers[None, :]), axis=1) > 0.2] if len(inner) else inner
        k = np.clip(np.searchsorted(layers, inner), 1, len(layers) - 1)  # the layers below and above each top
        below, above = inner - layers[k - 1], layers[k] - inner
        spans = above + below >= storey_min_m  # between a floor and a ceiling, not within one smeared layer
        nearer_above = np.count_nonzero(spans & (above < below))
        return nearer_above > flip_ratio * max(np.count_nonzero(spans & (below < above)), 1)
    mid = 0.5 * (lo_z + hi_z)  # one layer: the planes stand on it, or hang under it
    return np.count_nonzero(z < mid - 0.2) > flip_ratio * max(np.count_nonzero(z > mid + 0.2), 1)


def level_scene(scene: Scene) -> tuple[Scene, Levelling]:
    """The scene levelled (see the module docstring) and what was found.

    Returns the scene unchanged (the same object) when the tilt is below :data:`level_min_deg` and no
    local floor needs flattening.

    Warns
    -----
    TiltWarning
        The tilt exceeds :data:`tilt_warn_deg`.
    """
    import warnings

    xyz = _sample(scene)
    (a, b, c), rms, cols, inl = fit_floor_plane(xyz)
    tilt = math.degrees(math.atan(math.hypot(a, b)))
    axis = math.degrees(math.atan2(b, a)) % 360.0
    applied = tilt >= level_min_deg
    if tilt > tilt_warn_deg:
        warnings.warn(TiltWarning(f"the scan's floor is tilted {tilt:.1f} deg (rising towards {axis:.0f} deg); "
                                  "levelled, but more than a gravity error: check the scan is the right way up"),
                      stacklevel=3)
    floor = cols[inl]
    px, py = (float(v) for v in np.median(floor[:, :2], axis=0)) if len(floor) else (0.0, 0.0)
    pivot = np.array([px, py, a * px + b * py + c])
    R = _rotation(a, b) if applied else np.eye(3)
    # local floors: each floor column's residual above the plane, after the turn
    fl = (floor - pivot) @ R.T + pivot
    resid = fl[:, 2] - pivot[2]
    bump = (np.abs(resid) > local_floor_min_m) & (np.abs(resid) < local_floor_max_m)
    if len(bump) and bump.mean() < local_floor_min_share:  # a few stray columns: noise, not a step or a ramp
        bump[:] = False
    flattened = float(bump.mean()) if len(bump) else 0.0
    lv = Levelling(tilt, axis, float(np.sqrt(np.mean(resid ** 2))) if len(resid) else rms, applied, flattened,
                   int(len(cols)))
    if not applied and not bump.any():
        return scene, lv
    corr = None
    if bump.any():  # a grid of corrections [m] over the floor columns (0 where the floor is on the plane)
        corr = _correction_grid(fl, np.where(bump, resid, 0.0))
        if corr is None:  # the floor columns spread over kilometres: no building's floor to flatten
            lv = replace(lv, flattened_share=0.0)
            if not applied:
                return scene, lv
    Rf = R.astype(np.float64)
    rooms = []
    for r in scene.rooms:  # loop over rooms and chunks of their points (bounded float64 copies), vectorised within
        out = np.empty_like(r.points)
        for i in range(0, len(r.points), level_chunk):
            p = r.points[i:i + level_chunk].astype(np.float64)
            if applied:
                p = (p - pivot) @ Rf.T + pivot
            if corr is not None:
                p[:, 2] -= corr(p[:, 0], p[:, 1])
            out[i:i + level_chunk] = p
        rooms.append(replace(r, points=out))
    return replace(scene, rooms=tuple(rooms)), lv


max_correction_cells = 4_000_000  # columns of the local-floor grid: 1 km x 1 km at 0.5 m


def _correction_grid(cols: np.ndarray, value: np.ndarray):
    """A function (x, y) -> correction [m], bilinear over the columns' grid, nearest column beyond; None when the
    columns span more than :data:`max_correction_cells`."""
    from scipy import ndimage

    lo = cols[:, :2].min(axis=0) - floor_cell_m / 2
    ij = np.floor((cols[:, :2] - lo) / floor_cell_m).astype(np.int64)
    shape = (int(ij[:, 1].max()) + 1, int(ij[:, 0].max()) + 1)
    if shape[0] * shape[1] > max_correction_cells:  # (a corrupt file's far columns): no grid of kilometres
        return None
    grid = np.zeros(shape)
    have = np.zeros(shape, bool)
    grid[ij[:, 1], ij[:, 0]] = value
    have[ij[:, 1], ij[:, 0]] = True
    _, (ir, ic) = ndimage.distance_transform_edt(~have, return_indices=True)
    grid = grid[ir, ic]  # columns with no floor take their nearest floor column's value

    def f(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        u = np.clip((x - lo[0]) / floor_cell_m - 0.5, 0, shape[1] - 1)
        v = np.clip((y - lo[1]) / floor_cell_m - 0.5, 0, shape[0] - 1)
        return ndimage.map_coordinates(grid, [v, u], order=1, mode="nearest")

    return f


def find_storeys(scene: Scene) -> Storeys:
    """The storeys of a levelled scene (see the module docstring)."""
    xyz = _sample(scene)  # (within the building's bulk)
    cell = layer_cell_m
    lo = column_min(xyz[:, :2])
    ij = np.floor((xyz[:, :2] - lo) / cell).astype(np.int64)
    W = int(ij[:, 0].max()) + 1
    col = ij[:, 1] * W + ij[:, 0]
    zb = np.floor((xyz[:, 2] - xyz[:, 2].min()) / layer_bin_m).astype(np.int64)
    nb = int(zb.max()) + 1
    ncol = (int(ij[:, 1].max()) + 1) * W  # the grid's columns
    if ncol * nb >= 2 ** 62:  # too many to key (bin, column) pairs in int64: the columns with a point, numbered densely
        _, col = np.unique(col, return_inverse=True)
        ncol = int(col.max()) + 1
    pairs = distinct(zb * ncol + col)  # (bin, column) pairs with a point, each once
    cover = np.bincount(pairs // ncol, minlength=nb).astype(np.float64)  # columns per height bin
    cover = np.maximum(cover, np.r_[cover[1:], 0])  # a layer may straddle two bins
    z0 = float(xyz[:, 2].min())
    peaks = [i for i in range(nb) if cover[i] > 0 and cover[i] >= cover[max(0, i - 1)]
             and cover[i] >= cover[min(nb - 1, i + 1)]]
    if not peaks:
        return Storeys((z0,), (None,))
    first = next(i for i in peaks if cover[i] >= layer_min_share * cover[peaks].max())
    first_z = z0 + (first + 0.5) * layer_bin_m
    floor = floor_under(xyz[:, 2], first_z)
    if floor != first_z:  # the lowest strong layer has the rooms under it: a ceiling seen better than its floor
        return Storeys((round(floor, 3),), (round(first_z, 3),))
    ref = cover[first]
    ring = int(round(0.3 / layer_bin_m))  # a layer stands out of what lies 30 cm above and below it (walls)
    around = np.array([np.median(np.r_[cover[max(0, i - 2 * ring):max(0, i - ring)],
                                       cover[i + ring:i + 2 * ring]]) if nb > ring else 0.0 for i in range(nb)])
    strong = [i for i in peaks if cover[i] >= layer_min_share * ref and i >= first and cover[i] >= 2 * around[i]]
    merged: list[int] = []
    for i in strong:  # layers within 15 cm are one
        if merged and (i - merged[-1]) * layer_bin_m <= 0.15:
            if cover[i] > cover[merged[-1]]:
                merged[-1] = i
            continue
        merged.append(i)
    zs = [z0 + (i + 0.5) * layer_bin_m for i in merged]
    if not zs:  # no layer stands out of the walls around it (a scan mostly of walls): one storey, its lowest layer
        return Storeys((z0 + (first + 0.5) * layer_bin_m,), (None,))
    floors, ceilings = [zs[0]], []
    k = 1
    while k < len(zs):
        if zs[k] - floors[-1] < storey_min_m:  # furniture tops, shelves: below any ceiling
            k += 1
            continue
        ceiling = zs[k]
        nxt = next((z for z in zs[k + 1:] if z > ceiling + 0.05), None)
        if nxt is None:
            ceilings.append(ceiling)
            break
        if nxt - ceiling <= slab_max_m:  # a slab: the next storey's floor
            ceilings.append(ceiling)
            floors.append(nxt)
            k = zs.index(nxt) + 1
        else:  # a storey with no ceiling scanned: that layer was the next floor
            ceilings.append(None)
            floors.append(ceiling)
            k += 1
    ceilings += [None] * (len(floors) - len(ceilings))
    return Storeys(tuple(round(z, 3) for z in floors), tuple(None if c is None else round(c, 3) for c in ceilings))


def keep_storey(scene: Scene, storeys: Storeys, k: int) -> tuple[Scene, int]:
    """The points of storey ``k`` (0 = the lowest) and the number of points left out."""
    if not 0 <= k < len(storeys.floors_z):
        raise InputError(f"--storey {k + 1}: the scan has {len(storeys.floors_z)} storey(s)",
                         hint=f"use --storey 1..{len(storeys.floors_z)}")
    lo, hi = storeys.bounds(k)
    rooms, dropped = [], 0
    for r in scene.rooms:  # loop over rooms, vectorised over their points
        z = r.points[:, 2]
        m = (z >= lo) & (z < hi)
        dropped += int((~m).sum())
        if m.any():
            rooms.append(replace(r, points=r.points[m], colors=r.colors[m],
                                 labels=None if r.labels is None else r.labels[m]))
    return replace(scene, rooms=tuple(rooms)), dropped

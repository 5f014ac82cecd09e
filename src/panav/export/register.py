"""The scan finds its place in the robot's map by itself (``panav align MAP --to robot_map.yaml``).

Both are 2-D maps of walls: the scan's bundle (its walls: observed, blocked cells that face
free space) and the robot's map_server map (its occupied cells). The transform scan -> robot
map is found with no hint, as correlative scan matchers do (Olson, "Real-time correlative
scan matching", ICRA 2009; Cartographer, slam_toolbox):

1. **Likelihood field.** Each robot-map cell scores exp(-d^2 / 2 sigma^2), d its distance to
   the nearest occupied cell: a wall landing near a wall scores; one landing in what the robot
   never saw scores nothing, and one landing on open floor the robot saw scores
   ``-free_penalty`` (so a repetitive floor shifted by one office, whose end walls land in a
   corridor, loses to the true pose).
2. **Global search.** For every yaw (``coarse_yaw_step_deg``), the scan's wall points are
   turned, drawn into an image and cross-correlated with the field by FFT: the best shift of
   each yaw at once, on a ``coarse_m`` grid.
3. **Local refinement.** The best distinct poses are refined on a finer grid (yaw steps of
   ``fine_yaw_step_deg``, shifts of one fine cell), then by trimmed ICP of the scan's wall
   points onto the robot's occupied cells (a shrinking match distance, 2-D Kabsch steps);
   the best is polished below a cell on a narrow field interpolated between cell centres.
4. **Sure or not.** The refined poses are scored on the fine grid both ways round (the scan's
   walls on the robot's walls, plus ``free_weight`` x free space on free space, plus
   ``back_weight`` x the robot's walls on the scan's own likelihood field where the scan saw
   anything: a floor shifted by one office along a repetitive corridor puts the robot's cross
   walls on the scan's open floor, which one way round alone sees only through the scan's walls): the best is
   kept when the runner-up (a pose more than ``distinct_m`` away at the floor's corners)
   scores below ``runner_up_share`` of it and the scan's free space lands on the robot's free
   space (``overlap_min``); else :class:`UnsureAlignmentError` names both.

Robust to a different resolution (everything is resampled), walls seen as thin surfaces,
speckle and clutter (they add occupied cells that few scan walls land on), and floor parts one
of the two never saw (unseen parts score nothing either way).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..errors import ExitStatus, InputError, PanavError
from ..ingest.gridmap import GridMap
from .frames import Alignment

coarse_m = 0.2  # [m] cell of the global search
coarse_yaw_step_deg = 1.5  # [deg] yaw step of the global search (every yaw, 0-360)
sigma_coarse_m = 0.3  # [m] width of the likelihood field of the global search
fine_m = 0.05  # [m] cell of the local refinement
fine_yaw_step_deg = 0.25  # [deg]
fine_yaw_span_deg = 2.0  # [deg] either side of a coarse pose
sigma_fine_m = 0.1  # [m]
icp_iterations = 30
icp_reach_m = (0.5, 0.3, 0.2, 0.1, 0.06)  # [m] ICP's match distance, shrinking over the iterations
peaks_per_yaw = 3  # shifts kept per yaw of the global search (a repetitive floor's coarse peaks are close)
peak_separation_m = 1.0  # [m] between them
candidates_screened = 16  # distinct coarse poses refined on the fine grid (with a sample of the walls)
candidates_refined = 3  # the best of those, refined by ICP and compared
distinct_m = 0.5  # [m] two poses whose floor corners move more than this apart are different answers
runner_up_share = 0.85  # the best pose is sure when the runner-up scores below this share of it
polish_step_m, polish_span_m = 0.01, 0.05  # [m] the last, sub-cell search of the shift (bilinear field)
polish_yaw_step_deg, polish_yaw_span_deg = 0.04, 0.4  # [deg]
polish_points = 6000  # wall points used by it
overlap_min = 0.45  # share of the scan's free space that must land on the robot's free space (a quarter unseen: 0.55-0.7)
max_wall_points = 20_000  # scan wall points used (a strided sample)
free_weight = 0.5  # weight of the free space landing on free space in a pose's score (the walls' weigh 1)
free_penalty = 0.5  # field value taken off the robot's free cells far from any wall (unknown cells: 0)
back_weight = 1.0  # weight of the robot's walls landing on the scan's walls (the score both ways round)
restart_offsets_m = ((0.3, 0.0), (-0.3, 0.0), (0.0, 0.3), (0.0, -0.3))  # [m] ICP restarts about the best pose


class UnsureAlignmentError(PanavError):
    """``panav align --to`` could not tell the scan's pose for sure (a near-symmetric floor, little overlap).

    ``candidates``: the poses it could not choose between (:class:`Alignment`, best first).
    """

    exit_status = ExitStatus.BAD_INPUT

    def __init__(self, message: str, *, hint: str | None = None, candidates: tuple = ()):
        super().__init__(message, hint=hint)
        self.candidates = tuple(candidates)


@dataclass(frozen=True)
class Registration:
    """The outcome of :func:`register_to_map`.

    Attributes
    ----------
    alignment : Alignment
        scan frame -> robot map frame (``map = R(yaw) scan + (x, y)``), as ``--pair`` stores it.
    score : float
        The pose's agreement: the mean likelihood (0-1) of the scan's walls on the robot map, plus
        ``free_weight`` x the share of its free space on the robot's free space.
    overlap : float
        Share of the scan's free cells that land on the robot map's free cells.
    residual_m : float
        RMS distance of the scan's wall points to the robot's nearest occupied cell (those within 0.2 m) [m].
    inlier_share : float
        Share of the scan's wall points within 0.2 m of an occupied cell.
    confidence : float
        1 - runner-up score / best score (0: two poses fit equally well).
    runner_up : Alignment or None
        The best pose that is a different answer.
    runner_up_score : float
    seconds : float
    """

    alignment: Alignment
    score: float
    overlap: float
    residual_m: float
    inlier_share: float
    confidence: float
    runner_up: Alignment | None
    runner_up_score: float
    seconds: float

    def to_dict(self) -> dict:
        ru = self.runner_up
        return {**self.alignment.to_dict(), "method": "panav align --to (correlative search + ICP)",
                "score": round(self.score, 4), "overlap": round(self.overlap, 4),
                "inlier_share": round(self.inlier_share, 4), "confidence": round(self.confidence, 4),
                "runner_up": None if ru is None else {"x_m": round(ru.x_m, 3), "y_m": round(ru.y_m, 3),
                                                      "yaw_rad": round(ru.yaw_rad, 6),
                                                      "score": round(self.runner_up_score, 4)},
                "seconds": round(self.seconds, 3)}


# --------------------------------------------------------------------------- the two maps as point sets

def scan_points(maps) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(wall points, free points, floor corners) [m] of a bundle's maps (local frame): walls are observed blocked
    cells next to free ones, free points a sample of the traversable cells, corners its free space's box."""
    from scipy import ndimage

    T = maps.traversable
    obs = ~np.isnan(maps.height)
    wall = obs & ~T & ndimage.binary_dilation(T)
    r, c = np.nonzero(wall)
    if len(r) < 20:
        raise InputError("the scan's map shows almost no walls to align", hint="check MAPDIR/traversable.png")
    step = max(1, len(r) // max_wall_points)
    wx, wy = maps.grid.cell_to_world(r[::step], c[::step])
    fr, fc = np.nonzero(T)
    fstep = max(1, len(fr) // 20_000)
    fx, fy = maps.grid.cell_to_world(fr[::fstep], fc[::fstep])
    free = np.column_stack([fx, fy])
    lo, hi = free.min(axis=0), free.max(axis=0)
    corners = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    return np.column_stack([wx, wy]), free, corners


@dataclass
class _Field:
    """A likelihood field on a grid (row 0 north) and the robot map's free cells on it."""

    origin: np.ndarray  # (x, y) [m] of the lower-left corner
    res: float
    L: np.ndarray  # float32 (H, W)
    free: np.ndarray  # bool (H, W)
    seen: np.ndarray | None = None  # bool (H, W): cells the map observed (the scan's own field)

    def cells(self, xy: np.ndarray):
        H = self.L.shape[0]
        col = np.floor((xy[:, 0] - self.origin[0]) / self.res).astype(np.int64)
        row = H - 1 - np.floor((xy[:, 1] - self.origin[1]) / self.res).astype(np.int64)
        ok = (row >= 0) & (row < H) & (col >= 0) & (col < self.L.shape[1])
        return row, col, ok

    def bilinear(self, xy: np.ndarray) -> np.ndarray:
        """The field at points (N, 2) [m], interpolated between cell centres (0 off the grid)."""
        from scipy import ndimage

        H = self.L.shape[0]
        u = (xy[:, 0] - self.origin[0]) / self.res - 0.5
        v = H - 1 - ((xy[:, 1] - self.origin[1]) / self.res - 0.5)
        return ndimage.map_coordinates(self.L, [v, u], order=1, mode="constant", cval=0.0)

    def score(self, xy: np.ndarray) -> float:
        row, col, ok = self.cells(xy)
        v = np.zeros(len(xy), np.float32)
        v[ok] = self.L[row[ok], col[ok]]
        return float(v.mean())

    def agreement(self, walls: np.ndarray, free: np.ndarray) -> float:
        """A pose's score: its walls on the robot's walls, plus its free space on the robot's free space (a turned or
        shifted twin of a floor puts free space on walls and in the unknown)."""
        return self.score(walls) + free_weight * self.on_free(free)

    def on_free(self, xy: np.ndarray) -> float:
        row, col, ok = self.cells(xy)
        f = np.zeros(len(xy), bool)
        f[ok] = self.free[row[ok], col[ok]]
        return float(f.mean())


def _field(robot: GridMap, res: float, sigma: float, margin_m: float) -> _Field:
    """The robot map's likelihood field at ``res`` [m] (its image frame: no yaw), with a margin."""
    from scipy import ndimage

    k = res / robot.resolution
    H, W = robot.values.shape
    pad = int(math.ceil(margin_m / res))
    Hc, Wc = int(math.ceil(H / k)) + 2 * pad, int(math.ceil(W / k)) + 2 * pad
    def resampled(mask: np.ndarray) -> np.ndarray:
        """The robot map's cells of ``mask`` on this grid (rows from the top, the lower-left corner shared, padded)."""
        r, c = np.nonzero(mask)
        out = np.zeros((Hc, Wc), bool)
        out[Hc - 1 - pad - np.floor((H - 1 - r + 0.5) * robot.resolution / res).astype(np.int64),
            pad + np.floor((c + 0.5) * robot.resolution / res).astype(np.int64)] = True
        return out

    occ = resampled(robot.occupied)
    free = resampled(robot.free) & ~occ
    d = ndimage.distance_transform_edt(~occ) * res
    L = np.exp(-(d * d) / (2 * sigma * sigma)).astype(np.float32)
    L[free & (d > 2 * sigma)] -= free_penalty  # a wall where the robot saw open floor contradicts it
    origin = np.array([robot.origin[0] - pad * res, robot.origin[1] - pad * res])
    return _Field(origin, res, L, free)


def _scan_field(maps, res: float, sigma: float) -> _Field:
    """The scan's own likelihood field (its local frame), built as the robot's: walls score, its open floor far
    from a wall is penalised, what it never saw scores nothing."""
    from scipy import ndimage

    k = max(1, int(round(res / maps.grid.resolution)))
    T = maps.traversable
    obs = ~np.isnan(maps.height)
    wall = obs & ~T
    H, W = T.shape
    Hc, Wc = -(-H // k), -(-W // k)

    def blocks(m):
        pad = np.zeros((Hc * k, Wc * k), bool)
        pad[:H, :W] = m
        return pad.reshape(Hc, k, Wc, k).any(axis=(1, 3))

    occ = blocks(wall)
    free = blocks(T) & ~occ
    d = ndimage.distance_transform_edt(~occ) * (k * maps.grid.resolution)
    L = np.exp(-(d * d) / (2 * sigma * sigma)).astype(np.float32)
    L[free & (d > 2 * sigma)] -= free_penalty
    ox, oy = maps.grid.origin_m
    r0 = Hc * k - H  # the padded rows are at the bottom (south): the lower-left corner moves down by them
    return _Field(np.array([ox, oy - r0 * maps.grid.resolution]), k * maps.grid.resolution, L, free, blocks(obs))


def _turn(xy: np.ndarray, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return xy @ np.array([[c, s], [-s, c]])


# --------------------------------------------------------------------------- search

def _global(field: _Field, walls: np.ndarray, yaws: np.ndarray, *, near_xy=None, reach_m=None):
    """For each yaw, the best shift (x, y) [m] of the turned walls by FFT cross-correlation and its score."""
    from scipy import fft

    H, W = field.L.shape
    centre = walls.mean(axis=0)
    pts = walls - centre
    ext = int(math.ceil(np.abs(pts).max() / field.res)) + 2
    Hp, Wp = fft.next_fast_len(H + 2 * ext), fft.next_fast_len(W + 2 * ext)
    FL = fft.rfft2(field.L, s=(Hp, Wp), workers=-1)
    out = []
    for yaw in yaws:  # loop over yaws: one FFT each, vectorised over every shift
        q = _turn(pts, float(yaw))
        # point q at shift 0 lands at (row, col) = (-qy, qx) / res around image (0, 0): wrap-around indices
        rr = np.round(-q[:, 1] / field.res).astype(np.int64) % Hp
        cc = np.round(q[:, 0] / field.res).astype(np.int64) % Wp
        img = np.bincount(rr * Wp + cc, minlength=Hp * Wp).reshape(Hp, Wp).astype(np.float32)  # points per cell
        corr = fft.irfft2(FL * np.conj(fft.rfft2(img, workers=-1)), s=(Hp, Wp), workers=-1)[:H, :W]
        if near_xy is not None:  # only shifts near the hint
            r0, c0, _ = field.cells(np.asarray([near_xy]))
            rad = int(math.ceil(reach_m / field.res))
            mask = np.full((H, W), -np.inf, np.float32)
            mask[max(0, r0[0] - rad):r0[0] + rad + 1, max(0, c0[0] - rad):c0[0] + rad + 1] = 0
            corr = corr + mask
        sup = int(math.ceil(peak_separation_m / field.res))
        for _ in range(peaks_per_yaw):  # the best few shifts of this yaw, each a peak separation from the others
            j = int(np.argmax(corr))
            r, c = divmod(j, W)
            if not np.isfinite(corr[r, c]):
                break
            landing = np.array([field.origin[0] + (c + 0.5) * field.res, field.origin[1] + (H - 1 - r + 0.5) * field.res])
            t = landing - _turn(centre[None], float(yaw))[0]  # where the walls' centre lands = R(yaw) centre + t
            out.append((float(yaw), float(t[0]), float(t[1]), float(corr[r, c]) / len(pts)))
            corr[max(0, r - sup):r + sup + 1, max(0, c - sup):c + sup + 1] = -np.inf
    return out


def _refine(field: _Field, walls: np.ndarray, yaw: float, t: np.ndarray) -> tuple[float, np.ndarray, float]:
    """A finer yaw and shift search around (yaw, t) on ``field`` (vectorised over shifts)."""
    best = (-1.0, yaw, t)
    n = 3
    offs = np.arange(-n, n + 1) * field.res
    dx, dy = np.meshgrid(offs, offs)
    shifts = np.column_stack([dx.ravel(), dy.ravel()])
    sr = np.round(-shifts[:, 1] / field.res).astype(np.int64)
    sc = np.round(shifts[:, 0] / field.res).astype(np.int64)
    H, W = field.L.shape
    pad = 2 * n  # a frame of zeros round the field: every shifted cell of a point on or near the grid lies in it
    Lp = np.zeros((H + 2 * pad, W + 2 * pad), field.L.dtype)
    Lp[pad:pad + H, pad:pad + W] = field.L
    flat, Wp = Lp.ravel(), W + 2 * pad
    step = sr * Wp + sc  # (S,) each shift as a step in the padded field's flat index
    for dyaw in np.radians(np.arange(-fine_yaw_span_deg, fine_yaw_span_deg + 1e-9, fine_yaw_step_deg)):
        q = _turn(walls, yaw + dyaw) + t
        row, col, _ = field.cells(q)
        # points off the grid by more than the shifts reach score 0 at every shift: left out
        near = (row >= -n) & (row < H + n) & (col >= -n) & (col < W + n)
        # the points' distinct cells, each weighted by its points (walls sampled finer than the field share cells)
        key, count = np.unique((row[near] + pad) * Wp + (col[near] + pad), return_counts=True)
        v = flat[key[None, :] + step[:, None]] @ count / len(q)
        j = int(np.argmax(v))
        if v[j] > best[0]:
            best = (float(v[j]), yaw + dyaw, t + shifts[j])
    return best[1], best[2], best[0]


def _icp(walls: np.ndarray, tree, occ_xy: np.ndarray, yaw: float, t: np.ndarray) -> tuple[float, np.ndarray]:
    """Trimmed point-to-point ICP of the wall points onto the robot's occupied cells."""
    for it in range(icp_iterations):  # loop over iterations, vectorised over points
        reach = icp_reach_m[min(len(icp_reach_m) - 1, it * len(icp_reach_m) // icp_iterations)]
        q = _turn(walls, yaw) + t
        d, j = tree.query(q, distance_upper_bound=reach, workers=-1)
        ok = np.isfinite(d)
        if ok.sum() < 10:
            break
        p, m = walls[ok], occ_xy[j[ok]]
        pc, mc = p.mean(axis=0), m.mean(axis=0)
        P, M = p - pc, m - mc
        yaw_new = math.atan2(float((P[:, 0] * M[:, 1] - P[:, 1] * M[:, 0]).sum()),
                             float((P[:, 0] * M[:, 0] + P[:, 1] * M[:, 1]).sum()))
        t_new = mc - _turn(pc[None], yaw_new)[0]
        done = abs(yaw_new - yaw) < 1e-6 and np.hypot(*(t_new - t)) < 1e-5
        yaw, t = yaw_new, t_new
        if done:
            break
    return yaw, t


def _polish(field: _Field, walls: np.ndarray, yaw: float, t: np.ndarray) -> tuple[float, np.ndarray]:
    """A sub-cell search of yaw and shift maximising the bilinear field (the last few millimetres).

    Coarse to fine: the whole span (:data:`polish_span_m`, :data:`polish_yaw_span_deg`) at three steps, then the
    steps themselves (:data:`polish_step_m`, :data:`polish_yaw_step_deg`) about its best; the field is smooth at
    this scale, and it costs an eighth of searching the span at the fine steps."""
    pts = walls[:: max(1, len(walls) // polish_points)]
    passes = ((polish_span_m, 3 * polish_step_m, polish_yaw_span_deg, 3 * polish_yaw_step_deg),
              (2 * polish_step_m, polish_step_m, 2 * polish_yaw_step_deg, polish_yaw_step_deg))
    for span, step, yaw_span, yaw_step in passes:
        yaw, t = _search_about(field, pts, yaw, t, span, step, yaw_span, yaw_step)
    return yaw, t


def _search_about(field: _Field, pts: np.ndarray, yaw: float, t: np.ndarray, span_m: float, step_m: float,
                  yaw_span_deg: float, yaw_step_deg: float) -> tuple[float, np.ndarray]:
    """The best pose on the grid of shifts (+-``span_m`` at ``step_m``) and yaws about (yaw, t), by the bilinear field."""
    def steps(span, step):
        n = int(math.ceil(span / step - 1e-9))
        return np.arange(-n, n + 1) * step

    dx, dy = (a.ravel() for a in np.meshgrid(steps(span_m, step_m), steps(span_m, step_m)))
    best = (-np.inf, yaw, t)
    for dyaw in np.radians(steps(yaw_span_deg, yaw_step_deg)):
        q = _turn(pts, yaw + dyaw) + t  # (N, 2); every shift at once: (S, N) points
        xy = np.stack([q[None, :, 0] + dx[:, None], q[None, :, 1] + dy[:, None]], axis=-1).reshape(-1, 2)
        v = field.bilinear(xy).reshape(len(dx), len(pts)).mean(axis=1)
        j = int(np.argmax(v))
        if v[j] > best[0]:
            best = (float(v[j]), yaw + dyaw, t + np.array([dx[j], dy[j]]))
    return best[1], best[2]


def _corner_distance(a: tuple[float, np.ndarray], b: tuple[float, np.ndarray], corners: np.ndarray) -> float:
    return float(np.max(np.hypot(*(_turn(corners, a[0]) + a[1] - _turn(corners, b[0]) - b[1]).T)))


def _global_pair(field: _Field, walls: np.ndarray, yaws: np.ndarray, s_img: np.ndarray, m_img: np.ndarray):
    """For each yaw, the shift that takes the scan point ``s_img`` onto ``m_img`` and its score."""
    out = []
    for yaw in yaws:  # loop over yaws, vectorised over points
        t = m_img - _turn(s_img[None], float(yaw))[0]
        out.append((float(yaw), float(t[0]), float(t[1]), field.score(_turn(walls, float(yaw)) + t)))
    return out


def register_to_map(bundle, robot: GridMap, *, near: tuple[float, float, float] | None = None,
                    near_reach_m: float = 2.0, near_yaw_deg: float = 15.0,
                    pair: tuple[tuple[float, float], tuple[float, float]] | None = None) -> Registration:
    """Find the scan -> robot map transform of a bundle (see the module docstring).

    Parameters
    ----------
    bundle : MapBundle
        The scan's maps (any resolution; a georeferenced scan's offset is accounted for).
    robot : GridMap
        The robot's map (:func:`panav.ingest.gridmap.load_map`; any resolution, an origin yaw).
    near : (x [m], y [m], yaw [rad]), optional, keyword-only
        A rough guess of the scan -> map transform: the search keeps within ``near_reach_m`` [m]
        and ``near_yaw_deg`` [deg] of it.
    pair : ((scan x, y), (map x, y)) [m], optional, keyword-only
        One scan point and its place on the robot map: every yaw is searched about it.

    Returns
    -------
    Registration

    Raises
    ------
    UnsureAlignmentError
        Two different poses fit nearly as well, or the scan's free space barely lands on the robot's.
    InputError
        Either map shows (almost) no walls.
    """
    from scipy import ndimage
    from scipy.spatial import cKDTree

    t0 = time.perf_counter()
    if int(robot.occupied.sum()) < 20:
        raise InputError(f"{robot.path}: the robot map shows almost no occupied cells to align to")
    walls, free, corners = scan_points(bundle.maps)
    off = np.asarray((bundle.frame_offset_m or (0.0, 0.0))[:2], np.float64)
    ryaw = float(robot.origin[2])
    ro = np.asarray(robot.origin[:2], np.float64)
    coarse = _field(robot, max(coarse_m, robot.resolution), sigma_coarse_m, 2.0)
    fine = _field(robot, max(fine_m, robot.resolution), sigma_fine_m, 1.0)
    sharp = _field(robot, robot.resolution, max(robot.resolution, 0.03), 1.0)  # the robot's own cells, narrow
    # a guess is in the robot's world frame from the scan's frame: into the robot image's frame, from local coordinates
    if near is not None:
        g = Alignment(*near).after_shift(off)
        yaw_img = g.yaw_rad - ryaw
        t_img = _turn((np.array([g.x_m, g.y_m]) - ro)[None], -ryaw)[0] + ro
        yaws = yaw_img + np.radians(np.arange(-near_yaw_deg, near_yaw_deg + 1e-9, coarse_yaw_step_deg))
        centre = walls.mean(axis=0)
        near_xy = _turn(centre[None], yaw_img)[0] + t_img
    else:
        yaws = np.radians(np.arange(0.0, 360.0, coarse_yaw_step_deg))
        near_xy = None
    if pair is not None:  # one point tied: every yaw about it (the shift follows from the yaw)
        s_img = np.asarray(pair[0], np.float64) - off
        m_img = _turn((np.asarray(pair[1], np.float64) - ro)[None], -ryaw)[0] + ro
        poses = _global_pair(coarse, walls, np.radians(np.arange(0.0, 360.0, coarse_yaw_step_deg / 3)), s_img, m_img)
    else:
        poses = _global(coarse, walls, yaws, near_xy=near_xy, reach_m=near_reach_m)
    poses.sort(key=lambda p: -p[3])
    picked: list[tuple[float, np.ndarray]] = []
    for yaw, x, y, _ in poses:  # the best distinct coarse poses
        cand = (yaw, np.array([x, y]))
        if all(_corner_distance(cand, p, corners) > distinct_m for p in picked):
            picked.append(cand)
        if len(picked) >= candidates_screened:
            break
    sample = walls[:: max(1, len(walls) // polish_points)]
    screened = []
    for yaw, t in picked:  # a fine search of each with a sample of the walls: the coarse field is blurry
        yaw, t, sc = _refine(fine, sample, yaw, t)
        screened.append((sc, yaw, t))
    screened.sort(key=lambda r: -r[0])
    picked = [(yaw, t) for _, yaw, t in screened[:candidates_refined]]
    occ_r, occ_c = np.nonzero(robot.occupied)
    H = robot.values.shape[0]
    occ_xy = np.column_stack([ro[0] + (occ_c + 0.5) * robot.resolution,
                              ro[1] + (H - 1 - occ_r + 0.5) * robot.resolution])
    tree = cKDTree(occ_xy)
    back = _scan_field(bundle.maps, max(fine_m, bundle.maps.grid.resolution), sigma_fine_m)
    rr, rc = np.nonzero(robot.occupied & ndimage.binary_dilation(robot.free))  # the robot's walls that face free space
    step = max(1, len(rr) // max_wall_points)
    rwall_xy = np.column_stack([ro[0] + (rc[::step] + 0.5) * robot.resolution,
                                ro[1] + (H - 1 - rr[::step] + 0.5) * robot.resolution])

    def agree(yaw: float, t: np.ndarray) -> float:
        """A pose's score both ways round: the scan's walls and free space on the robot map's
        (:meth:`_Field.agreement`), plus ``back_weight`` x the robot's walls on the scan's own field, where the
        scan saw anything (a floor shifted along a repetitive corridor puts the robot's cross walls on the scan's
        open floor)."""
        q = _turn(rwall_xy - t, -yaw)  # the robot's walls in the scan's frame
        row, col, ok = back.cells(q)
        ok[ok] = back.seen[row[ok], col[ok]]
        there = float(back.L[row[ok], col[ok]].mean()) if ok.sum() >= 20 else 0.0
        return fine.agreement(_turn(walls, yaw) + t, _turn(free, yaw) + t) + back_weight * there

    refined = []
    for yaw, t in picked:  # loop over a few candidates
        yaw, t = _icp(walls, tree, occ_xy, yaw, t)
        refined.append(((yaw, t), agree(yaw, t)))
    refined.sort(key=lambda r: -r[1])

    def finish(pose):  # ICP may stop a cell or two short on cluttered maps: the field's own search, then polish
        y, tt = pose
        for _ in range(2):
            y1, t1, _ = _refine(fine, sample, y, tt)
            moved = float(np.hypot(*(t1 - tt))) > fine.res or abs(y1 - y) > math.radians(fine_yaw_step_deg)
            y, tt = _polish(sharp, walls, y1, t1)
            if not moved:
                break
        return (y, tt), agree(y, tt)

    finished = [finish(refined[0][0])]
    for pose, sc in refined[1:]:  # a different answer that scores better is finished too, and compared
        if sc > finished[0][1] and all(_corner_distance(pose, f[0], corners) > distinct_m for f in finished):
            finished.append(finish(pose))
    finished.sort(key=lambda r: -r[1])
    base = finished[0][0]
    restarts = []
    for dx, dy in restart_offsets_m:  # restarts about the best: ICP stops in the nearest basin (a corridor's
        # furniture-lined walls hold a pose a few decimetres along it); the whole score judges where they end
        p = _icp(sample, tree, occ_xy, base[0], base[1] + np.array([dx, dy]))  # a sample of the walls: cheap
        if 2 * fine.res < _corner_distance(p, base, corners) <= distinct_m:
            restarts.append((agree(*p), p))
    top = max(restarts, key=lambda r: r[0]) if restarts else None
    if top is not None and top[0] > refined[0][1]:  # finished (the costly part) only when it starts out better
        p = finish(top[1])
        if p[1] > finished[0][1] + 1e-9:
            finished[0] = p
    (yaw, t), best = finished[0]
    refined = finished + [r for r in refined[1:] if all(_corner_distance(r[0], f[0], corners) > distinct_m
                                                         for f in finished)]
    runner = next(((p, s) for p, s in refined[1:] if _corner_distance(p, (yaw, t), corners) > distinct_m), None)
    if runner is None:  # every refined pose fell into the best's basin: the best distinct screened pose, refined
        other = next(((y, tt) for _, y, tt in screened if _corner_distance((y, tt), (yaw, t), corners) > 2 * distinct_m),
                     None)
        if other is not None:
            p = _icp(walls, tree, occ_xy, *other)
            if _corner_distance(p, (yaw, t), corners) > distinct_m:
                runner = (p, agree(*p))
    q = _turn(walls, yaw) + t
    d, _ = tree.query(q, distance_upper_bound=0.2, workers=-1)
    inl = np.isfinite(d)
    resid = float(np.sqrt(np.mean(d[inl] ** 2))) if inl.any() else float("inf")
    overlap = fine.on_free(_turn(free, yaw) + t)

    def world(p) -> Alignment:  # image frame -> robot world (its origin yaw), after the scan's local shift
        y_img, t_img = p
        yw = y_img + ryaw
        tw = _turn((t_img - ro)[None], ryaw)[0] + ro
        local = Alignment(float(tw[0]), float(tw[1]), float(math.atan2(math.sin(yw), math.cos(yw))), resid, 0)
        return local.after_shift(-off)  # the stored transform takes scan-frame points (scan = local + offset)

    a = world((yaw, t))
    ru, ru_score = (world(runner[0]), runner[1]) if runner else (None, 0.0)
    conf = 1.0 - ru_score / best if best > 0 else 0.0
    reg = Registration(a, best, overlap, resid, float(inl.mean()), conf, ru, ru_score, time.perf_counter() - t0)
    if runner is not None and ru_score >= runner_up_share * best:
        raise UnsureAlignmentError(
            f"two poses fit the robot map nearly as well: x {a.x_m:.2f} m, y {a.y_m:.2f} m, yaw "
            f"{math.degrees(a.yaw_rad):.1f} deg (score {best:.3f}) and x {ru.x_m:.2f} m, y {ru.y_m:.2f} m, yaw "
            f"{math.degrees(ru.yaw_rad):.1f} deg (score {ru_score:.3f})",
            hint="give one point pair (--pair scan_x,scan_y:map_x,map_y) or a rough guess (--near x,y,yaw)",
            candidates=(a, ru))
    if overlap < overlap_min:
        raise UnsureAlignmentError(
            f"only {overlap:.0%} of the scan's free space lands on the robot map's free space at the best pose "
            f"(x {a.x_m:.2f} m, y {a.y_m:.2f} m, yaw {math.degrees(a.yaw_rad):.1f} deg)",
            hint="are they maps of the same floor? give --near x,y,yaw or point pairs with --pair", candidates=(a,))
    return reg


def to_robot_image(alignment: Alignment, bundle, robot: GridMap, xy_local: np.ndarray) -> np.ndarray:
    """Points of the bundle's maps (local frame [m], (N, 2)) in the robot map's image frame [m] (its origin, no
    yaw): where :func:`panav.render.alignment_image` draws them."""
    off = np.asarray((bundle.frame_offset_m or (0.0, 0.0))[:2], np.float64)
    world = alignment.apply(np.asarray(xy_local, np.float64) + off)
    ro = np.asarray(robot.origin[:2], np.float64)
    return _turn(world - ro, -float(robot.origin[2])) + ro

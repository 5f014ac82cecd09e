"""Compiled ray casting of the lidar simulator (numba): first returns through a voxel grid (3-D DDA).

Amanatides and Woo's traversal: from the ray's origin, step to whichever voxel boundary (x, y or z) comes first,
until an occupied voxel or the range. The return is the point where the ray enters that voxel, with the axis of the
face it entered (its normal) and the cosine of the angle of incidence on it. The voxels are uint8: :data:`SOLID`
stops every ray; :data:`GLASS` is specular: it returns a given share of the rays that meet it within a cone about
its normal and lets every other ray through; :data:`SCREEN` is translucent (frosted glass, a slatted or perforated
panel): it returns a given share of the rays that meet it at any angle. Each crossing of a pane or a screen is one
seeded draw, a hash of the ray's index: the same map whatever the threads.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange


SOLID = 1  # a voxel of a wall, a floor or furniture
GLASS = 2  # a voxel of a glass pane
SCREEN = 3  # a voxel of a translucent screen


@njit(cache=True, nogil=True)
def _unit(n, k):
    """A uniform draw in [0, 1) from the integers ``n`` and ``k`` (splitmix64's finaliser)."""
    z = np.uint64(n) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(k + 1) * np.uint64(0xD1B54A32D192ED03)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True, nogil=True)
def _ray(occ, lo, size, ox, oy, oz, dx, dy, dz, max_range, glass_p, glass_cos, screen_p, ray_id):
    """(t [m], face axis) of the first voxel along the ray that returns it, or (inf, -1): a :data:`SOLID` one, a
    pane of :data:`GLASS` met with a cosine of incidence >= ``glass_cos`` where the ray's draw (``ray_id`` and the
    count of panes crossed) falls under ``glass_p``, or a :data:`SCREEN` where the draw falls under ``screen_p``."""
    nx, ny, nz = occ.shape
    fx, fy, fz = (ox - lo[0]) / size, (oy - lo[1]) / size, (oz - lo[2]) / size
    i, j, k = int(math.floor(fx)), int(math.floor(fy)), int(math.floor(fz))
    if i < 0 or j < 0 or k < 0 or i >= nx or j >= ny or k >= nz:
        return np.inf, -1
    si = 1 if dx > 0 else -1
    sj = 1 if dy > 0 else -1
    sk = 1 if dz > 0 else -1
    big = 1e30
    tdx = size / abs(dx) if dx != 0 else big
    tdy = size / abs(dy) if dy != 0 else big
    tdz = size / abs(dz) if dz != 0 else big
    tx = ((i + (1 if dx > 0 else 0)) - fx) * size / dx if dx != 0 else big
    ty = ((j + (1 if dy > 0 else 0)) - fy) * size / dy if dy != 0 else big
    tz = ((k + (1 if dz > 0 else 0)) - fz) * size / dz if dz != 0 else big
    t = 0.0
    axis = -1
    in_glass = False
    panes = 0
    while t <= max_range:
        if tx < ty and tx < tz:
            i += si
            t = tx
            tx += tdx
            axis = 0
        elif ty < tz:
            j += sj
            t = ty
            ty += tdy
            axis = 1
        else:
            k += sk
            t = tz
            tz += tdz
            axis = 2
        if i < 0 or j < 0 or k < 0 or i >= nx or j >= ny or k >= nz:
            return np.inf, -1
        v = occ[i, j, k]
        if v == SOLID:
            return t, axis
        if v == GLASS or v == SCREEN:
            if not in_glass:  # entering a pane or a screen: one draw
                in_glass = True
                if v == SCREEN:
                    hit = _unit(ray_id, panes) < screen_p
                else:
                    cos_i = abs(dx) if axis == 0 else abs(dy) if axis == 1 else abs(dz)
                    hit = cos_i >= glass_cos and _unit(ray_id, panes) < glass_p
                if hit:
                    return t, axis
                panes += 1
        else:
            in_glass = False
    return np.inf, -1


@njit(cache=True, parallel=True)
def cast(occ, lo, size, poses, dirs, spin, max_range, glass_p, glass_cos, screen_p, salt):
    """Every beam ``dirs`` (float64 (B, 3), unit) from every pose (float64 (P, 3) [m]), turned about z by the pose's
    ``spin`` [rad], through ``occ`` (uint8 (X, Y, Z): 0 empty, :data:`SOLID`, :data:`GLASS`, :data:`SCREEN`; corner
    ``lo`` [m], ``size`` [m] voxels); a pane returns ``glass_p`` of the rays within ``glass_cos`` of its normal, a
    screen ``screen_p`` of every ray (draws seeded by ``salt``): (points float64 (P*B, 3)
    [m], NaN for no return; face axis int8; cosine of incidence)."""
    P, B = poses.shape[0], dirs.shape[0]
    pts = np.full((P * B, 3), np.nan)
    face = np.full(P * B, -1, np.int8)
    cosi = np.zeros(P * B)
    for p in prange(P):
        c, s = math.cos(spin[p]), math.sin(spin[p])
        for b in range(B):
            dx = c * dirs[b, 0] - s * dirs[b, 1]
            dy = s * dirs[b, 0] + c * dirs[b, 1]
            dz = dirs[b, 2]
            n = p * B + b
            t, axis = _ray(occ, lo, size, poses[p, 0], poses[p, 1], poses[p, 2], dx, dy, dz, max_range, glass_p,
                           glass_cos, screen_p, n + salt * P * B)
            if axis >= 0:
                pts[n, 0] = poses[p, 0] + t * dx
                pts[n, 1] = poses[p, 1] + t * dy
                pts[n, 2] = poses[p, 2] + t * dz
                face[n] = axis
                cosi[n] = abs(dx) if axis == 0 else abs(dy) if axis == 1 else abs(dz)
    return pts, face, cosi


@njit(cache=True)
def trace_free(free, x0, y0, x1, y1, res, H):
    """Mark in ``free`` (bool (H, W), row 0 north, grid corner at the origin) the cells a segment (x0, y0) ->
    (x1, y1) [m] crosses before its end (a half-cell step; the end cell is left to the caller)."""
    W = free.shape[1]
    n = int(math.hypot(x1 - x0, y1 - y0) / (0.5 * res))
    for k in range(n):
        t = k / max(n, 1)
        col = int(math.floor((x0 + t * (x1 - x0)) / res))
        row = H - 1 - int(math.floor((y0 + t * (y1 - y0)) / res))
        if 0 <= row < H and 0 <= col < W:
            free[row, col] = True


@njit(cache=True)
def trace_all(free, starts, ends, res, H):
    """:func:`trace_free` for every segment (``starts``, ``ends``: float64 (N, 2) [m])."""
    for i in range(starts.shape[0]):
        trace_free(free, starts[i, 0], starts[i, 1], ends[i, 0], ends[i, 1], res, H)

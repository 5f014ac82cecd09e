"""Compiled kernel of :mod:`panav.maps.lidar`: horizontal rays carved from the sensor's poses."""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange


@njit(cache=True, parallel=True)
def carve(occ, rows, cols, max_cells, n_rays, out):
    """Mark in ``out`` (bool (H, W)) every cell a ray from a pose (``rows``, ``cols``: int64 (P,)) crosses before an
    ``occ`` cell or ``max_cells`` cells; ``n_rays`` rays per pose, evenly spread. Poses are split among threads; a
    cell written twice gets the same value."""
    H, W = occ.shape
    for p in prange(rows.shape[0]):
        r0 = rows[p]
        c0 = cols[p]
        if occ[r0, c0]:
            continue
        for k in range(n_rays):
            a = 2.0 * math.pi * k / n_rays
            dr = -math.sin(a)
            dc = math.cos(a)
            fr = r0 + 0.5
            fc = c0 + 0.5
            for _ in range(max_cells * 2):
                fr += dr * 0.5
                fc += dc * 0.5
                i = int(math.floor(fr))
                j = int(math.floor(fc))
                if i < 0 or i >= H or j < 0 or j >= W or occ[i, j]:
                    break
                out[i, j] = True
    return out

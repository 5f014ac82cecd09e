"""Compiled helpers of the topology stage."""
from __future__ import annotations

import numpy as np
from numba import njit

MAX_VOXELS = 64_000_000  # a dense bitmap larger than this falls back to sorting


@njit(cache=True, nogil=True)
def voxel_first(points, voxel, lo, dims):
    """Indices of the first point in each occupied voxel (a dense bitmap over the box)."""
    nx, ny, nz = dims[0], dims[1], dims[2]
    seen = np.zeros(nx * ny * nz, np.bool_)
    keep = np.empty(points.shape[0], np.int64)
    m = 0
    inv = 1.0 / voxel
    for i in range(points.shape[0]):
        a = int((points[i, 0] - lo[0]) * inv)
        b = int((points[i, 1] - lo[1]) * inv)
        c = int((points[i, 2] - lo[2]) * inv)
        a = min(max(a, 0), nx - 1)
        b = min(max(b, 0), ny - 1)
        c = min(max(c, 0), nz - 1)
        k = (a * ny + b) * nz + c
        if not seen[k]:
            seen[k] = True
            keep[m] = i
            m += 1
    return keep[:m]

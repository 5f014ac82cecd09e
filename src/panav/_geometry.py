"""Small geometry helpers shared by the stages (polyline simplification)."""
from __future__ import annotations

import numpy as np
from numba import njit

simplify_tol_default = 0.05  # [m] max deviation of the simplified polyline from the input


@njit(cache=True)
def _rdp_keep(x, y, tol):
    n = x.shape[0]
    keep = np.zeros(n, np.bool_)
    keep[0] = True
    keep[n - 1] = True
    stack = [(0, n - 1)]
    while len(stack) > 0:
        a, b = stack.pop()
        if b <= a + 1:
            continue
        dx, dy = x[b] - x[a], y[b] - y[a]
        norm = np.hypot(dx, dy)
        best, bi = -1.0, -1
        for i in range(a + 1, b):
            if norm > 0:
                d = abs(dy * (x[i] - x[a]) - dx * (y[i] - y[a])) / norm
            else:
                d = np.hypot(x[i] - x[a], y[i] - y[a])
            if d > best:
                best, bi = d, i
        if best > tol:
            keep[bi] = True
            stack.append((a, bi))
            stack.append((bi, b))
    return keep


def simplify(points_m: np.ndarray, tol_m: float = simplify_tol_default) -> np.ndarray:
    """Ramer-Douglas-Peucker simplification of a polyline (N, 2) [m]."""
    if len(points_m) <= 2:
        return points_m.copy()
    keep = _rdp_keep(points_m[:, 0].astype(np.float64), points_m[:, 1].astype(np.float64), float(tol_m))
    return points_m[keep]


def self_intersects(poly: np.ndarray) -> bool:
    """True when two non-adjacent edges of the closed polygon (K, 2) cross (vectorised over edge pairs)."""
    a, b = poly, np.roll(poly, -1, axis=0)
    k = len(poly)
    i, j = np.triu_indices(k, 2)
    keep = ~((i == 0) & (j == k - 1))  # the first and last edges share a vertex
    i, j = i[keep], j[keep]
    if i.size == 0:
        return False

    def cross(o, p, q):
        return (p[..., 0] - o[..., 0]) * (q[..., 1] - o[..., 1]) - (p[..., 1] - o[..., 1]) * (q[..., 0] - o[..., 0])

    d1, d2 = cross(a[i], b[i], a[j]), cross(a[i], b[i], b[j])
    d3, d4 = cross(a[j], b[j], a[i]), cross(a[j], b[j], b[i])
    return bool(np.any((d1 * d2 < 0) & (d3 * d4 < 0)))

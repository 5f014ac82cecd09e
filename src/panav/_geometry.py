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


def self_intersects(poly: np.ndarray, *, chunk_pairs: int = 1 << 20) -> bool:
    """True when two non-adjacent edges of the closed polygon (K, 2) [m] cross.

    A sweep over x: only edges whose x-extents overlap are tested, in blocks of at most
    ``chunk_pairs`` pairs (vectorised), so a room outline of K vertices costs O(K log K)
    plus its overlapping pairs, in bounded memory.
    """
    a = np.asarray(poly, np.float64)
    b = np.roll(a, -1, axis=0)
    k = len(a)
    if k < 4:
        return False
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    order = np.argsort(lo[:, 0], kind="stable")
    xs = lo[order, 0]
    reach = np.searchsorted(xs, hi[order, 0], side="right")  # sorted edges starting before each one ends
    counts = np.maximum(reach - np.arange(k) - 1, 0)
    ends = np.cumsum(counts)
    first = 0
    while first < k:  # blocks of sorted edges whose candidate pairs fit in one chunk
        last = int(np.searchsorted(ends, (ends[first - 1] if first else 0) + chunk_pairs, side="right"))
        last = max(last, first + 1)
        n = counts[first:last]
        if n.sum():
            i_s = np.repeat(np.arange(first, last), n)
            within = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
            ei, ej = order[i_s], order[i_s + 1 + within]
            gap = np.abs(ei - ej)
            keep = (gap != 1) & (gap != k - 1)  # edges that share a vertex
            keep &= (lo[ei, 1] <= hi[ej, 1]) & (lo[ej, 1] <= hi[ei, 1])  # y-extents overlap too
            ei, ej = ei[keep], ej[keep]
            if ei.size and _any_crossing(a[ei], b[ei], a[ej], b[ej]):
                return True
        first = last
    return False


def _any_crossing(p1: np.ndarray, p2: np.ndarray, q1: np.ndarray, q2: np.ndarray) -> bool:
    """True when any segment p1-p2 properly crosses its q1-q2 (arrays (N, 2))."""
    def cross(o, p, q):
        return (p[:, 0] - o[:, 0]) * (q[:, 1] - o[:, 1]) - (p[:, 1] - o[:, 1]) * (q[:, 0] - o[:, 0])

    d1, d2 = cross(p1, p2, q1), cross(p1, p2, q2)
    d3, d4 = cross(q1, q2, p1), cross(q1, q2, p2)
    return bool(np.any((d1 * d2 < 0) & (d3 * d4 < 0)))

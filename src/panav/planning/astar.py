"""A* on an 8-connected grid, compiled with numba.

The cost of a move is its length in cells (1 or sqrt(2)) times the cost of the cell
entered; cells cost >= 1 (:data:`FREE_COST`) or are blocked (infinite). The heuristic is
the octile distance, admissible and consistent for these costs, so the path is optimal.

An optional ``order`` grid (int16, -1 forbidden) constrains the path to visit regions
in sequence: a move from a cell of order i may enter only cells of order i or i + 1.
With every free cell at order 0 this is plain A*.

Open list: a binary heap over parallel arrays (priority, cell), with lazy deletion of
stale entries.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..errors import InputError

SQRT2 = np.sqrt(2.0)
FREE_COST = 1.0  #: cost of a free cell (the minimum)
TIE_BREAK = 1e-9  # among equal f, expand the cell nearer the goal first (keeps the path optimal)


@njit(cache=True, nogil=True)
def _push(hp, hc, n, pri, cell):
    if n == hp.shape[0]:
        hp2 = np.empty(hp.shape[0] * 2, np.float64)
        hc2 = np.empty(hc.shape[0] * 2, np.int64)
        hp2[:n] = hp[:n]
        hc2[:n] = hc[:n]
        hp, hc = hp2, hc2
    i = n
    hp[i] = pri
    hc[i] = cell
    while i > 0:
        p = (i - 1) >> 1
        if hp[p] <= hp[i]:
            break
        hp[p], hp[i] = hp[i], hp[p]
        hc[p], hc[i] = hc[i], hc[p]
        i = p
    return hp, hc, n + 1


@njit(cache=True, nogil=True)
def _pop(hp, hc, n):
    pri, cell = hp[0], hc[0]
    n -= 1
    hp[0] = hp[n]
    hc[0] = hc[n]
    i = 0
    while True:
        left = 2 * i + 1
        if left >= n:
            break
        m = left
        if left + 1 < n and hp[left + 1] < hp[left]:
            m = left + 1
        if hp[i] <= hp[m]:
            break
        hp[m], hp[i] = hp[i], hp[m]
        hc[m], hc[i] = hc[i], hc[m]
        i = m
    return pri, cell, n


@njit(cache=True, nogil=True)
def _astar(cost, order, use_order, start, goal, W):
    """A* over a flat grid whose outer ring is blocked (so no bounds checks are needed)."""
    n_cells = cost.shape[0]
    g = np.full(n_cells, np.inf)
    parent = np.full(n_cells, -1, np.int64)
    closed = np.zeros(n_cells, np.bool_)
    hp = np.empty(4096, np.float64)
    hc = np.empty(4096, np.int64)
    gr = goal // W
    gc = goal - gr * W
    g[start] = 0.0
    offs = np.array([-W - 1, -W, -W + 1, -1, 1, W - 1, W, W + 1])
    steps = np.array([SQRT2, 1.0, SQRT2, 1.0, 1.0, SQRT2, 1.0, SQRT2])
    hp, hc, n = _push(hp, hc, 0, 0.0, start)
    expanded = 0
    while n > 0:
        _, u, n = _pop(hp, hc, n)
        if closed[u]:
            continue  # a stale entry
        closed[u] = True
        expanded += 1
        if u == goal:
            break
        ou = order[u] if use_order else 0
        gu = g[u]
        for k in range(8):
            v = u + offs[k]
            cv = cost[v]
            if cv == np.inf or closed[v]:
                continue
            if use_order:
                ov = order[v]
                if ov != ou and ov != ou + 1:
                    continue
            ng = gu + steps[k] * cv
            if ng < g[v]:
                g[v] = ng
                parent[v] = u
                vr = v // W
                dr = abs(vr - gr)
                dc = abs(v - vr * W - gc)
                h = (max(dr, dc) - min(dr, dc)) + SQRT2 * min(dr, dc)
                hp, hc, n = _push(hp, hc, n, ng + h * (1.0 + TIE_BREAK), v)
    if not closed[goal]:
        return np.empty(0, np.int64), np.inf, expanded
    length = 0
    v = goal
    while v != -1:
        length += 1
        v = parent[v]
    path = np.empty(length, np.int64)
    v = goal
    for i in range(length - 1, -1, -1):
        path[i] = v
        v = parent[v]
    return path, g[goal], expanded


def astar(cost: np.ndarray, start: tuple[int, int], goal: tuple[int, int], *,
          order: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """Cheapest 8-connected path from ``start`` to ``goal``.

    Parameters
    ----------
    cost : ndarray of float32, shape (H, W)
        Cost of entering each cell (>= 1; ``inf`` blocked).
    start, goal : (int, int)
        (row, col) cells.
    order : ndarray of int16, shape (H, W), optional, keyword-only
        Region sequence number per cell (-1 forbidden); a move may stay in its region
        or enter the next one.

    Returns
    -------
    cells : ndarray of int32, shape (K, 2)
        (row, col) from start to goal; empty (0, 2) when there is no path.
    cost : float
        Total path cost [cells x cell cost]; ``inf`` when there is no path.
    """
    cost = np.ascontiguousarray(cost, dtype=np.float32)
    H, W = cost.shape
    for name, (r, c) in (("start", start), ("goal", goal)):
        if not (0 <= r < H and 0 <= c < W):
            raise InputError(f"A* {name} {(r, c)} is off the {H} x {W} grid")
    use_order = order is not None
    if use_order and order.shape != cost.shape:
        raise InputError("order grid and cost grid differ in shape")
    if not (np.isfinite(cost[start]) and np.isfinite(cost[goal])):
        return np.empty((0, 2), np.int32), float("inf")
    if use_order and (order[start] < 0 or order[goal] < 0):
        return np.empty((0, 2), np.int32), float("inf")
    Wp = W + 2  # a blocked border ring replaces bounds checks
    padded = np.full((H + 2, Wp), np.inf, np.float32)
    padded[1:-1, 1:-1] = cost
    if use_order:
        order_arr = np.full((H + 2, Wp), -1, np.int16)
        order_arr[1:-1, 1:-1] = order
    else:
        order_arr = np.zeros((1, 1), np.int16)
    s_flat = (int(start[0]) + 1) * Wp + int(start[1]) + 1
    g_flat = (int(goal[0]) + 1) * Wp + int(goal[1]) + 1
    flat, total, _ = _astar(padded.ravel(), order_arr.ravel(), use_order, s_flat, g_flat, Wp)
    if flat.size == 0:
        return np.empty((0, 2), np.int32), float("inf")
    r, c = np.divmod(flat, Wp)
    return np.column_stack([r - 1, c - 1]).astype(np.int32), float(total)

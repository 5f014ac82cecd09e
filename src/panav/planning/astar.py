"""A* on an 8-connected grid, compiled with numba.

The cost of a move is its length in cells (1 or sqrt(2)) times the cost of the cell
entered; cells cost >= 1 (:data:`FREE_COST`) or are blocked (infinite). The heuristic is
the octile distance, admissible and consistent for these costs, so the path is optimal.

An optional ``order`` grid (int16, -1 forbidden) constrains the path to visit regions
in sequence: a move from a cell of order i may enter only cells of order i or i + 1.
With every free cell at order 0 this is plain A*.

Open list: a 4-ary min-heap of (priority, cell) rows, with lazy deletion of stale
entries.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..errors import InputError

SQRT2 = np.sqrt(2.0)
FREE_COST = 1.0  #: cost of a free cell (the minimum)
TIE_BREAK = 1e-9  # among equal f, expand the cell nearer the goal first (keeps the path optimal)


ARITY = 4  # a 4-ary heap: half the depth of a binary one, children in one cache line


@njit(cache=True, nogil=True, inline="always")
def _push(heap, n, pri, cell):
    """Push (pri, cell) onto the d-ary min-heap ``heap`` ((cap, 2) float64 rows); may grow it."""
    if n == heap.shape[0]:
        bigger = np.empty((heap.shape[0] * 2, 2), np.float64)
        bigger[:n] = heap[:n]
        heap = bigger
    i = n
    while i > 0:
        p = (i - 1) // ARITY
        if heap[p, 0] <= pri:
            break
        heap[i, 0] = heap[p, 0]
        heap[i, 1] = heap[p, 1]
        i = p
    heap[i, 0] = pri
    heap[i, 1] = cell
    return heap, n + 1


@njit(cache=True, nogil=True, inline="always")
def _pop(heap, n):
    """Pop the minimum; returns (cell, new size)."""
    cell = int(heap[0, 1])
    n -= 1
    pri, last = heap[n, 0], heap[n, 1]
    i = 0
    while True:
        first = ARITY * i + 1
        if first >= n:
            break
        m = first
        mv = heap[first, 0]
        end = min(first + ARITY, n)
        for ch in range(first + 1, end):
            if heap[ch, 0] < mv:
                m = ch
                mv = heap[ch, 0]
        if pri <= mv:
            break
        heap[i, 0] = mv
        heap[i, 1] = heap[m, 1]
        i = m
    heap[i, 0] = pri
    heap[i, 1] = last
    return cell, n


@njit(cache=True, nogil=True)
def _astar(cost, order, use_order, start, goal, W):
    """A* over a flat grid whose outer ring is blocked (so no bounds checks are needed)."""
    n_cells = cost.shape[0]
    g = np.full(n_cells, np.inf)
    parent = np.full(n_cells, -1, np.int32)
    closed = np.zeros(n_cells, np.bool_)
    heap = np.empty((4096, 2), np.float64)  # rows (priority, cell)
    gr = goal // W
    gc = goal - gr * W
    g[start] = 0.0
    offs = np.array([-W - 1, -W, -W + 1, -1, 1, W - 1, W, W + 1])
    drs = np.array([-1, -1, -1, 0, 0, 1, 1, 1])
    dcs = np.array([-1, 0, 1, -1, 1, -1, 0, 1])
    steps = np.array([SQRT2, 1.0, SQRT2, 1.0, 1.0, SQRT2, 1.0, SQRT2])
    heap, n = _push(heap, 0, 0.0, start)
    expanded = 0
    while n > 0:
        u, n = _pop(heap, n)
        if closed[u]:
            continue  # a stale entry
        closed[u] = True
        expanded += 1
        if u == goal:
            break
        ou = order[u] if use_order else 0
        gu = g[u]
        ur = u // W  # once per expansion; neighbours are offsets from it
        uc = u - ur * W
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
                dr = abs(ur + drs[k] - gr)
                dc = abs(uc + dcs[k] - gc)
                h = (max(dr, dc) - min(dr, dc)) + SQRT2 * min(dr, dc)
                heap, n = _push(heap, n, ng + h * (1.0 + TIE_BREAK), v)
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

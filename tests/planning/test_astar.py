"""Compiled A* against a brute-force Dijkstra on small random grids."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from panav.errors import InputError
from panav.planning import astar

SQ2 = np.sqrt(2.0)


def _dijkstra(cost, start, goal, order=None):
    """Brute force: the grid as a sparse graph (move cost = step length x cost of the cell entered)."""
    H, W = cost.shape
    rows, cols, vals = [], [], []
    for r in range(H):
        for c in range(W):
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    rr, cc = r + dr, c + dc
                    if (dr or dc) and 0 <= rr < H and 0 <= cc < W and np.isfinite(cost[rr, cc]) \
                            and np.isfinite(cost[r, c]):
                        if order is not None and not (order[r, c] >= 0 and order[rr, cc] in (order[r, c], order[r, c] + 1)):
                            continue
                        rows.append(r * W + c)
                        cols.append(rr * W + cc)
                        vals.append((SQ2 if dr and dc else 1.0) * cost[rr, cc])
    g = csr_matrix((vals, (rows, cols)), shape=(H * W, H * W))
    return dijkstra(g, indices=start[0] * W + start[1])[goal[0] * W + goal[1]]


def _check_path(cells, cost, start, goal, total, order=None):
    assert tuple(cells[0]) == start and tuple(cells[-1]) == goal
    steps = np.abs(np.diff(cells, axis=0))
    assert (steps.max(axis=1) == 1).all()  # 8-connected, no repeats
    assert np.isfinite(cost[cells[:, 0], cells[:, 1]]).all()
    moves = np.where(steps.sum(axis=1) == 2, SQ2, 1.0) * cost[cells[1:, 0], cells[1:, 1]]
    assert moves.sum() == pytest.approx(total, rel=1e-5)
    if order is not None:
        o = order[cells[:, 0], cells[:, 1]]
        assert (np.diff(o) >= 0).all() and (np.diff(o) <= 1).all()


grids = st.integers(2, 9).flatmap(lambda h: st.integers(2, 9).flatmap(lambda w: st.tuples(
    st.just((h, w)), st.lists(st.sampled_from([1.0, 1.0, 1.0, 1.5, 3.0, np.inf]), min_size=h * w, max_size=h * w),
    st.integers(0, h * w - 1), st.integers(0, h * w - 1))))


@settings(max_examples=150, deadline=None)
@given(grids)
def test_astar_matches_dijkstra(case):
    (h, w), vals, s, g = case
    cost = np.array(vals, np.float32).reshape(h, w)
    start, goal = divmod(s, w), divmod(g, w)
    cost[start] = cost[goal] = 1.0
    cells, total = astar(cost, start, goal)
    expect = _dijkstra(cost, start, goal)
    if np.isinf(expect):
        assert len(cells) == 0 and np.isinf(total)
    else:
        assert total == pytest.approx(expect, rel=1e-6)
        _check_path(cells, cost, start, goal, total)


@settings(max_examples=100, deadline=None)
@given(grids, st.integers(0, 2 ** 31))
def test_ordered_astar_matches_dijkstra_on_the_ordered_graph(case, seed):
    (h, w), vals, s, g = case
    cost = np.array(vals, np.float32).reshape(h, w)
    rng = np.random.default_rng(seed)
    order = np.minimum(np.arange(w)[None, :].repeat(h, 0) * 3 // w, 2).astype(np.int16)  # three bands left to right
    order[rng.random((h, w)) < 0.1] = -1
    start, goal = (int(rng.integers(h)), 0), (int(rng.integers(h)), w - 1)
    cost[start] = cost[goal] = 1.0
    order[start], order[goal] = 0, 2
    cells, total = astar(cost, start, goal, order=order)
    expect = _dijkstra(cost, start, goal, order)
    if np.isinf(expect):
        assert len(cells) == 0
    else:
        assert total == pytest.approx(expect, rel=1e-6)
        _check_path(cells, cost, start, goal, total, order)


def test_blocked_endpoints_and_bad_input():
    cost = np.ones((3, 3), np.float32)
    cost[1, 1] = np.inf
    assert len(astar(cost, (1, 1), (0, 0))[0]) == 0
    cells, total = astar(cost, (0, 0), (2, 2))  # around the blocked centre: straight, diagonal, straight
    assert total == pytest.approx(2 + SQ2, rel=1e-6) and len(cells) == 4
    with pytest.raises(InputError):
        astar(cost, (0, 0), (5, 5))

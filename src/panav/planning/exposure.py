"""The exposure layer: how much a cell is seen and heard from occupied rooms.

For every room r with a sensitivity weight w_r in [0, 1] (from its type and what is
carried: :func:`panav.selection.room_weights`, or a VLM's answer), exposure at a cell is

    E(cell) = sum_r  w_r * max(0, 1 - d_r(cell) / range_m)

where d_r is the *walking* distance [m] from the room to the cell: a shortest 8-connected
path through free cells from the room's door openings (its free cells next to a free cell
of another room), so walls shield and only what lies in front of a door is exposed. The
room's own cells have d_r = 0. ``range_m`` (default 2 m) is roughly the distance at which
a passer-by is seen and heard through an open door. Everything is in metres: nothing
depends on the grid's size or the building's extent. The start and goal rooms are left
out (the robot is expected there).

The distances are a bounded Dijkstra per room (compiled; octile steps, within 8 % of the
Euclidean length), so the cost grows with the rooms' door areas, not with the grid.
"""
from __future__ import annotations

import numpy as np
import numba
from numba import njit, prange

from ..errors import InputError
from .astar import SQRT2, _pop, _push

exposure_range_default = 2.0  # [m] a door's exposure falls to zero this far away (walking)


@njit(cache=True, nogil=True)
def _room_field(free, room, sources, rid, w, radius, W, dist, touched, heap, out):
    """Add w * (1 - d / radius) of one room's bounded walking distance d [cells] to ``out`` (flat padded grids).

    ``dist`` must be all inf on entry and is left so; returns the (possibly grown) heap.
    """
    offs = np.array([-W - 1, -W, -W + 1, -1, 1, W - 1, W, W + 1])
    steps = np.array([SQRT2, 1.0, SQRT2, 1.0, 1.0, SQRT2, 1.0, SQRT2])
    nt = 0
    hn = 0
    for j in range(sources.shape[0]):
        s = sources[j]
        if dist[s] > 0.0:
            dist[s] = 0.0
            touched[nt] = s
            nt += 1
            heap, hn = _push(heap, hn, 0.0, s)
    while hn > 0:
        d0 = heap[0, 0]
        u, hn = _pop(heap, hn)
        if d0 > dist[u]:
            continue  # stale
        for q in range(8):
            v = u + offs[q]
            if not free[v] or room[v] == rid:
                continue
            nd = d0 + steps[q]
            if nd < dist[v] and nd <= radius:
                if dist[v] == np.inf:
                    touched[nt] = v
                    nt += 1
                dist[v] = nd
                heap, hn = _push(heap, hn, nd, v)
    for i in range(nt):
        v = touched[i]
        if room[v] != rid:  # the room's own cells are added once, outside
            out[v] += w * (1.0 - dist[v] / radius)
        dist[v] = np.inf
    return heap


@njit(cache=True, parallel=True)
def _accumulate(free, room, sources, src_start, src_room, weights, radius, W, n_chunks):
    """Every room's field, rooms shared round-robin among ``n_chunks`` threads; (n_chunks, n) partial sums."""
    n = free.shape[0]
    outs = np.zeros((n_chunks, n), np.float32)
    for ch in prange(n_chunks):
        dist = np.full(n, np.inf)
        touched = np.empty(n, np.int64)
        heap = np.empty((4096, 2), np.float64)
        for k in range(ch, src_room.shape[0], n_chunks):
            heap = _room_field(free, room, sources[src_start[k]:src_start[k + 1]], src_room[k], weights[k], radius,
                               W, dist, touched, heap, outs[ch])
    return outs


@njit(cache=True, parallel=True)
def _combine(parts, free, room, own):
    """The threads' partial sums added up, plus each room's own weight on its free cells (d = 0); 0 elsewhere."""
    n = parts.shape[1]
    out = np.empty(n, np.float32)
    for i in prange(n):
        v = np.float32(0.0)
        for c in range(parts.shape[0]):
            v += parts[c, i]
        out[i] = v + own[room[i] + 1] if free[i] else np.float32(0.0)
    return out


@njit(cache=True, nogil=True)
def _openings(free, room, active, W):
    """Free cells of an active room with a free 8-neighbour in another room (flat padded grid)."""
    offs = np.array([-W - 1, -W, -W + 1, -1, 1, W - 1, W, W + 1])
    out = np.empty(free.shape[0], np.int64)
    n = 0
    for u in range(W + 1, free.shape[0] - W - 1):
        r = room[u]
        if not free[u] or not active[r + 1]:
            continue
        for q in range(8):
            v = u + offs[q]
            if free[v] and room[v] != r:
                out[n] = u
                n += 1
                break
    return out[:n]


def exposure_layer(room_id: np.ndarray, free: np.ndarray, weights: np.ndarray, *, resolution: float,
                   range_m: float = exposure_range_default, exclude: tuple[int, ...] = ()) -> np.ndarray:
    """Exposure per cell: the weighted sum of each room's falloff with walking distance.

    Parameters
    ----------
    room_id : ndarray of int32, shape (H, W)
        Room per cell (-1 none), from the map bundle.
    free : ndarray of bool, shape (H, W)
        Cells a person can walk through (the traversability map).
    weights : ndarray of float, shape (n_rooms,)
        Sensitivity w in [0, 1] of each room id (0: not exposed).
    resolution : float, keyword-only
        Cell side [m].
    range_m : float, keyword-only
        Walking distance [m] at which a room's exposure reaches 0.
    exclude : tuple of int, keyword-only
        Room ids left out (the start and goal rooms).

    Returns
    -------
    ndarray of float32, shape (H, W)
        Exposure (dimensionless, >= 0; 1 at the door of one fully sensitive room); 0 on
        cells that are not free.
    """
    room_id = np.asarray(room_id)
    free = np.asarray(free, bool)
    weights = np.asarray(weights, np.float64)
    if room_id.shape != free.shape:
        raise InputError("room map and traversability map differ in shape")
    if not (np.isfinite(range_m) and range_m > 0):
        raise InputError(f"--exposure-range must be a positive number of metres, got {range_m}")
    if not (np.isfinite(resolution) and resolution > 0):
        raise InputError(f"resolution must be > 0 m, got {resolution}")
    if weights.size and not (np.all(np.isfinite(weights)) and weights.min() >= 0 and weights.max() <= 1):
        raise InputError("room weights must lie in [0, 1]")
    H, W = room_id.shape
    Wp = W + 2
    rid = np.full((H + 2, Wp), -1, np.int32)
    rid[1:-1, 1:-1] = room_id
    fr = np.zeros((H + 2, Wp), bool)
    fr[1:-1, 1:-1] = free
    out = np.zeros((H + 2) * Wp, np.float32)
    active = [i for i in range(len(weights)) if weights[i] > 0 and i not in set(exclude)]
    if active:
        lut = np.zeros(len(weights) + 1, bool)
        lut[np.asarray(active) + 1] = True
        flat_r, flat_f = rid.ravel(), fr.ravel()
        idx = _openings(flat_f, flat_r, lut, Wp)  # door openings, sorted by cell
        rooms_of = flat_r[idx]
        order = np.argsort(rooms_of, kind="stable")
        idx, rooms_of = idx[order], rooms_of[order]
        ids, starts = np.unique(rooms_of, return_index=True)
        src_start = np.append(starts, len(idx)).astype(np.int64)
        wr = np.zeros(len(weights) + 1)
        wr[ids + 1] = weights[ids]
        parts = _accumulate(flat_f, flat_r, idx, src_start, ids.astype(np.int32), weights[ids].astype(np.float64),
                            float(range_m / resolution), Wp, max(1, min(len(ids), numba.get_num_threads())))
        out = _combine(parts, flat_f, flat_r, wr.astype(np.float32))
    E = out.reshape(H + 2, Wp)[1:-1, 1:-1].astype(np.float32)
    E[~free] = 0.0
    return E


def path_exposure(E: np.ndarray, cells: np.ndarray, resolution: float) -> float:
    """Exposure integrated along a cell path [exposure x m]: sum of E over its cells times the cell side."""
    cells = np.asarray(cells)
    if cells.size == 0:
        return 0.0
    return float(E[cells[:, 0], cells[:, 1]].sum() * resolution)

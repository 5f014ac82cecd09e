"""Compiled per-point kernels of the metric maps (numba).

One pass over a room's points updates every per-cell accumulator at once: the
highest point below the ceiling cut (as an int64 key: height in mm, then point index,
so ``max`` picks the highest point and breaks exact ties by the later point), the
floor and obstacle hits, and the room vote. In numpy this takes a scatter-max, a
second pass for the colours, several boolean scatters and a bincount per room; fused
and compiled it is one read of the points.
"""
from __future__ import annotations

import heapq

import numpy as np
from numba import njit, prange

HEIGHT_OFFSET_MM = 1 << 20  # keys hold height + this [mm], so heights down to -1 km stay positive
INDEX_BITS = 32  # point indices below 2**32 per scene
NO_KEY = 0  # every real key is > 0 (its height part is >= 1), so a zeroed array means "no point"


@njit(cache=True, nogil=True)
def bounds(points):
    """(xmin, ymin, zmin, xmax, ymax, zmax) [m] of float32 points (N, 3), one read."""
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for i in range(points.shape[0]):
        for j in range(3):
            v = np.float64(points[i, j])
            if v < lo[j]:
                lo[j] = v
            if v > hi[j]:
                hi[j] = v
    out = np.empty(6)
    out[:3] = lo
    out[3:] = hi
    return out


@njit(cache=True, nogil=True)
def room_stats(room_id, n_rooms):
    """Per room: cell count, sums of row and column indices (for centroids), and the
    bounding box of its cells (rmin, rmax, cmin, cmax; rmax < rmin for a room with none)."""
    H, W = room_id.shape
    cnt = np.zeros(n_rooms, np.int64)
    sr = np.zeros(n_rooms, np.float64)
    sc = np.zeros(n_rooms, np.float64)
    box = np.empty((n_rooms, 4), np.int64)
    box[:, 0] = H
    box[:, 1] = -1
    box[:, 2] = W
    box[:, 3] = -1
    for r in range(H):
        for c in range(W):
            k = room_id[r, c]
            if k >= 0:
                cnt[k] += 1
                sr[k] += r
                sc[k] += c
                if r < box[k, 0]:
                    box[k, 0] = r
                if r > box[k, 1]:
                    box[k, 1] = r
                if c < box[k, 2]:
                    box[k, 2] = c
                if c > box[k, 3]:
                    box[k, 3] = c
    return cnt, sr, sc, box


@njit(cache=True, nogil=True)
def project_room(pts, ox, oy, res, H, W, floor_z, cut, floor_band, ob_lo, ob_hi, fb_lo, fb_hi,
                 point_offset, room_index, key, floor_hit, obst_hit, seen, count, best_count, room_of):
    """Accumulate one room's points (float32 (N, 3) [m]) into flat cell arrays."""
    n = pts.shape[0]
    cells = np.empty(n, np.int32)
    inv = 1.0 / res
    for i in range(n):
        col = int(np.floor((np.float64(pts[i, 0]) - ox) * inv))
        row = H - 1 - int(np.floor((np.float64(pts[i, 1]) - oy) * inv))
        if col < 0 or col >= W or row < 0 or row >= H:  # an outlier beyond the building's grid
            cells[i] = -1
            continue
        c = row * W + col
        h = np.float64(pts[i, 2]) - floor_z
        if abs(h) < floor_band:
            floor_hit[c] = True
        if (ob_lo <= h < ob_hi) or (fb_lo <= h < fb_hi):
            obst_hit[c] = True
        if h < cut:
            seen[c] = True
            hmm = int(np.round(h * 1000.0)) + HEIGHT_OFFSET_MM
            if hmm < 1:
                hmm = 1
            k = (np.int64(hmm) << INDEX_BITS) | np.int64(point_offset + i)
            if k > key[c]:
                key[c] = k
            count[c] += 1
            cells[i] = c
        else:
            cells[i] = -1
    # room vote: most points below the cut wins; a tie keeps the earlier (lower-id) room
    for i in range(n):
        c = cells[i]
        if c >= 0 and count[c] > 0:
            if count[c] > best_count[c]:
                best_count[c] = count[c]
                room_of[c] = room_index
            count[c] = 0  # each cell is decided once per room, and the scratch is clean again


@njit(cache=True, nogil=True, parallel=True)
def merge_accumulators(key, floor_hit, obst_hit, seen, best_count, room_of,
                       key2, floor_hit2, obst_hit2, seen2, best_count2, room_of2):
    """Fold a second thread's accumulators into the first, exactly as one sequential pass
    over all rooms would: max key, OR of hits, and the vote (more points wins; a tie goes
    to the lower room id)."""
    for c in prange(key.shape[0]):
        if key2[c] > key[c]:
            key[c] = key2[c]
        floor_hit[c] |= floor_hit2[c]
        obst_hit[c] |= obst_hit2[c]
        seen[c] |= seen2[c]
        b2 = best_count2[c]
        if b2 > best_count[c] or (b2 == best_count[c] and b2 > 0 and room_of2[c] < room_of[c]):
            best_count[c] = b2
            room_of[c] = room_of2[c]


@njit(cache=True, nogil=True, parallel=True)
def decode_keys(key, colors, top, height):
    """Colour (uint8 (n_cells, 3)) and height [m] (float32) of each cell's winning point."""
    mask = (np.int64(1) << INDEX_BITS) - 1
    for c in prange(key.shape[0]):
        k = key[c]
        if k > 0:
            idx = k & mask
            top[c, 0] = colors[idx, 0]
            top[c, 1] = colors[idx, 1]
            top[c, 2] = colors[idx, 2]
            height[c] = np.float32(((k >> INDEX_BITS) - HEIGHT_OFFSET_MM) / 1000.0)


@njit(cache=True, nogil=True, parallel=True)
def _window_rows(src, r, erode, out):
    """Row pass: out[i, j] = any (dilate) or all (erode) of src[i, j-r : j+r+1].

    A running count keeps it O(1) per cell; cells beyond the edge count as False.
    """
    H, W = src.shape
    size = 2 * r + 1
    for i in prange(H):
        run = 0
        for j in range(min(r, W)):
            run += src[i, j]
        for j in range(W):
            if j + r < W:
                run += src[i, j + r]
            if j - r - 1 >= 0:
                run -= src[i, j - r - 1]
            out[i, j] = (run == size) if erode else (run > 0)


@njit(cache=True, nogil=True)
def _window_cols(src, r, erode, out):
    """Column pass of :func:`_window_rows` (rows outer, so memory is read in order)."""
    H, W = src.shape
    size = 2 * r + 1
    run = np.zeros(W, np.int64)
    for i in range(min(r, H)):
        for j in range(W):
            run[j] += src[i, j]
    for i in range(H):
        if i + r < H:
            for j in range(W):
                run[j] += src[i + r, j]
        if i - r - 1 >= 0:
            for j in range(W):
                run[j] -= src[i - r - 1, j]
        for j in range(W):
            out[i, j] = (run[j] == size) if erode else (run[j] > 0)


@njit(cache=True, nogil=True)
def close_square(mask, r):
    """Closing of a bool (H, W) mask by a (2r+1) x (2r+1) square, OR-ed with the mask."""
    a = np.empty_like(mask)
    b = np.empty_like(mask)
    _window_rows(mask, r, False, a)
    _window_cols(a, r, False, b)
    _window_rows(b, r, True, a)
    _window_cols(a, r, True, b)
    for i in range(mask.shape[0]):
        for j in range(mask.shape[1]):
            if mask[i, j]:
                b[i, j] = True
    return b


@njit(cache=True, nogil=True, parallel=True)
def fill_nearest(fill, seen, r, room_id, top, height):
    """Copy room, colour and height into each ``fill`` cell from its nearest ``seen`` cell.

    Rings of growing Chebyshev radius up to ``r`` are searched; within a ring the
    Euclidean-nearest cell wins (first in row-major order on a tie).
    """
    H, W = fill.shape
    for i in prange(H):  # rows are independent: fill cells are written, only seen cells are read
        for j in range(W):
            if not fill[i, j]:
                continue
            best = -1
            bd = 1 << 30
            for rad in range(1, r + 1):
                for di in range(-rad, rad + 1):
                    ii = i + di
                    if ii < 0 or ii >= H:
                        continue
                    step = 1 if (di == -rad or di == rad) else 2 * rad
                    for dj in range(-rad, rad + 1, step):
                        jj = j + dj
                        if jj < 0 or jj >= W or not seen[ii, jj]:
                            continue
                        d = di * di + dj * dj
                        if d < bd:
                            bd = d
                            best = ii * W + jj
                if best >= 0 and bd <= rad * rad:
                    break  # nothing in a farther ring can be nearer
            if best >= 0:
                bi = best // W
                bj = best - bi * W
                room_id[i, j] = room_id[bi, bj]
                top[i, j, 0] = top[bi, bj, 0]
                top[i, j, 1] = top[bi, bj, 1]
                top[i, j, 2] = top[bi, bj, 2]
                height[i, j] = height[bi, bj]


@njit(cache=True, nogil=True)
def flood_regions(labels, free, depth):
    """Marker-based watershed: grow the labels (> 0) of ``labels`` over the ``free``
    cells, deepest first (priority ``depth``, float32 (H, W), e.g. the distance to the
    nearest obstacle), 4-connected, in place. Regions then meet where depth is lowest
    between them: in doorways. Ties go to the region that reached the cell first."""
    H, W = labels.shape
    heap = [(np.float32(0.0), np.int64(0), np.int64(0))]
    heap.pop()
    order = np.int64(0)
    for r in range(H):
        for c in range(W):
            if labels[r, c] > 0:
                heapq.heappush(heap, (-depth[r, c], order, np.int64(r * W + c)))
                order += 1
    while len(heap) > 0:
        _, _, idx = heapq.heappop(heap)
        r, c = idx // W, idx % W
        lab = labels[r, c]
        for k in range(4):
            rr = r + (1 if k == 0 else -1 if k == 1 else 0)
            cc = c + (1 if k == 2 else -1 if k == 3 else 0)
            if 0 <= rr < H and 0 <= cc < W and free[rr, cc] and labels[rr, cc] == 0:
                labels[rr, cc] = lab
                heapq.heappush(heap, (-depth[rr, cc], order, np.int64(rr * W + cc)))
                order += 1

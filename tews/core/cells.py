"""2D cell lists for variable smoothing lengths: counting sort, per-cell reach, brute-force twin.

Points (real particles and their wall images) are binned in square cells of side ``c`` over
their bounding box and sorted by cell (row-major, key = cy * nx + cx) with a counting sort, so
the particles of one cell are contiguous and ``cell_start[c] .. cell_start[c + 1]`` lists them.

Variable h. A pair (i, j) interacts when r_ij < kappa max(h_i, h_j) (the momentum equation
holds W(h_i) and W(h_j)); the depth sum of i needs only r_ij < kappa h_i. A cell at Chebyshev
ring distance m from i's cell is at least (m - 1) c away, so it can hold a partner of i only if

    m <= ceil(kappa h_i / c)       (i reaches it)      or
    m <= ring[cell] = ceil(kappa h_max(cell) / c)   (one of its particles reaches i).

``dilated[cell]`` is the maximum of ``ring`` over the (2 K + 1)^2 block around the cell
(K = the largest ring), so the walk around i stops at max(ceil(kappa h_i / c), dilated) rings
and skips every cell failing both tests: exact, and in uniform water the walk is the usual
3 x 3 block. The cell side is c = kappa median(h) / CELL_DIVISIONS (two rings for the typical particle, more
only for the larger h of shallow zones and thin films, whose h is bounded by the guard h_max of
tews.setup), enlarged if the box would need more than ``max_cells`` cells. Half the support
rather than the whole: the walks run each row's cells as one contiguous run of the sorted order,
so the candidates a particle checks fall from a 3 x 3 block of side kappa h (9 (kappa h)^2) to a
5 x 5 block of half that side (6.25 (kappa h)^2). Measured (dam break on the column at t = 0.6 s,
2,673 particles, thread CPU time on one thread): a depth-solve sweep 1.00 -> 0.82 ms, the pair
forces 1.38 -> 1.29 ms; a third of the support was slower again (the per-row overhead). The median, not the
mean: in the dam break on the column a tenth of the particles (the 0.01 m wet bed, h 5.5 times
the column's) raised the mean h by half and the candidates per particle from ~60 to ~200.

Beyond the cells i reaches itself (out to the dilated ring), a cell is walked only if its
largest h reaches i: ``cell_distance2`` (a lower bound of the distance to its points) against
(kappa ``cell_hmax``)^2. Trimming each row to the chord of the circle r < kappa h_i instead of
the square was tried and measured slower (2026-12-14, dam break on the column at t = 0.6 s,
thread CPU time on one thread: depth sweep 0.92 -> 1.02 ms, pair forces 1.37 -> 1.56 ms): the
per-row square root and the split runs cost more than the candidates saved. What pays is what
the loops do with a candidate: they keep it in a partner list without a branch (the in-or-out
test is a coin toss for the branch predictor, ~2.5 candidates per partner) and evaluate the
list in a second, predictable loop (tews.core.depth2d, tews.core.momentum2d).

The walk itself is written inline in every loop that uses it (depth2d, momentum2d): a jitted
call taking arrays costs ~100 ns of reference counting, more than the pair physics.
``neighbours_cells`` is the same walk building explicit lists, checked against brute force in
the tests.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

# grid meta (float64) slots returned by cell_grid
G_XMIN, G_YMIN, G_C, G_INVC = range(4)
CELL_DIVISIONS = 2.0  # cells per support radius (see above)
# The parallel loops over the sorted slots (depth solve, pair forces) cut them into this many
# contiguous chunks: a fixed number, not the thread count, so that results are bitwise the same
# on any number of threads; a few per thread for balance.
N_CHUNKS = 4

# The O(n) loops around them (the step's kick, drift, first guess, checks and next CFL step,
# the copies into the extended arrays, the wall guard, the cells' reach, the pair buffers'
# zeroing, image counts and sum) are cut into STEP_CHUNKS chunks and run in
# parallel only from PARALLEL_LOOPS points up: waking the threads costs 5-170 us per parallel
# region (tews.thread_wait_policy), more than all of these loops take at a few thousand points
# (the dam break on the column, 3,800 points with images: about 40 us a step together), while
# at 100k particles they were about 5 ms of a 55 ms step on one thread, serial work that
# capped two threads' speed-up. Their reductions (first bad particle, largest speed, smallest
# step, sums in chunk order) are exact or fixed in order: results do not depend on the chunks
# or the threads.
PARALLEL_LOOPS = 20_000
STEP_CHUNKS = 16


@nb.njit(cache=True, inline="always")
def chunk_bounds(chunk, total):
    """The sorted slots lo .. hi - 1 of chunk ``chunk`` (of N_CHUNKS) of ``total``."""
    return chunk_span(chunk, total, N_CHUNKS)


@nb.njit(cache=True, inline="always")
def chunk_span(chunk, total, chunks):
    """Items lo .. hi - 1 of chunk ``chunk`` when ``total`` items are cut into ``chunks``."""
    per = (total + chunks - 1) // chunks
    return min(chunk * per, total), min((chunk + 1) * per, total)


@nb.njit(cache=True)
def cell_grid(px, py, h, total, n_h, kappa, max_cells):
    """(meta[4], nx, ny): the grid over the box of the first ``total`` points.

    The cell side is kappa / CELL_DIVISIONS times the median of h over (a strided sample of at
    most ~1000 of) its first ``n_h`` entries (the real particles), enlarged so that
    nx * ny <= max_cells.
    """
    xmin = px[0]
    xmax = px[0]
    ymin = py[0]
    ymax = py[0]
    for k in range(1, total):
        xmin = min(xmin, px[k])
        xmax = max(xmax, px[k])
        ymin = min(ymin, py[k])
        ymax = max(ymax, py[k])
    # the median of at most ~1000 evenly strided entries: the side need not be exact (the walk
    # is exact for any side), and a full median of 1M entries would cost milliseconds per step
    stride = max(n_h // 1024, 1)
    c = kappa * np.median(h[:max(n_h, 1):stride]) / CELL_DIVISIONS
    w = xmax - xmin
    ht = ymax - ymin
    if (w / c + 1.0) * (ht / c + 1.0) > max_cells:
        c = max(c, math.sqrt(w * ht / max_cells) * 1.05, (w + ht) / max_cells * 1.05)
    nx = int(w / c) + 1
    ny = int(ht / c) + 1
    meta = np.empty(4)
    meta[G_XMIN] = xmin
    meta[G_YMIN] = ymin
    meta[G_C] = c
    meta[G_INVC] = 1.0 / c
    return meta, nx, ny


@nb.njit(cache=True)
def counting_sort(px, py, total, meta, nx, ny, cell_of, order, cell_start):
    """cell_of[k], the sorted order (order[s] = k) and cell_start[0 .. nx*ny] (prefix sums).

    Stable: points of one cell keep their input order, so the sort is deterministic.
    """
    ncell = nx * ny
    for c in range(ncell + 1):
        cell_start[c] = 0
    inv = meta[G_INVC]
    x0 = meta[G_XMIN]
    y0 = meta[G_YMIN]
    for k in range(total):
        cx = min(int((px[k] - x0) * inv), nx - 1)
        cy = min(int((py[k] - y0) * inv), ny - 1)
        c = cy * nx + cx
        cell_of[k] = c
        cell_start[c + 1] += 1
    for c in range(ncell):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:ncell].copy()
    for k in range(total):
        c = cell_of[k]
        order[fill[c]] = k
        fill[c] += 1


@nb.njit(cache=True, inline="always")
def cell_distance2(xi, yi, gx, gy, x0, y0, c):
    """A lower bound of the squared distance from (xi, yi) to the points of cell (gx, gy).

    The cell's band is [x0 + gx c, x0 + (gx + 1) c] in x (and so in y); each gap is shortened
    by 1e-9 c because a point binned by int((x - x0) / c) may lie an ulp outside the band's
    computed edges.
    """
    xb = x0 + gx * c
    yb = y0 + gy * c
    dx = max(max(xb - xi, xi - (xb + c)) - 1e-9 * c, 0.0)
    dy = max(max(yb - yi, yi - (yb + c)) - 1e-9 * c, 0.0)
    return dx * dx + dy * dy


@nb.njit(cache=True)
def cell_reach(sorted_h, total, cell_start, nx, ny, kappa, inv_c, cell_hmax, ring, dilated):
    """cell_hmax[c] = max h in c, ring[c] = ceil(kappa cell_hmax / cell side), dilated = max of
    ring over the K-block (in parallel from PARALLEL_LOOPS points up).

    The block maximum is separable (rows, then columns), and each pass is a running maximum
    over windows of 2 K + 1 (``_window_max``): 3-4 operations per cell whatever K is, where
    the direct loop over each window took 2 K + 1. Measured (dam break on the column at
    t = 0.5 s, 3,913 cells, K = 6, one thread): 60 us a step with the direct loops, 6 % of the
    step; 27 us with the running maximum. Returns K, the largest ring.
    """
    if total >= PARALLEL_LOOPS:
        return _cell_reach_chunks(sorted_h, cell_start, nx, ny, kappa, inv_c, cell_hmax, ring,
                                  dilated)
    ncell = nx * ny
    big = _rings_range(sorted_h, cell_start, kappa, inv_c, cell_hmax, ring, 0, ncell)
    if big <= 1:
        dilated[:ncell] = big
        return big
    tmp = np.empty(ncell, dtype=np.int64)
    _row_max_range(ring, tmp, nx, big, 0, ny)
    _column_max_range(tmp, dilated, nx, ny, big, 0, nx)
    return big


@nb.njit(cache=True, parallel=True)
def _cell_reach_chunks(sorted_h, cell_start, nx, ny, kappa, inv_c, cell_hmax, ring, dilated):
    ncell = nx * ny
    bigs = np.empty(STEP_CHUNKS, dtype=np.int64)
    for c in nb.prange(STEP_CHUNKS):
        lo, hi = chunk_span(c, ncell, STEP_CHUNKS)
        bigs[c] = _rings_range(sorted_h, cell_start, kappa, inv_c, cell_hmax, ring, lo, hi)
    big = bigs.max()
    if big <= 1:
        dilated[:ncell] = big
        return big
    tmp = np.empty(ncell, dtype=np.int64)
    for c in nb.prange(STEP_CHUNKS):
        lo, hi = chunk_span(c, ny, STEP_CHUNKS)
        _row_max_range(ring, tmp, nx, big, lo, hi)
    for c in nb.prange(STEP_CHUNKS):
        lo, hi = chunk_span(c, nx, STEP_CHUNKS)
        _column_max_range(tmp, dilated, nx, ny, big, lo, hi)
    return big


@nb.njit(cache=True, inline="always")
def _rings_range(sorted_h, cell_start, kappa, inv_c, cell_hmax, ring, lo, hi):
    """Cells lo .. hi - 1: their largest h and ring; returns the largest ring among them."""
    big = 0
    for c in range(lo, hi):
        hm = 0.0
        for s in range(cell_start[c], cell_start[c + 1]):
            hm = max(hm, sorted_h[s])
        cell_hmax[c] = hm
        r = int(math.ceil(kappa * hm * inv_c)) if hm > 0.0 else 0
        ring[c] = r
        big = max(big, r)
    return big


@nb.njit(cache=True, inline="always")
def _window_max(src, dst, first, stride, count, big, line, fwd, bwd):
    """dst[first + x stride] = max of src[first + g stride] over g in [x - big, x + big] (cut
    to 0 .. count - 1), for x in 0 .. count - 1: van Herk's (1992) and Gil & Werman's (1993)
    running maximum. The line is copied into ``line`` with big zeros each side (rings are
    >= 0, so a zero changes no maximum), which makes every window exactly w = 2 big + 1 long;
    ``fwd`` and ``bwd`` hold the maxima from the start of each block of w forward and from its
    end backward, and a window [x, x + 2 big] of the padded line, which meets at most two
    blocks, has the maximum max(bwd[x], fwd[x + 2 big]). The scratch arrays are at least
    count + 2 big long."""
    w = 2 * big + 1
    length = count + 2 * big
    for p in range(big):
        line[p] = 0
        line[length - 1 - p] = 0
    for g in range(count):
        line[big + g] = src[first + g * stride]
    for b0 in range(0, length, w):
        b1 = min(b0 + w, length)
        m = line[b0]
        fwd[b0] = m
        for p in range(b0 + 1, b1):
            m = max(m, line[p])
            fwd[p] = m
        m = line[b1 - 1]
        bwd[b1 - 1] = m
        for p in range(b1 - 2, b0 - 1, -1):
            m = max(m, line[p])
            bwd[p] = m
    for x in range(count):
        dst[first + x * stride] = max(bwd[x], fwd[x + 2 * big])


@nb.njit(cache=True, inline="always")
def _row_max_range(ring, tmp, nx, big, row_lo, row_hi):
    """The separable max filter of half-width big, along the rows row_lo .. row_hi - 1."""
    line = np.empty(nx + 2 * big, dtype=np.int64)
    fwd = np.empty(nx + 2 * big, dtype=np.int64)
    bwd = np.empty(nx + 2 * big, dtype=np.int64)
    for cy in range(row_lo, row_hi):
        _window_max(ring, tmp, cy * nx, 1, nx, big, line, fwd, bwd)


@nb.njit(cache=True, inline="always")
def _column_max_range(tmp, dilated, nx, ny, big, col_lo, col_hi):
    """... then along the columns col_lo .. col_hi - 1."""
    line = np.empty(ny + 2 * big, dtype=np.int64)
    fwd = np.empty(ny + 2 * big, dtype=np.int64)
    bwd = np.empty(ny + 2 * big, dtype=np.int64)
    for cx in range(col_lo, col_hi):
        _window_max(tmp, dilated, cx, nx, ny, big, line, fwd, bwd)


@nb.njit(cache=True)
def neighbours_cells(px, py, h, total, kappa, symmetric):
    """Reference use of the cell walk: the sorted partner lists of every point.

    ``symmetric``: partners with r < kappa max(h_i, h_j) (momentum), else r < kappa h_i (depth).
    Returns (counts[total], flat partner indices grouped by point, ascending within a point).
    """
    meta, nx, ny = cell_grid(px, py, h, total, total, kappa, 4 * total + 64)
    cell_of = np.empty(total, dtype=np.int64)
    order = np.empty(total, dtype=np.int64)
    start = np.empty(nx * ny + 1, dtype=np.int64)
    counting_sort(px, py, total, meta, nx, ny, cell_of, order, start)
    sh = np.empty(total)
    for s in range(total):
        sh[s] = h[order[s]]
    hmax = np.empty(nx * ny)
    ring = np.empty(nx * ny, dtype=np.int64)
    dil = np.empty(nx * ny, dtype=np.int64)
    x0, y0, c, inv_c = meta[G_XMIN], meta[G_YMIN], meta[G_C], meta[G_INVC]
    cell_reach(sh, total, start, nx, ny, kappa, inv_c, hmax, ring, dil)
    counts = np.zeros(total, dtype=np.int64)
    out = []
    for i in range(total):
        ci = cell_of[i]
        cx = ci % nx
        cy = ci // nx
        ki = int(math.ceil(kappa * h[i] * inv_c))
        kk = max(ki, dil[ci]) if symmetric else ki
        found = []
        for gy in range(max(cy - kk, 0), min(cy + kk, ny - 1) + 1):
            for gx in range(max(cx - kk, 0), min(cx + kk, nx - 1) + 1):
                cc = gy * nx + gx
                if max(abs(gx - cx), abs(gy - cy)) > ki:
                    # beyond the cells i reaches: only a cell whose largest h reaches i
                    reach_c = kappa * hmax[cc]
                    if not symmetric or (cell_distance2(px[i], py[i], gx, gy, x0, y0, c)
                                         >= reach_c * reach_c):
                        continue
                for s in range(start[cc], start[cc + 1]):
                    j = order[s]
                    if j == i:
                        continue
                    r = math.hypot(px[i] - px[j], py[i] - py[j])
                    reach = kappa * (max(h[i], h[j]) if symmetric else h[i])
                    if r < reach:
                        found.append(j)
        found.sort()
        counts[i] = len(found)
        out.extend(found)
    return counts, np.array(out, dtype=np.int64)


def neighbours_brute(px, py, h, kappa, symmetric):
    """The O(N^2) NumPy twin of neighbours_cells (for tests)."""
    px, py, h = (np.asarray(a, dtype=np.float64) for a in (px, py, h))
    r = np.hypot(px[:, None] - px[None, :], py[:, None] - py[None, :])
    reach = kappa * (np.maximum(h[:, None], h[None, :]) if symmetric else h[:, None])
    mask = r < reach
    np.fill_diagonal(mask, False)
    counts = mask.sum(axis=1)
    flat = np.concatenate([np.nonzero(row)[0] for row in mask]) if len(h) else np.zeros(0, int)
    return counts, flat.astype(np.int64)

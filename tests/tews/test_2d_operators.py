"""2D operators: kernel normalisation (D = 2), cell-list neighbours against brute force, the
depth summation in uniform water, the depth solve against its brute-force twin, the symmetric
pair loop against the plain gather of the momentum equation.

Bounds: normalisation 1e-6 (quadrature on a 0.002 h grid is exact to ~1e-7 for these piecewise
polynomials); neighbour lists identical; uniform depth reproduced to the Newton tolerance 1e-6
(relative) in the interior, the self-consistency of the solve to 1e-9.
"""
from __future__ import annotations

import numpy as np
import pytest

from tews.core.cells import neighbours_brute, neighbours_cells
from tews.core.kernels import KERNEL_IDS, SUPPORT, kernel, kernel_w


@pytest.mark.parametrize("name", sorted(KERNEL_IDS))
def test_kernel_normalisation_2d(name):
    kid, h = KERNEL_IDS[name], 0.7
    kappa = SUPPORT[name]
    # integral over the plane = int_0^{kappa h} W(r) 2 pi r dr (midpoint rule, fine grid)
    n = 200000
    dr = kappa * h / n
    r = (np.arange(n) + 0.5) * dr
    w = np.array([kernel_w(kid, 2, float(q), h) for q in r[::50]])  # coarse check of kernel_w
    total = sum(kernel(kid, 2, float(q), h)[0] * 2 * np.pi * q * dr for q in r)
    assert abs(total - 1.0) < 1e-6
    # kernel_w equals kernel's W; dW/dh obeys the scaling -(2 W + r dW/dr) / h
    for q in (0.1, 0.9 * h, 1.5 * h):
        wv, dwr, dwh = kernel(kid, 2, q, h)
        eps = 1e-6
        num = (kernel(kid, 2, q, h + eps)[0] - kernel(kid, 2, q, h - eps)[0]) / (2 * eps)
        assert abs(dwh - num) < 1e-5 * max(1.0, abs(num))
        numr = (kernel(kid, 2, q + eps, h)[0] - kernel(kid, 2, q - eps, h)[0]) / (2 * eps)
        assert abs(dwr - numr) < 1e-5 * max(1.0, abs(numr))
    assert np.allclose(w, [kernel(kid, 2, float(q), h)[0] for q in r[::50]])


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("symmetric", [True, False])
def test_cell_neighbours_equal_brute_force(seed, symmetric):
    rng = np.random.default_rng(seed)
    n = 600
    x = rng.uniform(0.0, 3.0, n)
    y = rng.uniform(-1.0, 1.0, n)
    # variable h over a factor of 10, with a few large ones (thin films)
    h = 0.03 * np.exp(rng.uniform(0.0, np.log(10.0), n))
    h[rng.choice(n, 10, replace=False)] = 0.5
    for kappa in (2.0, 3.0):
        c_cells, f_cells = neighbours_cells(x, y, h, n, kappa, symmetric)
        c_brute, f_brute = neighbours_brute(x, y, h, kappa, symmetric)
        assert np.array_equal(c_cells, c_brute)
        assert np.array_equal(f_cells, f_brute)
        assert c_cells.sum() > 0


def _box(kernel_name="wendland", spacing=0.05, depth=0.2, volumes="variable", h_factor=1.3):
    return {
        "name": "box", "dim": 2,
        "domain": {"x": [0.0, 1.0], "y": [0.0, 0.8]},
        "bed": {"kind": "flat", "z": -depth},
        "water": {"level": 0.0},
        "walls": {"x_min": "wall", "x_max": "wall", "y_min": "wall", "y_max": "wall"},
        "numerics": {"spacing": spacing, "kernel": kernel_name, "h_factor": h_factor,
                     "volumes": volumes},
        "duration": 0.05,
    }


@pytest.mark.parametrize("name", sorted(KERNEL_IDS))
def test_depth_summation_reproduces_uniform_depth(name):
    from tews.core import integrator2d as ig
    from tews.core.depth2d import depth_sum_brute
    from tews.scenario import load_scenario
    from tews.simulation2d import accelerations, build_run_2d

    run = build_run_2d(load_scenario(_box(name)))
    accelerations(run)
    s, n = run.state, run.n
    d = s[ig.DEPTH, :n]
    x, y = s[ig.X, :n], s[ig.Y, :n]
    reach = SUPPORT[name] * s[ig.H, :n].max()
    interior = (x > reach) & (x < 1.0 - reach) & (y > reach) & (y < 0.8 - reach)
    assert interior.sum() >= 20
    assert np.max(np.abs(d[interior] / 0.2 - 1.0)) < 1e-5
    # walls by images: the depth is uniform up to the walls too (mirror images complete the sum)
    assert np.max(np.abs(d / 0.2 - 1.0)) < 1e-5
    # the solved depth is the brute-force sum at the solved h (self-consistency of the root)
    for i in (0, n // 2, n - 1):
        if interior[i]:
            brute = depth_sum_brute(KERNEL_IDS[name], x, y, s[ig.VOL, :n], s[ig.H, :n], i)
            assert abs(brute - d[i]) < 1e-6 * d[i]
    # water at rest in a flat box: no acceleration beyond round-off
    a = np.hypot(s[ig.AX, :n], s[ig.AY, :n])
    assert a.max() < 1e-9 * 9.81 * 0.2 / s[ig.H, :n].min()


def _pair_forces_brute(kind, g, va, ve, x, y, u, v, vol, h, d, alpha, code):
    """NumPy twin of the momentum equation (tews.core.momentum2d docstring), gather over all j."""
    kappa = SUPPORT[[k for k, i in KERNEL_IDS.items() if i == kind][0]]
    n = x.size
    ax, ay, rate = np.zeros(n), np.zeros(n), np.zeros(n)
    for i in np.nonzero(code == 0)[0]:
        for j in range(n):
            dx, dy = x[i] - x[j], y[i] - y[j]
            r = float(np.hypot(dx, dy))
            if j == i or r == 0.0 or r >= kappa * max(h[i], h[j]):
                continue
            dwi = kernel(kind, 2, r, float(h[i]))[1]
            dwj = kernel(kind, 2, r, float(h[j]))[1]
            e = np.array([dx, dy]) / r
            a = -0.5 * g * vol[j] * (dwi / alpha[i] + dwj / alpha[j]) * e
            dvel = np.array([u[i] - u[j], v[i] - v[j]])
            vx = dvel @ np.array([dx, dy])
            if vx < 0.0:
                hm, dm = 0.5 * (h[i] + h[j]), 0.5 * (d[i] + d[j])
                cm = 0.5 * (np.sqrt(g * d[i]) + np.sqrt(g * d[j]))
                pi = -va * cm * (hm * vx / (r * r + ve * hm * hm)) / dm
                a -= vol[j] * pi * 0.5 * (dwi + dwj) * e
            ax[i] += a[0]
            ay[i] += a[1]
            rate[i] += vol[j] * (dvel @ (dwi * e)) / alpha[i]
    return ax, ay, rate


@pytest.mark.parametrize("seed", [0, 1])
def test_symmetric_pair_forces_equal_the_gather_formula(seed):
    """pair_forces_2d evaluates each pair once (lower sorted slot owns it; images act on the real
    particle only) over cell lists with variable h: it must equal the plain gather of the
    momentum equation over all pairs, to round-off, including partners only a large h_j reaches,
    and give m_i a_i + m_j a_j = 0 where no image acts."""
    import numba as nb

    from tews.core.cells import (G_INVC, N_CHUNKS, cell_grid, cell_reach, chunk_bounds,
                                 counting_sort)
    from tews.core.momentum2d import _chunk_windows, pair_forces_2d

    rng = np.random.default_rng(seed)
    n = 400
    x, y = rng.uniform(0.0, 1.0, n), rng.uniform(0.0, 0.6, n)
    h = 0.03 * np.exp(rng.uniform(0.0, np.log(3.0), n))
    h[rng.choice(n, 8, replace=False)] = 0.12  # film particles reaching far
    u, v = rng.normal(0, 0.5, n), rng.normal(0, 0.5, n)
    vol, d = rng.uniform(1e-4, 3e-4, n), rng.uniform(0.05, 0.3, n)
    alpha = rng.uniform(0.7, 1.3, n)
    code = np.zeros(n, dtype=np.int64)
    code[rng.choice(n, 40, replace=False)] = 1  # stand-ins for wall images: partners only
    kind, g, va, ve = KERNEL_IDS["johnson"], 9.81, 0.5, 0.01
    meta, nx, ny = cell_grid(x, y, h, n, n, 2.0, 4 * n + 64)
    cell_of, order = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
    start = np.empty(nx * ny + 1, dtype=np.int64)
    counting_sort(x, y, n, meta, nx, ny, cell_of, order, start)
    srt = {k: np.ascontiguousarray(a[order]) for k, a in
           dict(x=x, y=y, u=u, v=v, vol=vol, h=h, d=d, a=alpha).items()}
    ring, dil = np.empty(nx * ny, dtype=np.int64), np.empty(nx * ny, dtype=np.int64)
    hmax = np.empty(nx * ny)
    rows = cell_reach(srt["h"], n, start, nx, ny, 2.0, meta[G_INVC], hmax, ring, dil)
    # each chunk's buffer window holds every slot it writes to: its own and its real
    # partners' of higher slot
    win_lo, win_hi, _ = _chunk_windows(np.ascontiguousarray(cell_of[order]), n, nx, ny, start,
                                       rows)
    sorted_code = code[order]
    r = np.hypot(srt["x"][:, None] - srt["x"], srt["y"][:, None] - srt["y"])
    partner = r < 2.0 * np.maximum(srt["h"][:, None], srt["h"])
    for c in range(N_CHUNKS):
        lo, hi = chunk_bounds(c, n)
        assert win_lo[c] == lo
        for k in range(lo, hi):
            if sorted_code[k] == 0:
                later = np.flatnonzero(partner[k] & (sorted_code == 0))
                assert later.max(initial=k) < win_hi[c], (c, k)
    assert np.all(win_hi <= n)
    one, zero = np.ones(n), np.zeros(n)
    # what the depth solve leaves per slot for the momentum equation (the pressure weights
    # are 1 / alpha themselves on a flat bed, integrator2d.bed_forces)
    inv = (1.0 / srt["h"], np.sqrt(g * srt["d"]), 1.0 / srt["a"])
    results, before = [], nb.get_num_threads()
    try:
        for threads in (1, min(2, nb.config.NUMBA_NUM_THREADS)):
            nb.set_num_threads(threads)
            ax, ay, rate = np.zeros(n), np.zeros(n), np.zeros(n)
            pair_forces_2d(kind, g, va, ve, True, False, srt["x"], srt["y"], srt["u"], srt["v"],
                           srt["vol"], srt["h"], srt["d"], *inv, inv[2], one, zero, zero, one,
                           np.ascontiguousarray(code[order]), order.copy(),
                           np.ascontiguousarray(cell_of[order]), n, nx, ny, meta, start,
                           hmax, dil, rows, ax, ay, rate, np.zeros((0, 2)), False, one)
            results.append((ax, ay, rate))
    finally:
        nb.set_num_threads(before)
    assert all(np.array_equal(a, b) for a, b in zip(*results))  # bitwise on 1 and 2 threads
    bx, by, br = _pair_forces_brute(kind, g, va, ve, x, y, u, v, vol, h, d, alpha, code)
    ax, ay, rate = results[0]
    real = code == 0
    scale = np.abs(np.concatenate([bx, by])).max()
    assert np.abs(ax - bx)[real].max() <= 1e-12 * scale
    assert np.abs(ay - by)[real].max() <= 1e-12 * scale
    assert np.abs(rate - br)[real].max() <= 1e-12 * np.abs(br).max()
    # momentum: with no images every pair's forces cancel
    code[:] = 0
    ax, ay, rate = np.zeros(n), np.zeros(n), np.zeros(n)
    pair_forces_2d(kind, g, va, ve, True, False, srt["x"], srt["y"], srt["u"], srt["v"],
                   srt["vol"], srt["h"], srt["d"], *inv, inv[2], one, zero, zero, one,
                   np.zeros(n, dtype=np.int64), order.copy(),
                   np.ascontiguousarray(cell_of[order]), n, nx, ny, meta, start,
                   hmax, dil, rows, ax, ay, rate, np.zeros((0, 2)), False, one)
    assert abs(np.sum(vol * ax)) <= 1e-13 * np.sum(vol * np.abs(ax))
    assert abs(np.sum(vol * ay)) <= 1e-13 * np.sum(vol * np.abs(ay))


@pytest.mark.parametrize("seed", [0, 1])
def test_depth_solve_on_a_random_cloud_is_the_brute_force_sum(seed):
    """The depth solve's row-trimmed cell walk misses no partner: on a random cloud with
    volumes over a factor 4 (h over a factor 2, with a few capped thin-film particles), every
    converged depth equals the brute-force sum sum_j V_j W(r_ij, h_i) at its own h_i."""
    from tews.core.cells import cell_grid, counting_sort
    from tews.core.depth2d import depth_solve_2d

    rng = np.random.default_rng(seed)
    n = 500
    x, y = rng.uniform(0.0, 1.0, n), rng.uniform(0.0, 0.7, n)
    vol = 0.2 * (1.0 / 600.0) * rng.uniform(0.5, 2.0, n)  # ~600 particles per unit area, 0.2 m
    kind = KERNEL_IDS["johnson"]
    h_const = 1.3 * np.sqrt(vol)  # h = h_const / sqrt(d): 1.3 (V / d)^(1/2)
    h_max = np.full(n, 10.0)
    h_max[rng.choice(n, 5, replace=False)] = 0.02  # capped: the explicit sum at h_max
    d0 = np.full(n, 0.2)
    h0 = np.minimum(h_const / np.sqrt(d0), h_max)
    meta, nx, ny = cell_grid(x, y, h0, n, n, 2.0, 4 * n + 64)
    cell_of, order = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
    start = np.empty(nx * ny + 1, dtype=np.int64)
    counting_sort(x, y, n, meta, nx, ny, cell_of, order, start)
    sx, sy, svol = (np.ascontiguousarray(a[order]) for a in (x, y, vol))
    depth, h, alpha = d0.copy(), h0.copy(), np.ones(n)
    out = [np.zeros(n) for _ in range(6)]
    fails, _, held = depth_solve_2d(kind, sx, sy, svol, np.zeros(n, dtype=np.int64),
                                    order.copy(), np.ascontiguousarray(cell_of[order]), n, nx,
                                    ny, meta, start, h_const, h_max, depth, h, alpha,
                                    np.zeros(n), 1e-12, 50, 9.81, *out)
    assert fails == 0 and held == 0
    for i in range(n):
        brute = sum(vol[j] * kernel(kind, 2, float(np.hypot(x[i] - x[j], y[i] - y[j])),
                                    float(h[i]))[0] for j in range(n))
        assert abs(brute - depth[i]) <= 1e-9 * depth[i]
    ed, eh, ea, einv_h, ec, einv_a = out
    assert np.array_equal(ed, depth[order]) and np.array_equal(eh, h[order])
    assert np.allclose(einv_h * eh, 1.0, rtol=1e-15, atol=0)
    assert np.allclose(ec, np.sqrt(9.81 * ed), rtol=1e-15, atol=0)
    assert np.allclose(einv_a * ea, 1.0, rtol=1e-15, atol=0)


@pytest.mark.parametrize("seed,nx,ny", [(0, 37, 23), (1, 37, 23), (2, 37, 23), (3, 5, 40),
                                        (4, 3, 2), (5, 1, 9)])
def test_cell_reach_dilation_is_the_window_maximum(seed, nx, ny):
    """cell_reach's dilated ring is the maximum of the per-cell rings over the (2K + 1)^2 block
    around each cell (K the largest ring), clipped at the grid's edges: checked against NumPy on
    random h, including a few large h (K of several cells), empty cells, and grids narrower
    than the window (the running maximum's padding)."""
    from tews.core.cells import cell_reach

    rng = np.random.default_rng(seed)
    kappa, c = 2.0, 0.05
    counts = rng.integers(0 if nx * ny > 50 else 1, 4, nx * ny)
    start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    h = rng.uniform(0.005, 0.03, int(start[-1]))
    h[rng.choice(h.size, 4, replace=False)] = rng.uniform(0.05, 0.2, 4)
    hmax, ring, dil = np.empty(nx * ny), np.empty(nx * ny, np.int64), np.empty(nx * ny, np.int64)
    big = cell_reach(h, h.size, start, nx, ny, kappa, 1.0 / c, hmax, ring, dil)
    want_hmax = np.array([h[start[k]:start[k + 1]].max() if counts[k] else 0.0
                          for k in range(nx * ny)])
    assert np.array_equal(hmax, want_hmax)
    want_ring = np.where(want_hmax > 0, np.ceil(kappa * want_hmax / c), 0).astype(int)
    assert np.array_equal(ring, want_ring) and big == want_ring.max() and big >= 4
    r2 = want_ring.reshape(ny, nx)
    want = np.array([[r2[max(j - big, 0):j + big + 1, max(i - big, 0):i + big + 1].max()
                      for i in range(nx)] for j in range(ny)])
    assert np.array_equal(dil.reshape(ny, nx), want)


def test_depth_solve_holds_h_at_a_degenerate_root():
    """The hold rule in 2D (tews.core.depth2d): a light particle 0.1 dx from a 4x heavier one
    (the "pair collapse" of tews.core.depth). Without a previous h (a run's first solve) the
    solve runs away: measured, the pair's Newton iteration diverges (d doubling to 2^20 times
    its guess) and the light one's d goes to 13x its guess as h shrinks to 0.19 h0. With the
    previous h both keep it: depth = the explicit sum there, alpha = 1, counted; every other
    particle's solve is unchanged."""
    from tews.core.cells import cell_grid, counting_sort
    from tews.core.depth2d import depth_solve_2d

    kind = KERNEL_IDS["johnson"]
    dx, d0, hf = 0.02, 0.1, 1.3
    g1 = np.arange(-4, 5) * dx
    gx, gy = np.meshgrid(g1, g1)
    centre = gx.size // 2
    x = np.append(gx.ravel(), 0.1 * dx)
    y = np.append(gy.ravel(), 0.0)
    n = x.size
    vol = np.full(n, d0 * dx * dx)
    vol[centre] *= 4.0
    h0 = np.full(n, hf * dx)
    h_const = h0 * np.sqrt(d0)
    meta, nx, ny = cell_grid(x, y, h0, n, n, 2.0, 4 * n + 64)
    cell_of, order = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
    start = np.empty(nx * ny + 1, dtype=np.int64)
    counting_sort(x, y, n, meta, nx, ny, cell_of, order, start)
    r = np.hypot(x[:, None] - x[None, :], y[:, None] - y[None, :])
    explicit = np.array([sum(vol[j] * kernel(kind, 2, float(r[i, j]), hf * dx)[0]
                             for j in range(n)) for i in range(n)])

    def solve(h_prev):
        depth, h, alpha = explicit.copy(), h0.copy(), np.ones(n)
        counts = depth_solve_2d(kind, x[order].copy(), y[order].copy(), vol[order].copy(),
                                np.zeros(n, dtype=np.int64), order.copy(), cell_of[order].copy(),
                                n, nx, ny, meta, start, h_const, np.full(n, 10.0), depth, h,
                                alpha, h_prev, 1e-6, 20, 9.81, *(np.zeros(n) for _ in range(6)))
        return counts, depth, h, alpha

    pair = [centre, n - 1]
    (fails, _, held), d_free, h_free, _ = solve(np.zeros(n))
    assert held == 0 and fails >= 1
    assert d_free[n - 1] > 2.0 * explicit[n - 1] and h_free[n - 1] < 0.5 * hf * dx
    h_prev = h0.copy()
    (fails, _, held), d, h, alpha = solve(h_prev)
    assert held == 2
    assert np.array_equal(h[pair], h0[pair]) and np.array_equal(h_prev, h)
    assert np.allclose(d[pair], explicit[pair], rtol=1e-12)
    assert np.array_equal(alpha[pair], [1.0, 1.0])
    rest = np.setdiff1d(np.arange(n), pair)
    assert np.array_equal(d[rest], d_free[rest]) and np.array_equal(h[rest], h_free[rest])


@pytest.mark.parametrize("seed,width", [(0, 0.6), (1, 0.6), (2, 0.6), (3, 0.6), (4, 0.12),
                                        (5, 0.12)])
def test_wall_images_exist_wherever_a_real_partner_reaches(seed, width):
    """tews.boundaries.walls.build_images (the side's reach kept per bin along it): every
    mirror point of a particle across a side (and across two sides, near a corner) that lies
    within kappa max(h_i, h_j) of some real particle j is an image, checked by brute force on
    random clouds with a few large-h particles near the sides; in a basin 0.12 m wide, narrower
    than two reaches, across both sides of an axis (build_images mirrored across the nearer one
    only until 2026-12-17); and the local rule makes fewer images than one largest h per side
    would."""
    from tews.boundaries.walls import MARGIN, build_images

    rng = np.random.default_rng(seed)
    n, kappa = 400, 2.0
    bounds = np.array([0.0, 1.6, 0.0, width])
    x = rng.uniform(0.0, 1.6, n)
    y = rng.uniform(0.0, width, n)
    h = rng.uniform(0.01, 0.02, n)
    big = rng.choice(n, 4, replace=False)
    h[big] = rng.uniform(0.05, 0.08, 4) * min(1.0, width / 0.16)  # kappa h within the width
    x[big[:2]] = rng.uniform(0.0, 0.05, 2)  # near x = 0 and y = 0
    y[big[2:]] = rng.uniform(0.0, 0.05, 2) * width / 0.6
    is_wall = np.array([1, 0, 1, 1], dtype=np.int64)
    cap = 9 * n
    tx, ty = np.empty(cap), np.empty(cap)
    src, code = np.empty(cap, np.int64), np.empty(cap, np.int64)
    total = build_images(x, y, h, n, bounds, is_wall, kappa, tx, ty, src, code)
    made = {(int(src[k]), round(float(tx[k]), 12), round(float(ty[k]), 12))
            for k in range(n, total)}
    # each image's code: the axes it is mirrored on, and the velocity component a wall negates
    for k in range(n, total):
        in_x = tx[k] != x[src[k]]
        in_y = ty[k] != y[src[k]]
        side_x = 0 if tx[k] < bounds[0] else 1
        side_y = 2 if ty[k] < bounds[2] else 3
        expect = (int(in_x) | 2 * int(in_y) | 4 * int(in_x and is_wall[side_x] == 1)
                  | 8 * int(in_y and is_wall[side_y] == 1))
        assert code[k] == expect, k
    # arrays too short: nothing written past them, the same count returned (the caller grows)
    short = n + (total - n) // 2
    sx, sy = np.full(short, np.nan), np.full(short, np.nan)
    ss, sc = np.empty(short, np.int64), np.empty(short, np.int64)
    assert build_images(x, y, h, n, bounds, is_wall, kappa, sx, sy, ss, sc) == total
    both_sides = 0
    for i in range(n):
        xs = [x[i], 2 * bounds[0] - x[i], 2 * bounds[1] - x[i]]
        ys = [y[i], 2 * bounds[2] - y[i], 2 * bounds[3] - y[i]]
        for sx in range(3):
            for sy in range(3):
                if sx == sy == 0:
                    continue
                px, py = xs[sx], ys[sy]
                r = np.hypot(px - x, py - y)
                if np.any(r < kappa * np.maximum(h[i], h)):
                    assert (i, round(float(px), 12), round(float(py), 12)) in made, (i, sx, sy)
                    both_sides += sy == 2 and abs(y[i] - bounds[2]) < kappa * h[i]
    if width < 0.2:  # the narrow basin has particles mirrored across both y sides
        assert both_sides > 0
    # one largest h per side (the former rule) would mirror far more
    reach = MARGIN * kappa * h
    h_side = h[(x < reach) | (y < reach) | (1.6 - x < reach) | (width - y < reach)].max()
    near_any = ((x < MARGIN * kappa * np.maximum(h, h_side)) | (y < MARGIN * kappa * np.maximum(h, h_side))
                | (1.6 - x < MARGIN * kappa * np.maximum(h, h_side))
                | (width - y < MARGIN * kappa * np.maximum(h, h_side)))
    if width >= 0.2:
        assert total - n < near_any.sum()

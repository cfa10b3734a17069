"""A ``grid`` bed as the columns see it: smoothed by each column's own 2D kernel.

A column's depth is a kernel average, d_i = sum_j V_j W(|x_i - x_j|, h_i), so still water
balances the bed smoothed by the same kernel at the same h, not the point bed (the table bed's
reason, tews.core.bed.smoothed_bed). For a ``grid`` bed (bilinear, tews.core.bed2d) the bed a
column at (x, y) with smoothing length h sees is

    zbar(x, y, h) = int int z_e(x', y') W(|(x - x', y - y')|, h) dx' dy'

with z_e the bilinear bed continued beyond the domain: mirrored across each wall (the water a
column near a wall sees is the mirror image of the water inside, tews.boundaries.walls; as
tews.simulation2d.mirrored_table does for a table bed in x, here in x and y) and clamped
beyond an open side (z_e(x, y) = z_b(x_hi, y) for x > x_hi, likewise for the other sides).

No closed form: the run tabulates it once (``smoothed_grid_tables``, NumPy/SciPy), and the step
interpolates the table (``grid_bed_point``, jitted):

- levels h_k = h_lo sqrt(2)^k, k = 0..K-1, h_lo = h0 / 2 (h0 = h_factor * spacing, the finest
  particles'), up to two levels past the largest thin-film cap h_max = h0 / sqrt(
  min_depth_factor) (so the interval holding h_max has its whole stencil), and no further than
  h = the domain's larger side (beyond it the smoothed bed hardly changes; it is clamped);
- per level a regular grid over the domain plus PAD nodes beyond each side, spacing
  max(h_k, h0) / NODES_PER_H (h0 / 4 at and below h0); the bilinear bed z_e is sampled at
  SAMPLES_PER_NODE points per node spacing and convolved with the kernel sampled on the same
  points, weights W(r, h_k) dx dy normalised to sum 1 (a flat bed is reproduced exactly), by
  FFT (scipy.signal.fftconvolve); the result at the nodes is prefiltered into cubic B-spline
  coefficients (scipy.ndimage.spline_filter), so the 2D spline interpolates it;
- in the step, the interpolant is

      F(x, y, h) = sum_l c_l(t) S_l(x, y),   s = ln(h / h_lo) / ln(sqrt 2) = j + t,

  S_l the bicubic B-spline of level l (C2 in x and y), c_l the Catmull-Rom weights of the
  levels j - 1, j, j + 1, j + 2 (C1 in ln h; below level 0 and above level K - 1 the table is
  reflected, Z_-1 = Z_1 and Z_K = Z_K-2, so F is constant in h beyond the end levels and still
  C1 there). The step uses F's exact derivatives:

      d zbar/dx = sum_l c_l dS_l/dx,   d zbar/dy = sum_l c_l dS_l/dy,
      d zbar/dh = sum_l c_l'(t) S_l / (h ln sqrt 2),

  so the bed force -g grad F and the pressure weights built on dF/dh are the derivatives of one
  C1 function of (x, y, h): still water has an energy whose minimum settling can find. (A C0
  interpolant, bilinear or linear in ln h, has kinks, and in still water every column sits at
  h = h0, a level: a kink in the energy there has no balance.)

Accuracy (a 0.2 m bump of width 0.3 m, quintic, h0 = 0.065 m, against a direct convolution,
tests/tews/test_2d_grid_bed.py): zbar within 1e-5 m on a level, 1e-4 m between levels (2e-4 m
at 7 h0); grad zbar within 6e-4 (9e-4 at 7 h0; slopes up to 0.43); d zbar/dh within 6 %
(Catmull-Rom's derivative across a factor sqrt 2 of h). A biquadratic spline (C1, its force
only C0) was 1.7x cheaper and did not settle (1e-4 m/s left after 3000 FIRE steps).

Memory: with h_factor f, (4 / f)^2 (h0 / max(h_k, h0))^2 nodes per lattice cell per level (9.5
at f = 1.3 for each level at or below h0, a quarter of that at 2 h0), about 38 for the whole
set, 4 bytes each: ~160 bytes per lattice cell of the domain with the pads (``table_bytes``;
conical-island 8.7 MB at 0.05 m, thacker-2d 1.1 MB). Cost: ~140 ns per particle per
evaluation on one core (the point slope: 20 ns).
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from tews.core.bed2d import GRID, bed_fields_2d
from tews.core.kernels import KERNEL_IDS, SUPPORT, shape, sigma

NODES_PER_H = 4.0  # table nodes per smoothing length (at and above h0)
SAMPLES_PER_NODE = 2  # samples of the bilinear bed per node spacing, for the convolution
PAD = 6  # nodes beyond each side of the domain (the spline prefilter's edge fades as 0.27^PAD)
# the coefficients are stored in float32: half the memory; the interpolant of the rounded
# coefficients is as smooth, and its derivatives as exact (rounding 6e-8 of the relief)
COEF_DTYPE = np.float32
LEVEL_STEP = math.log(math.sqrt(2.0))  # ln h from one level to the next
# columns of a level row
L_H, L_X0, L_Y0, L_DX, L_DY, L_NX, L_NY, L_FIRST, L_IDX, L_IDY, L_IH = range(11)
N_LEVEL_COLS = 11


def no_tables():
    """The (levels, coef) of a bed that is not a grid bed (nothing to interpolate)."""
    return np.zeros((0, N_LEVEL_COLS)), np.zeros(0, dtype=COEF_DTYPE)


def level_heights(h0: float, h_top: float, extent: float) -> np.ndarray:
    """h_k = (h0 / 2) sqrt(2)^k: two levels past h_top, none past max(extent, 2 h0)."""
    h_lo = 0.5 * h0
    cap = max(extent, 2.0 * h0)
    hs = [h_lo]
    above = 0
    while above < 2 and hs[-1] < cap:
        hs.append(h_lo * math.sqrt(2.0) ** len(hs))
        if hs[-1] >= h_top:
            above += 1
    return np.array(hs)


@nb.njit(cache=True)
def _kernel_grid(kind, h, dcx, dcy, rx, ry):
    """W(r, h) dcx dcy on the offsets (b dcy, a dcx), |a| <= rx, |b| <= ry, normalised to sum 1."""
    kappa = 3.0 if kind == 0 else 2.0
    out = np.zeros((2 * ry + 1, 2 * rx + 1))
    norm = sigma(kind, 2) / (h * h)
    total = 0.0
    for b in range(-ry, ry + 1):
        for a in range(-rx, rx + 1):
            q = math.hypot(a * dcx, b * dcy) / h
            if q < kappa:
                f, _ = shape(kind, 2, q)
                w = norm * f * dcx * dcy
                out[b + ry, a + rx] = w
                total += w
    for b in range(2 * ry + 1):
        for a in range(2 * rx + 1):
            out[b, a] /= total
    return out


def _fold(v, lo, hi, wall_lo, wall_hi):
    """Coordinates of z_e: mirrored across walls (repeatedly, if a wall faces a wall), then
    clamped into [lo, hi] (beyond an open side the bed is its value on the side)."""
    v = np.asarray(v, dtype=np.float64)
    if wall_lo and wall_hi:
        length = hi - lo
        t = np.mod(v - lo, 2.0 * length)
        v = lo + np.where(t > length, 2.0 * length - t, t)
    else:
        if wall_lo:
            v = np.where(v < lo, 2.0 * lo - v, v)
        if wall_hi:
            v = np.where(v > hi, 2.0 * hi - v, v)
    return np.clip(v, lo, hi)


def _axis(lo, hi, target):
    """(spacing, number of intervals across the domain): a whole number of intervals."""
    m = max(int(math.ceil((hi - lo) / target - 1e-9)), 1)
    return (hi - lo) / m, m


def smoothed_grid_tables(kernel: str, gx, gy, gz, domain_x, domain_y, walls, h0: float,
                         h_top: float):
    """(levels, coef): the tables of zbar for a grid bed (module docstring).

    ``walls`` = (x_min, x_max, y_min, y_max) booleans, True for a wall. ``levels[k]`` holds
    h_k, the first node (x0, y0, padded), the spacings, the node counts, where level k's
    coefficients start in ``coef`` (row-major, y outer), 1 / dx, 1 / dy and 1 / h_k.
    """
    from scipy.ndimage import spline_filter
    from scipy.signal import fftconvolve

    kind = KERNEL_IDS[kernel]
    kappa = SUPPORT[kernel]
    xlo, xhi = float(domain_x[0]), float(domain_x[1])
    ylo, yhi = float(domain_y[0]), float(domain_y[1])
    gx = np.asarray(gx, dtype=np.float64)
    gy = np.asarray(gy, dtype=np.float64)
    gz = np.asarray(gz, dtype=np.float64)
    z_ref = float(np.median(gz))  # convolve z - z_ref: FFT round-off relative to the relief
    hs = level_heights(h0, h_top, max(xhi - xlo, yhi - ylo))
    rows, parts = [], []
    first = 0
    m = SAMPLES_PER_NODE
    for h in hs:
        dx, mx = _axis(xlo, xhi, max(h, h0) / NODES_PER_H)
        dy, my = _axis(ylo, yhi, max(h, h0) / NODES_PER_H)
        nx, ny = mx + 1 + 2 * PAD, my + 1 + 2 * PAD
        x0, y0 = xlo - PAD * dx, ylo - PAD * dy
        dcx, dcy = dx / m, dy / m
        rx = int(math.ceil(kappa * h / dcx))
        ry = int(math.ceil(kappa * h / dcy))
        w = _kernel_grid(kind, h, dcx, dcy, rx, ry)
        xs = x0 + (np.arange((nx - 1) * m + 1 + 2 * rx) - rx) * dcx
        ys = y0 + (np.arange((ny - 1) * m + 1 + 2 * ry) - ry) * dcy
        fx = _fold(xs, xlo, xhi, walls[0], walls[1])
        fy = _fold(ys, ylo, yhi, walls[2], walls[3])
        px, py = np.meshgrid(fx, fy)
        px, py = px.ravel(), py.ravel()
        z = np.empty(px.size)
        scratch = np.empty(px.size)
        bed_fields_2d(GRID, np.zeros(2), np.zeros(2), gx, gy, gz, px, py, px.size, z, scratch,
                      scratch, 0.0, True)
        z = z.reshape(fy.size, fx.size) - z_ref
        zbar = fftconvolve(z, w, mode="valid")[::m, ::m] + z_ref
        assert zbar.shape == (ny, nx), (zbar.shape, ny, nx)
        c = spline_filter(zbar, order=3, mode="mirror", output=np.float64)
        rows.append([h, x0, y0, dx, dy, nx, ny, first, 1.0 / dx, 1.0 / dy, 1.0 / h])
        parts.append(c.ravel())
        first += nx * ny
    return np.array(rows, dtype=np.float64), np.concatenate(parts).astype(COEF_DTYPE)


def table_bytes(levels: np.ndarray, coef: np.ndarray) -> int:
    return int(levels.nbytes + coef.nbytes)


@nb.njit(cache=True, inline="always")
def _bspline(f):
    """Cubic B-spline weights of the nodes i-1..i+2 at fraction f in [0, 1), and d/df."""
    g = 1.0 - f
    f2 = f * f
    f3 = f2 * f
    b0 = g * g * g / 6.0
    b1 = (3.0 * f3 - 6.0 * f2 + 4.0) / 6.0
    b2 = (-3.0 * f3 + 3.0 * f2 + 3.0 * f + 1.0) / 6.0
    b3 = f3 / 6.0
    d0 = -0.5 * g * g
    d1 = 1.5 * f2 - 2.0 * f
    d2 = -1.5 * f2 + f + 0.5
    d3 = 0.5 * f2
    return b0, b1, b2, b3, d0, d1, d2, d3


@nb.njit(cache=True, inline="always")
def _row(coef, k, bx0, bx1, bx2, bx3, ex0, ex1, ex2, ex3):
    c0 = coef[k]
    c1 = coef[k + 1]
    c2 = coef[k + 2]
    c3 = coef[k + 3]
    return (bx0 * c0 + bx1 * c1 + bx2 * c2 + bx3 * c3,
            ex0 * c0 + ex1 * c1 + ex2 * c2 + ex3 * c3)


@nb.njit(cache=True, inline="always")
def _level(levels, coef, l, x, y):
    """(S, dS/dx, dS/dy) of level l's bicubic B-spline at (x, y)."""
    nx = int(levels[l, L_NX])
    ny = int(levels[l, L_NY])
    idx = levels[l, L_IDX]
    idy = levels[l, L_IDY]
    u = (x - levels[l, L_X0]) * idx
    v = (y - levels[l, L_Y0]) * idy
    i = int(math.floor(u))
    j = int(math.floor(v))
    # beyond the pads (never inside the domain) the end cell's cubic continues: still smooth
    i = min(max(i, 1), nx - 3)
    j = min(max(j, 1), ny - 3)
    bx0, bx1, bx2, bx3, ex0, ex1, ex2, ex3 = _bspline(u - i)
    by0, by1, by2, by3, ey0, ey1, ey2, ey3 = _bspline(v - j)
    k = int(levels[l, L_FIRST]) + (j - 1) * nx + i - 1
    r0, d0 = _row(coef, k, bx0, bx1, bx2, bx3, ex0, ex1, ex2, ex3)
    r1, d1 = _row(coef, k + nx, bx0, bx1, bx2, bx3, ex0, ex1, ex2, ex3)
    r2, d2 = _row(coef, k + 2 * nx, bx0, bx1, bx2, bx3, ex0, ex1, ex2, ex3)
    r3, d3 = _row(coef, k + 3 * nx, bx0, bx1, bx2, bx3, ex0, ex1, ex2, ex3)
    s = by0 * r0 + by1 * r1 + by2 * r2 + by3 * r3
    sx = (by0 * d0 + by1 * d1 + by2 * d2 + by3 * d3) * idx
    sy = (ey0 * r0 + ey1 * r1 + ey2 * r2 + ey3 * r3) * idy
    return s, sx, sy


@nb.njit(cache=True, inline="always")
def _reflect(l, nlev):
    if l < 0:
        return -l
    if l > nlev - 1:
        return 2 * (nlev - 1) - l
    return l


@nb.njit(cache=True, inline="always")
def grid_bed_point(levels, coef, x, y, h):
    """(zbar, d zbar/dx, d zbar/dy, d zbar/dh) of the interpolant F at one point (module doc)."""
    nlev = levels.shape[0]
    s = math.log(h * levels[0, L_IH]) * (1.0 / LEVEL_STEP)
    if s <= 0.0:  # clamped below the first level (F constant in h, as its reflection makes it)
        z, zx, zy = _level(levels, coef, 0, x, y)
        return z, zx, zy, 0.0
    if s >= nlev - 1:  # clamped above the last
        z, zx, zy = _level(levels, coef, nlev - 1, x, y)
        return z, zx, zy, 0.0
    j = min(int(s), nlev - 2)
    t = s - j
    t2 = t * t
    t3 = t2 * t
    # Catmull-Rom weights of the levels j-1 .. j+2 and their t-derivatives
    c0 = 0.5 * (-t + 2.0 * t2 - t3)
    c1 = 0.5 * (2.0 - 5.0 * t2 + 3.0 * t3)
    c2 = 0.5 * (t + 4.0 * t2 - 3.0 * t3)
    c3 = 0.5 * (-t2 + t3)
    e0 = 0.5 * (-1.0 + 4.0 * t - 3.0 * t2)
    e1 = 0.5 * (-10.0 * t + 9.0 * t2)
    e2 = 0.5 * (1.0 + 8.0 * t - 9.0 * t2)
    e3 = 0.5 * (-2.0 * t + 3.0 * t2)
    s0, s0x, s0y = _level(levels, coef, _reflect(j - 1, nlev), x, y)
    s1, s1x, s1y = _level(levels, coef, j, x, y)
    s2, s2x, s2y = _level(levels, coef, j + 1, x, y)
    if c3 == 0.0 and e3 == 0.0:  # exactly on level j (still water at h0)
        s3 = s3x = s3y = 0.0
    else:
        s3, s3x, s3y = _level(levels, coef, _reflect(j + 2, nlev), x, y)
    z = c0 * s0 + c1 * s1 + c2 * s2 + c3 * s3
    zx = c0 * s0x + c1 * s1x + c2 * s2x + c3 * s3x
    zy = c0 * s0y + c1 * s1y + c2 * s2y + c3 * s3y
    zt = e0 * s0 + e1 * s1 + e2 * s2 + e3 * s3
    return z, zx, zy, zt * (1.0 / LEVEL_STEP) / h


@nb.njit(cache=True, parallel=True)
def smoothed_grid_bed(levels, coef, x, y, h, n, ax, ay, dzdh, gravity):
    """ax, ay = -g grad F; dzdh = dF/dh (if of size >= n), at each particle's own h."""
    want_dh = dzdh.size >= n
    for i in nb.prange(n):
        _, zx, zy, zh = grid_bed_point(levels, coef, x[i], y[i], h[i])
        ax[i] = -gravity * zx
        ay[i] = -gravity * zy
        if want_dh:
            dzdh[i] = zh


@nb.njit(cache=True, parallel=True)
def grid_bed_at(levels, coef, x, y, h, out):
    """out[:, i] = (zbar, d/dx, d/dy, d/dh) at (x[i], y[i], h[i]) (tests, Python callers: the
    records' bed under each column, tews.simulation2d.column_bed; in parallel, each point on
    its own, so the same numbers on any thread count)."""
    for i in nb.prange(x.size):
        z, zx, zy, zh = grid_bed_point(levels, coef, x[i], y[i], h[i])
        out[0, i] = z
        out[1, i] = zx
        out[2, i] = zy
        out[3, i] = zh

"""The landslide source in 2D: the semi-elliptical slide of tews.sources.landslide with a width.

Same kinematics, shapes, transfer and packed rows as in 1D (``pack_slides``, ``slide_state``,
whose rows of 5 give x_c, half footprint, peak, shape, period); in 2D the
bed rise is the 1D profile times the cross-slope factor of contract.md,

    zeta(x, y, t) = zeta_1D(x, t) sqrt(1 - (2 (y - y0) / width)^2),   |y - y0| < width / 2,

with the ``saucer`` (Enet & Grilli 2007) the one exception: its rise is
(sech(C q) sech(C p) - eps) / (1 - eps) of the peak (tews.sources.landslide.saucer_profile),
which is not a product of an x and a y section. The slide acts on the water as the bed does
(tews.core.integrator2d.bed_forces): through its kernel-smoothed rise

    zbar_s(x, h, t) = int int zeta(x', t) W(|x - x'|, h) dx'
                    ~ sum_q w_q(t) W(|x - x_q(t)|, h),

the quadrature on a fixed grid of nodes x_q in the slide's own frame (``slide_nodes_2d``; about
NODES_PER_H nodes per smoothing length, w_q = zeta(x_q) times the node's area), moving with the
slide. The force is the exact gradient of this smooth function of (x, h), -g grad zbar_s, and
its h-derivative joins the pressure weights: the still slide is then part of an energy, and
still water over it has an energy to settle into. (The former centred difference of zeta over
+-h_i was not the gradient of anything. Measured on enet-grilli at 0.04 m with a slide that
never moves, within 2 s: 0.24-0.33 m/s over its rim before, 0.03-0.09 m/s now. Settling
still stalls over the slide's lateral rim, at 3e-4 m/s with damping 0.3. Neither the pressure
weights' beta nor the Newton tolerance causes it; not understood.) The point
rise (``slide_elevation_2d``) is what the outputs' surface uses. ``slides_y`` holds
(y0, width) per slide, and after ``slide_nodes_2d`` the node grid (n_x, n_y, dx, dy, first
node). The Tinti transfer factor uses the still depth along x at the slide's
middle, so a 2D slide runs on a table bed (flat, slope or points), which scenario validation
requires.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from tews.core.kernels import kernel
from tews.sources.landslide import SHAPE_COSINE, SHAPE_SAUCER, saucer_profile


def pack_slides_y(scenario) -> np.ndarray:
    rows = [[s.y0, s.width] for s in scenario.landslides]
    return np.array(rows, dtype=np.float64).reshape(-1, 2)


@nb.njit(cache=True, inline="always")
def _zeta2(x, y, x_c, half, peak, y0, halfw, shape, param):
    q = (x - x_c) / half
    p = (y - y0) / halfw
    if q * q >= 1.0 or p * p >= 1.0:
        return 0.0
    if shape == SHAPE_COSINE:  # truncated cosine along x (tews.sources.landslide)
        return 0.5 * peak * (1.0 + math.cos(2.0 * math.pi * (x - x_c) / param)) * math.sqrt(
            1.0 - p * p)
    if shape == SHAPE_SAUCER:  # sech(C q) sech(C p), not a product of sections
        return peak * saucer_profile(q, p, param)
    return peak * math.sqrt((1.0 - q * q) * (1.0 - p * p))


@nb.njit(cache=True)
def slide_elevation_2d(state, slides_y, x, y):
    """Bed rise (m) at (x, y) of every slide, ``state`` from landslide.slide_state (a run
    without slides keeps one row of zeros there: the slides are slides_y's rows)."""
    z = 0.0
    for k in range(slides_y.shape[0]):
        z += _zeta2(x, y, state[k, 0], state[k, 1], state[k, 2], slides_y[k, 0],
                    0.5 * slides_y[k, 1], state[k, 3], state[k, 4])
    return z


@nb.njit(cache=True, parallel=True)
def add_slide_rises_2d(state, slides_y, x, y, n, z_out):
    """z_out[i] += the point rise zeta of every slide at (x[i], y[i]) (the outputs' surface)."""
    ns = state.shape[0]
    for i in nb.prange(n):
        for k in range(ns):
            z_out[i] += _zeta2(x[i], y[i], state[k, 0], state[k, 1], state[k, 2],
                               slides_y[k, SY_Y0], 0.5 * slides_y[k, SY_WIDTH], state[k, 3],
                               state[k, 4])

# quadrature nodes of a slide per (smallest) smoothing length along each axis
NODES_PER_H = 4.0
# slides_y columns: y0, width, then the node grid of slide_nodes_2d
SY_Y0, SY_WIDTH, SY_NX, SY_NY, SY_DX, SY_DY, SY_FIRST = range(7)


def slide_nodes_2d(slides_y: np.ndarray, state: np.ndarray, h_min: float):
    """(slides_y widened to 7 columns, unit node weights): the quadrature of each slide's rise.

    Nodes at the cell centres of a regular grid over the footprint in the slide's frame (x from
    x_c - half, y from y0 - width / 2), about h_min / NODES_PER_H apart; the weight of a node
    is the rise there at unit peak times the cell's area (the peak of the time, with its Tinti
    factor, multiplies them in the step). ``state`` from slide_state at any time (half, shape
    and period do not change).
    """
    rows, weights = [], []
    first = 0
    for k in range(slides_y.shape[0]):
        half, shape, period = state[k, 1], state[k, 3], state[k, 4]
        y0, halfw = slides_y[k, 0], 0.5 * slides_y[k, 1]
        nx = max(int(math.ceil(2.0 * half * NODES_PER_H / h_min)), 2)
        ny = max(int(math.ceil(2.0 * halfw * NODES_PER_H / h_min)), 2)
        dx = 2.0 * half / nx
        dy = 2.0 * halfw / ny
        xs = -half + (np.arange(nx) + 0.5) * dx
        ys = y0 - halfw + (np.arange(ny) + 0.5) * dy
        w = np.array([[_zeta2(a, b, 0.0, half, 1.0, y0, halfw, shape, period) for a in xs]
                      for b in ys]) * dx * dy
        rows.append([y0, 2.0 * halfw, nx, ny, dx, dy, first])
        weights.append(w.ravel())
        first += nx * ny
    wide = np.array(rows, dtype=np.float64).reshape(-1, 7)
    return wide, (np.concatenate(weights) if weights else np.zeros(0))


@nb.njit(cache=True, inline="always")
def node_grid_sum(kind, xi, yi, hi, reach, x_lo, y_lo, nx, ny, dx, dy, node_w, first, scale):
    """(value, d/dx, d/dy, d/dh) at (xi, yi, hi) of scale sum_q w_q W(|x - x_q|, h) over the
    nodes of a regular grid (node (a, b) at x_lo + (a + 1/2) dx, y_lo + (b + 1/2) dy, weight
    node_w[first + b nx + a]) within ``reach`` = kappa hi: the quadrature of a kernel-smoothed
    rise (the slides here; the bed mirrored into a structure, tews.boundaries.structure_bed).
    Only the nodes of the window round the point are visited."""
    z = 0.0
    gx = 0.0
    gy = 0.0
    gh = 0.0
    a0 = max(int(math.floor((xi - reach - x_lo) / dx - 0.5)), 0)
    a1 = min(int(math.ceil((xi + reach - x_lo) / dx - 0.5)), nx - 1)
    b0 = max(int(math.floor((yi - reach - y_lo) / dy - 0.5)), 0)
    b1 = min(int(math.ceil((yi + reach - y_lo) / dy - 0.5)), ny - 1)
    for b in range(b0, b1 + 1):
        ry = yi - (y_lo + (b + 0.5) * dy)
        row = first + b * nx
        for a in range(a0, a1 + 1):
            wq = node_w[row + a]
            if wq == 0.0:
                continue
            rx = xi - (x_lo + (a + 0.5) * dx)
            r2 = rx * rx + ry * ry
            if r2 >= reach * reach:
                continue
            r = math.sqrt(r2)
            w, dw, dwh = kernel(kind, 2, r, hi)
            wq *= scale
            z += wq * w
            gh += wq * dwh
            if r > 0.0:
                gx += wq * dw * rx / r
                gy += wq * dw * ry / r
    return z, gx, gy, gh


@nb.njit(cache=True, parallel=True)
def add_smoothed_slides_2d(kind, state, slides_y, node_w, x, y, h, n, ax, ay, dzdh, gravity):
    """ax, ay += -g grad zbar_s; dzdh += d zbar_s / dh, at each particle's own h (module doc).

    Only particles whose support reaches a slide's footprint visit its nodes, and only the
    nodes within their support.
    """
    kappa = 3.0 if kind == 0 else 2.0
    ns = state.shape[0]
    for i in nb.prange(n):
        xi = x[i]
        yi = y[i]
        hi = h[i]
        reach = kappa * hi
        gx = 0.0
        gy = 0.0
        gh = 0.0
        for k in range(ns):
            x_c, half, peak = state[k, 0], state[k, 1], state[k, 2]
            y0, halfw = slides_y[k, SY_Y0], 0.5 * slides_y[k, SY_WIDTH]
            if abs(xi - x_c) >= half + reach or abs(yi - y0) >= halfw + reach:
                continue
            nx = int(slides_y[k, SY_NX])
            ny = int(slides_y[k, SY_NY])
            dx = slides_y[k, SY_DX]
            dy = slides_y[k, SY_DY]
            first = int(slides_y[k, SY_FIRST])
            _, sx, sy, sh = node_grid_sum(kind, xi, yi, hi, reach, x_c - half, y0 - halfw, nx,
                                          ny, dx, dy, node_w, first, peak)
            gx += sx
            gy += sy
            gh += sh
        ax[i] -= gravity * gx
        ay[i] -= gravity * gy
        dzdh[i] += gh


@nb.njit(cache=True)
def smoothed_slide_rise_2d(kind, state, slides_y, node_w, x, y, h):
    """zbar_s at one point for smoothing length h (tests: the quadrature's own value)."""
    kappa = 3.0 if kind == 0 else 2.0
    z = 0.0
    for k in range(state.shape[0]):
        x_lo = state[k, 0] - state[k, 1]
        y_lo = slides_y[k, SY_Y0] - 0.5 * slides_y[k, SY_WIDTH]
        nx = int(slides_y[k, SY_NX])
        for b in range(int(slides_y[k, SY_NY])):
            for a in range(nx):
                rx = x - (x_lo + (a + 0.5) * slides_y[k, SY_DX])
                ry = y - (y_lo + (b + 0.5) * slides_y[k, SY_DY])
                r = math.sqrt(rx * rx + ry * ry)
                if r < kappa * h:
                    w, _, _ = kernel(kind, 2, r, h)
                    z += state[k, 2] * node_w[int(slides_y[k, SY_FIRST]) + b * nx + a] * w
    return z

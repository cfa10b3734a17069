"""Sampling the 2D particles at points: gauges, transects and the maxima grid.

Shepard-normalised SPH interpolation, as in 1D (tews.outputs.gauges):

    A(x) = sum_j (V_j / d_j) W(|x - x_j|, h_j)          (wet plan-area fraction, ~1 in water)
    f(x) = sum_j (V_j / d_j) f_j W(|x - x_j|, h_j) / A   for f = eta, d, u, v

A point is dry (NaN) where A < 0.5 or the interpolated depth is below ``d_wet``.
The particles are binned once per call in cells of side kappa max_j h_j, so each point visits
the 3 x 3 cells around it: the cost is (particles + points x neighbours), not their product.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from tews.core.kernels import kernel_w

WET_FRACTION = 0.5


@nb.njit(cache=True)
def _bin(x, y, n, c):
    xmin = x[0]
    xmax = x[0]
    ymin = y[0]
    ymax = y[0]
    for i in range(n):
        xmin = min(xmin, x[i])
        xmax = max(xmax, x[i])
        ymin = min(ymin, y[i])
        ymax = max(ymax, y[i])
    nx = int((xmax - xmin) / c) + 1
    ny = int((ymax - ymin) / c) + 1
    while nx * ny > 4 * n + 64:
        c *= 1.5
        nx = int((xmax - xmin) / c) + 1
        ny = int((ymax - ymin) / c) + 1
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    cell = np.empty(n, dtype=np.int64)
    for i in range(n):
        k = min(int((y[i] - ymin) / c), ny - 1) * nx + min(int((x[i] - xmin) / c), nx - 1)
        cell[i] = k
        start[k + 1] += 1
    for k in range(nx * ny):
        start[k + 1] += start[k]
    fill = start[:nx * ny].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        order[fill[cell[i]]] = i
        fill[cell[i]] += 1
    return xmin, ymin, c, nx, ny, start, order


@nb.njit(cache=True, inline="always")
def _mirror_sums(kind, px, py, xmin, ymin, c, nx, ny, start, order, x, y, vol, depth, h, u, v,
                 zb, su_sign, sv_sign, acc):
    """acc += the Shepard sums (area, eta, depth, u, v) at (px, py) of the real particles in
    the 3 x 3 cells around it, velocities times the signs of the mirror."""
    cx = int(math.floor((px - xmin) / c))
    cy = int(math.floor((py - ymin) / c))
    for gy in range(max(cy - 1, 0), min(cy + 1, ny - 1) + 1):
        for gx in range(max(cx - 1, 0), min(cx + 1, nx - 1) + 1):
            cc = gy * nx + gx
            for s in range(start[cc], start[cc + 1]):
                j = order[s]
                dx = px - x[j]
                dy = py - y[j]
                w = kernel_w(kind, 2, math.sqrt(dx * dx + dy * dy), h[j])
                if w == 0.0:
                    continue
                a = vol[j] / depth[j] * w
                acc[0] += a
                acc[1] += a * (zb[j] + depth[j])
                acc[2] += a * depth[j]
                acc[3] += a * su_sign * u[j]
                acc[4] += a * sv_sign * v[j]


@nb.njit(cache=True, inline="always")
def _sample_one(kind, px, py, reach, bounds, is_wall, xmin, ymin, c, nx, ny, start, order, x,
                y, vol, depth, h, u, v, zb, d_wet, out, p):
    acc = np.zeros(5)
    for mx in range(3):  # 0: the point itself, 1: mirrored across x_lo, 2: across x_hi
        if mx == 0:
            qx = px
        elif mx == 1:
            if px - bounds[0] >= reach:
                continue
            qx = 2.0 * bounds[0] - px
        else:
            if bounds[1] - px >= reach:
                continue
            qx = 2.0 * bounds[1] - px
        sx = -1.0 if mx > 0 and is_wall[mx - 1] == 1 else 1.0
        for my in range(3):
            if my == 0:
                qy = py
            elif my == 1:
                if py - bounds[2] >= reach:
                    continue
                qy = 2.0 * bounds[2] - py
            else:
                if bounds[3] - py >= reach:
                    continue
                qy = 2.0 * bounds[3] - py
            sy = -1.0 if my > 0 and is_wall[my + 1] == 1 else 1.0
            _mirror_sums(kind, qx, qy, xmin, ymin, c, nx, ny, start, order, x, y, vol, depth,
                         h, u, v, zb, sx, sy, acc)
    area = acc[0]
    out[4, p] = area
    if area < WET_FRACTION or acc[2] / area < d_wet:
        out[0, p] = np.nan
        out[1, p] = np.nan
        out[2, p] = np.nan
        out[3, p] = np.nan
    else:
        out[0, p] = acc[1] / area
        out[1, p] = acc[2] / area
        out[2, p] = acc[3] / area
        out[3, p] = acc[4] / area


# from this many points on, the points are sampled in parallel (below, waking the threads
# costs more than the sums: a gauge or two)
PARALLEL_POINTS = 64


@nb.njit(cache=True, parallel=True)
def _sample_parallel(kind, qx, qy, reach, bounds, is_wall, xmin, ymin, c, nx, ny, start, order,
                     x, y, vol, depth, h, u, v, zb, d_wet, out):
    for p in nb.prange(qx.size):
        _sample_one(kind, qx[p], qy[p], reach, bounds, is_wall, xmin, ymin, c, nx, ny, start,
                    order, x, y, vol, depth, h, u, v, zb, d_wet, out, p)


@nb.njit(cache=True)
def sample_walled_2d(kind, qx, qy, x, y, vol, depth, h, u, v, zb, n, bounds, is_wall, d_wet,
                     out):
    """sample_points_2d with the particles' wall images (tews.boundaries.walls), without
    building them: the image of j across a side contributes W(|q - image_j|, h_j) =
    W(|mirror(q) - x_j|, h_j) (a reflection keeps distances), so each point sums the real
    particles around itself and around each of its mirrors within reach kappa max_j h_j of a
    side (across one side, or two at a corner), a wall's mirror with the normal velocity
    negated (an open side's copies it, as its images do). The same terms as the images'
    sums for points in the domain: an image that reaches such a point belongs to a particle
    within kappa h of the side, which build_images mirrors. Points in parallel from
    PARALLEL_POINTS up."""
    kappa = 3.0 if kind == 0 else 2.0
    h_max = 0.0
    for i in range(n):
        h_max = max(h_max, h[i])
    reach = kappa * h_max
    xmin, ymin, c, nx, ny, start, order = _bin(x, y, n, reach)
    if qx.size >= PARALLEL_POINTS:
        _sample_parallel(kind, qx, qy, reach, bounds, is_wall, xmin, ymin, c, nx, ny, start,
                         order, x, y, vol, depth, h, u, v, zb, d_wet, out)
    else:
        for p in range(qx.size):
            _sample_one(kind, qx[p], qy[p], reach, bounds, is_wall, xmin, ymin, c, nx, ny,
                        start, order, x, y, vol, depth, h, u, v, zb, d_wet, out, p)


# no side within reach of any point: sample_points_2d's bounds
_NO_SIDES = np.array([-np.inf, np.inf, -np.inf, np.inf])
_NO_WALLS = np.zeros(4, dtype=np.int64)


@nb.njit(cache=True)
def sample_points_2d(kind, qx, qy, x, y, vol, depth, h, u, v, zb, n, d_wet, out):
    """out[:, p] = (eta, depth, u, v, area) at points (qx[p], qy[p]) from the given points
    alone (no sides: sample_walled_2d with every side at infinity); NaN (area kept) if dry."""
    sample_walled_2d(kind, qx, qy, x, y, vol, depth, h, u, v, zb, n, _NO_SIDES, _NO_WALLS,
                     d_wet, out)

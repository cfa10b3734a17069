"""Walls and open sides in 2D by image (ghost) particles, on the four sides of the domain.

Every real particle within reach of a side gets an image mirrored across it (and, near a corner,
one more mirrored across both sides). In a basin narrower than two reaches a particle can be
within reach of both sides of an axis, and is mirrored across each (until 2026-12-17 only
across the lower one: the front particles of a dry-bed dam break in a 0.32 m channel missed
the images across the upper wall of rows 0.14-0.18 m from it, an asymmetric push of 0.09
m/s^2 at rest; in a 0.3 m channel that drove particles into the walls, 851 reflections in
189 steps).
Completeness: an image of second order (a mirror of a mirror) lies at least W from every real
particle, W the distance between the two sides, so with kappa h <= W (the smoothing length's
cap, tews.setup2d.basin_h_cap) the first-order images are all a pair can reach.

An image carries its parent's volume, depth, h and grad-h factor alpha; its velocity is
mirrored across a ``wall`` (the normal component changes sign: no flow through the wall, the
same ghost treatment as the 1D solver) and copied across an ``open`` side (zero normal gradient: water leaves without a reflection, and a particle that
crosses an open side is removed and its volume counted as outflow).

Reach. An image of i interacts with a real j when their distance is below kappa max(h_i, h_j).
That distance is at least the sum of their distances to the side, and at least their distance
along it. So i needs an image when it is closer to the side than kappa h_i (its own reach), or
than kappa h_j for a j with h_j > h_i that itself reaches the side (within kappa h_j of it) and
lies within kappa h_j of i along the side. The second term is local: each side is cut into
SIDE_BINS bins along its length, a bin keeps the largest h of the particles in it that reach
the side, and a bin's ``cover`` is the largest of those over the bins within that h's reach
(``_side_reach``; exact in the bound, as a bin's extent only widens it). A 20 % margin (MARGIN,
on both distances) covers the growth of h during the depth solve that follows (the cell walk of
the depth solve is exact in h; only the set of images is fixed per step).

Until 2026-12-17 the second term was one value per side, the largest h of every particle
reaching it: in the dam break on the column the thin wet bed's few particles of h ~0.06 m
mirrored every particle within 0.14 m of the side walls along the whole tank, 1,360 images for
2,673 particles. An image beyond every partner's reach adds nothing to any sum (the kernels are
zero there), so the local cover changes which points are sorted, not what is summed: results
move by round-off (the cells' box and so the summation order change).

Images are tagged by ``code``: bit 0 mirrored in x, bit 1 mirrored in y, bit 2 u negated,
bit 3 v negated. The Bonet-Lok matrix of an image is the parent's with its off-diagonal terms
negated once per mirror.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from tews.core.cells import PARALLEL_LOOPS, STEP_CHUNKS, chunk_span

MARGIN = 1.2
SIDE_BINS = 64  # bins along each side for the local reach (module docstring)
SIDE_XLO, SIDE_XHI, SIDE_YLO, SIDE_YHI = range(4)


@nb.njit(cache=True, inline="always")
def _side_bin(coord, lo, inv_w):
    """The bin of an along-side coordinate (clamped: a particle may sit an ulp outside)."""
    b = int((coord - lo) * inv_w)
    return min(max(b, 0), SIDE_BINS - 1)


@nb.njit(cache=True)
def _side_reach(x, y, h, n, bounds, kappa):
    """cover[side, bin] (module docstring): the largest h_j of the particles j reaching the
    side whose reach MARGIN kappa h_j along it touches the bin. Sides: SIDE_XLO, SIDE_XHI (bins
    along y), SIDE_YLO, SIDE_YHI (bins along x)."""
    binmax = np.zeros((4, SIDE_BINS))
    wy = (bounds[3] - bounds[2]) / SIDE_BINS
    wx = (bounds[1] - bounds[0]) / SIDE_BINS
    inv_wy = 1.0 / wy
    inv_wx = 1.0 / wx
    for i in range(n):
        hi = h[i]
        r = MARGIN * kappa * hi
        if x[i] - bounds[0] < r:
            b = _side_bin(y[i], bounds[2], inv_wy)
            binmax[SIDE_XLO, b] = max(binmax[SIDE_XLO, b], hi)
        if bounds[1] - x[i] < r:
            b = _side_bin(y[i], bounds[2], inv_wy)
            binmax[SIDE_XHI, b] = max(binmax[SIDE_XHI, b], hi)
        if y[i] - bounds[2] < r:
            b = _side_bin(x[i], bounds[0], inv_wx)
            binmax[SIDE_YLO, b] = max(binmax[SIDE_YLO, b], hi)
        if bounds[3] - y[i] < r:
            b = _side_bin(x[i], bounds[0], inv_wx)
            binmax[SIDE_YHI, b] = max(binmax[SIDE_YHI, b], hi)
    cover = np.zeros((4, SIDE_BINS))
    for side in range(4):
        inv_w = inv_wy if side < 2 else inv_wx
        for b in range(SIDE_BINS):
            hb = binmax[side, b]
            if hb == 0.0:
                continue
            # a point within MARGIN kappa hb of one in bin b lies at most ceil(that / w)
            # bins away
            k = int(math.ceil(MARGIN * kappa * hb * inv_w))
            for c in range(max(b - k, 0), min(b + k, SIDE_BINS - 1) + 1):
                cover[side, c] = max(cover[side, c], hb)
    return cover


@nb.njit(cache=True, inline="always")
def _put_image(i, gx, gy, code, k, tx, ty, tsrc, tcode):
    """Write the image of i at (gx, gy) with ``code`` at slot k; return k + 1."""
    tx[k] = gx
    ty[k] = gy
    tsrc[k] = i
    tcode[k] = code
    return k + 1


@nb.njit(cache=True)
def build_images(x, y, h, n, bounds, is_wall, kappa, tx, ty, tsrc, tcode):
    """Real particles then their images into tx, ty, tsrc (parent), tcode; returns the total.

    ``bounds`` = (x_lo, x_hi, y_lo, y_hi); ``is_wall[side]`` 1 for a wall, 0 for open.
    If the arrays are too short the count is still returned (the caller grows and retries).
    Capacity is checked once per particle, for all of its images: a check per image write
    made the loop 3-4x slower (the dam break on the column, 2,673 particles and 908 images:
    85 -> 20 us, measured 2026-12-17 in a jitted loop of 300 calls).
    """
    cap = tx.shape[0]
    cover = _side_reach(x, y, h, n, bounds, kappa)
    x_lo, x_hi, y_lo, y_hi = bounds[0], bounds[1], bounds[2], bounds[3]
    inv_wy = SIDE_BINS / (y_hi - y_lo)
    inv_wx = SIDE_BINS / (x_hi - x_lo)
    for i in range(min(n, cap)):
        tx[i] = x[i]
        ty[i] = y[i]
        tsrc[i] = i
        tcode[i] = 0
    # codes (module docstring): the mirror's axis bit, and its velocity component negated
    # across a wall
    c_xlo = 1 | (is_wall[SIDE_XLO] << 2)
    c_xhi = 1 | (is_wall[SIDE_XHI] << 2)
    c_ylo = 2 | (is_wall[SIDE_YLO] << 3)
    c_yhi = 2 | (is_wall[SIDE_YHI] << 3)
    k = n
    for i in range(n):
        hi = h[i]
        xi = x[i]
        yi = y[i]
        by = _side_bin(yi, y_lo, inv_wy)
        bx = _side_bin(xi, x_lo, inv_wx)
        # the sides within reach: both of an axis when the basin is narrower than two reaches
        # (a narrow channel); tews.setup2d.basin_h_cap keeps kappa h within the width, so the
        # first-order images are all there is to reach (module docstring)
        near_xlo = xi - x_lo < MARGIN * kappa * max(hi, cover[SIDE_XLO, by])
        near_xhi = x_hi - xi < MARGIN * kappa * max(hi, cover[SIDE_XHI, by])
        near_ylo = yi - y_lo < MARGIN * kappa * max(hi, cover[SIDE_YLO, bx])
        near_yhi = y_hi - yi < MARGIN * kappa * max(hi, cover[SIDE_YHI, bx])
        n_x = int(near_xlo) + int(near_xhi)
        n_y = int(near_ylo) + int(near_yhi)
        count = n_x + n_y + n_x * n_y
        if count == 0:
            continue
        if k + count > cap:
            k += count
            continue
        gx_lo = 2.0 * x_lo - xi
        gx_hi = 2.0 * x_hi - xi
        gy_lo = 2.0 * y_lo - yi
        gy_hi = 2.0 * y_hi - yi
        # x mirrors, then y mirrors, then corners (the order images always had: a basin wide
        # enough for one side per axis gives the points in the same order as before)
        if near_xlo:
            k = _put_image(i, gx_lo, yi, c_xlo, k, tx, ty, tsrc, tcode)
        if near_xhi:
            k = _put_image(i, gx_hi, yi, c_xhi, k, tx, ty, tsrc, tcode)
        if near_ylo:
            k = _put_image(i, xi, gy_lo, c_ylo, k, tx, ty, tsrc, tcode)
        if near_yhi:
            k = _put_image(i, xi, gy_hi, c_yhi, k, tx, ty, tsrc, tcode)
        if near_xlo and near_ylo:
            k = _put_image(i, gx_lo, gy_lo, c_xlo | c_ylo, k, tx, ty, tsrc, tcode)
        if near_xlo and near_yhi:
            k = _put_image(i, gx_lo, gy_hi, c_xlo | c_yhi, k, tx, ty, tsrc, tcode)
        if near_xhi and near_ylo:
            k = _put_image(i, gx_hi, gy_lo, c_xhi | c_ylo, k, tx, ty, tsrc, tcode)
        if near_xhi and near_yhi:
            k = _put_image(i, gx_hi, gy_hi, c_xhi | c_yhi, k, tx, ty, tsrc, tcode)
    return k


@nb.njit(cache=True, inline="always")
def image_signs(code):
    """(sign of u, sign of v, sign of the Bonet-Lok off-diagonal terms) of an image code."""
    su = -1.0 if (code >> 2) & 1 else 1.0
    sv = -1.0 if (code >> 3) & 1 else 1.0
    mirrors = (code & 1) + ((code >> 1) & 1)
    so = -1.0 if mirrors == 1 else 1.0
    return su, sv, so


def image_signs_array(code):
    """NumPy twin of image_signs for arrays of codes: (sign of u, sign of v)."""
    import numpy as np

    code = np.asarray(code)
    return (np.where((code >> 2) & 1, -1.0, 1.0), np.where((code >> 3) & 1, -1.0, 1.0))


@nb.njit(cache=True)
def wall_guard(x, y, u, v, h, n, bounds, is_wall, ax, ay):
    """``wall_guard_range`` over all n particles (in parallel from PARALLEL_LOOPS up)."""
    if n >= PARALLEL_LOOPS:
        _wall_guard_chunks(x, y, u, v, h, n, bounds, is_wall, ax, ay)
    else:
        wall_guard_range(x, y, u, v, h, 0, n, bounds, is_wall, ax, ay)


@nb.njit(cache=True, parallel=True)
def _wall_guard_chunks(x, y, u, v, h, n, bounds, is_wall, ax, ay):
    for c in nb.prange(STEP_CHUNKS):
        lo, hi = chunk_span(c, n, STEP_CHUNKS)
        wall_guard_range(x, y, u, v, h, lo, hi, bounds, is_wall, ax, ay)


@nb.njit(cache=True, inline="always")
def wall_guard_range(x, y, u, v, h, lo, hi, bounds, is_wall, ax, ay):
    """ax, ay += the push that keeps fast thin fronts from running through a wall.

    The images alone hold water at rest (their depth gradient balances the pressure), but a
    front of depth d arriving at speed u_n cannot be stopped by them when u_n^2 / 2 exceeds
    the work of the depth gradient, about g d (measured: a 0.01 m film front at ~3 m/s in the
    dam break on the column crossed the far wall at t = 0.49 s). Each particle within 2 h_i of
    a wall and moving toward it feels, along the wall's inward normal,

        a = u_n^2 / h_i (1 - q) / sqrt(q),   q = dist / (2 h_i) (floored at 0.01), u_n > 0,

    the dynamic part of the structures' repulsion (tews.boundaries.structures), whose work over
    the range, (8/3) u_n^2, exceeds u_n^2 / 2. It is zero for water at rest or moving along
    the wall, so still water and the images' hydrostatics are untouched; it is dissipative
    (it does not push a particle moving away), as the impact of a bore is.
    Particles lo .. hi - 1.
    """
    for i in range(lo, hi):
        hi_ = h[i]
        r = 2.0 * hi_
        for side in range(4):
            if is_wall[side] == 0:
                continue
            if side == 0:
                dist, nx_, ny_ = x[i] - bounds[0], 1.0, 0.0
            elif side == 1:
                dist, nx_, ny_ = bounds[1] - x[i], -1.0, 0.0
            elif side == 2:
                dist, nx_, ny_ = y[i] - bounds[2], 0.0, 1.0
            else:
                dist, nx_, ny_ = bounds[3] - y[i], 0.0, -1.0
            if dist >= r:
                continue
            un = -(u[i] * nx_ + v[i] * ny_)
            if un <= 0.0:
                continue
            q = max(dist / r, 0.01)
            a = un * un / hi_ * (1.0 - q) / q ** 0.5
            ax[i] += a * nx_
            ay[i] += a * ny_

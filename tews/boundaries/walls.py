"""Walls and open sides in 2D by image (ghost) particles, on the four sides of the domain.

Every real particle within reach of a side gets an image mirrored across it (and, near a corner,
a third image mirrored across both sides). An image carries its parent's volume, depth, h and
grad-h factor alpha; its velocity is mirrored across a ``wall`` (the normal component changes
sign: no flow through the wall, the same ghost treatment as the 1D solver) and copied across an
``open`` side (zero normal gradient: water leaves without a reflection, and a particle that
crosses an open side is removed and its volume counted as outflow).

Reach. An image of i interacts with a real j when their distance is below kappa max(h_i, h_j),
and that distance is at least the sum of their distances to the side. So the images needed are
those of particles closer to the side than kappa max(h_i, H_side) with H_side the largest h of
the particles that themselves reach the side (within kappa h_j of it). A 20 % margin covers the
growth of h during the depth solve that follows (the cell walk of the depth solve is exact in
h; only the set of images is fixed per step).

Images are tagged by ``code``: bit 0 mirrored in x, bit 1 mirrored in y, bit 2 u negated,
bit 3 v negated. The Bonet-Lok matrix of an image is the parent's with its off-diagonal terms
negated once per mirror.
"""
from __future__ import annotations

import numba as nb

from tews.core.cells import PARALLEL_LOOPS, STEP_CHUNKS, chunk_span

MARGIN = 1.2
SIDE_XLO, SIDE_XHI, SIDE_YLO, SIDE_YHI = range(4)


@nb.njit(cache=True)
def _side_reach(x, y, h, n, bounds, kappa):
    """H_side for the four sides (see module docstring)."""
    hx_lo = 0.0
    hx_hi = 0.0
    hy_lo = 0.0
    hy_hi = 0.0
    for i in range(n):
        r = MARGIN * kappa * h[i]
        if x[i] - bounds[0] < r:
            hx_lo = max(hx_lo, h[i])
        if bounds[1] - x[i] < r:
            hx_hi = max(hx_hi, h[i])
        if y[i] - bounds[2] < r:
            hy_lo = max(hy_lo, h[i])
        if bounds[3] - y[i] < r:
            hy_hi = max(hy_hi, h[i])
    return hx_lo, hx_hi, hy_lo, hy_hi


@nb.njit(cache=True)
def build_images(x, y, h, n, bounds, is_wall, kappa, tx, ty, tsrc, tcode):
    """Real particles then their images into tx, ty, tsrc (parent), tcode; returns the total.

    ``bounds`` = (x_lo, x_hi, y_lo, y_hi); ``is_wall[side]`` 1 for a wall, 0 for open.
    If the arrays are too short the count is still returned (the caller grows and retries).
    """
    cap = tx.shape[0]
    hx_lo, hx_hi, hy_lo, hy_hi = _side_reach(x, y, h, n, bounds, kappa)
    x_lo, x_hi, y_lo, y_hi = bounds[0], bounds[1], bounds[2], bounds[3]
    for i in range(n):
        if i < cap:
            tx[i] = x[i]
            ty[i] = y[i]
            tsrc[i] = i
            tcode[i] = 0
    k = n
    for i in range(n):
        hi = h[i]
        mx = 0
        my = 0
        gx = 0.0
        gy = 0.0
        negu = 0
        negv = 0
        if x[i] - x_lo < MARGIN * kappa * max(hi, hx_lo):
            mx = 1
            gx = 2.0 * x_lo - x[i]
            negu = is_wall[SIDE_XLO]
        elif x_hi - x[i] < MARGIN * kappa * max(hi, hx_hi):
            mx = 1
            gx = 2.0 * x_hi - x[i]
            negu = is_wall[SIDE_XHI]
        if y[i] - y_lo < MARGIN * kappa * max(hi, hy_lo):
            my = 1
            gy = 2.0 * y_lo - y[i]
            negv = is_wall[SIDE_YLO]
        elif y_hi - y[i] < MARGIN * kappa * max(hi, hy_hi):
            my = 1
            gy = 2.0 * y_hi - y[i]
            negv = is_wall[SIDE_YHI]
        if mx == 1:
            if k < cap:
                tx[k] = gx
                ty[k] = y[i]
                tsrc[k] = i
                tcode[k] = 1 | (negu << 2)
            k += 1
        if my == 1:
            if k < cap:
                tx[k] = x[i]
                ty[k] = gy
                tsrc[k] = i
                tcode[k] = 2 | (negv << 3)
            k += 1
        if mx == 1 and my == 1:
            if k < cap:
                tx[k] = gx
                ty[k] = gy
                tsrc[k] = i
                tcode[k] = 3 | (negu << 2) | (negv << 3)
            k += 1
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

"""SPH kernels W(r, h) for D = 1 and 2, their radial derivative dW/dr and dW/dh.

Every kernel is W(r, h) = sigma_D / h^D * f(q), q = r / h, with compact support q < KAPPA:

- ``quintic``  (Morris 1996; the paper's 1D kernel), support 3h:
  f = (3-q)^5 - 6 (2-q)^5 + 15 (1-q)^5 (terms only where positive);
  sigma_1 = 1/120, sigma_2 = 7 / (478 pi).
- ``cubic``    (Monaghan & Lattanzio 1985), support 2h:
  f = 1 - 3/2 q^2 + 3/4 q^3 (q < 1), 1/4 (2-q)^3 (q < 2); sigma_1 = 2/3, sigma_2 = 10 / (7 pi).
- ``wendland`` (Wendland C2, 1995), support 2h:
  1D f = (1 - q/2)^3 (3/2 q + 1), sigma_1 = 5/8;  2D f = (1 - q/2)^4 (2 q + 1), sigma_2 = 7 / (4 pi).
- ``johnson``  (Johnson, Stryk & Beissel 1996, quadratic; the paper's 2D kernel), support 2h:
  f = 3/16 q^2 - 3/4 q + 3/4, sigma_1 = 1, sigma_2 = 2 / pi.

Kernels are selected by an integer id (``KERNEL_IDS``) resolved once per run: Numba's cache
cannot store functions specialised on first-class function arguments (measured: every start
is a cache miss), so the choice is a switch on a run constant, which the branch predictor
makes free. dW/dh follows from the scaling: dW/dh = -(D W + r dW/dr) / h.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

KERNEL_IDS = {"quintic": 0, "cubic": 1, "wendland": 2, "johnson": 3}
SUPPORT = {"quintic": 3.0, "cubic": 2.0, "wendland": 2.0, "johnson": 2.0}
_SUPPORT_BY_ID = (3.0, 2.0, 2.0, 2.0)


@nb.njit(cache=True, inline="always")
def support_radius(kind: int) -> float:
    """Support of the kernel in units of h (KAPPA)."""
    if kind == 0:
        return 3.0
    return 2.0


@nb.njit(cache=True, inline="always")
def sigma(kind: int, dim: int) -> float:
    """Normalisation constant sigma_D so that the integral of W over R^D is 1."""
    if kind == 0:
        return 1.0 / 120.0 if dim == 1 else 7.0 / (478.0 * math.pi)
    if kind == 1:
        return 2.0 / 3.0 if dim == 1 else 10.0 / (7.0 * math.pi)
    if kind == 2:
        return 5.0 / 8.0 if dim == 1 else 7.0 / (4.0 * math.pi)
    return 1.0 if dim == 1 else 2.0 / math.pi


@nb.njit(cache=True, inline="always")
def shape(kind: int, dim: int, q: float):
    """(f(q), f'(q)) of the dimensionless kernel shape, zero outside the support."""
    if kind == 0:
        if q >= 3.0:
            return 0.0, 0.0
        a = 3.0 - q
        a2 = a * a
        f = a2 * a2 * a
        df = -5.0 * a2 * a2
        if q < 2.0:
            b = 2.0 - q
            b2 = b * b
            f -= 6.0 * b2 * b2 * b
            df += 30.0 * b2 * b2
            if q < 1.0:
                c = 1.0 - q
                c2 = c * c
                f += 15.0 * c2 * c2 * c
                df -= 75.0 * c2 * c2
        return f, df
    if kind == 1:
        if q >= 2.0:
            return 0.0, 0.0
        if q < 1.0:
            return 1.0 - 1.5 * q * q + 0.75 * q * q * q, -3.0 * q + 2.25 * q * q
        b = 2.0 - q
        return 0.25 * b * b * b, -0.75 * b * b
    if kind == 2:
        if q >= 2.0:
            return 0.0, 0.0
        a = 1.0 - 0.5 * q
        if dim == 1:
            a2 = a * a
            return a2 * a * (1.5 * q + 1.0), -1.5 * a2 * (1.5 * q + 1.0) + 1.5 * a2 * a
        a3 = a * a * a
        return a3 * a * (2.0 * q + 1.0), -2.0 * a3 * (2.0 * q + 1.0) + 2.0 * a3 * a
    if q >= 2.0:
        return 0.0, 0.0
    return 0.1875 * q * q - 0.75 * q + 0.75, 0.375 * q - 0.75


@nb.njit(cache=True, inline="always")
def kernel(kind: int, dim: int, r: float, h: float):
    """(W, dW/dr, dW/dh) at distance r >= 0 for smoothing length h > 0."""
    inv_h = 1.0 / h
    q = r * inv_h
    f, df = shape(kind, dim, q)
    norm = sigma(kind, dim) * inv_h
    if dim == 2:
        norm *= inv_h
    w = norm * f
    dw_dr = norm * df * inv_h
    dw_dh = -(dim * w + r * dw_dr) * inv_h
    return w, dw_dr, dw_dh


@nb.njit(cache=True, inline="always")
def kernel_w(kind: int, dim: int, r: float, h: float) -> float:
    """W alone (for interpolation at gauges)."""
    inv_h = 1.0 / h
    f, _ = shape(kind, dim, r * inv_h)
    norm = sigma(kind, dim) * inv_h
    if dim == 2:
        norm *= inv_h
    return norm * f


@nb.njit(cache=True, inline="always")
def kernel_dr(kind: int, dim: int, r: float, inv_h: float) -> float:
    """dW/dr at distance r from 1 / h (the pair loop keeps 1 / h per particle: no division)."""
    _, df = shape(kind, dim, r * inv_h)
    norm = sigma(kind, dim) * inv_h * inv_h
    if dim == 2:
        norm *= inv_h
    return norm * df


@nb.njit(cache=True)
def marginal_kernel_2d(kind: int, q, n_t: int = 1024):
    """W_m(q) = int W_2D(sqrt(q^2 + t^2), 1) dt over the line at distance q from the centre.

    The bed of a 2D column uniform in y (a ``table`` bed: flat, slope, points) is smoothed by
    the 2D kernel exactly as a 1D bed is by W_m (tews.core.bed.smoothed_bed): integrating the
    kernel over y first leaves this 1D kernel, itself of unit integral. Gauss-Legendre-free:
    the composite midpoint rule on [0, sqrt(kappa^2 - q^2)] in the variable t = s^2 / L (the
    substitution removes the square-root end behaviour), n_t points.
    """
    kappa = 3.0 if kind == 0 else 2.0
    out = np.zeros(q.size)
    for k in range(q.size):
        qq = abs(q[k])
        if qq >= kappa:
            continue
        half = math.sqrt(kappa * kappa - qq * qq)
        acc = 0.0
        for m in range(n_t):
            s = (m + 0.5) / n_t
            t = half * s * s
            acc += kernel_w(kind, 2, math.sqrt(qq * qq + t * t), 1.0) * 2.0 * half * s
        out[k] = 2.0 * acc / n_t
    return out

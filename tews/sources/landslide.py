"""The landslide source: a rigid semi-elliptical slide moving down a plane slope.

Kinematics (Watts et al. 2001; Grilli & Watts 2005): along the slope

    s(t) = s0 ln cosh(t / t0),   s0 = ut^2 / a0,   t0 = ut / a0

with a0 the initial acceleration and ut the terminal velocity, or a measured motion s(t) given as a
table (piecewise linear). The slide's middle starts at horizontal x0 and moves to
x_c(t) = x0 + s(t) cos(theta) (downslope is +x). It raises the bed by (contract.md)

    zeta(x, t) = (T / cos theta) sqrt(1 - (2 (x - x_c) / (b cos theta))^2),  |x - x_c| < b cos(theta) / 2

Transfer to the water (``transfer``):
- ``none``: the water sees exactly this bed.
- ``tinti``: the thickness seen by the water is reduced by the Kajiura-type factor
  1 / cosh(k H_c) (Tinti et al. 2005, as applied in the paper), with k = pi / (b cos theta) (the
  slide's footprint taken as half a wavelength) and H_c the still-water depth above the slide's
  top at its middle, at time t. This is our reading of the paper, which gives no formula: a single
  factor per slide and time, applied to the whole thickness profile.

The bed slope seen by a particle is the centred difference of zeta over +-h_i (its smoothing
length): the semi-ellipse has vertical tangents at its ends, where the point gradient is infinite,
while the kernel-scale difference is finite and O(h^2)-consistent where the shape is smooth.

Packed form for the jitted loop (one row per slide in ``slides``, float64):
  0 x0, 1 length b, 2 thickness T, 3 cos(theta), 4 s0 (or 0 for a table), 5 t0, 6 transfer (0/1),
  7 still level, 8 first index into the motion table, 9 number of table points,
  10 shape (SHAPE_SEMI_ELLIPSE, SHAPE_COSINE, SHAPE_SAUCER), 11 the shape's parameter: the
  cosine period along the slope, or the saucer's epsilon.

``truncated_cosine`` (Zhou & Teng 2010, NTHMP BP11): zeta = (T / cos theta) (1 + cos(2 pi s / L0)) / 2
for |s| <= b / 2, s = (x - x_c) / cos(theta) the distance along the slope from the middle.

``saucer`` (Enet & Grilli 2007, NTHMP BP3; the form of GeoClaw's bp03 set-up): zeta =
(T / cos theta) / (1 - eps) (sech(C q) - eps) for |q| < 1, q = 2 s / b, C = acosh(1 / eps): in 1D
the centre-line section of the 2D saucer (tews.sources.landslide2d). Unlike the other two it
meets the slope at a finite angle, with no vertical tangent at its ends.
The motion tables of all slides are concatenated in ``motion_t``, ``motion_s``.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from tews.core.bed import bed_elevation

N_FIELDS = 12
SHAPE_SEMI_ELLIPSE, SHAPE_COSINE, SHAPE_SAUCER = 0.0, 1.0, 2.0
SHAPE_CODES = {"semi_ellipse": SHAPE_SEMI_ELLIPSE, "truncated_cosine": SHAPE_COSINE,
               "saucer": SHAPE_SAUCER}


def shape_parameter(slide) -> float:
    """Row 11 of a packed slide: the cosine's period, the saucer's epsilon (the scenario model
    fills in its default), else 0."""
    if slide.shape == "truncated_cosine":
        return float(slide.period)
    if slide.shape == "saucer":
        return float(slide.epsilon)
    return 0.0


def pack_slides(scenario, bed_x, bed_z):
    """(slides[n, N_FIELDS], motion_t, motion_s) from the scenario's landslides."""
    rows, mt, ms = [], [], []
    for s in scenario.landslides:
        cos_t = math.cos(math.radians(s.slope_deg))
        if s.motion is None:
            s0, t0, first, count = s.ut**2 / s.a0, s.ut / s.a0, 0, 0
        else:
            s0, t0, first, count = 0.0, 1.0, len(mt), len(s.motion.t)
            mt.extend(s.motion.t)
            ms.extend(s.motion.s)
        rows.append([s.x0, s.length, s.thickness, cos_t, s0, t0,
                     1.0 if s.transfer == "tinti" else 0.0, scenario.water.level, first, count,
                     SHAPE_CODES[s.shape], shape_parameter(s)])
    slides = np.array(rows, dtype=np.float64).reshape(-1, N_FIELDS)
    return slides, np.array(mt + [0.0], dtype=np.float64), np.array(ms + [0.0], dtype=np.float64)


def held_slides(slides: np.ndarray, motion_t: np.ndarray) -> np.ndarray:
    """A copy of the packed ``slides`` that stay at their start: each is given the one-point
    motion table s = 0 (the trailing zero ``pack_slides`` appends). For settling still water
    before t = 0 (tews.simulation.settle, tews.simulation2d.settle_2d)."""
    held = slides.copy()
    if held.shape[0]:
        held[:, 4] = 0.0  # a table motion ...
        held[:, 8] = motion_t.size - 1  # ... of one point, s = 0
        held[:, 9] = 1
    return held


@nb.njit(cache=True)
def slide_displacement(slides, k, motion_t, motion_s, t):
    """s(t) along the slope (m) for slide k."""
    if slides[k, 4] > 0.0:
        return slides[k, 4] * math.log(math.cosh(t / slides[k, 5]))
    first = int(slides[k, 8])
    count = int(slides[k, 9])
    return np.interp(t, motion_t[first:first + count], motion_s[first:first + count])


@nb.njit(cache=True)
def slide_state(slides, motion_t, motion_s, bed_x, bed_z, t, out):
    """Per slide at time t: out[k] = (x_c, half footprint, peak thickness seen by the water,
    shape, the shape's parameter in x: the cosine's period, the saucer's epsilon) (rows of
    5)."""
    for k in range(slides.shape[0]):
        cos_t = slides[k, 3]
        x_c = slides[k, 0] + slide_displacement(slides, k, motion_t, motion_s, t) * cos_t
        half = 0.5 * slides[k, 1] * cos_t
        peak = slides[k, 2] / cos_t
        if slides[k, 6] > 0.5:
            depth_top = slides[k, 7] - bed_elevation(bed_x, bed_z, x_c) - peak
            if depth_top > 0.0:
                peak /= math.cosh(math.pi / (2.0 * half) * depth_top)
        out[k, 0] = x_c
        out[k, 1] = half
        out[k, 2] = peak
        out[k, 3] = slides[k, 10]
        out[k, 4] = slides[k, 11] * cos_t if slides[k, 10] == SHAPE_COSINE else slides[k, 11]


@nb.njit(cache=True, inline="always")
def _zeta(x, x_c, half, peak, shape, param):
    q = (x - x_c) / half
    if q * q >= 1.0:
        return 0.0
    if shape == SHAPE_COSINE:
        return 0.5 * peak * (1.0 + math.cos(2.0 * math.pi * (x - x_c) / param))
    if shape == SHAPE_SAUCER:
        return peak * saucer_profile(q, 0.0, param)
    return peak * math.sqrt(1.0 - q * q)


@nb.njit(cache=True, inline="always")
def saucer_profile(q, p, eps):
    """(sech(C q) sech(C p) - eps) / (1 - eps), floored at 0, C = acosh(1 / eps): the saucer at
    unit peak, q and p the coordinates over the half length and half width (module doc)."""
    c = math.log((1.0 + math.sqrt(1.0 - eps * eps)) / eps)  # acosh(1 / eps)
    z = (1.0 / (math.cosh(c * q) * math.cosh(c * p)) - eps) / (1.0 - eps)
    return z if z > 0.0 else 0.0


@nb.njit(cache=True)
def slide_elevation(state, x):
    """Bed rise (m) at x from every slide, given ``state`` from slide_state."""
    z = 0.0
    for k in range(state.shape[0]):
        z += _zeta(x, state[k, 0], state[k, 1], state[k, 2], state[k, 3], state[k, 4])
    return z


@nb.njit(cache=True)
def add_slide_gradients(state, x, h, n, out, factor):
    """out[i] += factor * centred difference of the slides' bed rise over +-h_i (module doc)."""
    for k in range(state.shape[0]):
        x_c, half, peak, shape, per = state[k, 0], state[k, 1], state[k, 2], state[k, 3], state[k, 4]
        for i in range(n):
            xi = x[i]
            hi = h[i]
            if abs(xi - x_c) < half + hi:
                out[i] += factor * (_zeta(xi + hi, x_c, half, peak, shape, per)
                                    - _zeta(xi - hi, x_c, half, peak, shape, per)) / (2.0 * hi)


@nb.njit(cache=True)
def add_slide_elevations(state, x, n, out):
    """out[i] += bed rise of every slide at x[i]."""
    for k in range(state.shape[0]):
        x_c, half, peak, shape, per = state[k, 0], state[k, 1], state[k, 2], state[k, 3], state[k, 4]
        for i in range(n):
            out[i] += _zeta(x[i], x_c, half, peak, shape, per)

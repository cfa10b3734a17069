"""Quiet water sleeps (1D, ``numerics.sleep``; issue 7): only a window of particles is computed.

The particles are sorted along x, so the water that moves is one index window [ws, we) with
margins; everything outside it is at rest, far from any motion, and is not advanced: its
position, velocity, depth, h, alpha and correction are frozen, and it costs no depth solve and
no force evaluation. It still appears as a neighbour (in the extended arrays) of the awake
particles next to it, so the window's edge sees the full sums.

Which particles are awake is decided each step, after the drift, from the previous window:

- active: |u_i| > u_tol or |a_i| > a_tol (config C_SLEEP_U, C_SLEEP_A), or within
  REACH of a slide's footprint (the bed moves under them);
- awake: every particle within MARGIN = 2 R of an active one, R = 1.2 kappa max(h) (a particle
  moved this step changes its neighbours' depths within R, and those change the forces within
  another R: the influence of one step reaches 2 R; an awake particle still at rest inside the
  margin registers the arriving motion as |a| > a_tol and widens the window next step).

So a particle wakes one step before any force of the motion can reach it, with the state it
fell asleep in; the only departure from the all-awake run is that motions below (u_tol, a_tol)
are frozen. The velocity-Verlet kick uses the acceleration of the window it was computed in
(a newly woken particle gets its first half kick after its first force evaluation).

Every O(n) pass that is not physics stays global (image build, copies, CFL step, order check):
they cost a few per cent of a step. A step whose ordering changed or whose particle count
changed (open end) computes the whole set (a conservative, exact fallback).
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from tews.core import integrator as ig
from tews.core.bed import smoothed_bed
from tews.core.depth import depth_solve_1d
from tews.core.friction import manning_friction
from tews.core.momentum import gradient_correction_1d, pair_forces_1d
from tews.core.neighbours import build_extended, copy_to_images, is_sorted
from tews.outputs.runup import track_shoreline_1d
from tews.sources.landslide import add_slide_gradients, slide_state

from tews.core.integrator import (  # the state/config layout is the integrator's
    ACC, ALPHA, C_CFL, C_DT, C_DAMP, C_G, C_MANNING, C_TOL, C_VA, C_VE, C_XHI, C_XLO, CORR,
    DEPTH, DZDH, H, HBOUND, HCONST, HMAX, RATE, U, VOL, X)
# sleep parameters (float64): u_tol, a_tol
P_U, P_A = 0, 1
# window (int64): ws, we, awake particle-steps (counter), steps computed in full
W_S, W_E, W_AWAKE, W_FULL = 0, 1, 2, 3


@nb.njit(cache=True)
def _reach(state, n, kappa):
    hmax = 0.0
    for i in range(n):
        hmax = max(hmax, state[H, i])
    return 1.2 * kappa * hmax


@nb.njit(cache=True)
def choose_window(state, n, ws, we, flags, slide_buf, reach, u_tol, a_tol):
    """The awake window after a step: (ws, we), from the activity inside the previous window."""
    x = state[X]
    first = -1
    last = -1
    for i in range(ws, we):
        if abs(state[U, i]) > u_tol or abs(state[ACC, i]) > a_tol:
            if first < 0:
                first = i
            last = i
    xa = 1e300
    xb = -1e300
    if first >= 0:
        xa = x[first]
        xb = x[last]
    if flags[ig.F_SLIDES] == 1:
        for k in range(slide_buf.shape[0]):
            xa = min(xa, slide_buf[k, 0] - slide_buf[k, 1] - reach)
            xb = max(xb, slide_buf[k, 0] + slide_buf[k, 1] + reach)
    if xb < xa:
        return 0, 0
    margin = 2.0 * reach
    xa -= margin
    xb += margin
    a = 0
    while a < n and x[a] < xa:
        a += 1
    b = n
    while b > a and x[b - 1] > xb:
        b -= 1
    return a, b


@nb.njit(cache=True)
def accelerations_window(state, n, ws, we, config, flags, bed_x, bed_z, moments, slides,
                         motion_t, motion_s, slide_buf, t, ext_x, ext_u, ext_vol, ext_h,
                         ext_depth, ext_alpha, ext_corr, ext_parent, stats):
    """tews.core.integrator.accelerations on the awake window [ws, we) only."""
    kind = flags[ig.F_KERNEL]
    kappa = 3.0 if kind == 0 else 2.0
    x = state[X]
    depth = state[DEPTH]
    h = state[H]
    offset, total = build_extended(x, state[U], state[VOL], h, n, config[C_XLO], config[C_XHI],
                                   flags[ig.F_WALL_LO] == 1, flags[ig.F_WALL_HI] == 1, True,
                                   True, kappa, ext_x, ext_u, ext_vol, ext_h, ext_parent)
    if flags[ig.F_SLIDES] == 1:
        slide_state(slides, motion_t, motion_s, bed_x, bed_z, t, slide_buf)
    m = we - ws
    if m <= 0:
        return 0, -1
    reach = _reach(state, n, kappa)
    ka = offset + ws
    kb = offset + we
    lo = ka
    while lo > 0 and ext_x[ka] - ext_x[lo - 1] < reach:
        lo -= 1
    hi = kb
    while hi < total and ext_x[hi] - ext_x[kb - 1] < reach:
        hi += 1
    sub = hi - lo
    off = ka - lo
    fails, its, held = depth_solve_1d(kind, ext_x[lo:hi], ext_vol[lo:hi], sub, off, m,
                                      state[HCONST, ws:we], state[HMAX, ws:we], depth[ws:we],
                                      h[ws:we], state[ALPHA, ws:we], state[HBOUND, ws:we],
                                      config[C_TOL], flags[ig.F_MAXIT])
    stats[ig.S_NEWTON_FAIL] += fails
    stats[ig.S_NEWTON_IT] += its
    stats[ig.S_H_HELD] += held
    stats[ig.S_DEPTH_SOLVES] += m
    for i in range(ws, we):
        d = depth[i]
        if not math.isfinite(d):
            return 1, i
        if d <= 0.0:
            return 2, i
        if d < stats[ig.S_MIN_DEPTH]:
            stats[ig.S_MIN_DEPTH] = d
    copy_to_images(h, ext_h, ext_parent, offset, n, total)
    copy_to_images(depth, ext_depth, ext_parent, offset, n, total)
    copy_to_images(state[ALPHA], ext_alpha, ext_parent, offset, n, total)
    corr = state[CORR]
    if flags[ig.F_CORR] == 1:
        gradient_correction_1d(kind, ext_x[lo:hi], ext_vol[lo:hi], ext_h[lo:hi],
                               ext_depth[lo:hi], sub, off, m, corr[ws:we])
    acc = state[ACC]
    dzdh = state[DZDH]
    g = config[C_G]
    smoothed_bed(bed_x, bed_z, x[ws:we], h[ws:we], m, np.empty(0), acc[ws:we], dzdh[ws:we],
                 moments, kappa)
    hbound = state[HBOUND]
    for i in range(ws, we):
        acc[i] *= -g
        beta = 0.0 if hbound[i] != 0.0 else -h[i] / depth[i] * dzdh[i]
        c = 1.0 + 2.0 * beta
        corr[i] = c if flags[ig.F_CORR] == 0 else corr[i] * c
    copy_to_images(corr, ext_corr, ext_parent, offset, n, total)
    if flags[ig.F_SLIDES] == 1:
        add_slide_gradients(slide_buf, x[ws:we], h[ws:we], m, acc[ws:we], -g)
    pair_forces_1d(kind, g, config[C_VA], config[C_VE], flags[ig.F_VISC] == 1, ext_x[lo:hi],
                   ext_u[lo:hi], ext_vol[lo:hi], ext_h[lo:hi], ext_depth[lo:hi],
                   ext_alpha[lo:hi], ext_corr[lo:hi], sub, off, m, acc[ws:we],
                   state[RATE, ws:we])
    return 0, -1


@nb.njit(cache=True)
def advance_sleep_1d(state, ids, n, config, flags, bed_x, bed_z, moments, slides, motion_t,
                     motion_s, slide_buf, t, t_end, ext_x, ext_u, ext_vol, ext_h, ext_depth,
                     ext_alpha, ext_corr, ext_parent, stats, window, sleep, runup_extremes,
                     land_at_low_x, d_wet, mode=ig.LAND):
    """tews.core.integrator.advance_1d with the quiet water asleep (module notes); ``mode``
    as there (LAND, SHORT or PASS).

    ``window`` (int64[4]): the awake window [ws, we) whose ``state[ACC]`` is valid on entry, and
    two counters (awake particle-steps, steps computed in full). ``sleep``: (u_tol, a_tol).
    """
    steps = 0
    x = state[X]
    u = state[U]
    acc = state[ACC]
    g = config[C_G]
    kind = flags[ig.F_KERNEL]
    kappa = 3.0 if kind == 0 else 2.0
    ws, we = window[W_S], window[W_E]
    eps_t = 1e-12 * max(1.0, abs(t_end))
    use_slides = slides.shape[0] > 0
    while t < t_end - eps_t:
        if config[C_DT] > 0.0:
            dt = config[C_DT]
        else:
            dt = ig.cfl_step(state, n, g, config[C_CFL])
            if dt < 1e-12:
                window[W_S], window[W_E] = ws, we
                return t, n, steps, 4, -1
        if t + dt > t_end - eps_t:
            if mode == ig.SHORT:
                break
            if mode == ig.LAND:
                dt = t_end - t
        half = 0.5 * dt
        for i in range(ws, we):
            u[i] += half * acc[i]
            x[i] += dt * u[i]
        for i in range(ws, we):
            if not (math.isfinite(x[i]) and math.isfinite(u[i])):
                window[W_S], window[W_E] = ws, we
                return t, n, steps, 1, i
        n_before = n
        full = not is_sorted(x, n)
        n, status, bad = ig._enforce_order_and_ends(state, ids, n, config, flags, stats)
        if status != 0:
            window[W_S], window[W_E] = 0, n
            return t, n, steps, status, bad
        if full or n != n_before:
            ws, we = 0, n
            window[W_FULL] += 1
        else:
            if flags[ig.F_SLIDES] == 1:
                slide_state(slides, motion_t, motion_s, bed_x, bed_z, t + dt, slide_buf)
            ws, we = choose_window(state, n, ws, we, flags, slide_buf, _reach(state, n, kappa),
                                   sleep[P_U], sleep[P_A])
        depth = state[DEPTH]
        rate = state[RATE]
        for i in range(ws, we):
            guess = depth[i] + dt * rate[i]
            depth[i] = min(max(guess, 0.5 * depth[i]), 2.0 * depth[i])
        t += dt
        status, bad = accelerations_window(state, n, ws, we, config, flags, bed_x, bed_z, moments,
                                           slides, motion_t, motion_s, slide_buf, t, ext_x, ext_u,
                                           ext_vol, ext_h, ext_depth, ext_alpha, ext_corr,
                                           ext_parent, stats)
        if status != 0:
            window[W_S], window[W_E] = ws, we
            return t, n, steps, status, bad
        for i in range(ws, we):
            u[i] += half * acc[i]
        if flags[ig.F_FRICTION] == 1 and we > ws:
            manning_friction(u[ws:we], depth[ws:we], we - ws, dt, g, config[C_MANNING])
        if config[C_DAMP] > 0.0:
            for i in range(ws, we):
                u[i] *= 1.0 - config[C_DAMP]
        for i in range(ws, we):
            s = abs(u[i])
            if not math.isfinite(s):
                window[W_S], window[W_E] = ws, we
                return t, n, steps, 1, i
            if s > stats[ig.S_MAX_SPEED]:
                stats[ig.S_MAX_SPEED] = s
        window[W_AWAKE] += we - ws
        track_shoreline_1d(x, state[DEPTH], n, land_at_low_x, d_wet, bed_x, bed_z, slide_buf,
                           use_slides, runup_extremes)
        steps += 1
    window[W_S], window[W_E] = ws, we
    return t, n, steps, 0, -1

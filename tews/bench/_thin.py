"""Thinnest variants of the 1D step, for `tews bench effects` (not used by the solver).

``variant(corr, slides, friction, visc, wall_lo, wall_hi)`` returns a jitted ``advance`` with the
same signature as ``tews.core.integrator.advance_1d``. It is a line-for-line copy of
``advance_1d`` / ``accelerations`` / ``_enforce_order_and_ends`` / ``pair_forces_1d`` /
``pair_terms``, except that each optional effect is a Python constant captured by the closure:
Numba freezes closure values at compile time and prunes the dead branches, so in a variant
built with ``friction=False`` the friction code is not in the machine code at all (nor is the
flag read). ``wall_lo``/``wall_hi`` True removes the open-end code at that end (the removal of
particles that left, and the image velocity sign test).

Each variant is compiled separately in the process (no on-disk cache: a closure of run
constants), a few seconds each.

Keep in step with tews/core/integrator.py and tews/core/momentum.py: a change there that is
not copied here makes the benchmark compare different physics (the benchmark checks that the
thin run ends in the same state as the real one, bitwise, and says so).
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from tews.core import integrator as ig
from tews.core.bed import smoothed_bed
from tews.core.depth import depth_solve_1d
from tews.core.friction import manning_friction
from tews.core.kernels import kernel
from tews.core.momentum import gradient_correction_1d
from tews.core.neighbours import apply_order, build_extended, copy_to_images, is_sorted
from tews.sources.landslide import add_slide_gradients, slide_state

from tews.core.integrator import (  # the shipped step's state/config/stats layout
    ACC, ALPHA, C_CFL, C_DAMP, C_DT, C_G, C_MANNING, C_TOL, C_VA, C_VE, C_XHI, C_XLO, CORR,
    DEPTH, DZDH, F_KERNEL, F_MAXIT, H, HBOUND, HCONST, HMAX, RATE, S_DEPTH_SOLVES, S_H_HELD,
    S_MAX_SPEED, S_MIN_DEPTH, S_NEWTON_FAIL, S_NEWTON_IT, S_OUT_VOL, S_WALL_REFLECT, U, VOL, X)

_VARIANTS: dict = {}


def variant(corr: bool, slides: bool, friction: bool, visc: bool, wall_lo: bool, wall_hi: bool):
    key = (bool(corr), bool(slides), bool(friction), bool(visc), bool(wall_lo), bool(wall_hi))
    if key not in _VARIANTS:
        _VARIANTS[key] = _make(*key)
    return _VARIANTS[key]


def variant_for(flags) -> "callable":
    """The variant with exactly the effects of a run's flags (tews.simulation.Run1D.flags)."""
    return variant(flags[ig.F_CORR] == 1, flags[ig.F_SLIDES] == 1, flags[ig.F_FRICTION] == 1,
                   flags[ig.F_VISC] == 1, flags[ig.F_WALL_LO] == 1, flags[ig.F_WALL_HI] == 1)


def _make(USE_CORR, USE_SLIDES, USE_FRICTION, USE_VISC, WALL_LO, WALL_HI):
    @nb.njit(inline="always")
    def pair_terms(kind, gravity, visc_alpha, visc_eps, r, h_a, h_b, u_a, u_b,
                   d_a, d_b, alpha_a, alpha_b, corr_a, corr_b, vol_a, vol_b):
        _, dwa, _ = kernel(kind, 1, r, h_a)
        _, dwb, _ = kernel(kind, 1, r, h_b)
        grad = -(corr_a * dwa / alpha_a + corr_b * dwb / alpha_b)
        fa = -0.5 * gravity * vol_b * grad
        fb = 0.5 * gravity * vol_a * grad
        v_ab = u_a - u_b
        if USE_VISC:
            vx = -v_ab * r
            if vx < 0.0:
                hm = 0.5 * (h_a + h_b)
                dm = 0.5 * (d_a + d_b)
                cm = 0.5 * (math.sqrt(gravity * d_a) + math.sqrt(gravity * d_b))
                mu = hm * vx / (r * r + visc_eps * hm * hm)
                pi_ab = -visc_alpha * cm * mu / dm
                grad_m = -0.5 * (dwa + dwb)
                fa -= vol_b * pi_ab * grad_m
                fb += vol_a * pi_ab * grad_m
        return fa, fb, -vol_b * v_ab * dwa / alpha_a, -vol_a * v_ab * dwb / alpha_b

    @nb.njit
    def pair_forces(kind, gravity, visc_alpha, visc_eps, ext_x, ext_u, ext_vol,
                    ext_h, ext_depth, ext_alpha, ext_corr, total, offset, n, acc, rate):
        kappa = 3.0 if kind == 0 else 2.0
        for i in range(n):
            rate[i] = 0.0
        end = offset + n
        for p in range(total):
            reach = kappa * ext_h[p]
            xp = ext_x[p]
            j = p + 1
            step = 1
            while True:
                if step == 1:
                    if j >= total or ext_x[j] - xp >= reach:
                        step = -1
                        j = p - 1
                        continue
                    r = ext_x[j] - xp
                    a = p
                    b = j
                else:
                    if j < 0 or xp - ext_x[j] >= reach:
                        break
                    r = xp - ext_x[j]
                    if r < kappa * ext_h[j]:
                        j -= 1
                        continue
                    a = j
                    b = p
                j += step
                real_a = offset <= a < end
                real_b = offset <= b < end
                if r <= 0.0 or not (real_a or real_b):
                    continue
                fa, fb, ra, rb = pair_terms(kind, gravity, visc_alpha, visc_eps, r,
                                            ext_h[a], ext_h[b], ext_u[a], ext_u[b], ext_depth[a],
                                            ext_depth[b], ext_alpha[a], ext_alpha[b], ext_corr[a],
                                            ext_corr[b], ext_vol[a], ext_vol[b])
                if real_a:
                    acc[a - offset] += fa
                    rate[a - offset] += ra
                if real_b:
                    acc[b - offset] += fb
                    rate[b - offset] += rb

    @nb.njit
    def accelerations(state, n, config, flags, bed_x, bed_z, moments, slides, motion_t, motion_s,
                      slide_buf, t, ext_x, ext_u, ext_vol, ext_h, ext_depth, ext_alpha, ext_corr,
                      ext_parent, stats):
        kind = flags[F_KERNEL]
        kappa = 3.0 if kind == 0 else 2.0
        x = state[X]
        depth = state[DEPTH]
        h = state[H]
        offset, total = build_extended(x, state[U], state[VOL], h, n, config[C_XLO],
                                       config[C_XHI], WALL_LO, WALL_HI, True, True,
                                       kappa, ext_x, ext_u, ext_vol, ext_h, ext_parent)
        fails, its, held = depth_solve_1d(kind, ext_x, ext_vol, total, offset, n, state[HCONST],
                                          state[HMAX], depth, h, state[ALPHA], state[HBOUND],
                                          config[C_TOL], flags[F_MAXIT])
        stats[S_NEWTON_FAIL] += fails
        stats[S_NEWTON_IT] += its
        stats[S_H_HELD] += held
        stats[S_DEPTH_SOLVES] += n
        for i in range(n):
            d = depth[i]
            if not math.isfinite(d):
                return 1, i
            if d <= 0.0:
                return 2, i
            if d < stats[S_MIN_DEPTH]:
                stats[S_MIN_DEPTH] = d
        copy_to_images(h, ext_h, ext_parent, offset, n, total)
        copy_to_images(depth, ext_depth, ext_parent, offset, n, total)
        copy_to_images(state[ALPHA], ext_alpha, ext_parent, offset, n, total)
        corr = state[CORR]
        if USE_CORR:
            gradient_correction_1d(kind, ext_x, ext_vol, ext_h, ext_depth, total, offset, n, corr)
        acc = state[ACC]
        dzdh = state[DZDH]
        g = config[C_G]
        smoothed_bed(bed_x, bed_z, x, h, n, np.empty(0), acc, dzdh, moments, kappa)
        hbound = state[HBOUND]
        for i in range(n):
            acc[i] *= -g
            beta = 0.0 if hbound[i] != 0.0 else -h[i] / depth[i] * dzdh[i]
            c = 1.0 + 2.0 * beta
            if USE_CORR:
                corr[i] = corr[i] * c
            else:
                corr[i] = c
        copy_to_images(corr, ext_corr, ext_parent, offset, n, total)
        if USE_SLIDES:
            slide_state(slides, motion_t, motion_s, bed_x, bed_z, t, slide_buf)
            add_slide_gradients(slide_buf, x, h, n, acc, -g)
        pair_forces(kind, g, config[C_VA], config[C_VE], ext_x, ext_u,
                    ext_vol, ext_h, ext_depth, ext_alpha, ext_corr, total, offset, n, acc,
                    state[RATE])
        return 0, -1

    @nb.njit
    def enforce(state, ids, n, config, stats):
        x = state[X]
        if not is_sorted(x, n):
            order = np.argsort(x[:n], kind="mergesort")
            apply_order(order, state, ids, n)
        lo, hi = config[C_XLO], config[C_XHI]
        reflected = False
        if WALL_LO:
            m = 0
            while m < n and x[m] < lo:
                if lo - x[m] > state[H, m]:
                    return n, 3, m
                x[m] = 2.0 * lo - x[m]
                state[U, m] = -state[U, m]
                stats[S_WALL_REFLECT] += 1
                reflected = True
                m += 1
        if WALL_HI:
            m = n - 1
            while m >= 0 and x[m] > hi:
                if x[m] - hi > state[H, m]:
                    return n, 3, m
                x[m] = 2.0 * hi - x[m]
                state[U, m] = -state[U, m]
                stats[S_WALL_REFLECT] += 1
                reflected = True
                m -= 1
        if reflected and not is_sorted(x, n):
            order = np.argsort(x[:n], kind="mergesort")
            apply_order(order, state, ids, n)
        if WALL_LO:
            if n > 0 and x[0] < lo:
                return n, 3, 0
        else:
            m = 0
            while m < n and x[m] < lo:
                m += 1
            if m > 0:
                for k in range(m):
                    stats[S_OUT_VOL] += state[VOL, k]
                for a in range(state.shape[0]):
                    for k in range(n - m):
                        state[a, k] = state[a, k + m]
                for k in range(n - m):
                    ids[0, k] = ids[0, k + m]
                n -= m
        if WALL_HI:
            if n > 0 and x[n - 1] > hi:
                return n, 3, n - 1
        else:
            m = 0
            while m < n and x[n - 1 - m] > hi:
                m += 1
            if m > 0:
                for k in range(m):
                    stats[S_OUT_VOL] += state[VOL, n - 1 - k]
                n -= m
        if n == 0:
            return n, 5, -1
        return n, 0, -1

    @nb.njit
    def advance(state, ids, n, config, flags, bed_x, bed_z, moments, slides, motion_t, motion_s,
                slide_buf, t, t_end, ext_x, ext_u, ext_vol, ext_h, ext_depth, ext_alpha,
                ext_corr, ext_parent, stats, runup_extremes, land_at_low_x, d_wet):
        steps = 0
        x = state[X]
        u = state[U]
        acc = state[ACC]
        g = config[C_G]
        eps_t = 1e-12 * max(1.0, abs(t_end))
        while t < t_end - eps_t:
            if config[C_DT] > 0.0:
                dt = config[C_DT]
            else:
                dt = ig.cfl_step(state, n, g, config[C_CFL])
                if dt < 1e-12:
                    return t, n, steps, 4, -1
            if t + dt > t_end - eps_t:
                dt = t_end - t
            half = 0.5 * dt
            for i in range(n):
                u[i] += half * acc[i]
                x[i] += dt * u[i]
            for i in range(n):
                if not (math.isfinite(x[i]) and math.isfinite(u[i])):
                    return t, n, steps, 1, i
            n, status, bad = enforce(state, ids, n, config, stats)
            if status != 0:
                return t, n, steps, status, bad
            depth = state[DEPTH]
            rate = state[RATE]
            for i in range(n):
                guess = depth[i] + dt * rate[i]
                depth[i] = min(max(guess, 0.5 * depth[i]), 2.0 * depth[i])
            t += dt
            status, bad = accelerations(state, n, config, flags, bed_x, bed_z, moments, slides,
                                        motion_t, motion_s, slide_buf, t, ext_x, ext_u, ext_vol,
                                        ext_h, ext_depth, ext_alpha, ext_corr, ext_parent, stats)
            if status != 0:
                return t, n, steps, status, bad
            for i in range(n):
                u[i] += half * acc[i]
            if USE_FRICTION:
                manning_friction(u, state[DEPTH], n, dt, g, config[C_MANNING])
            if config[C_DAMP] > 0.0:
                for i in range(n):
                    u[i] *= 1.0 - config[C_DAMP]
            for i in range(n):
                s = abs(u[i])
                if not math.isfinite(s):
                    return t, n, steps, 1, i
                if s > stats[S_MAX_SPEED]:
                    stats[S_MAX_SPEED] = s
            steps += 1
        return t, n, steps, 0, -1

    return advance

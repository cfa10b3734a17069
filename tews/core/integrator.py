"""Time stepping in 1D: velocity Verlet (Newmark beta = 0, gamma = 1/2), fixed or CFL steps.

One step (kick-drift-kick, second order, symplectic for a fixed dt):

    v^{n+1/2} = v^n + dt/2 a^n
    x^{n+1}   = x^n + dt v^{n+1/2}
    d^{n+1}   = depth solve at x^{n+1};   a^{n+1} = a(x^{n+1}, v^{n+1/2}, t^{n+1})
    v^{n+1}   = v^{n+1/2} + dt/2 a^{n+1}
    v^{n+1}  <- implicit Manning friction (only when manning > 0)

CFL steps: dt = C min_i h_i / (c_i + |v_i|), c_i = sqrt(g d_i).

The whole loop up to the next output time runs inside one jitted call, so a 15,000-step run pays
the Python call overhead once per output interval, not once per step. Which optional terms run is
decided once per call from run constants (``use_*``); none of them is tested per particle.

The particle state is one float array ``state[FIELD, i]`` (rows below) and one int array
``ids[0, i]`` (original particle index), so that reordering moves every field together.
A step that leaves the state invalid stops the loop with a status code (see STATUS) and the
index of the offending particle; the caller turns it into a SimulationError.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from tews.core.bed import smoothed_bed
from tews.core.depth import depth_solve_1d
from tews.core.friction import manning_friction
from tews.core.momentum import gradient_correction_1d, pair_forces_1d
from tews.core.neighbours import apply_order, build_extended, copy_to_images, is_sorted
from tews.outputs.runup import track_shoreline_1d
from tews.sources.landslide import add_slide_elevations, add_slide_gradients, slide_state

X, U, VOL, HCONST, HMAX, DEPTH, H, ALPHA, ACC, CORR, RATE, DZDH, HBOUND = range(13)
N_FIELDS = 13

# the step loops' modes (1D and 2D): what the step that would pass t_end does. LAND shortens
# it to end on t_end; SHORT returns before it (t <= t_end < t + the next step), so that the
# caller can record the state before an output time; PASS takes it in full and returns after
# it, past t_end. SHORT then PASS is tews.outputs.dense's dense output.
LAND, SHORT, PASS = 0, 1, 2

STATUS = {
    0: "ok",
    1: "non-finite position, velocity or depth (NaN/Inf)",
    2: "non-positive depth",
    3: "a particle crossed a wall (left the closed domain) by more than its smoothing length in one step",
    4: "the time step collapsed below 1e-12 s",
    5: "every particle left the domain",
}

# config (float64) slots
C_G, C_VA, C_VE, C_MANNING, C_TOL, C_XLO, C_XHI, C_CFL, C_DT, C_DAMP = range(10)
N_CONFIG = 10
# flags (int64) slots
F_KERNEL, F_VISC, F_FRICTION, F_CORR, F_SLIDES, F_WALL_LO, F_WALL_HI, F_MAXIT = range(8)
# stats (float64) slots
(S_NEWTON_FAIL, S_NEWTON_IT, S_OUT_VOL, S_MIN_DEPTH, S_MAX_SPEED, S_DEPTH_SOLVES, S_H_HELD,
 S_WALL_REFLECT) = range(8)
N_STATS = 8


@nb.njit(cache=True)
def accelerations(state, n, config, flags, bed_x, bed_z, moments, slides, motion_t, motion_s,
                  slide_buf, t, ext_x, ext_u, ext_vol, ext_h, ext_depth, ext_alpha, ext_corr,
                  ext_parent, stats):
    """Depth solve and accelerations at the current positions; returns (status, particle)."""
    kind = flags[F_KERNEL]
    kappa = 3.0 if kind == 0 else 2.0
    x = state[X]
    depth = state[DEPTH]
    h = state[H]
    offset, total = build_extended(x, state[U], state[VOL], h, n, config[C_XLO], config[C_XHI],
                                   flags[F_WALL_LO] == 1, flags[F_WALL_HI] == 1, True, True,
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
    if flags[F_CORR] == 1:
        gradient_correction_1d(kind, ext_x, ext_vol, ext_h, ext_depth, total, offset, n, corr)
    acc = state[ACC]
    dzdh = state[DZDH]
    g = config[C_G]
    # bed seen by the columns (kernel-smoothed; tews.core.bed.smoothed_bed): acc = -g dzbar/dx,
    # and the Lagrangian's d zbar/dh term, which enters the pressure weights (1 + 2 beta_i)
    smoothed_bed(bed_x, bed_z, x, h, n, np.empty(0), acc, dzdh, moments, kappa)
    hbound = state[HBOUND]
    for i in range(n):
        acc[i] *= -g
        # h fixed (capped or held): d_i does not depend on h_i, so no d zbar/dh term
        beta = 0.0 if hbound[i] != 0.0 else -h[i] / depth[i] * dzdh[i]
        c = 1.0 + 2.0 * beta
        corr[i] = c if flags[F_CORR] == 0 else corr[i] * c
    copy_to_images(corr, ext_corr, ext_parent, offset, n, total)
    if flags[F_SLIDES] == 1:
        slide_state(slides, motion_t, motion_s, bed_x, bed_z, t, slide_buf)
        add_slide_gradients(slide_buf, x, h, n, acc, -g)
    pair_forces_1d(kind, g, config[C_VA], config[C_VE], flags[F_VISC] == 1, ext_x, ext_u,
                   ext_vol, ext_h, ext_depth, ext_alpha, ext_corr, total, offset, n, acc,
                   state[RATE])
    return 0, -1


@nb.njit(cache=True)
def cfl_step(state, n, gravity, cfl):
    dt = 1e30
    for i in range(n):
        speed = math.sqrt(gravity * state[DEPTH, i]) + abs(state[U, i])
        dt = min(dt, state[H, i] / max(speed, 1e-12))
    return cfl * dt


@nb.njit(cache=True)
def _enforce_order_and_ends(state, ids, n, config, flags, stats):
    """Keep particles sorted; remove those past an open end; reflect or flag those past a wall.

    Wall rule: a particle that has drifted past a wall by less than its smoothing length in
    this step is reflected, x <- 2 x_w - x and u <- -u (it swaps places with its own mirror
    ghost, which is what the ghost-particle wall models; kinetic energy is kept), and counted
    (S_WALL_REFLECT). A thin, fast film has almost no pressure to push against its ghosts, so
    without this a 1 mm bore runs through the wall. A particle further past the wall than h
    did not get there by a stable step: the step is refused with status 3.

    Returns (new n, status, particle).
    """
    x = state[X]
    if not is_sorted(x, n):
        order = np.argsort(x[:n], kind="mergesort")
        apply_order(order, state, ids, n)
    lo, hi = config[C_XLO], config[C_XHI]
    reflected = False
    if flags[F_WALL_LO] == 1:
        m = 0
        while m < n and x[m] < lo:
            if lo - x[m] > state[H, m]:
                return n, 3, m
            x[m] = 2.0 * lo - x[m]
            state[U, m] = -state[U, m]
            stats[S_WALL_REFLECT] += 1
            reflected = True
            m += 1
    if flags[F_WALL_HI] == 1:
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
    # leading particles past the low end
    m = 0
    while m < n and x[m] < lo:
        m += 1
    if m > 0:
        if flags[F_WALL_LO] == 1:
            return n, 3, 0
        for k in range(m):
            stats[S_OUT_VOL] += state[VOL, k]
        for a in range(state.shape[0]):
            for k in range(n - m):
                state[a, k] = state[a, k + m]
        for k in range(n - m):
            ids[0, k] = ids[0, k + m]
        n -= m
    m = 0
    while m < n and x[n - 1 - m] > hi:
        m += 1
    if m > 0:
        if flags[F_WALL_HI] == 1:
            return n, 3, n - 1
        for k in range(m):
            stats[S_OUT_VOL] += state[VOL, n - 1 - k]
        n -= m
    if n == 0:
        return n, 5, -1
    return n, 0, -1


@nb.njit(cache=True)
def advance_1d(state, ids, n, config, flags, bed_x, bed_z, moments, slides, motion_t, motion_s,
               slide_buf, t, t_end, ext_x, ext_u, ext_vol, ext_h, ext_depth, ext_alpha,
               ext_corr, ext_parent, stats, runup_extremes, land_at_low_x, d_wet, mode=LAND):
    """Step from t toward t_end; ``mode`` (LAND, SHORT or PASS, above) says what the step
    that would pass t_end does.

    Returns (t, n, steps, status, particle). ``state[ACC]`` must hold a(t) on entry.
    ``runup_extremes`` (empty without run-up output) takes in the run-up after every step
    (tews.outputs.runup.track_shoreline_1d; not at t: on a resumed run slide_buf is refilled
    by the first step's evaluation).
    """
    steps = 0
    x = state[X]
    u = state[U]
    acc = state[ACC]
    g = config[C_G]
    eps_t = 1e-12 * max(1.0, abs(t_end))
    use_slides = slides.shape[0] > 0
    while t < t_end - eps_t:
        if config[C_DT] > 0.0:
            dt = config[C_DT]
        else:
            dt = cfl_step(state, n, g, config[C_CFL])
            if dt < 1e-12:
                return t, n, steps, 4, -1
        if t + dt > t_end - eps_t:
            if mode == SHORT:
                break
            if mode == LAND:
                dt = t_end - t
        half = 0.5 * dt
        for i in range(n):
            u[i] += half * acc[i]
            x[i] += dt * u[i]
        for i in range(n):
            if not (math.isfinite(x[i]) and math.isfinite(u[i])):
                return t, n, steps, 1, i
        n, status, bad = _enforce_order_and_ends(state, ids, n, config, flags, stats)
        if status != 0:
            return t, n, steps, status, bad
        depth = state[DEPTH]
        rate = state[RATE]
        for i in range(n):  # first guess of the depth solve: continuity over the step
            guess = depth[i] + dt * rate[i]
            depth[i] = min(max(guess, 0.5 * depth[i]), 2.0 * depth[i])
        t += dt
        status, bad = accelerations(state, n, config, flags, bed_x, bed_z, moments, slides, motion_t,
                                    motion_s, slide_buf, t, ext_x, ext_u, ext_vol, ext_h,
                                    ext_depth, ext_alpha, ext_corr, ext_parent, stats)
        if status != 0:
            return t, n, steps, status, bad
        for i in range(n):
            u[i] += half * acc[i]
        if flags[F_FRICTION] == 1:
            manning_friction(u, state[DEPTH], n, dt, g, config[C_MANNING])
        if config[C_DAMP] > 0.0:  # only while settling the initial state (tews.simulation.settle)
            for i in range(n):
                u[i] *= 1.0 - config[C_DAMP]
        for i in range(n):
            s = abs(u[i])
            if not math.isfinite(s):
                return t, n, steps, 1, i
            if s > stats[S_MAX_SPEED]:
                stats[S_MAX_SPEED] = s
        track_shoreline_1d(x, state[DEPTH], n, land_at_low_x, d_wet, bed_x, bed_z, slide_buf,
                           use_slides, runup_extremes)
        steps += 1
    return t, n, steps, 0, -1


@nb.njit(cache=True)
def bed_under_particles(state, n, bed_x, bed_z, moments, kind, slide_buf, use_slides):
    """The bed seen by each column: kernel-smoothed static bed at h_i plus the slides."""
    zb = np.empty(n)
    kappa = 3.0 if kind == 0 else 2.0
    smoothed_bed(bed_x, bed_z, state[X], state[H], n, zb, np.empty(0), np.empty(0), moments, kappa)
    if use_slides:
        add_slide_elevations(slide_buf, state[X], n, zb)
    return zb


@nb.njit(cache=True)
def energy_1d(state, n, gravity, bed_x, bed_z, moments, kind, slide_buf, use_slides, rho):
    """(mass, kinetic, potential) energy of the columns: sum m (v^2/2), sum m g (zbar_b + d/2).

    With the bed the columns see (smoothed at h_i): the energy the dynamics conserves.
    """
    mass = 0.0
    kin = 0.0
    pot = 0.0
    zb_all = bed_under_particles(state, n, bed_x, bed_z, moments, kind, slide_buf, use_slides)
    for i in range(n):
        m = rho * state[VOL, i]
        zb = zb_all[i]
        mass += m
        kin += 0.5 * m * state[U, i] ** 2
        pot += m * gravity * (zb + 0.5 * state[DEPTH, i])
    return mass, kin, pot

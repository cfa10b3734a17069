"""Thinnest 2D variant for `tews bench effects`: the 2D step with the structures' code absent.

``advance_no_structures`` has the signature of ``tews.core.integrator2d.advance_2d``; it is a
line-for-line copy of ``advance_2d`` / ``evaluate`` / ``accelerations`` (which call the
shipped ``sort_and_solve`` and ``pair_forces`` phases) without the two structure phases (the
repulsion after the pair forces, the inside-a-structure check after the drift), which the shipped code gates by ``if flags[F_STRUCT] == 1:`` (one test per phase per
step), and without the run-up tracking (the bench has no transects; with none, the shipped
loop's tracking returns at once). Compiled in the process (no cache). Keep in step with tews/core/integrator2d.py: the
benchmark checks the thin run ends bitwise in the shipped run's state.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from tews.boundaries.walls import wall_guard
from tews.core import integrator2d as ig

from tews.core.integrator2d import (  # the shipped 2D step's slot layout
    AX, AY, C_CFL, C_DT, C_G, C_XLO, C_YHI, F_WALL_XLO, F_WALL_YHI, H, S_MAX_SPEED, U, V, X,
    Y)
GROW = ig.GROW


@nb.njit
def accelerations(state, n, config, flags, bed_kind, bed_x, bed_z, grid_x, grid_y, grid_z,
                  bed_moments, bed_levels, bed_coef, slides, slides_y, slide_nodes, motion_t,
                  motion_s, slide_buf, boxes, bp, box_bed, t, ext_f, ext_i, stats, force):
    g = config[C_G]
    status, bad, total, meta, nx, ny, cell_start = ig.sort_and_solve(state, n, config, flags,
                                                                     ext_f, ext_i, stats, boxes)
    if status == GROW:
        return GROW, -1, bad
    if status != 0:
        return status, bad, 0
    ax = state[AX]
    ay = state[AY]
    ig.bed_and_slide_forces(state, n, flags, g, bed_kind, bed_x, bed_z, grid_x, grid_y,
                            grid_z, bed_moments, bed_levels, bed_coef, slides, slides_y,
                            slide_nodes, motion_t, motion_s, slide_buf, t, ext_f, ext_i, total,
                            box_bed)
    ig.pair_forces(state, config, flags, ext_f, ext_i, total, meta, nx, ny, cell_start,
                   np.zeros((0, 2)))
    bounds = config[C_XLO:C_YHI + 1]
    is_wall = flags[F_WALL_XLO:F_WALL_YHI + 1]
    wall_guard(state[X], state[Y], state[U], state[V], state[H], n, bounds, is_wall, ax, ay)
    return 0, -1, total


@nb.njit
def evaluate(state, n, config, flags, bed_kind, bed_x, bed_z, grid_x, grid_y, grid_z,
             bed_moments, bed_levels, bed_coef, slides, slides_y, slide_nodes, motion_t,
             motion_s, slide_buf, boxes, bp, box_bed, t, ext_f, ext_i, stats, force):
    while True:
        status, bad, need = accelerations(state, n, config, flags, bed_kind, bed_x, bed_z,
                                          grid_x, grid_y, grid_z, bed_moments, bed_levels,
                                          bed_coef, slides, slides_y, slide_nodes, motion_t,
                                          motion_s, slide_buf, boxes, bp, box_bed, t, ext_f,
                                          ext_i, stats, force)
        if status != GROW:
            return status, bad, ext_f, ext_i
        cap = int(1.25 * need) + 64
        ext_f = np.zeros((ig.N_EXT_F, cap))
        ext_i = np.zeros((ig.N_EXT_I, cap), dtype=np.int64)


@nb.njit
def advance_no_structures(state, ids, n, config, flags, bed_kind, bed_x, bed_z, grid_x, grid_y,
                          grid_z, bed_moments, bed_levels, bed_coef, slides, slides_y,
                          slide_nodes, motion_t, motion_s, slide_buf, boxes, bp, box_bed, t,
                          t_end, ext_f, ext_i, stats, force, impulse, runup_lines, d_wet,
                          runup_slot, runup_extremes, mode=ig.LAND, dt_next=0.0):
    steps = 0
    g = config[C_G]
    eps_t = 1e-12 * max(1.0, abs(t_end))
    ns = force.shape[0]
    bounds = config[C_XLO:C_YHI + 1]
    next_dt = 0.0
    if config[C_DT] <= 0.0:
        next_dt = dt_next if dt_next > 0.0 else ig.cfl_step_2d(state, n, g, config[C_CFL])
    while t < t_end - eps_t:
        if config[C_DT] > 0.0:
            dt = config[C_DT]
        else:
            dt = next_dt
            if dt < 1e-12:
                return t, n, steps, 4, -1, ext_f, ext_i, next_dt
        if t + dt > t_end - eps_t:
            if mode == ig.SHORT:
                break
            if mode == ig.LAND:
                dt = t_end - t
        bad, outside = ig.drift_step(state, n, dt, bounds)
        if bad >= 0:
            return t, n, steps, 1, bad, ext_f, ext_i, next_dt
        if outside:
            n, status, bad = ig._check_sides(state, ids, n, config, flags, stats)
            if status != 0:
                return t, n, steps, status, bad, ext_f, ext_i, next_dt
        t += dt
        for s in range(ns):
            impulse[s, 0] += 0.5 * dt * force[s, 0]
            impulse[s, 1] += 0.5 * dt * force[s, 1]
        status, bad, ext_f, ext_i = evaluate(state, n, config, flags, bed_kind, bed_x, bed_z,
                                             grid_x, grid_y, grid_z, bed_moments, bed_levels,
                                             bed_coef, slides, slides_y, slide_nodes,
                                             motion_t, motion_s, slide_buf, boxes, bp, box_bed,
                                             t, ext_f, ext_i, stats, force)
        if status != 0:
            return t, n, steps, status, bad, ext_f, ext_i, next_dt
        for s in range(ns):
            impulse[s, 0] += 0.5 * dt * force[s, 0]
            impulse[s, 1] += 0.5 * dt * force[s, 1]
        bad, top, next_dt = ig.close_step(state, n, dt, config, flags)
        if bad >= 0:
            return t, n, steps, 1, bad, ext_f, ext_i, next_dt
        if top > stats[S_MAX_SPEED]:
            stats[S_MAX_SPEED] = top
        steps += 1
    return t, n, steps, 0, -1, ext_f, ext_i, next_dt

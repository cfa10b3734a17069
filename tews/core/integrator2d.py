"""Time stepping in 2D: velocity Verlet (Newmark beta = 0, gamma = 1/2), fixed or CFL steps.

The step is the 1D one (tews.core.integrator): kick dt/2, drift, depth solve and accelerations
at the new positions, kick dt/2, implicit Manning friction. The whole loop up to the next output
time is one jitted call (``advance_2d``; its ``mode`` lets the controller record output times
inside a step rather than shorten the step to land on them). CFL steps:
dt = C min_i min(h_i / (c_i + |v_i|), sqrt(h_i / |a_i|)), the second (Monaghan's force
criterion) for the stiff push of structures' repulsive particles.

One evaluation of the accelerations (``accelerations``; steps 1-4 are ``sort_and_solve``, the
pair forces ``pair_forces``, shared with the benchmark's thin copy in tews.bench._thin2d):
 1. images of the particles near the four sides (tews.boundaries.walls);
 2. real particles and images binned in cells and sorted by cell (tews.core.cells), copied in
    that order into the extended arrays ``ext_f[E*, k]`` (float) and ``ext_i[E*, k]`` (int),
    so that each cell's particles are contiguous in memory;
 3. depth solve (tews.core.depth2d), images copy their parent's depth, h and alpha;
 4. Bonet-Lok matrices if asked (tews.core.momentum2d), identity otherwise;
 5. bed forces (``bed_forces``: the bed smoothed by each column's kernel, a table bed's
    exactly, a grid bed's from its tables) and the slides' smoothed rises, pair forces
    (tews.core.momentum2d), the walls' guard against fast fronts (tews.boundaries.walls.
    wall_guard), structures' repulsion (tews.boundaries.structures), whose reaction is the
    force on each structure.
The extended arrays grow when the images outnumber their capacity (they are returned).

State: ``state[FIELD, i]`` (rows below) and ``ids[0, i]``, the original particle index.
A step that leaves the state invalid stops with a status code (STATUS) and the particle index.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from tews.boundaries.structures import (add_structure_images, add_structure_repulsion,
                                         corner_viscosity_factors, reflect_from_structures)
from tews.boundaries.structure_bed import add_box_bed_2d
from tews.boundaries.walls import build_images, image_signs, wall_guard
from tews.core.bed import smoothed_bed
from tews.core.bed2d import bed_fields_2d
from tews.core.cells import (G_INVC, PARALLEL_LOOPS, STEP_CHUNKS, cell_grid, cell_reach,
                             chunk_span, counting_sort)
from tews.core.depth2d import depth_solve_2d
from tews.core.friction import manning_friction_2d
from tews.core.gridbed2d import smoothed_grid_bed
from tews.core.integrator import LAND, PASS, SHORT  # noqa: F401 (the step loops' modes)
from tews.core.momentum2d import gradient_correction_2d, pair_forces_2d
from tews.outputs.runup2d import runup_candidates_2d, track_runup_2d
from tews.sources.landslide import slide_state
from tews.sources.landslide2d import add_smoothed_slides_2d

X, Y, U, V, VOL, HCONST, HMAX, DEPTH, H, ALPHA, AX, AY, RATE, HPREV = range(14)
N_FIELDS = 14
EX, EY, EU, EV, EVOL, EH, ED, EA, E00, E01, E10, E11, TX, TY, EIH, EC, EIA, EPW, TW = range(19)
N_EXT_F = 19
# TW: a point's volume weight before the sort (1, or a structure image's, tews.boundaries.
# structures.add_structure_images). Read only by the sort, so its row then holds EVF, each
# slot's viscosity factor round the structures' convex corners (corner_viscosity_factors)
EVF = TW
ESRC, ECODE, ECELL, TSRC, TCODE, TCELL, ORDER, REALPOS = range(8)
N_EXT_I = 8

STATUS = {
    0: "ok",
    1: "non-finite position, velocity or depth (NaN/Inf)",
    2: "non-positive depth",
    3: "a particle crossed a wall (left the closed domain)",
    4: "the time step collapsed below 1e-12 s",
    5: "every particle left the domain",
    6: "a particle entered a structure (and its mirror across the nearest face is inside one too)",
}
GROW = 7  # internal: the extended arrays are too small

(C_G, C_VA, C_VE, C_MANNING, C_TOL, C_XLO, C_XHI, C_YLO, C_YHI, C_CFL, C_DT, C_RHO, C_DAMP,
 C_FIRE, C_FIRE_ALPHA, C_FIRE_POS, C_CORNER_VA) = range(17)
N_CONFIG = 17
# C_CORNER_VA: the artificial viscosity's alpha round a structure's convex corners (physics.
# viscosity.corner_alpha; tews.boundaries.structures.corner_viscosity_factors)
# only while settling (tews.simulation2d.settle_2d), 0 otherwise: C_DAMP, velocity damping per
# step; C_FIRE, FIRE's starting mixing alpha (``fire_velocities``), with its running alpha and
# its count of steps since the power was last negative
FIRE_N_MIN, FIRE_F_ALPHA = 5, 0.99  # FIRE (Bitzek et al. 2006): steps before alpha shrinks, rate
(F_KERNEL, F_VISC, F_FRICTION, F_CORR, F_SLIDES, F_STRUCT, F_WALL_XLO, F_WALL_XHI, F_WALL_YLO,
 F_WALL_YHI, F_MAXIT, F_BED) = range(12)
N_FLAGS = 12
# F_BED: how the static bed acts (tews.simulation2d.bed_mode): none (flat), the kernel-smoothed
# table bed (flat in y), the point gradient of a grid bed (not chosen by bed_mode: kept for
# comparison), the kernel-smoothed grid bed (tabulated, tews.core.gridbed2d)
BED_FLAT, BED_SMOOTHED, BED_POINT, BED_GRID_SMOOTHED = 0, 1, 2, 3
(S_NEWTON_FAIL, S_NEWTON_IT, S_OUT_VOL, S_MIN_DEPTH, S_MAX_SPEED, S_DEPTH_SOLVES, S_IMAGES,
 S_REFLECT, S_H_HELD, S_STRUCT_REFLECT, S_STRUCT_IMAGES) = range(11)
# S_STRUCT_IMAGES: the structures' images summed over evaluations (per depth solve, S_DEPTH_SOLVES
# counts particles: the cost model's structure feature, tews.estimate.structure_images)
N_STATS = 11


@nb.njit(cache=True, inline="always")
def _fill_range(state, ext_f, ext_i, lo, hi):
    order = ext_i[ORDER]
    for s in range(lo, hi):
        k = order[s]
        src = ext_i[TSRC, k]
        code = ext_i[TCODE, k]
        su, sv, _ = image_signs(code)
        ext_f[EX, s] = ext_f[TX, k]
        ext_f[EY, s] = ext_f[TY, k]
        ext_f[EU, s] = su * state[U, src]
        ext_f[EV, s] = sv * state[V, src]
        ext_f[EVOL, s] = state[VOL, src] * ext_f[TW, k]
        ext_f[EH, s] = state[H, src]
        ext_i[ESRC, s] = src
        ext_i[ECODE, s] = code
        ext_i[ECELL, s] = ext_i[TCELL, k]
        if code == 0:
            ext_i[REALPOS, src] = s


@nb.njit(cache=True, parallel=True)
def _fill_chunks(state, ext_f, ext_i, total):
    for c in nb.prange(STEP_CHUNKS):
        lo, hi = chunk_span(c, total, STEP_CHUNKS)
        _fill_range(state, ext_f, ext_i, lo, hi)


@nb.njit(cache=True)
def _fill_sorted(state, ext_f, ext_i, total):
    """The extended arrays in cell order (step 2 of the module docstring)."""
    if total >= PARALLEL_LOOPS:
        _fill_chunks(state, ext_f, ext_i, total)
    else:
        _fill_range(state, ext_f, ext_i, 0, total)


@nb.njit(cache=True, inline="always")
def _images_range(ext_f, ext_i, lo, hi, with_correction):
    for s in range(lo, hi):
        code = ext_i[ECODE, s]
        if code == 0:
            continue
        p = ext_i[REALPOS, ext_i[ESRC, s]]
        if with_correction:
            _, _, so = image_signs(code)
            ext_f[E00, s] = ext_f[E00, p]
            ext_f[E01, s] = so * ext_f[E01, p]
            ext_f[E10, s] = so * ext_f[E10, p]
            ext_f[E11, s] = ext_f[E11, p]
        else:
            ext_f[ED, s] = ext_f[ED, p]
            ext_f[EH, s] = ext_f[EH, p]
            ext_f[EA, s] = ext_f[EA, p]
            ext_f[EIH, s] = ext_f[EIH, p]
            ext_f[EC, s] = ext_f[EC, p]
            ext_f[EIA, s] = ext_f[EIA, p]


@nb.njit(cache=True, parallel=True)
def _images_chunks(ext_f, ext_i, total, with_correction):
    for c in nb.prange(STEP_CHUNKS):
        lo, hi = chunk_span(c, total, STEP_CHUNKS)
        _images_range(ext_f, ext_i, lo, hi, with_correction)


@nb.njit(cache=True)
def _copy_to_images(ext_f, ext_i, total, with_correction):
    """Images take their parent's depth, h, alpha (or Bonet-Lok matrix, mirrored)."""
    if total >= PARALLEL_LOOPS:
        _images_chunks(ext_f, ext_i, total, with_correction)
    else:
        _images_range(ext_f, ext_i, 0, total, with_correction)


@nb.njit(cache=True, inline="always")
def _depths_range(depth, lo, hi):
    """(status 1 non-finite / 2 non-positive / 0, the first such particle or -1, the smallest
    depth) over particles lo .. hi - 1."""
    smallest = math.inf
    for i in range(lo, hi):
        d = depth[i]
        if not math.isfinite(d):
            return 1, i, smallest
        if d <= 0.0:
            return 2, i, smallest
        smallest = min(smallest, d)
    return 0, -1, smallest


@nb.njit(cache=True, parallel=True)
def _depths_chunks(depth, n):
    codes = np.empty(STEP_CHUNKS, dtype=np.int64)
    firsts = np.empty(STEP_CHUNKS, dtype=np.int64)
    least = np.empty(STEP_CHUNKS)
    for c in nb.prange(STEP_CHUNKS):
        lo, hi = chunk_span(c, n, STEP_CHUNKS)
        codes[c], firsts[c], least[c] = _depths_range(depth, lo, hi)
    for c in range(STEP_CHUNKS):
        if codes[c] != 0:
            return codes[c], firsts[c], least.min()
    return 0, -1, least.min()


@nb.njit(cache=True)
def check_depths(depth, n):
    """``_depths_range`` over all n particles (in parallel above PARALLEL_LOOPS)."""
    if n >= PARALLEL_LOOPS:
        return _depths_chunks(depth, n)
    return _depths_range(depth, 0, n)


@nb.njit(cache=True)
def sort_and_solve(state, n, config, flags, ext_f, ext_i, stats, boxes):
    """Steps 1-4 of an evaluation (module docstring): images (the walls', then the
    structures' when there are any), cell sort, depth solve, images' copies, Bonet-Lok
    matrices. Returns (status, particle or need, total, meta, nx, ny, cell_start); status GROW
    with the count needed when the extended arrays are too short."""
    kind = flags[F_KERNEL]
    kappa = 3.0 if kind == 0 else 2.0
    bounds = config[C_XLO:C_YHI + 1]
    is_wall = flags[F_WALL_XLO:F_WALL_YHI + 1]
    total = build_images(state[X], state[Y], state[H], n, bounds, is_wall, kappa, ext_f[TX],
                         ext_f[TY], ext_i[TSRC], ext_i[TCODE])
    ext_f[TW, :min(total, ext_f.shape[1])] = 1.0
    walls_total = total
    if flags[F_STRUCT] == 1:
        total = add_structure_images(boxes, state[X], state[Y], state[H], state[VOL],
                                     state[DEPTH], n, kind, kappa, bounds, total, ext_f[TX],
                                     ext_f[TY], ext_i[TSRC], ext_i[TCODE], ext_f[TW])
    meta = np.zeros(4)
    no_cells = np.zeros(1, dtype=np.int64)
    if total > ext_f.shape[1]:
        return GROW, total, total, meta, 0, 0, no_cells
    stats[S_STRUCT_IMAGES] += total - walls_total
    stats[S_IMAGES] = total - n
    meta, nx, ny = cell_grid(ext_f[TX], ext_f[TY], state[H], total, n, kappa, 2 * total + 64)
    cell_start = np.empty(nx * ny + 1, dtype=np.int64)
    counting_sort(ext_f[TX], ext_f[TY], total, meta, nx, ny, ext_i[TCELL], ext_i[ORDER],
                  cell_start)
    _fill_sorted(state, ext_f, ext_i, total)
    fails, its, held = depth_solve_2d(kind, ext_f[EX], ext_f[EY], ext_f[EVOL], ext_i[ECODE],
                                      ext_i[ESRC], ext_i[ECELL], total, nx, ny, meta,
                                      cell_start, state[HCONST], state[HMAX], state[DEPTH],
                                      state[H], state[ALPHA], state[HPREV], config[C_TOL],
                                      flags[F_MAXIT], config[C_G], ext_f[ED], ext_f[EH],
                                      ext_f[EA], ext_f[EIH], ext_f[EC], ext_f[EIA])
    stats[S_NEWTON_FAIL] += fails
    stats[S_NEWTON_IT] += its
    stats[S_H_HELD] += held
    stats[S_DEPTH_SOLVES] += n
    status, bad, smallest = check_depths(state[DEPTH], n)
    if status != 0:
        return status, bad, total, meta, nx, ny, cell_start
    if smallest < stats[S_MIN_DEPTH]:
        stats[S_MIN_DEPTH] = smallest
    _copy_to_images(ext_f, ext_i, total, False)
    if uses_corner_viscosity(config, flags):
        corner_viscosity_factors(boxes, bounds, ext_f[EX], ext_f[EY], ext_f[EH], total,
                                 config[C_CORNER_VA] / config[C_VA], ext_f[EVF])
    if flags[F_CORR] == 1:
        gradient_correction_2d(kind, ext_f[EX], ext_f[EY], ext_f[EVOL], ext_f[EH], ext_f[ED],
                               ext_i[ECODE], ext_i[ECELL], total, nx, ny, meta[G_INVC],
                               cell_start, ext_f[E00], ext_f[E01], ext_f[E10], ext_f[E11])
        _copy_to_images(ext_f, ext_i, total, True)
    return 0, -1, total, meta, nx, ny, cell_start


@nb.njit(cache=True, inline="always")
def uses_corner_viscosity(config, flags):
    """Whether the viscosity is raised round the structures' convex corners (EVF)."""
    return (flags[F_STRUCT] == 1 and flags[F_VISC] == 1 and config[C_VA] > 0.0
            and config[C_CORNER_VA] > config[C_VA])


@nb.njit(cache=True)
def pair_forces(state, config, flags, ext_f, ext_i, total, meta, nx, ny, cell_start, box_push):
    """Step 5's pair forces, added into state[AX/AY]; state[RATE] = Dd/Dt; box_push[s] = minus
    the sum of V_i a_i over the pairs of real particles with box s's images (the pressure of
    the water on the box, over rho: tews.core.momentum2d.pair_forces_2d). Without the
    correction pair_forces_2d does not read E00..E11 (L = I). The pressure weights are
    ext_f[EPW] where pressure_weights wrote them (a smoothed bed or a slide), else 1 / alpha
    itself."""
    kind = flags[F_KERNEL]
    kappa = 3.0 if kind == 0 else 2.0
    cell_hmax = np.empty(nx * ny)
    ring = np.empty(nx * ny, dtype=np.int64)
    dil = np.empty(nx * ny, dtype=np.int64)
    rows = cell_reach(ext_f[EH], total, cell_start, nx, ny, kappa, meta[G_INVC], cell_hmax,
                      ring, dil)
    weights = ext_f[EPW] if uses_pressure_weights(flags) else ext_f[EIA]
    pair_forces_2d(kind, config[C_G], config[C_VA], config[C_VE], flags[F_VISC] == 1,
                   flags[F_CORR] == 1, ext_f[EX], ext_f[EY], ext_f[EU], ext_f[EV], ext_f[EVOL],
                   ext_f[EH], ext_f[ED], ext_f[EIH], ext_f[EC], ext_f[EIA], weights, ext_f[E00],
                   ext_f[E01], ext_f[E10], ext_f[E11], ext_i[ECODE], ext_i[ESRC], ext_i[ECELL],
                   total, nx, ny, meta, cell_start, cell_hmax, dil, rows, state[AX],
                   state[AY], state[RATE], box_push, uses_corner_viscosity(config, flags),
                   ext_f[EVF])


@nb.njit(cache=True)
def bed_forces(state, n, flags, g, bed_kind, bed_x, bed_z, grid_x, grid_y, grid_z,
               bed_moments, bed_levels, bed_coef, dzdh):
    """state[AX/AY] = the static bed's acceleration (the pair forces add to it); dzdh[i] = the
    smoothed bed's d zbar/dh at particle i where it has one (dzdh may be of size 0 otherwise).

    - BED_FLAT: zero.
    - BED_SMOOTHED (a table bed, uniform in y): the bed the column sees is the bed smoothed by
      its kernel, zbar(x, h) = int int z_b(x') W(|x - x'|, h) dx' dy', which for a bed uniform
      in y is the 1D smoothing by the kernel's marginal (``bed_moments``, tews.simulation.
      kernel_moments(dim=2); exact for the piecewise-linear table, tews.core.bed.smoothed_bed).
      a_i = -g d zbar/dx; the h-derivative enters the pressure weights (``pressure_weights``).
      Why smoothed: a column's depth is a kernel average, so still water over a kink balances
      the kernel-averaged bed, not the point slope (tests/tews/test_2d_lake_at_rest.py).
    - BED_GRID_SMOOTHED (a grid bed, the default): the same zbar(x, y, h) of the bilinear
      grid, mirrored across walls, tabulated per run at levels of h (``bed_levels``,
      ``bed_coef``) and interpolated (bicubic B-spline in x, y, Catmull-Rom in ln h:
      tews.core.gridbed2d); a_i = -g grad F(x_i, y_i, h_i) and dzdh_i = dF/dh, the exact
      derivatives of the interpolant F.
    - BED_POINT (a grid bed, kept for comparison): -g grad z_b at the particle (bilinear
      patch), not smoothed, no h-derivative.
    """
    ax = state[AX]
    ay = state[AY]
    mode = flags[F_BED]
    if mode == BED_POINT:
        bed_fields_2d(bed_kind, bed_x, bed_z, grid_x, grid_y, grid_z, state[X], state[Y], n,
                      ax, ax, ay, -g, False)
        return
    if mode == BED_FLAT:
        ax[:n] = 0.0
        ay[:n] = 0.0
        return
    if mode == BED_GRID_SMOOTHED:
        smoothed_grid_bed(bed_levels, bed_coef, state[X], state[Y], state[H], n, ax, ay, dzdh,
                          g)
        return
    kappa = 3.0 if flags[F_KERNEL] == 0 else 2.0
    smoothed_bed(bed_x, bed_z, state[X], state[H], n, np.empty(0), ax, dzdh, bed_moments, kappa)
    for i in range(n):
        ax[i] *= -g
        ay[i] = 0.0


@nb.njit(cache=True, inline="always")
def uses_pressure_weights(flags):
    """Whether the bed or a slide has an h-derivative (a smoothed table or grid bed, or any
    slide)."""
    return (flags[F_BED] == BED_SMOOTHED or flags[F_BED] == BED_GRID_SMOOTHED
            or flags[F_SLIDES] == 1)


@nb.njit(cache=True)
def pressure_weights(state, n, dzdh, ext_f, ext_i, total):
    """ext_f[EPW] = (1 + 2 beta_i) / alpha_i at each slot, beta_i = -(h_i / (2 d_i)) d zbar/dh.

    From the Lagrangian's bed term sum_i m_i g zbar(x_i, h_i), h_i = h_const_i / d_i^(1/2): the
    d zbar/dh part, -g (d zbar/dh)(dh_i/dd_i) grad d_i, joins the pressure term (the 1D
    construction, tews.core.integrator.accelerations, with D = 2). A column whose h does not
    follow its depth (at its thin-film cap, or held: alpha = 1) gets beta = 0. Images copy
    their parent's.
    """
    h = state[H]
    depth = state[DEPTH]
    alpha = state[ALPHA]
    hmax = state[HMAX]
    pos = ext_i[REALPOS]
    for i in range(n):
        beta = 0.0
        if h[i] < hmax[i] and alpha[i] != 1.0:
            beta = -0.5 * h[i] / depth[i] * dzdh[i]
        p = pos[i]
        ext_f[EPW, p] = ext_f[EIA, p] * (1.0 + 2.0 * beta)
    for s in range(total):
        if ext_i[ECODE, s] != 0:
            ext_f[EPW, s] = ext_f[EPW, pos[ext_i[ESRC, s]]]


@nb.njit(cache=True)
def bed_and_slide_forces(state, n, flags, g, bed_kind, bed_x, bed_z, grid_x, grid_y, grid_z,
                         bed_moments, bed_levels, bed_coef, slides, slides_y, slide_nodes,
                         motion_t, motion_s, slide_buf, t, ext_f, ext_i, total, box_bed):
    """Step 5's bed part: state[AX/AY] = the bed's and the slides' accelerations (their
    kernel-smoothed rises, tews.sources.landslide2d), with the bed mirrored into the
    structures (``box_bed``, its node weights: tews.boundaries.structure_bed; none over a flat
    bed), and the pressure weights they imply."""
    weighted = uses_pressure_weights(flags)
    dzdh = np.zeros(n if weighted else 0)
    bed_forces(state, n, flags, g, bed_kind, bed_x, bed_z, grid_x, grid_y, grid_z,
               bed_moments, bed_levels, bed_coef, dzdh)
    if box_bed.shape[0] > 0:
        add_box_bed_2d(flags[F_KERNEL], box_bed, state[X], state[Y], state[H], n, state[AX],
                       state[AY], dzdh, g)
    if flags[F_SLIDES] == 1:
        slide_state(slides, motion_t, motion_s, bed_x, bed_z, t, slide_buf)
        add_smoothed_slides_2d(flags[F_KERNEL], slide_buf, slides_y, slide_nodes, state[X],
                               state[Y], state[H], n, state[AX], state[AY], dzdh, g)
    if weighted:
        pressure_weights(state, n, dzdh, ext_f, ext_i, total)


@nb.njit(cache=True)
def accelerations(state, n, config, flags, bed_kind, bed_x, bed_z, grid_x, grid_y, grid_z,
                  bed_moments, bed_levels, bed_coef, slides, slides_y, slide_nodes, motion_t,
                  motion_s, slide_buf, boxes, bp, box_bed, t, ext_f, ext_i, stats, force):
    """Depth solve and accelerations at the current positions: (status, particle, need)."""
    g = config[C_G]
    status, bad, total, meta, nx, ny, cell_start = sort_and_solve(state, n, config, flags,
                                                                  ext_f, ext_i, stats, boxes)
    if status == GROW:
        return GROW, -1, bad
    if status != 0:
        return status, bad, 0
    ax = state[AX]
    ay = state[AY]
    bed_and_slide_forces(state, n, flags, g, bed_kind, bed_x, bed_z, grid_x, grid_y, grid_z,
                         bed_moments, bed_levels, bed_coef, slides, slides_y, slide_nodes,
                         motion_t, motion_s, slide_buf, t, ext_f, ext_i, total, box_bed)
    box_push = np.zeros((force.shape[0], 2))
    pair_forces(state, config, flags, ext_f, ext_i, total, meta, nx, ny, cell_start, box_push)
    bounds = config[C_XLO:C_YHI + 1]
    is_wall = flags[F_WALL_XLO:F_WALL_YHI + 1]
    wall_guard(state[X], state[Y], state[U], state[V], state[H], n, bounds, is_wall, ax, ay)
    if flags[F_STRUCT] == 1:
        # the guard's reaction, then the water's pressure through the images
        add_structure_repulsion(boxes, bp, config[C_RHO], state[X], state[Y], state[U],
                                state[V], state[H], state[VOL], n, ax, ay, force)
        for s in range(force.shape[0]):
            force[s, 0] += config[C_RHO] * box_push[s, 0]
            force[s, 1] += config[C_RHO] * box_push[s, 1]
    return 0, -1, total


@nb.njit(cache=True)
def evaluate(state, n, config, flags, bed_kind, bed_x, bed_z, grid_x, grid_y, grid_z,
             bed_moments, bed_levels, bed_coef, slides, slides_y, slide_nodes, motion_t,
             motion_s, slide_buf, boxes, bp, box_bed, t, ext_f, ext_i, stats, force):
    """``accelerations``, growing the extended arrays as needed: (status, bad, ext_f, ext_i)."""
    while True:
        status, bad, need = accelerations(state, n, config, flags, bed_kind, bed_x, bed_z,
                                          grid_x, grid_y, grid_z, bed_moments, bed_levels,
                                          bed_coef, slides, slides_y, slide_nodes, motion_t,
                                          motion_s, slide_buf, boxes, bp, box_bed, t, ext_f,
                                          ext_i, stats, force)
        if status != GROW:
            return status, bad, ext_f, ext_i
        cap = int(1.25 * need) + 64
        ext_f = np.zeros((N_EXT_F, cap))
        ext_i = np.zeros((N_EXT_I, cap), dtype=np.int64)


@nb.njit(cache=True)
def cfl_step_2d(state, n, gravity, cfl):
    """cfl times min_i min(h_i / (c_i + |v_i|), sqrt(h_i / |a_i|)) (the module docstring)."""
    return cfl * kick_step(state, n, 0.0, False, gravity)[2]


@nb.njit(cache=True, inline="always")
def _drift_range(state, lo, hi, dt, bounds):
    """Kick dt/2, drift dt and the depth solve's first guess (continuity over the step, within
    [d/2, 2d], and the h it implies) for particles lo .. hi - 1.

    Returns (the first particle with a non-finite position, or -1; 1 if any is outside
    ``bounds`` = (x_lo, x_hi, y_lo, y_hi), else 0).
    """
    half = 0.5 * dt
    first = -1
    outside = 0
    for i in range(lo, hi):
        u = state[U, i] + half * state[AX, i]
        v = state[V, i] + half * state[AY, i]
        x = state[X, i] + dt * u
        y = state[Y, i] + dt * v
        state[U, i] = u
        state[V, i] = v
        state[X, i] = x
        state[Y, i] = y
        d = state[DEPTH, i]
        guess = min(max(d + dt * state[RATE, i], 0.5 * d), 2.0 * d)
        state[DEPTH, i] = guess
        hg = state[HCONST, i] / math.sqrt(guess)
        state[H, i] = hg if hg < state[HMAX, i] else state[HMAX, i]
        if first < 0 and not (math.isfinite(x) and math.isfinite(y)):
            first = i
        if x < bounds[0] or x > bounds[1] or y < bounds[2] or y > bounds[3]:
            outside = 1
    return first, outside


@nb.njit(cache=True, parallel=True)
def _drift_chunks(state, n, dt, bounds):
    firsts = np.empty(STEP_CHUNKS, dtype=np.int64)
    outs = np.empty(STEP_CHUNKS, dtype=np.int64)
    for c in nb.prange(STEP_CHUNKS):
        lo, hi = chunk_span(c, n, STEP_CHUNKS)
        firsts[c], outs[c] = _drift_range(state, lo, hi, dt, bounds)
    first = -1
    outside = 0
    for c in range(STEP_CHUNKS):
        if first < 0:
            first = firsts[c]
        outside |= outs[c]
    return first, outside


@nb.njit(cache=True)
def drift_step(state, n, dt, bounds):
    """``_drift_range`` over all n particles (in parallel above PARALLEL_LOOPS)."""
    if n >= PARALLEL_LOOPS:
        return _drift_chunks(state, n, dt, bounds)
    return _drift_range(state, 0, n, dt, bounds)


@nb.njit(cache=True, inline="always")
def _measure_range(state, lo, hi, dt, do_kick, gravity):
    """Kick dt/2 if ``do_kick``, then, for particles lo .. hi - 1: (the first with a
    non-finite velocity, or -1; the largest speed; min_i min(h_i / (c_i + |v_i|),
    sqrt(h_i / |a_i|)), the CFL step over its number)."""
    half = 0.5 * dt
    first = -1
    top = 0.0
    step = 1e30
    for i in range(lo, hi):
        u = state[U, i]
        v = state[V, i]
        if do_kick:
            u += half * state[AX, i]
            v += half * state[AY, i]
            state[U, i] = u
            state[V, i] = v
        speed = math.sqrt(u * u + v * v)
        if first < 0 and not math.isfinite(speed):
            first = i
        top = max(top, speed)
        hi_ = state[H, i]
        ax = state[AX, i]
        ay = state[AY, i]
        a2 = ax * ax + ay * ay
        dti = hi_ / max(math.sqrt(gravity * state[DEPTH, i]) + speed, 1e-12)
        if a2 > 0.0:
            dti = min(dti, math.sqrt(hi_ / math.sqrt(a2)))
        step = min(step, dti)
    return first, top, step


@nb.njit(cache=True, parallel=True)
def _measure_chunks(state, n, dt, do_kick, gravity):
    firsts = np.empty(STEP_CHUNKS, dtype=np.int64)
    tops = np.empty(STEP_CHUNKS)
    steps = np.empty(STEP_CHUNKS)
    for c in nb.prange(STEP_CHUNKS):
        lo, hi = chunk_span(c, n, STEP_CHUNKS)
        firsts[c], tops[c], steps[c] = _measure_range(state, lo, hi, dt, do_kick, gravity)
    first = -1
    for c in range(STEP_CHUNKS):
        if first < 0:
            first = firsts[c]
    return first, tops.max(), steps.min()


@nb.njit(cache=True)
def kick_step(state, n, dt, do_kick, gravity):
    """``_measure_range`` over all n particles (in parallel above PARALLEL_LOOPS)."""
    if n >= PARALLEL_LOOPS:
        return _measure_chunks(state, n, dt, do_kick, gravity)
    return _measure_range(state, 0, n, dt, do_kick, gravity)


@nb.njit(cache=True)
def _check_sides(state, ids, n, config, flags, stats):
    """Remove particles past an open side (volume counted); reflect those past a wall.

    A particle that a drift carried past a wall (the images and tews.boundaries.walls.
    wall_guard failed to stop it within the step) is put back at its mirror position with its
    normal velocity reversed (specular reflection), and counted in stats[S_REFLECT]: no
    particle is ever outside a wall. Returns (new n, status, particle).
    """
    x = state[X]
    y = state[Y]
    lo_x, hi_x, lo_y, hi_y = config[C_XLO], config[C_XHI], config[C_YLO], config[C_YHI]
    keep = 0
    for i in range(n):
        for _ in range(2):
            side = -1
            if x[i] < lo_x:
                side = 0
            elif x[i] > hi_x:
                side = 1
            elif y[i] < lo_y:
                side = 2
            elif y[i] > hi_y:
                side = 3
            if side < 0 or flags[F_WALL_XLO + side] == 0:
                break
            stats[S_REFLECT] += 1
            if side == 0:
                x[i] = min(2.0 * lo_x - x[i], hi_x)
                state[U, i] = abs(state[U, i])
            elif side == 1:
                x[i] = max(2.0 * hi_x - x[i], lo_x)
                state[U, i] = -abs(state[U, i])
            elif side == 2:
                y[i] = min(2.0 * lo_y - y[i], hi_y)
                state[V, i] = abs(state[V, i])
            else:
                y[i] = max(2.0 * hi_y - y[i], lo_y)
                state[V, i] = -abs(state[V, i])
        if x[i] < lo_x or x[i] > hi_x or y[i] < lo_y or y[i] > hi_y:
            stats[S_OUT_VOL] += state[VOL, i]
            continue
        if keep != i:
            for a in range(state.shape[0]):
                state[a, keep] = state[a, i]
            ids[0, keep] = ids[0, i]
        keep += 1
    if keep == 0:
        return 0, 5, -1
    return keep, 0, -1


@nb.njit(cache=True)
def _kick(state, n, dt):
    half = 0.5 * dt
    for i in range(n):
        state[U, i] += half * state[AX, i]
        state[V, i] += half * state[AY, i]


@nb.njit(cache=True)
def damp_velocities(state, n, damping):
    """v <- (1 - damping) v: the settling step's friction (tews.simulation2d.settle_2d)."""
    f = 1.0 - damping
    for i in range(n):
        state[U, i] *= f
        state[V, i] *= f


@nb.njit(cache=True)
def fire_velocities(state, n, config):
    """One FIRE step on the velocities (Bitzek et al. 2006; tews.simulation2d.settle_2d).

    With the power P = sum_i V_i a_i . v_i: if P > 0, v <- (1 - alpha) v + alpha (|v| / |a|) a
    (norms weighted by V_i, the kinetic-energy metric), and alpha shrinks by FIRE_F_ALPHA per
    step after FIRE_N_MIN such steps; if P <= 0 the velocities are zeroed and alpha restarts at
    config[C_FIRE]. The step itself is not changed (CFL). Inertia carries the columns along
    the soft directions of the energy, where damping makes them crawl: still water over a 2D
    bump creeps into its equilibrium by vortical rearrangements of the lattice that cost almost
    no energy (measured where a 2D bump meets a wall: damping 0.05 per step left 1.1e-5 m/s
    after 3000 steps; FIRE converged in 2000, to 1.7e-7 m/s). Nearly undamped as alpha
    shrinks, it can also let a shoreline's thin columns run away when the rest converges
    slowly (a small 2D bump on a plane beach: 0.1-0.3 m/s at the shoreline; damping held them
    but crawled at the bump); settle_2d then keeps the laid state.
    """
    p = 0.0
    vv = 0.0
    aa = 0.0
    for i in range(n):
        m = state[VOL, i]
        u = state[U, i]
        v = state[V, i]
        ax = state[AX, i]
        ay = state[AY, i]
        p += m * (ax * u + ay * v)
        vv += m * (u * u + v * v)
        aa += m * (ax * ax + ay * ay)
    if p > 0.0 and aa > 0.0:
        alpha = config[C_FIRE_ALPHA]
        keep = 1.0 - alpha
        mix = alpha * math.sqrt(vv / aa)
        for i in range(n):
            state[U, i] = keep * state[U, i] + mix * state[AX, i]
            state[V, i] = keep * state[V, i] + mix * state[AY, i]
        config[C_FIRE_POS] += 1.0
        if config[C_FIRE_POS] > FIRE_N_MIN:
            config[C_FIRE_ALPHA] = alpha * FIRE_F_ALPHA
    else:
        for i in range(n):
            state[U, i] = 0.0
            state[V, i] = 0.0
        config[C_FIRE_ALPHA] = config[C_FIRE]
        config[C_FIRE_POS] = 0.0


@nb.njit(cache=True)
def close_step(state, n, dt, config, flags):
    """The step's second half: kick dt/2, Manning friction, the settling's damping or FIRE
    (whichever is on), then ``kick_step``'s checks. Returns (the first particle with a
    non-finite velocity or -1, the largest speed, the next CFL step)."""
    g = config[C_G]
    effects = flags[F_FRICTION] == 1 or config[C_DAMP] > 0.0 or config[C_FIRE] > 0.0
    if effects:
        _kick(state, n, dt)
        if flags[F_FRICTION] == 1:
            manning_friction_2d(state[U], state[V], state[DEPTH], n, dt, g, config[C_MANNING])
        if config[C_DAMP] > 0.0:
            damp_velocities(state, n, config[C_DAMP])
        if config[C_FIRE] > 0.0:
            fire_velocities(state, n, config)
    bad, top, span = kick_step(state, n, dt, not effects, g)
    return bad, top, config[C_CFL] * span


@nb.njit(cache=True)
def advance_2d(state, ids, n, config, flags, bed_kind, bed_x, bed_z, grid_x, grid_y, grid_z,
               bed_moments, bed_levels, bed_coef, slides, slides_y, slide_nodes, motion_t,
               motion_s, slide_buf, boxes, bp, box_bed, t, t_end, ext_f, ext_i, stats, force,
               impulse, runup_lines, d_wet, runup_slot, runup_extremes, mode=LAND,
               dt_next=0.0):
    """Step from t toward t_end; state[AX/AY] must hold a(t).

    ``mode`` says what the step that would pass t_end does (the output stops of
    tews.simulation2d): LAND shortens it to end on t_end; SHORT returns before it (t <= t_end <
    t + the next step), so that the caller can record the state before the output time; PASS
    takes it in full and returns after it, past t_end. SHORT then PASS is the controller's
    dense output: the step sequence is the one of a run without outputs.

    ``impulse[s] += integral of force[s] dt`` (trapezoid over the steps).
    ``runup_extremes[j]`` takes in the run-up along transect j (rows of ``runup_lines``,
    tews.outputs.runup2d) after every step (none when there are no transects; not at t: on a
    resumed run slide_buf is refilled by the first step's evaluation).
    ``dt_next`` > 0 is the CFL step of the state in hand, as the last call returned it (the
    same number cfl_step_2d gives: the controller carries it from call to call rather than
    have each call recompute it, 22 us on the dam break on the column); 0 computes it.
    Returns (t, n, steps, status, particle, ext_f, ext_i, the CFL step of the state reached).
    """
    steps = 0
    g = config[C_G]
    eps_t = 1e-12 * max(1.0, abs(t_end))
    ns = force.shape[0]
    bounds = config[C_XLO:C_YHI + 1]
    # the CFL step of the state in hand; each step's closing loop (kick_step) gives the next
    next_dt = 0.0
    if config[C_DT] <= 0.0:
        next_dt = dt_next if dt_next > 0.0 else cfl_step_2d(state, n, g, config[C_CFL])
    # in PASS the last step ends up to one step past t_end: twice the first step's length
    # covers it (CFL steps change by far less than that from one step to the next)
    first_dt = config[C_DT] if config[C_DT] > 0.0 else next_dt
    span = t_end - t + (2.0 * first_dt if mode == PASS else 0.0)
    ptr, candidates = _runup_candidates(state, ids, n, g, runup_lines, span)
    while t < t_end - eps_t:
        if config[C_DT] > 0.0:
            dt = config[C_DT]
        else:
            dt = next_dt
            if dt < 1e-12:
                return t, n, steps, 4, -1, ext_f, ext_i, next_dt
        if t + dt > t_end - eps_t:
            if mode == SHORT:
                break
            if mode == LAND:
                dt = t_end - t
        bad, outside = drift_step(state, n, dt, bounds)
        if bad >= 0:
            return t, n, steps, 1, bad, ext_f, ext_i, next_dt
        if outside:
            n, status, bad = _check_sides(state, ids, n, config, flags, stats)
            if status != 0:
                return t, n, steps, status, bad, ext_f, ext_i, next_dt
        if flags[F_STRUCT] == 1:
            reflected, bad = reflect_from_structures(boxes, state[X], state[Y], state[U],
                                                     state[V], n, bounds)
            stats[S_STRUCT_REFLECT] += reflected
            if bad >= 0:
                return t, n, steps, 6, bad, ext_f, ext_i, next_dt
        t += dt
        for s in range(ns):
            impulse[s, 0] += 0.5 * dt * force[s, 0]
            impulse[s, 1] += 0.5 * dt * force[s, 1]
        status, bad, ext_f, ext_i = evaluate(state, n, config, flags, bed_kind, bed_x, bed_z,
                                             grid_x, grid_y, grid_z, bed_moments, bed_levels,
                                             bed_coef, slides, slides_y, slide_nodes, motion_t,
                                             motion_s, slide_buf, boxes, bp, box_bed, t, ext_f,
                                             ext_i, stats, force)
        if status != 0:
            return t, n, steps, status, bad, ext_f, ext_i, next_dt
        for s in range(ns):
            impulse[s, 0] += 0.5 * dt * force[s, 0]
            impulse[s, 1] += 0.5 * dt * force[s, 1]
        bad, top, next_dt = close_step(state, n, dt, config, flags)
        if bad >= 0:
            return t, n, steps, 1, bad, ext_f, ext_i, next_dt
        if top > stats[S_MAX_SPEED]:
            stats[S_MAX_SPEED] = top
        track_runup_2d(state[X], state[Y], state[DEPTH], ids[0], n, runup_lines, d_wet, ptr,
                       candidates, runup_slot, bed_kind, bed_x, bed_z, grid_x, grid_y, grid_z,
                       slide_buf, slides_y, runup_extremes)
        steps += 1
    return t, n, steps, 0, -1, ext_f, ext_i, next_dt


@nb.njit(cache=True)
def _runup_candidates(state, ids, n, g, runup_lines, interval):
    """The particles that can reach a transect's band within ``interval`` (runup_candidates_2d):
    those within 2 (|u|max + 2 sqrt(g d_max)) interval of it now: twice the speed of a dry-bed
    front (2 sqrt(g d), Ritter) on top of the fastest flow now. A particle from farther away
    would have to outrun that front."""
    if runup_lines.shape[0] == 0:
        return np.zeros(1, dtype=np.int64), np.empty(0, dtype=np.int64)
    top = 0.0
    deepest = 0.0
    for i in range(n):
        top = max(top, state[U, i] ** 2 + state[V, i] ** 2)
        deepest = max(deepest, state[DEPTH, i])
    reach = 2.0 * (math.sqrt(top) + 2.0 * math.sqrt(g * deepest)) * interval
    return runup_candidates_2d(state[X], state[Y], ids[0], n, runup_lines, reach)


@nb.njit(cache=True)
def energy_2d(state, n, gravity, zb, rho):
    """(mass, kinetic, potential, momentum x, momentum y) of the columns; zb = z_b(x_i, t)."""
    mass = 0.0
    kin = 0.0
    pot = 0.0
    px = 0.0
    py = 0.0
    for i in range(n):
        m = rho * state[VOL, i]
        mass += m
        kin += 0.5 * m * (state[U, i] ** 2 + state[V, i] ** 2)
        pot += m * gravity * (zb[i] + 0.5 * state[DEPTH, i])
        px += m * state[U, i]
        py += m * state[V, i]
    return mass, kin, pot, px, py

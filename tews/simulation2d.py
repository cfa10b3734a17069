"""The 2D run: a ``dim: 2`` scenario in, an xarray Dataset out (contract.md "Result").

The same three nouns as the 1D run (tews.simulation): the initial particles of tews.setup2d,
the jitted step loop tews.core.integrator2d.advance_2d, and this controller, which advances
from one output time to the next and lets each writer record what the scenario asked for.
The output times do not set the steps (dense output, ``_loop_2d``): a time that falls inside a
step is recorded from the states at the step's two ends, so asking for outputs, and how often,
changes neither the run nor its number of steps. The writers:

- gauges: ``eta``, ``depth``, ``u``, ``v`` (gauge, time) by Shepard interpolation
  (tews.outputs.sample2d); NaN where dry.
- transects (run-up): along each named line, from its first (seaward) point to its second
  (landward), the most landward wet particle near the line gives the run-up R = z_b + d and the
  shoreline (TransectWriter; the 1D definition of tews.outputs.runup). Variables
  ``shoreline_x``/``shoreline_y``/``runup`` (transect, time), and ``max_runup``/``min_runup``
  (transect), the extremes over every step, not just the output times (the step loop tracks
  them: tews.outputs.runup2d.track_runup_2d).
- maxima grid: ``max_eta``, ``max_depth``, ``max_speed`` (y, x), the maxima of the
  interpolated fields over the states around each output time (every ``output_dt``: the two
  ends of the step it falls in); NaN where never wet.
- structures: ``force_x``/``force_y`` (structure, time), N. The value at time t_k is the mean
  force over the output interval (t_{k-1}, t_k], the impulse difference divided by the
  interval (the repulsive force varies from step to step as particles pass boundary
  particles; its interval mean is what a load cell low-pass filtered at the output rate
  sees). At t = 0 it is the instantaneous force.
- snapshots: ``particle_x``, ``particle_y``, ``particle_depth``, ``particle_eta``,
  ``particle_u``, ``particle_v`` (snapshot_time, particle), NaN-padded.

Attributes are the 1D ones (``dim`` = 2), with mass/energy/momentum diagnostics, and
``lattice_stable`` (1 or 0): whether the scenario's kernel and h_factor are in a window where
still water on the square lattice stays still (tews.lattice.square_lattice_stable). Outside one
the run goes ahead; ``simulate_2d`` and ``resume_2d`` warn (RuntimeWarning) and ``tews run``
says so in its summary.

Checkpoints and restart are the 1D ones (tews.checkpoint): ``simulate_2d(...,
checkpoint_every=S, checkpoint_dir=DIR)``, a checkpoint of the last good state when a run goes
unstable, and ``resume_2d(path)`` (``tews run --resume``), bitwise equal to the uninterrupted
run; what the loop carries from stop to stop is listed at "checkpoints" below.
Still water (tews.simulation.is_still_water) is settled before t = 0 as in 1D
(``settle_2d``, switched by ``numerics.settle``): over an uneven bed the laid lattice is not
exactly the discrete equilibrium; FIRE steps find it (damped steps too slowly over a 2D bed).
On a flat bed it is one evaluation.
At rest only where the square lattice is stable for the kernel and h_factor: elsewhere
round-off grows in still water (tews.setup2d, "Still water on the square lattice").
"""
from __future__ import annotations

import json
import math
import time
import warnings

# the OpenMP wait policy of the parallel 2D loops is set in tews/__init__.py
from dataclasses import dataclass, field

import numba
import numpy as np
import xarray as xr

import tews
from tews.boundaries.structure_bed import box_bed_nodes, box_bed_rise_2d
from tews.boundaries.structures import pack_structures
from tews.core import integrator2d as ig
from tews.core.bed import smoothed_bed
from tews.core.bed2d import TABLE, bed_arrays_2d, bed_fields_2d
from tews.core.gridbed2d import grid_bed_at, no_tables, smoothed_grid_tables
from tews.core.kernels import KERNEL_IDS
from tews.errors import SimulationError
from tews.outputs import dense, runup2d
from tews.outputs.dense import lerp_outputs
from tews.outputs.sample2d import sample_walled_2d
from tews.scenario import Scenario, load_scenario
from tews.lattice import (CORNER_ALPHA, SQUARE_LATTICE_STABLE, convex_corners_need_viscosity,
                          square_lattice_stable)
from tews.setup2d import (FACE_OFFSET_TOLERANCE, check_transects, lattice_sum_2d, layout_2d,
                          structure_face_offsets)
from tews.simulation import (RHO, _output_times, is_still_water, kernel_moments,
                             settle_outflow, wet_threshold)
from tews.sources.landslide import held_slides, pack_slides, slide_state
from tews.sources.landslide2d import add_slide_rises_2d, pack_slides_y, slide_nodes_2d

_COMPILED = {"done": False, "seconds": 0.0}


@dataclass
class Run2D:
    """Everything the jitted 2D loop needs, as plain arrays."""

    scenario: Scenario
    state: np.ndarray
    ids: np.ndarray
    n: int
    config: np.ndarray
    flags: np.ndarray
    bed: tuple  # (kind, bed_x, bed_z, grid_x, grid_y, grid_z, moments, levels, coef):
    # bed_arrays_run
    slides: np.ndarray
    slides_y: np.ndarray  # per slide: y0, width and its quadrature node grid (landslide2d)
    slide_nodes: np.ndarray  # the slides' quadrature node weights at unit peak
    motion_t: np.ndarray
    motion_s: np.ndarray
    slide_buf: np.ndarray
    boxes: np.ndarray
    bp: np.ndarray
    box_bed: np.ndarray  # the bed mirrored into the boxes (structure_bed.box_bed_nodes; empty)
    ext_f: np.ndarray
    ext_i: np.ndarray
    stats: np.ndarray
    force: np.ndarray
    impulse: np.ndarray
    runup_lines: np.ndarray  # the transects (tews.outputs.runup2d RL_* columns)
    runup_slot: np.ndarray  # work: each original particle's storage index
    runup_extremes: np.ndarray  # (highest, lowest) run-up so far along each transect, every step
    d_wet: float = 1e-6
    t: float = 0.0
    steps: int = 0
    n0: int = 0
    extra: dict = field(default_factory=dict)
    # column_bed of the state in hand while the controller records it (``_observe``): the
    # gauges, surface and energy all need it, and over a grid bed it is the records' main cost
    # (the conical island at 0.05 m: 8 ms of the 8 ms a gauge sample takes); None otherwise
    zb_held: np.ndarray | None = None

    @property
    def kernel_id(self) -> int:
        return int(self.flags[ig.F_KERNEL])


def particle_count_2d(scenario: Scenario) -> int:
    return int(layout_2d(scenario).x.size)


def build_run_2d(scenario: Scenario) -> Run2D:
    """Initial state, run constants and work arrays of a 2D scenario."""
    num, phys = scenario.numerics, scenario.physics
    parts = layout_2d(scenario)
    n = parts.x.size
    state = np.zeros((ig.N_FIELDS, n))
    state[ig.X] = parts.x
    state[ig.Y] = parts.y
    state[ig.U] = parts.u
    state[ig.V] = parts.v
    state[ig.VOL] = parts.volume
    state[ig.HCONST] = parts.h_const
    state[ig.HMAX] = parts.h_max
    state[ig.DEPTH] = parts.depth0
    state[ig.H] = np.minimum(parts.h_const / np.sqrt(parts.depth0), parts.h_max)
    state[ig.ALPHA] = 1.0
    ids = np.arange(n, dtype=np.int64).reshape(1, n)
    h0 = num.h_factor * float(np.min(parts.spacing))  # the finest particles' smoothing length
    bed = bed_arrays_run(scenario, h0,
                         float(np.max(parts.h_max)))
    slides, mt, ms = pack_slides(scenario, bed[1], bed[2])
    slide_buf = np.zeros((max(slides.shape[0], 1), 5))
    slides_y, slide_nodes = pack_slides_y(scenario), np.zeros(0)
    if slides.shape[0]:
        slide_state(slides, mt, ms, bed[1], bed[2], 0.0, slide_buf)
        slides_y, slide_nodes = slide_nodes_2d(slides_y, slide_buf, h0)
    visc = phys.viscosity
    config = np.zeros(ig.N_CONFIG)
    config[ig.C_G] = phys.gravity
    config[ig.C_VA] = visc.alpha if visc is not None else 0.0
    config[ig.C_VE] = visc.epsilon if visc is not None else 0.01
    config[ig.C_CORNER_VA] = corner_alpha(scenario)
    config[ig.C_MANNING] = phys.manning
    config[ig.C_TOL] = num.newton_tolerance
    config[ig.C_XLO], config[ig.C_XHI] = scenario.domain.x
    config[ig.C_YLO], config[ig.C_YHI] = scenario.domain.y
    config[ig.C_CFL] = num.cfl
    config[ig.C_DT] = num.dt or 0.0
    config[ig.C_RHO] = column_mass_per_volume(scenario)
    eff = scenario.effects
    flags = np.zeros(ig.N_FLAGS, dtype=np.int64)
    flags[ig.F_KERNEL] = KERNEL_IDS[num.kernel]
    flags[ig.F_VISC] = int(eff["viscosity"])
    flags[ig.F_FRICTION] = int(eff["friction"])
    flags[ig.F_CORR] = int(eff["gradient_correction"])
    flags[ig.F_SLIDES] = int(eff["landslides"])
    flags[ig.F_STRUCT] = int(eff["structures"])
    w = scenario.walls
    flags[ig.F_WALL_XLO] = int(w.x_min == "wall")
    flags[ig.F_WALL_XHI] = int(w.x_max == "wall")
    flags[ig.F_WALL_YLO] = int((w.y_min or "wall") == "wall")
    flags[ig.F_WALL_YHI] = int((w.y_max or "wall") == "wall")
    flags[ig.F_MAXIT] = num.newton_max_iterations
    flags[ig.F_BED] = bed_mode(bed)
    if scenario.structures:
        spacing = float(np.min(parts.spacing))
        boxes, bp = pack_structures(scenario, spacing)
    else:
        boxes, bp = np.zeros((0, 5)), np.zeros((0, 6))
    box_bed = np.zeros(0)
    if scenario.structures and flags[ig.F_BED] != ig.BED_FLAT:
        def point_bed(px, py):
            px = np.ascontiguousarray(px, dtype=np.float64).ravel()
            py = np.ascontiguousarray(py, dtype=np.float64).ravel()
            z, scratch_x, scratch_y = np.empty(px.size), np.empty(px.size), np.empty(px.size)
            bed_fields_2d(bed[0], bed[1], bed[2], bed[3], bed[4], bed[5], px, py, px.size, z,
                          scratch_x, scratch_y, 0.0, True)
            return z

        box_bed = box_bed_nodes(boxes, (*scenario.domain.x, *scenario.domain.y),
                                flags[ig.F_WALL_XLO:ig.F_WALL_YHI + 1] == 1, point_bed, h0)
    ns = boxes.shape[0]
    cap = int(1.6 * n) + 64
    stats = np.zeros(ig.N_STATS)
    stats[ig.S_MIN_DEPTH] = np.inf
    return Run2D(scenario, state, ids, n, config, flags, bed, slides, slides_y, slide_nodes,
                 mt, ms, slide_buf, boxes, bp, box_bed,
                 np.zeros((ig.N_EXT_F, cap)), np.zeros((ig.N_EXT_I, cap), dtype=np.int64),
                 stats, np.zeros((max(ns, 1), 2)), np.zeros((max(ns, 1), 2)),
                 transect_lines(scenario), np.zeros(n, dtype=np.int64),
                 np.full((len(scenario.outputs.transects), 2), np.nan), n0=n,
                 d_wet=wet_threshold(float(parts.depth0.max())),
                 extra={"n_structures": ns, "n_boundary_particles": int(bp.shape[0]),
                        "structure_faces": structure_face_offsets(scenario, parts)})


def column_mass_per_volume(scenario: Scenario) -> float:
    """The mass of a water column per unit of its particle volume V, rho S: what turns the
    columns' accelerations into the force of the water on a structure (C_RHO), and their
    volumes into the result's masses (kg) and energies.

    The layout gives column k the volume V_k = d0_k dx dy / S, S the kernel's sum over the
    square lattice (tews.setup2d.lattice_sum_2d; h = h_factor sqrt(dx dy)), so that the depth
    summation reads the laid depth d0_k. The water the column stands for, and whose depth and
    velocity the momentum equation moves, is d0_k dx dy: rho V_k S. With rho V_k alone a
    kernel whose lattice sum is off 1 gives forces off by 1 / S: Johnson at h_factor 1.3 has S
    = 1.050 and its hydrostatic force on a wall-to-wall box read -5.0 % (-4.9 % at half the
    spacing, not converging: S depends on h / spacing only; the lattice sum across the face
    predicts 1 / S = 0.952; test_structure_force_is_the_hydrostatic_force_at_rest); at the
    dam break's h_factor 1.18, S = 1.058. The quintic at 1.25-1.3 has S = 1.0000. Cells
    stretched to fit a structure (tews.setup2d._axis_cells) have their own S, within 0.6 % of
    the square's for Johnson 1.18 at the dam break's 1.2 : 1 cells; the square's is taken.
    """
    num = scenario.numerics
    return RHO * lattice_sum_2d(num.kernel, 1.0, 1.0, num.h_factor)


def transect_lines(scenario: Scenario) -> np.ndarray:
    """The scenario's run-up transects as rows (x0, y0, ex, ey, length, band) of
    tews.outputs.runup2d: from the seaward end, the unit direction landward, the length, and the
    band's half-width, one particle spacing."""
    tr = scenario.outputs.transects
    lines = np.zeros((len(tr), runup2d.N_RL))
    for j, t in enumerate(tr):
        length = math.hypot(t.x[1] - t.x[0], t.y[1] - t.y[0])
        lines[j] = (t.x[0], t.y[0], (t.x[1] - t.x[0]) / length, (t.y[1] - t.y[0]) / length,
                    length, scenario.numerics.spacing)
    return lines


def bed_arrays_run(scenario: Scenario, h0: float | None = None,
                   h_top: float | None = None) -> tuple:
    """(kind, bed_x, bed_z, grid_x, grid_y, grid_z, moments, levels, coef): tews.core.bed2d.
    bed_arrays_2d, the marginal kernel's moment tables that smooth a table bed (tews.core.
    integrator2d.bed_forces; a table bed is mirrored across the x walls, ``mirrored_table``),
    and for an uneven grid bed the tables of its kernel-smoothed bed (tews.core.gridbed2d.
    smoothed_grid_tables, mirrored across every wall), made for smoothing lengths from h0 / 2
    (h0 = h_factor times the finest particle spacing) to beyond h_top (the largest thin-film
    cap h_max); both from the scenario's layout when not given."""
    kind, bx, bz, gx, gy, gz = bed_arrays_2d(scenario)
    levels, coef = no_tables()
    if kind == TABLE:
        bx, bz = mirrored_table(bx, bz, scenario.domain.x, scenario.walls.x_min == "wall",
                                scenario.walls.x_max == "wall")
    elif not np.all(gz == gz.flat[0]):
        if h0 is None or h_top is None:
            parts = layout_2d(scenario)
            h0 = scenario.numerics.h_factor * float(np.min(parts.spacing))
            h_top = float(np.max(parts.h_max))
        w = scenario.walls
        walls = (w.x_min == "wall", w.x_max == "wall", (w.y_min or "wall") == "wall",
                 (w.y_max or "wall") == "wall")
        levels, coef = smoothed_grid_tables(scenario.numerics.kernel, gx, gy, gz,
                                            scenario.domain.x, scenario.domain.y, walls, h0,
                                            h_top)
    return (kind, bx, bz, gx, gy, gz, kernel_moments(scenario.numerics.kernel, dim=2), levels,
            coef)


def mirrored_table(bed_x, bed_z, domain_x, wall_lo: bool, wall_hi: bool):
    """The table bed inside the domain, continued beyond each x wall by its mirror image.

    A wall acts through mirror images of the particles (tews.boundaries.walls): the water a
    column near the wall sees is the mirror of the water inside, so the bed its kernel smooths
    must be mirrored too. With the bed continued as it is (a slope cut by a wall), still water
    by the wall is not in balance (measured on enet-grilli cut at x = 3 m on its 15 degree
    slope: 0.03-0.05 m/s next to the wall after settling). Inside the domain the table is
    unchanged; bed_at_points and the outputs use the original bed.
    """
    lo, hi = float(domain_x[0]), float(domain_x[1])
    inner_x = np.concatenate([[lo], bed_x[(bed_x > lo) & (bed_x < hi)], [hi]])
    inner_z = np.interp(inner_x, bed_x, bed_z)
    xs, zs = [inner_x], [inner_z]
    if wall_lo:
        xs.insert(0, (2 * lo - inner_x)[::-1][:-1])
        zs.insert(0, inner_z[::-1][:-1])
    if wall_hi:
        xs.append((2 * hi - inner_x)[::-1][1:])
        zs.append(inner_z[::-1][1:])
    if not wall_lo and bed_x[0] < lo:  # open end: the scenario's own bed beyond it
        keep = bed_x < lo
        xs.insert(0, bed_x[keep])
        zs.insert(0, bed_z[keep])
    if not wall_hi and bed_x[-1] > hi:
        keep = bed_x > hi
        xs.append(bed_x[keep])
        zs.append(bed_z[keep])
    return np.concatenate(xs), np.concatenate(zs)


def bed_mode(bed: tuple) -> int:
    """How the static bed acts (integrator2d.F_BED): a bed of one level is flat (no force at
    all), any other table bed is kernel-smoothed exactly, any other grid bed through the
    tables of its kernel-smoothed bed (BED_GRID_SMOOTHED). BED_POINT, a grid bed's point
    gradient, is not chosen: it is kept for comparison (set run.flags[F_BED] by hand)."""
    kind, bz, gz = bed[0], bed[2], bed[5]
    if kind == TABLE:
        return ig.BED_FLAT if np.all(bz == bz[0]) else ig.BED_SMOOTHED
    return ig.BED_FLAT if np.all(gz == gz.flat[0]) else ig.BED_GRID_SMOOTHED


def _args(run: Run2D):
    kind, bx, bz, gx, gy, gz, moments, levels, coef = run.bed
    return (run.config, run.flags, kind, bx, bz, gx, gy, gz, moments, levels, coef, run.slides,
            run.slides_y, run.slide_nodes, run.motion_t, run.motion_s, run.slide_buf,
            run.boxes, run.bp, run.box_bed)


def _fail(run: Run2D, status: int, bad: int):
    pid = int(run.ids[0, bad]) if 0 <= bad < run.n else -1
    pos = float(run.state[ig.X, bad]) if 0 <= bad < run.n else None
    what = ig.STATUS.get(status, f"status {status}")
    if 0 <= bad < run.n:
        what += f" (particle at x = {run.state[ig.X, bad]:.6g} m, y = {run.state[ig.Y, bad]:.6g} m)"
    raise SimulationError(what, run.t, run.steps, pid, pos)


def accelerations(run: Run2D) -> None:
    """Depth solve and accelerations at the current state (raises on an invalid state)."""
    status, bad, run.ext_f, run.ext_i = ig.evaluate(run.state, run.n, *_args(run), run.t,
                                                    run.ext_f, run.ext_i, run.stats, run.force)
    if status != 0:
        _fail(run, status, bad)


def advance(run: Run2D, t_end: float, mode: int = ig.LAND, dt_next: float = 0.0) -> float:
    """Step the run to t_end (raises SimulationError on an invalid state). ``mode``: what the
    step that would pass t_end does (tews.core.integrator2d.advance_2d): LAND shortens it to
    end there, SHORT stops before it, PASS takes it and stops after it. ``dt_next``: the CFL
    step of the state in hand if known (what the last call returned, the state untouched
    since), else 0. Returns the CFL step of the state reached."""
    t, n, steps, status, bad, run.ext_f, run.ext_i, dt_next = ig.advance_2d(
        run.state, run.ids, run.n, *_args(run), run.t, t_end, run.ext_f, run.ext_i, run.stats,
        run.force, run.impulse, run.runup_lines, run.d_wet, run.runup_slot, run.runup_extremes,
        mode, dt_next)
    run.t, run.n = t, n
    run.steps += steps
    if status != 0:
        _fail(run, status, bad)
    return dt_next


# settled: largest speed below SETTLED_SPEED sqrt(g d_max) (and with FIRE the largest
# acceleration below SETTLED_ACCELERATION g). A settle that stops short of it (step cap, or
# stalled: STALL_CHUNKS chunks without halving the smallest residual before them) keeps its
# state if below KEEP_SPEED and KEEP_ACCELERATION, else the laid state is restored. Measured
# with damping at spacing 0.04 m: enet-grilli without its slide stopped at 3.4e-6 m/s (9e-7
# sqrt(g d_max)) after 3000 steps, kept; with its still slide it stalled at 0.017 m/s,
# restored.
SETTLED_SPEED = 1e-7
SETTLED_ACCELERATION = 1e-8  # of g, with FIRE (it zeroes the velocities at times)
KEEP_SPEED = 1e-4
KEEP_ACCELERATION = 1e-5  # of g
STALL_CHUNKS = 10


def settle_2d(run: Run2D, max_steps: int = 3000, chunk: int = 100, method: str = "fire",
              alpha: float = 0.1, damping: float = 0.05) -> dict:
    """Settle still water into the discrete equilibrium before t = 0 (the 1D settle,
    tews.simulation.settle, in 2D).

    The lattice of tews.setup2d reproduces the laid depth by summation, but over an uneven
    bed it is not exactly the equilibrium of the discrete equations: with the smoothed bed
    (tews.core.integrator2d.bed_forces) the pressure weight (1 + 2 beta) / alpha is 1 + beta
    rather than 1 at the laid state, a residual of about beta g |grad zbar| (measured 0.12
    m/s^2 on the flanks of a 0.2 m Gaussian ridge at spacing 0.05 m, 1 % of the bed force).
    Steps with slides held at their start remove it, relaxed by ``method``:

    - ``"fire"`` (the default): FIRE (tews.core.integrator2d.fire_velocities, mixing alpha
      starting at ``alpha``): the velocities are turned toward the force and zeroed when the
      power turns negative. Over a 2D bed (not uniform in y) the last of the residual goes
      into vortical rearrangements of the lattice that cost almost no energy; damping makes
      them crawl (measured on a 0.2 m 2D Gaussian bump, spacing 0.05 m, quintic 1.3: largest
      speed 1.4e-6 m/s after 3000 steps of damping 0.05 in mid-basin, 1.1e-5 m/s where the
      bump meets a wall, never converged), FIRE converges in about 2000 steps;
    - ``"damped"``: v <- (1 - damping) v after each step (the 1D settle's way).

    Then t, the step count, the statistics and the velocities are reset. Converged when the
    largest speed is below SETTLED_SPEED sqrt(g d_max) and, with FIRE, the largest
    acceleration below SETTLED_ACCELERATION g (FIRE zeroes the velocities now and then: the
    speed alone could stop it anywhere; under damping the speed is the acceleration times
    dt / damping). It also stops after ``max_steps`` or when stalled (STALL_CHUNKS chunks
    without halving the smallest residual), keeping its state below KEEP_SPEED and
    KEEP_ACCELERATION, else restoring the laid state; the result says ``settle_converged``
    (0 or 1) and ``settle_final_speed_m_s``; a FIRE step that leaves the state invalid also
    restores it (``settle_failure`` says why; with damping such an error is raised, as
    before). Only for still water (tews.simulation.is_still_water) with ``numerics.settle``.

    Measured (spacing 0.05 m, quintic 1.3, 3000 steps at most): FIRE converged where damping
    did too (the table lakes of tests/tews/test_2d_lake_at_rest.py, in 300-500 steps instead
    of 500-2200) and where damping did not (the 2D grid bumps of tests/tews/test_2d_grid_bed.py
    in about 2000 steps; a plane beach 1:6.7 with its shoreline, table or grid, in 500-600).
    Neither converges on: a square lattice that is unstable for the scenario's kernel and
    h_factor (wendland 1.3: it drifts toward another arrangement); enet-grilli at 0.04 m
    with quintic 1.3 (damping left 0.017 m/s, FIRE 0.15 m/s); a small 2D bump on that beach
    (damping 5e-4 m/s at the bump, creeping; FIRE ran the shoreline's thin columns to 0.1-0.3
    m/s). The laid state is then the start either way.
    """
    if method not in ("fire", "damped"):
        raise ValueError(f"settle_2d: method must be 'fire' or 'damped', not {method!r}")
    t0 = time.perf_counter()
    g = float(run.config[ig.C_G])
    if np.hypot(run.state[ig.AX, :run.n], run.state[ig.AY, :run.n]).max() < 1e-10 * g:
        # at rest already (a flat bed without structures: the lattice is normalised for it)
        return {"settle_steps": 0, "settle_time_s": time.perf_counter() - t0,
                "settle_final_speed": 0.0, "settle_final_acceleration": 0.0,
                "settle_converged": True, "settle_failure": ""}
    laid = run.state[:, :run.n].copy(), run.ids[:, :run.n].copy(), run.n
    volume0 = float(run.state[ig.VOL, :run.n].sum())
    slides, run.slides = run.slides, held_slides(run.slides, run.motion_t)
    if method == "fire":
        run.config[ig.C_FIRE] = alpha
        run.config[ig.C_FIRE_ALPHA] = alpha
        run.config[ig.C_FIRE_POS] = 0.0
    else:
        run.config[ig.C_DAMP] = damping
    speed_scale = math.sqrt(g * float(run.state[ig.DEPTH, :run.n].max()))
    steps = 0
    dt_probe = run.config[ig.C_DT] if run.config[ig.C_DT] > 0 else ig.cfl_step_2d(
        run.state, run.n, g, run.config[ig.C_CFL])
    speed = acc = float("inf")

    def below(v_frac, a_frac):  # FIRE zeroes the velocities at times: speed alone says little
        return speed < v_frac * speed_scale and (method != "fire" or acc < a_frac * g)

    history = []  # the residual after each chunk: acceleration with FIRE, else speed

    failure = ""
    try:
        while steps < max_steps:
            try:
                advance(run, run.t + chunk * dt_probe)
            except SimulationError as exc:
                if method != "fire":
                    raise
                # FIRE's nearly undamped motion can run a shoreline away where damping held
                # it: give up on settling, not on the run (the laid state is restored below)
                failure = exc.what
                break
            steps = run.steps
            s = run.state
            speed = float(np.hypot(s[ig.U, :run.n], s[ig.V, :run.n]).max())
            acc = float(np.hypot(s[ig.AX, :run.n], s[ig.AY, :run.n]).max())
            history.append(acc if method == "fire" else speed)
            if below(SETTLED_SPEED, SETTLED_ACCELERATION):
                break
            if (len(history) > STALL_CHUNKS
                    and min(history[-STALL_CHUNKS:]) > 0.5 * min(history[:-STALL_CHUNKS])):
                break
    finally:
        run.slides = slides
        run.config[[ig.C_DAMP, ig.C_FIRE, ig.C_FIRE_ALPHA, ig.C_FIRE_POS]] = 0.0
    converged = not failure and below(SETTLED_SPEED, SETTLED_ACCELERATION)
    kept = not failure and below(KEEP_SPEED, KEEP_ACCELERATION)
    if not kept:
        # no equilibrium near (an unstable lattice, a still slide): the laid state is the
        # better start (measured on enet-grilli with the former slide force: the unfinished
        # settle's state doubled the g1 error), so go back to it and say so
        state, ids, n = laid
        run.n = n
        run.state[:, :n] = state
        run.ids[:, :n] = ids
    run.state[ig.U, :run.n] = 0.0
    run.state[ig.V, :run.n] = 0.0
    run.t = 0.0
    run.steps = 0
    run.stats[:] = 0.0
    run.stats[ig.S_MIN_DEPTH] = np.inf
    run.impulse[:] = 0.0
    run.runup_extremes[:] = np.nan
    accelerations(run)
    return {"settle_steps": int(steps), "settle_time_s": time.perf_counter() - t0,
            "settle_final_speed": speed, "settle_final_acceleration": acc,
            "settle_converged": converged, "settle_kept": kept, "settle_failure": failure,
            "settle_outflow_kg": settle_outflow(volume0, float(run.state[ig.VOL, :run.n].sum()),
                                                run.config[ig.C_RHO])}


def nudge(run: Run2D, speed: float, seed: int = 1) -> None:
    """Give every column a random velocity, each component normal with standard deviation
    ``speed`` (generator ``seed``), and recompute the accelerations: the perturbation of the
    still-water stability checks (a structure's convex corners, a settled shoreline:
    docs/validation.md, benchmarks/shoreline_stability.py)."""
    n = run.n
    rng = np.random.default_rng(seed)
    run.state[ig.U, :n] = speed * rng.standard_normal(n)
    run.state[ig.V, :n] = speed * rng.standard_normal(n)
    accelerations(run)


def rest_drift(run: Run2D, t_end: float, every: float = 1.0) -> tuple[float, float]:
    """(largest particle speed sampled every ``every`` s, largest surface change) from now to
    ``t_end``: how far still water strays from rest (the lake-at-rest checks)."""
    eta0 = surface(run).copy()
    vmax = 0.0
    t = run.t
    while t < t_end - 1e-12:
        t = min(t + every, t_end)
        advance(run, t)
        n = run.n
        vmax = max(vmax, float(np.hypot(run.state[ig.U, :n], run.state[ig.V, :n]).max()))
    return vmax, float(np.abs(surface(run) - eta0).max())


def _update_slide_buf(run: Run2D) -> None:
    if run.slides.shape[0]:
        slide_state(run.slides, run.motion_t, run.motion_s, run.bed[1], run.bed[2], run.t,
                    run.slide_buf)


def bed_at_points(run: Run2D, x, y) -> np.ndarray:
    """z_b(x, y, t) at points (static bed plus slides at the run's time)."""
    x = np.ascontiguousarray(x, dtype=np.float64).ravel()
    y = np.ascontiguousarray(y, dtype=np.float64).ravel()
    kind, bx, bz, gx, gy, gz = run.bed[:6]
    z, dummy_x, dummy_y = np.empty(x.size), np.empty(x.size), np.empty(x.size)
    bed_fields_2d(kind, bx, bz, gx, gy, gz, x, y, x.size, z, dummy_x, dummy_y, 0.0, True)
    if run.slides.shape[0]:
        _update_slide_buf(run)
        add_slide_rises_2d(run.slide_buf, run.slides_y, x, y, x.size, z)
    return z


def column_bed(run: Run2D) -> np.ndarray:
    """The bed under each column as the surface and the energy count it.

    Over an uneven grid bed (BED_GRID_SMOOTHED) the model's bed, the kernel-smoothed zbar(x_i,
    y_i, h_i) the column feels (tews.core.gridbed2d). The depth is a kernel average: for
    water of true depth D = level - z_b, d_i ~ level - zbar_i (the laid lattice reads zbar + d
    = level to 4e-5 m over a 0.2 m bump at spacing 0.05 m), while z_b + d shows the
    smoothing's offset z_b - zbar as a standing dip or bump at every bend of the bed (-2.8 mm
    at the conical island's toe at spacing 0.1 m, 10 % of the incident crest at gauge g6; it
    grows with h). The settled equilibrium is not quite level in either reading: over the
    bump's top zbar + d = -3.4 mm, z_b + d = +4.9 mm (the pressure weights' beta terms).
    The same for an uneven table bed (BED_SMOOTHED, exactly: tews.core.bed.smoothed_bed with
    the marginal moments). Slides add their point rise; a flat bed is its level. Run-up
    (TransectWriter) stays on the point bed: it is where the water's edge is on the bed.
    """
    if run.zb_held is not None:
        return run.zb_held
    s, n = run.state, run.n
    mode = run.flags[ig.F_BED]
    if mode == ig.BED_GRID_SMOOTHED:
        out = np.empty((4, n))
        grid_bed_at(run.bed[7], run.bed[8], s[ig.X, :n].copy(), s[ig.Y, :n].copy(),
                    s[ig.H, :n].copy(), out)
        zb = out[0]
    elif mode == ig.BED_SMOOTHED:
        zb = np.empty(n)
        smoothed_bed(run.bed[1], run.bed[2], s[ig.X, :n].copy(), s[ig.H, :n].copy(), n, zb,
                     np.empty(0), np.empty(0), run.bed[6], 3.0 if run.kernel_id == 0 else 2.0)
    else:
        return bed_at_points(run, s[ig.X, :n], s[ig.Y, :n])
    if run.box_bed.shape[0]:  # the bed mirrored into the boxes, smoothed as the step feels it
        box_bed_rise_2d(run.kernel_id, run.box_bed, s[ig.X, :n].copy(),
                        s[ig.Y, :n].copy(), s[ig.H, :n].copy(), n, zb)
    if run.slides.shape[0]:  # slides: their point rise, as bed_at_points adds it
        _update_slide_buf(run)
        add_slide_rises_2d(run.slide_buf, run.slides_y, s[ig.X, :n].copy(),
                           s[ig.Y, :n].copy(), n, zb)
    return zb


def surface(run: Run2D) -> np.ndarray:
    """eta_i = zb_i + d_i of each column, zb_i from ``column_bed``."""
    return column_bed(run) + run.state[ig.DEPTH, :run.n]


def sample(run: Run2D, x, y) -> np.ndarray:
    """rows (eta, depth, u, v, area) of the current state at points (NaN where dry); eta is
    the Shepard average of the columns' zb_j + d_j (zb_j from ``column_bed``).

    The particles' wall images (those of tews.boundaries.walls.build_images, the same the
    dynamics uses) take part, as mirrors of the points (tews.outputs.sample2d.
    sample_walled_2d), so a point on or near a side has its full kernel support: without them
    the Shepard area at a wall is about 1/2 and a gauge on a wall (or on a symmetry plane)
    reads dry. Mirroring the points instead of building the images made a one-gauge sample of
    the dam break on the column 136 -> 38 us (equal to 1e-15).
    """
    x = np.ascontiguousarray(x, dtype=np.float64).ravel()
    y = np.ascontiguousarray(y, dtype=np.float64).ravel()
    s, n = run.state, run.n
    is_wall = np.ones(4, dtype=np.int64)  # images on every side (open sides copy, see walls)
    for k, side in enumerate((ig.F_WALL_XLO, ig.F_WALL_XHI, ig.F_WALL_YLO, ig.F_WALL_YHI)):
        is_wall[k] = run.flags[side]
    out = np.empty((5, x.size))
    sample_walled_2d(run.kernel_id, x, y, s[ig.X], s[ig.Y], s[ig.VOL], s[ig.DEPTH], s[ig.H],
                     s[ig.U], s[ig.V], column_bed(run), n,
                     run.config[ig.C_XLO:ig.C_YHI + 1].copy(), is_wall, run.d_wet, out)
    return out


def energy(run: Run2D):
    """(mass, kinetic, potential, momentum x, momentum y), the bed from ``column_bed`` (over a
    grid bed the energy the dynamics conserves)."""
    s, n = run.state, run.n
    return ig.energy_2d(s, n, run.config[ig.C_G], column_bed(run), run.config[ig.C_RHO])


# ------------------------------------------------------------------------- output writers
# Each writer: sample(run), the record of the state in hand; blend(a, b, w), the record at
# t_a + w (t_b - t_a) from the records a, b of two states (dense output, _loop_2d); put(k, r),
# r stored as output k.
class GaugeWriter2D:
    def __init__(self, run: Run2D, n_times: int):
        gauges = run.scenario.outputs.gauges
        self.names = [g.name for g in gauges]
        self.x = np.array([g.x for g in gauges], dtype=np.float64)
        self.y = np.array([g.y for g in gauges], dtype=np.float64)
        self.data = np.full((4, len(gauges), n_times), np.nan)

    def sample(self, run: Run2D) -> np.ndarray:
        return sample(run, self.x, self.y)[:4]

    blend = staticmethod(lerp_outputs)

    def put(self, k: int, value: np.ndarray) -> None:
        self.data[:, :, k] = value

    def dataset(self) -> dict:
        dims = ("gauge", "time")
        e, d, u, v = self.data
        return {
            "eta": (dims, e, {"units": "m", "standard_name": "sea_surface_height_above_mean_sea_level",
                              "long_name": "free-surface elevation at gauge"}),
            "depth": (dims, d, {"units": "m", "standard_name": "sea_floor_depth_below_sea_surface",
                                "long_name": "water depth at gauge (NaN where dry)"}),
            "u": (dims, u, {"units": "m s-1", "standard_name": "sea_water_x_velocity",
                            "long_name": "depth-averaged x velocity at gauge"}),
            "v": (dims, v, {"units": "m s-1", "standard_name": "sea_water_y_velocity",
                            "long_name": "depth-averaged y velocity at gauge"}),
        }


class TransectWriter:
    """Shoreline and run-up along each named transect, the 1D definition (tews.outputs.runup)
    applied along the line.

    The particles within a band of half-width ``numerics.spacing`` around the segment are
    projected on it; the most landward one (largest distance from the first, seaward point;
    ties to the smaller original index) whose depth exceeds d_wet is the shoreline column
    (tews.outputs.runup2d.shoreline_columns_2d). Its surface R = z_b + d is the run-up, and the
    shoreline is where the bed along the transect (sampled every spacing / 4) first reaches R
    landward of the column. At rest on a plane beach this is the still shoreline (R = 0) with
    no offset of half a particle spacing. NaN when no wet particle is in the band.

    ``runup`` and the shoreline are series at the output times; ``max_runup`` and
    ``min_runup`` are the extremes over every step of the run (the step loop folds each step's
    run-up into run.runup_extremes, tews.outputs.runup2d.track_runup_2d), the lab's highest water
    line, which a series sampled every 0.04 s misses when a run-up tongue is shorter-lived.
    """

    def __init__(self, run: Run2D, n_times: int):
        tr = run.scenario.outputs.transects
        self.names = [t.name for t in tr]
        step = 0.25 * run.scenario.numerics.spacing
        self.lines = []
        for x0, y0, ex, ey, length, _ in run.runup_lines:
            m = max(int(math.ceil(length / step)), 2) + 1
            f = np.linspace(0.0, length, m)
            px, py = x0 + f * ex, y0 + f * ey
            self.lines.append((f, px, py, bed_at_points(run, px, py)))
        self.sx = np.full((len(tr), n_times), np.nan)
        self.sy = np.full_like(self.sx, np.nan)
        self.z = np.full_like(self.sx, np.nan)

    def sample(self, run: Run2D) -> np.ndarray:
        """rows (shoreline x, shoreline y, run-up) per transect at the current state."""
        out = np.full((3, len(self.lines)), np.nan)
        s, n = run.state, run.n
        x, y, d = s[ig.X, :n], s[ig.Y, :n], s[ig.DEPTH, :n]
        column = np.empty(len(self.lines), dtype=np.int64)
        runup2d.shoreline_columns_2d(x, y, d, run.ids[0], n, run.runup_lines, run.d_wet, column)
        moving_bed = run.slides.shape[0] > 0
        kind, bx, bz, gx, gy, gz = run.bed[:6]
        for j, (f, px, py, zb_line) in enumerate(self.lines):
            i = int(column[j])
            if i < 0:
                continue
            r = runup2d.column_runup_2d(x, y, d, i, kind, bx, bz, gx, gy, gz, run.slide_buf,
                                        run.slides_y)
            if moving_bed:
                zb_line = bed_at_points(run, px, py)
            x0, y0, ex, ey = run.runup_lines[j, :4]
            along = (x[i] - x0) * ex + (y[i] - y0) * ey
            beyond = (f > along) & (zb_line >= r)
            q = int(np.argmax(beyond)) if beyond.any() else -1
            out[:, j] = px[q], py[q], r
        return out

    blend = staticmethod(lerp_outputs)

    def put(self, k: int, value: np.ndarray) -> None:
        self.sx[:, k], self.sy[:, k], self.z[:, k] = value

    def dataset(self, extremes: np.ndarray) -> dict:
        """``extremes``: the run's runup_extremes, every step's end (so every output but the
        one at t = 0, hence fmax/fmin with the series')."""
        dims = ("transect", "time")
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows: never wet
            highest = np.fmax(np.nanmax(self.z, axis=1), extremes[:, 0])
            lowest = np.fmin(np.nanmin(self.z, axis=1), extremes[:, 1])
        return {
            "shoreline_x": (dims, self.sx, {"units": "m", "long_name": "shoreline x along transect (where the bed reaches the run-up)"}),
            "shoreline_y": (dims, self.sy, {"units": "m", "long_name": "shoreline y along transect"}),
            "runup": (dims, self.z, {"units": "m", "long_name": "shoreline elevation (run-up) along transect"}),
            "max_runup": (("transect",), highest, {"units": "m", "long_name": "maximum run-up along transect (over every step)"}),
            "min_runup": (("transect",), lowest, {"units": "m", "long_name": "maximum run-down along transect (over every step)"}),
        }


class MaximaWriter:
    """Maxima over the output times of eta, depth and speed on the scenario's regular grid."""

    def __init__(self, run: Run2D):
        mg = run.scenario.outputs.maxima
        nx = max(int(round((mg.x[1] - mg.x[0]) / mg.spacing)), 1) + 1
        ny = max(int(round((mg.y[1] - mg.y[0]) / mg.spacing)), 1) + 1
        self.gx = np.linspace(mg.x[0], mg.x[1], nx)
        self.gy = np.linspace(mg.y[0], mg.y[1], ny)
        X, Y = np.meshgrid(self.gx, self.gy)
        self.qx, self.qy = X.ravel(), Y.ravel()
        self.max = np.full((3, ny * nx), -np.inf)

    def sample(self, run: Run2D) -> np.ndarray:
        out = sample(run, self.qx, self.qy)
        return np.stack((out[0], out[1], np.hypot(out[2], out[3])))

    # between two steps: the larger of the two states' fields (NaN where dry in both), not an
    # interpolation (a maximum is the largest state seen)
    blend = staticmethod(lambda a, b, w: np.fmax(a, b))

    def put(self, k: int, value: np.ndarray) -> None:
        ok = np.isfinite(value)
        self.max[ok] = np.maximum(self.max[ok], value[ok])

    def dataset(self) -> dict:
        m = np.where(np.isfinite(self.max), self.max, np.nan).reshape(3, self.gy.size, self.gx.size)
        dims = ("y", "x")
        return {
            "max_eta": (dims, m[0], {"units": "m", "long_name": "maximum free-surface elevation over the run (NaN: never wet)"}),
            "max_depth": (dims, m[1], {"units": "m", "long_name": "maximum water depth over the run"}),
            "max_speed": (dims, m[2], {"units": "m s-1", "long_name": "maximum depth-averaged speed over the run"}),
        }


class ForceWriter:
    """Interval-mean force on each structure (see the module docstring)."""

    def __init__(self, run: Run2D, n_times: int):
        self.names = [s.name for s in run.scenario.structures]
        ns = len(self.names)
        self.f = np.full((2, ns, n_times), np.nan)
        self.last_t = 0.0
        self.last_imp = np.zeros((ns, 2))

    def sample(self, run: Run2D) -> tuple:
        """(t, impulse, force) of the current state."""
        ns = len(self.names)
        return run.t, run.impulse[:ns].copy(), run.force[:ns].copy()

    @staticmethod
    def blend(a: tuple, b: tuple, w: float) -> tuple:
        """The impulse at t_a + w (t_b - t_a), the step's trapezoid rule cut there: the
        integral of the force interpolated linearly over the step (whose full trapezoid is
        b's impulse: the interval means add up to the impulse exactly)."""
        (ta, ia, fa), (tb, _, fb) = a, b
        tau = w * (tb - ta)
        f = fa + w * (fb - fa)
        return ta + tau, ia + 0.5 * tau * (fa + f), f

    def put(self, k: int, value: tuple) -> None:
        t, impulse, force = value
        if k == 0 or t <= self.last_t:
            self.f[:, :, k] = force.T
        else:
            self.f[:, :, k] = ((impulse - self.last_imp) / (t - self.last_t)).T
        self.last_t = t
        self.last_imp = impulse

    def dataset(self) -> dict:
        dims = ("structure", "time")
        return {
            "force_x": (dims, self.f[0], {"units": "N", "long_name": "x force of the water on the structure (mean over the output interval)"}),
            "force_y": (dims, self.f[1], {"units": "N", "long_name": "y force of the water on the structure (mean over the output interval)"}),
        }


SNAPSHOT_FIELDS = ("x", "y", "depth", "eta", "u", "v")


class SnapshotWriter2D(dense.ParticleRecords):
    FIELDS = SNAPSHOT_FIELDS

    def __init__(self, run: Run2D, times: list[float]):
        self.times = sorted(times)
        shape = (len(self.times), run.n0)
        self.fields = {k: np.full(shape, np.nan) for k in SNAPSHOT_FIELDS}

    def sample(self, run: Run2D) -> np.ndarray:
        """rows x, y, depth, eta, u, v by original particle index (NaN: left the domain)."""
        s, n = run.state, run.n
        return self.by_particle(run.ids[0, :n], run.n0,
                                (s[ig.X, :n], s[ig.Y, :n], s[ig.DEPTH, :n], surface(run),
                                 s[ig.U, :n], s[ig.V, :n]))

    def dataset(self) -> dict:
        dims = ("snapshot_time", "particle")
        f = self.fields
        meta = {"x": ("m", "particle x position"), "y": ("m", "particle y position"),
                "depth": ("m", "particle water depth"), "eta": ("m", "particle free-surface elevation"),
                "u": ("m s-1", "particle x velocity"), "v": ("m s-1", "particle y velocity")}
        return {f"particle_{k}": (dims, f[k], {"units": u, "long_name": ln})
                for k, (u, ln) in meta.items()}


def _compile_once(scenario: Scenario | None = None) -> float:
    """Compile (or load from the Numba cache) the 2D kernels with a tiny run; for a scenario
    over a grid bed, the grid bed's too, with a tiny run over one (its tables' kernels: 0.5 s
    the first time in a process, which its first run's setup took before, outside
    ``compile_time_s``). Returns the seconds this call spent."""
    seconds = 0.0
    if not _COMPILED["done"]:
        t0 = time.perf_counter()
        _run(load_scenario(warmup_scenario_2d()))
        _COMPILED["done"] = True
        _COMPILED["seconds"] = seconds = time.perf_counter() - t0
    if scenario is not None and scenario.bed.kind == "grid" and not _COMPILED.get("grid"):
        t0 = time.perf_counter()
        warm = warmup_scenario_2d()
        warm["bed"] = {"kind": "grid", "x": [0.0, 0.5, 1.0], "y": [0.0, 0.5],
                       "z": [[-0.1, -0.05, 0.0], [-0.1, -0.05, 0.02]]}
        _run(load_scenario(warm))
        _COMPILED["grid"] = True
        seconds += time.perf_counter() - t0
    return seconds


def warmup_scenario_2d() -> dict:
    """A tiny 2D scenario through every compiled path (walls, open side, structure, friction,
    correction, gauges, transect, maxima, snapshots)."""
    return {
        "name": "warmup-2d", "dim": 2,
        "domain": {"x": [0.0, 1.0], "y": [0.0, 0.5]},
        "bed": {"kind": "slope", "x0": 0.6, "z0": 0.0, "slope_deg": 10.0, "z_min": -0.1},
        "water": {"level": 0.0, "regions": [{"x": [0.0, 0.3], "y": [0.0, 0.5], "level": 0.05}]},
        "walls": {"x_min": "wall", "x_max": "open", "y_min": "wall", "y_max": "wall"},
        "structures": [{"name": "S", "x": [0.4, 0.45], "y": [0.2, 0.3]}],
        "physics": {"manning": 0.01},
        "numerics": {"spacing": 0.05, "gradient_correction": True, "kernel": "johnson"},
        "duration": 0.02,
        "outputs": {"gauges": [{"name": "G", "x": 0.2, "y": 0.25}], "gauge_dt": 0.01,
                    "snapshots_at": [0.02],
                    "transects": [{"name": "T", "x": [0.9, 0.2], "y": [0.25, 0.25]}],
                    "maxima": {"x": [0.0, 1.0], "y": [0.0, 0.5], "spacing": 0.1}},
    }


def simulate_2d(scenario: Scenario | dict | str, progress=None,
                checkpoint_every: float | None = None, checkpoint_dir=None):
    """Run a 2D scenario: (Dataset, final Run2D); raises SimulationError if it goes unstable.

    Checkpoints as in 1D (tews.checkpoint): ``checkpoint_every`` (simulated seconds) writes one
    at the first output stop at or after each multiple, into ``checkpoint_dir``;
    ``resume_2d(path)`` (or ``tews run --resume``) carries it on to the same, bitwise, result.
    A run that goes unstable writes its last good state as a checkpoint and names it in the
    SimulationError (``checkpoint_dir``, else $TMPDIR/tews-checkpoints).
    """
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    warn_lattice(scenario)
    compile_s = _compile_once(scenario)
    return _run(scenario, progress, compile_seconds=compile_s,
                checkpoint_every=checkpoint_every, checkpoint_dir=checkpoint_dir)


def corner_alpha(scenario: Scenario) -> float:
    """The viscosity's alpha round the structures' convex corners: physics.viscosity.corner_alpha
    as given, else tews.lattice.CORNER_ALPHA where the kernel and h_factor need it
    (tews.lattice.convex_corners_need_viscosity), else the bulk's alpha; 0 without viscosity."""
    visc = scenario.physics.viscosity
    if visc is None:
        return 0.0
    if visc.corner_alpha is not None:
        return visc.corner_alpha
    num = scenario.numerics
    if convex_corners_need_viscosity(num.kernel, num.h_factor):
        return max(CORNER_ALPHA, visc.alpha)
    return visc.alpha


def lattice_message(scenario: Scenario) -> str | None:
    """What to tell the user when the scenario's (kernel, h_factor) leaves the square lattice of
    still water unstable (None when it is stable)."""
    num = scenario.numerics
    if square_lattice_stable(num.kernel, num.h_factor):
        return None
    windows = ", ".join(f"{a:g}-{b:g}" for a, b in SQUARE_LATTICE_STABLE[num.kernel])
    return (f"kernel {num.kernel} with h_factor {num.h_factor:g}: the square lattice of still "
            f"water is linearly unstable in 2D (round-off in still water grows exponentially "
            f"into spurious currents of 0.06-0.2 m/s); stable "
            f"h_factor windows for {num.kernel}: {windows} (docs/scenario.md, \"Still water on "
            f"the square lattice\"); the result records lattice_stable = 0")


def warn_lattice(scenario: Scenario) -> None:
    """A RuntimeWarning when ``lattice_message`` has something to say (pointed at the caller of
    tews.simulation.simulate / resume, the usual way in)."""
    msg = lattice_message(scenario)
    if msg is not None:
        warnings.warn(msg, RuntimeWarning, stacklevel=4)


WARN_BOXES = 5  # the structures a layout warning names at most (the worst first)


def _run(scenario: Scenario, progress=None, compile_seconds: float = 0.0,
         checkpoint_every: float | None = None, checkpoint_dir=None, resume_from=None):
    for note in check_transects(scenario):  # raises for a transect drawn land to sea
        warnings.warn(note, RuntimeWarning, stacklevel=3)
    run = build_run_2d(scenario)
    faces = run.extra["structure_faces"]
    off = sorted((r for r in faces if r["offset"] > FACE_OFFSET_TOLERANCE),
                 key=lambda r: -r["offset"])
    if off:
        # the farthest few: a harbour of 30 buildings made a warning of 3,000 characters
        fits = "; ".join(f"{r['name']}: {r['offset']:.2f} spacings off, on the cell edges at "
                         f"x {[round(v, 6) for v in r['x']]}, y {[round(v, 6) for v in r['y']]}"
                         for r in off[:WARN_BOXES])
        if len(off) > WARN_BOXES:
            fits += (f"; and {len(off) - WARN_BOXES} more boxes off, each listed by "
                     "tews.setup2d.structure_face_offsets")
        warnings.warn("structures: a face lies off where a wall's first row of water would "
                      "stand (half a cell): the lattice could not be fitted to it, because it "
                      "lies within half a spacing of another structure's face line or of a "
                      "domain side, and still water beside it starts out of balance and moves "
                      "(0.31 m/s in 0.1 m of water at 0.6 spacings, docs/scenario.md); move "
                      f"the face onto the lattice's cell edges or onto the other line ({fits}; "
                      "the result records structure_face_offset)", RuntimeWarning, stacklevel=3)
    thin = [r["name"] for r in faces if r.get("thin")]
    if thin:
        names = ", ".join(thin[:WARN_BOXES]) + (f" and {len(thin) - WARN_BOXES} more"
                                                if len(thin) > WARN_BOXES else "")
        warnings.warn(f"structures: {names} thinner than two of the cells beside "
                      "them: a face mirrors only the water within the box's thickness of it, so "
                      "water on one side only is not held (0.1 m against a wall one cell thick, "
                      "dry beyond: -39 % of the hydrostatic force, 0.17 m/s; two cells: "
                      "+0.01 %); make it two cells thick, or use a finer spacing",
                      RuntimeWarning, stacklevel=3)
    settled = {"settle_steps": 0, "settle_time_s": 0.0}
    if resume_from is None:  # on resume the checkpoint has the accelerations, force, stats
        accelerations(run)
        if scenario.numerics.settle and is_still_water(scenario):
            try:
                settled = settle_2d(run)
            except SimulationError as exc:
                raise SimulationError(f"{exc.what} (while settling the initial still water, "
                                      f"{exc.step} settling steps before t = 0)", 0.0, 0,
                                      exc.particle, exc.position) from None
    times = _output_times(scenario)
    outputs = scenario.outputs
    gauge_w = GaugeWriter2D(run, times.size) if outputs.gauges else None
    tr_w = TransectWriter(run, times.size) if outputs.transects else None
    max_w = MaximaWriter(run) if outputs.maxima is not None else None
    force_w = ForceWriter(run, times.size) if scenario.structures else None
    writers = [w for w in (gauge_w, tr_w, max_w, force_w) if w is not None]
    snap_w = SnapshotWriter2D(run, outputs.snapshots_at) if outputs.snapshots_at else None
    snap_times = snap_w.times if snap_w else []
    mass0, kin0, pot0, px0, py0 = energy(run)
    energy_series = np.full(times.size, np.nan)
    stops = set(times.tolist()) if writers or checkpoint_every else {float(scenario.duration), 0.0}
    stops.update(snap_times)
    stops = np.array(sorted(stops))
    record_index = {float(t): k for k, t in enumerate(times)}
    snap_index = {float(t): k for k, t in enumerate(snap_times)}
    lp = _Loop2D(scenario, run, {"gauges": gauge_w, "transects": tr_w, "maxima": max_w,
                                 "forces": force_w, "snapshots": snap_w},
                 energy_series, (mass0, kin0, pot0, px0, py0), stops)
    if resume_from is not None:
        _restore_loop(lp, *resume_from)
    _loop_2d(lp, writers, snap_w, record_index, snap_index, progress, checkpoint_every,
             checkpoint_dir)
    mass0, kin0, pot0, px0, py0 = lp.e0
    energy_series, loop_seconds = lp.energy_series, lp.loop_seconds
    mass1, kin1, pot1, px1, py1 = energy(run)
    data_vars, coords = {}, {}
    if writers:
        coords["time"] = ("time", times, {"units": "s", "standard_name": "time", "axis": "T"})
        data_vars["energy"] = (("time",), energy_series,
                               {"units": "J", "long_name": "total energy of the water (kinetic + potential)"})
    if gauge_w is not None:
        coords["gauge"] = ("gauge", np.array(gauge_w.names, dtype=object),
                           {"cf_role": "timeseries_id", "long_name": "gauge name"})
        coords["gauge_x"] = ("gauge", gauge_w.x, {"units": "m", "long_name": "gauge x position"})
        coords["gauge_y"] = ("gauge", gauge_w.y, {"units": "m", "long_name": "gauge y position"})
        data_vars.update(gauge_w.dataset())
    if tr_w is not None:
        coords["transect"] = ("transect", np.array(tr_w.names, dtype=object),
                              {"long_name": "run-up transect name"})
        data_vars.update(tr_w.dataset(run.runup_extremes))
    if max_w is not None:
        coords["x"] = ("x", max_w.gx, {"units": "m", "axis": "X", "long_name": "maxima grid x"})
        coords["y"] = ("y", max_w.gy, {"units": "m", "axis": "Y", "long_name": "maxima grid y"})
        data_vars.update(max_w.dataset())
    if force_w is not None:
        coords["structure"] = ("structure", np.array(force_w.names, dtype=object),
                               {"long_name": "structure name"})
        data_vars.update(force_w.dataset())
    if snap_w is not None:
        coords["snapshot_time"] = ("snapshot_time", np.array(snap_w.times, dtype=float), {"units": "s"})
        coords["particle"] = ("particle", np.arange(run.n0), {"long_name": "particle index"})
        data_vars.update(snap_w.dataset())
    stats = run.stats
    e0, e1 = kin0 + pot0, kin1 + pot1
    out_volume = float(stats[ig.S_OUT_VOL])
    attrs = {
        "Conventions": "CF-1.8",
        "title": f"tews SPH-NSWE result: {scenario.name}",
        "featureType": "timeSeries",
        "source": f"tews {tews.__version__} (SPH-NSWE, 2D)",
        "scenario": scenario.canonical_json(),
        "scenario_hash": scenario.content_hash(),
        "scenario_name": scenario.name,
        "tews_version": tews.__version__,
        "dim": 2,
        "n_particles": int(run.n0),
        "n_particles_final": int(run.n),
        "n_boundary_particles": int(run.extra["n_boundary_particles"]),
        "n_steps": int(run.steps),
        "wall_time_s": float(loop_seconds),
        "solver_threads": int(numba.get_num_threads()),
        "solver_thread_wait": tews.thread_wait_policy(),
        "compile_time_s": float(compile_seconds),
        "effects": json.dumps({k: v for k, v in scenario.effects.items()}, sort_keys=True),
        "effects_ran": ",".join(k for k, v in scenario.effects.items() if v),
        "kernel": scenario.numerics.kernel,
        "h_factor": float(scenario.numerics.h_factor),
        "structure_face_offset": float(max((r["offset"] for r in run.extra["structure_faces"]),
                                           default=0.0)),
        "lattice_stable": int(square_lattice_stable(scenario.numerics.kernel,
                                                    scenario.numerics.h_factor)),
        "corner_alpha": float(corner_alpha(scenario)),
        "mass_initial_kg": float(mass0),
        "mass_final_kg": float(mass1),
        "mass_outflow_kg": float(run.config[ig.C_RHO] * out_volume),
        "mass_relative_error": float(abs(mass1 + run.config[ig.C_RHO] * out_volume - mass0)
                                     / mass0),
        "energy_initial_J": float(e0),
        "energy_final_J": float(e1),
        "energy_relative_change": float((e1 - e0) / max(abs(e0), 1e-300)),
        "momentum_x_initial": float(px0), "momentum_y_initial": float(py0),
        "momentum_x_final": float(px1), "momentum_y_final": float(py1),
        "settle_steps": int(settled["settle_steps"]),
        "settle_time_s": float(settled["settle_time_s"]),
        "settle_converged": int(settled.get("settle_converged", True)),
        "settle_final_speed_m_s": float(settled.get("settle_final_speed", 0.0)),
        "settle_failure": str(settled.get("settle_failure", "")),
        "settle_kept": int(settled.get("settle_kept", True)),
        "settle_outflow_kg": float(settled.get("settle_outflow_kg", 0.0)),
        "wall_reflections": int(stats[ig.S_REFLECT]),
        "structure_reflections": int(stats[ig.S_STRUCT_REFLECT]),
        "newton_failures": int(stats[ig.S_NEWTON_FAIL]),
        "h_held_count": int(stats[ig.S_H_HELD]),
        "newton_mean_iterations": float(stats[ig.S_NEWTON_IT] / max(stats[ig.S_DEPTH_SOLVES], 1)),
        "min_depth_m": float(stats[ig.S_MIN_DEPTH]),
        "max_speed_m_s": float(stats[ig.S_MAX_SPEED]),
    }
    if lp.resumed_from:
        attrs["resumed_from"] = lp.resumed_from
    return xr.Dataset(data_vars=data_vars, coords=coords, attrs=attrs), run


# ------------------------------------------------------------------------- checkpoints
# What the step loop carries from one call of advance_2d to the next, besides the constants
# build_run_2d makes from the scenario: the particle state (positions, velocities, depth and h
# as the next depth solve's first guess, accelerations and depth rates of the last evaluation),
# the original indices (their order is the state's: the cell sort is redone from it at every
# evaluation, so it needs nothing saved), the statistics, the structures' force of the last
# evaluation (it opens the next step's impulse trapezoid) and their impulse. The extended arrays
# (ext_f, ext_i) are refilled before every use; only their capacity is kept, which changes no
# result. slide_buf is a function of t. A new array the loop carries must be listed here
# (tests/tews/test_2d_checkpoint.py checks that every other Run2D array ends a run unchanged).
RUN_ARRAYS_2D = ("state", "ids", "stats", "force", "impulse", "runup_extremes")
REBUILT_2D = ("ext_f", "ext_i", "slide_buf", "runup_slot")


@dataclass
class _Loop2D:
    """The 2D controller between output stops: what a checkpoint saves (tews.checkpoint).

    ``writers`` maps a fixed name to each output writer (None when not asked for); a writer's
    running state is saved generically (tews.checkpoint.object_arrays: its array, dict-of-array
    and number attributes).
    """

    scenario: Scenario
    run: Run2D
    writers: dict
    energy_series: np.ndarray
    e0: tuple  # (mass, kinetic, potential, momentum x, momentum y) at t = 0
    stops: np.ndarray
    k: int = 0  # index of the next stop
    loop_seconds: float = 0.0
    resumed_from: str = ""


def _good_state(run: Run2D) -> tuple:
    return (run.n, run.t, run.steps) + tuple(getattr(run, a).copy() for a in RUN_ARRAYS_2D)


def _restore_good(run: Run2D, good: tuple) -> None:
    run.n, run.t, run.steps = good[:3]
    for a, arr in zip(RUN_ARRAYS_2D, good[3:]):
        getattr(run, a)[...] = arr


def _observe(run: Run2D, observers: dict) -> dict:
    """Each observer's record of the state in hand, the bed under the columns computed once
    for all of them (Run2D.zb_held)."""
    if not observers:  # a stop that records nothing (a checkpoint's, the end of a bare run)
        return {}
    _update_slide_buf(run)
    run.zb_held = column_bed(run)
    try:
        return {name: w.sample(run) for name, w in observers.items()}
    finally:
        run.zb_held = None


class _Stepper2D:
    """What tews.outputs.dense.run_stops drives in 2D: advance_2d's steps, with the CFL step
    of the state in hand carried from call to call (advance_2d's ``dt_next``)."""

    def __init__(self, lp: _Loop2D, checkpoint_dir=None):
        self.lp, self.run, self.checkpoint_dir = lp, lp.run, checkpoint_dir
        self.carried = 0.0

    def advance(self, t_end: float, mode: int) -> None:
        """advance, its time added to the loop's (wall_time_s: the stepping alone, without
        the records)."""
        t0 = time.perf_counter()
        try:
            self.carried = advance(self.run, t_end, mode, self.carried)
        finally:
            self.lp.loop_seconds += time.perf_counter() - t0

    def next_step(self) -> float:
        """The fixed dt, or the CFL step the last call returned (the number advance_2d takes)."""
        fixed = float(self.run.config[ig.C_DT])
        return fixed if fixed > 0.0 else self.carried

    def observe(self, observers: dict) -> dict:
        return _observe(self.run, observers)

    def good(self) -> tuple:
        return _good_state(self.run)

    def restore(self, good: tuple) -> None:
        _restore_good(self.run, good)

    def checkpoint(self, tag: str):
        return save_checkpoint_2d(self.lp, self.checkpoint_dir, tag=tag)


def _loop_2d(lp: _Loop2D, writers, snap_w, record_index, snap_index, progress=None,
             checkpoint_every: float | None = None, checkpoint_dir=None) -> None:
    """Advance from stop lp.k to the end, recording outputs and taking checkpoints, with dense
    output (tews.outputs.dense: the outputs change neither the run nor its number of steps;
    the dam break on the column with gauges every 0.01 s: 994 steps, 1051 when a step landed
    on each output time)."""
    observers = {name: w for name, w in lp.writers.items() if w is not None and w in writers}
    if writers:
        observers["energy"] = dense.EnergySeries(lp.energy_series,
                                                 lambda run: sum(energy(run)[1:3]))
    if snap_w is not None:
        observers[dense.SNAPSHOTS] = snap_w
    dense.run_stops(lp, observers, record_index, snap_index, _Stepper2D(lp, checkpoint_dir),
                    progress, checkpoint_every)


def save_checkpoint_2d(lp: _Loop2D, directory=None, tag: str = ""):
    """Write the 2D loop's current state as a checkpoint (tews.checkpoint); returns its path."""
    from tews import checkpoint as ck

    run, sc = lp.run, lp.scenario
    arrays = {f"run.{a}": getattr(run, a) for a in RUN_ARRAYS_2D}
    arrays["energy_series"] = lp.energy_series
    arrays["stops"] = lp.stops
    scalars = {}
    for name, w in lp.writers.items():
        if w is not None:
            a, s = ck.object_arrays(w, f"w.{name}")
            arrays.update(a)
            scalars.update(s)
    meta = {"scenario": sc.canonical_json(), "scenario_hash": sc.content_hash(),
            "tews_version": tews.__version__, "dim": 2, "t": run.t, "steps": run.steps,
            "n": run.n, "k": lp.k, "e0": list(lp.e0), "loop_seconds": lp.loop_seconds,
            "ext_capacity": int(run.ext_f.shape[1]), "threads": int(numba.get_num_threads()),
            "writers": scalars}
    path = ck.checkpoint_path(directory, sc.name, meta["scenario_hash"], run.t, tag)
    ck.write(path, arrays, meta, ck.FORMAT_2D)
    if not tag:
        ck.write(ck.checkpoint_path(directory, sc.name, meta["scenario_hash"], None, "latest"),
                 arrays, meta, ck.FORMAT_2D)
    return path


def _restore_loop(lp: _Loop2D, path: str, arrays: dict, meta: dict) -> None:
    """Put a checkpoint's state into a loop freshly prepared for its scenario."""
    from tews import checkpoint as ck

    run = lp.run
    for a in RUN_ARRAYS_2D:
        cur, got = getattr(run, a), arrays.get(f"run.{a}")
        if got is None or got.shape != cur.shape or got.dtype != cur.dtype:
            raise ck.CheckpointError(f"{path}: run.{a} does not fit this scenario's "
                                     f"{cur.dtype}{cur.shape}")
        cur[...] = got
    run.n, run.t, run.steps = int(meta["n"]), float(meta["t"]), int(meta["steps"])
    cap = int(meta["ext_capacity"])
    if cap != run.ext_f.shape[1]:
        run.ext_f = np.zeros((ig.N_EXT_F, cap))
        run.ext_i = np.zeros((ig.N_EXT_I, cap), dtype=np.int64)
    for name, w in lp.writers.items():
        if w is not None:
            ck.restore_object(w, f"w.{name}", arrays, meta["writers"], path)
    if arrays["energy_series"].shape != lp.energy_series.shape:
        raise ck.CheckpointError(f"{path}: energy_series does not fit this scenario's")
    lp.energy_series[...] = arrays["energy_series"]
    lp.e0 = tuple(float(v) for v in meta["e0"])
    lp.stops = np.array(arrays["stops"], dtype=np.float64)  # those of the run that wrote it
    lp.k = int(meta["k"])
    lp.loop_seconds = float(meta["loop_seconds"])
    lp.resumed_from = str(path)
    threads = int(numba.get_num_threads())
    if meta.get("threads") not in (None, threads):
        warnings.warn(f"{path} was written with {meta['threads']} threads, resumed with "
                      f"{threads}: the result may differ from the uninterrupted run's at "
                      "round-off (bitwise equality is for the same thread count)",
                      RuntimeWarning, stacklevel=3)


def resume_2d(checkpoint, progress=None, checkpoint_every: float | None = None,
              checkpoint_dir=None):
    """Carry on a 2D run from a checkpoint file to its end: (Dataset, final Run2D), bitwise the
    result the run that wrote it would have given uninterrupted (same build, same thread
    count): gauges, transects, maxima, forces, snapshots, energy series and the run's
    statistics. Raises CheckpointError if the file is not a 2D checkpoint of a valid scenario.
    """
    from tews import checkpoint as ck

    arrays, meta = ck.read(checkpoint, ck.FORMAT_2D)
    scenario = load_scenario(meta["scenario"])
    if scenario.content_hash() != meta["scenario_hash"]:
        raise ck.CheckpointError(f"{checkpoint}: the scenario does not match its hash")
    warn_lattice(scenario)
    compile_s = _compile_once(scenario)
    return _run(scenario, progress, compile_seconds=compile_s, checkpoint_every=checkpoint_every,
                checkpoint_dir=checkpoint_dir, resume_from=(str(checkpoint), arrays, meta))

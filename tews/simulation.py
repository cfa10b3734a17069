"""The run: a scenario in, an xarray Dataset out (contract.md "Result").

    ds = run(load_scenario(...))

The run is split in three nouns, as in Clawpack: the initial ``State`` built from the scenario
(``tews.setup``), the jitted step loop (``tews.core.integrator.advance_1d``), and this
controller, which advances through the output times and lets each output writer (gauges,
run-up, snapshots, diagnostics) record what it was asked for, and nothing else. The outputs
do not shorten any step (tews.outputs.dense: a time inside a step is recorded from the step's
two ends), so they change neither the run nor its cost; an output kind the scenario does not
ask for has no writer and costs nothing.

``wall_time_s`` is the time-stepping loop alone (no compile, no output, no I/O);
``compile_time_s`` is the time spent compiling or loading the Numba cache in this process.
"""
from __future__ import annotations

import json
import math
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

import tews
from tews.core import integrator as ig
from tews.core.bed import bed_elevations
from tews.core.kernels import KERNEL_IDS, SUPPORT
from tews.errors import SimulationError
from tews.outputs import dense
from tews.outputs.dataset import make_dataset
from tews.outputs.dense import lerp_outputs
from tews.outputs.gauges import sample_gauges_1d
from tews.outputs.runup import shoreline_1d
from tews.scenario import Scenario, load_scenario
from tews.setup import bed_table, layout_1d
from tews.sources.landslide import add_slide_elevations, held_slides, pack_slides, slide_state

if TYPE_CHECKING:  # xarray is imported when a result is built (tews.simulation's cold start)
    import xarray as xr

RHO = 1000.0
# wet threshold of gauges and shoreline, as a fraction of the largest initial depth
WET_FRACTION_OF_DEPTH = 1e-3
WET_DEPTH_CAP_M = 1e-3  # GeoClaw's default dry_tolerance: a deep domain must not make the shore "dry"
_COMPILED = {"done": False, "seconds": 0.0}


def particle_count(scenario: Scenario) -> int:
    """Number of water columns the scenario lays out (cheap: no run), 1D or 2D."""
    if scenario.dim == 2:
        from tews.simulation2d import particle_count_2d

        return particle_count_2d(scenario)
    return int(layout_1d(scenario).x.size)


@dataclass
class Run1D:
    """Everything the jitted loop needs, as plain arrays (structure of arrays)."""

    scenario: Scenario
    state: np.ndarray
    ids: np.ndarray
    n: int
    config: np.ndarray
    flags: np.ndarray
    bed_x: np.ndarray
    bed_z: np.ndarray
    moments: np.ndarray
    slides: np.ndarray
    motion_t: np.ndarray
    motion_s: np.ndarray
    slide_buf: np.ndarray
    ext: tuple
    stats: np.ndarray
    # (highest, lowest) run-up over every step; empty without run-up output (RunupWriter)
    runup_extremes: np.ndarray = field(default_factory=lambda: np.zeros(0))
    land_at_low_x: bool = True  # which end of the domain is land (the higher bed)
    d_wet: float = 1e-6
    t: float = 0.0
    steps: int = 0
    n0: int = 0
    volume0: float = 0.0
    extra: dict = field(default_factory=dict)

    @property
    def kernel_id(self) -> int:
        return int(self.flags[ig.F_KERNEL])


def build_run(scenario: Scenario) -> Run1D:
    """Initial state, run constants and work arrays of a 1D scenario."""
    num, phys = scenario.numerics, scenario.physics
    parts = layout_1d(scenario)
    n = parts.x.size
    cap = n
    state = np.zeros((ig.N_FIELDS, cap))
    state[ig.X, :n] = parts.x
    state[ig.U, :n] = parts.u
    state[ig.VOL, :n] = parts.volume
    state[ig.HCONST, :n] = parts.h_const
    state[ig.HMAX, :n] = parts.h_max
    state[ig.DEPTH, :n] = parts.depth0
    state[ig.H, :n] = parts.h_const / parts.depth0
    state[ig.ALPHA, :n] = 1.0
    state[ig.CORR, :n] = 1.0
    state[ig.HBOUND, :n] = -1.0  # first depth solve: no continuity guess yet (tews.core.depth)
    ids = np.arange(n, dtype=np.int64).reshape(1, n)
    bed_x, bed_z = bed_table(scenario)
    slides, mt, ms = pack_slides(scenario, bed_x, bed_z)
    visc = phys.viscosity
    config = np.zeros(ig.N_CONFIG)
    config[ig.C_G] = phys.gravity
    config[ig.C_VA] = visc.alpha if visc is not None else 0.0
    config[ig.C_VE] = visc.epsilon if visc is not None else 0.01
    config[ig.C_MANNING] = phys.manning
    config[ig.C_TOL] = num.newton_tolerance
    config[ig.C_XLO], config[ig.C_XHI] = scenario.domain.x
    config[ig.C_CFL] = num.cfl
    config[ig.C_DT] = num.dt or 0.0
    eff = scenario.effects
    flags = np.zeros(8, dtype=np.int64)
    flags[ig.F_KERNEL] = KERNEL_IDS[num.kernel]
    flags[ig.F_VISC] = int(eff["viscosity"])
    flags[ig.F_FRICTION] = int(eff["friction"])
    flags[ig.F_CORR] = int(eff["gradient_correction"])
    flags[ig.F_SLIDES] = int(eff["landslides"])
    flags[ig.F_WALL_LO] = int(scenario.walls.x_min == "wall")
    flags[ig.F_WALL_HI] = int(scenario.walls.x_max == "wall")
    flags[ig.F_MAXIT] = num.newton_max_iterations
    ext_cap = 3 * cap + 16
    ext = (np.zeros(ext_cap), np.zeros(ext_cap), np.zeros(ext_cap), np.zeros(ext_cap),
           np.zeros(ext_cap), np.ones(ext_cap), np.ones(ext_cap),
           np.zeros(ext_cap, dtype=np.int64))
    stats = np.zeros(ig.N_STATS)
    stats[ig.S_MIN_DEPTH] = np.inf
    run = Run1D(scenario, state, ids, n, config, flags, bed_x, bed_z,
                kernel_moments(num.kernel), slides, mt, ms,
                np.zeros((max(slides.shape[0], 1), 5)), ext, stats, n0=n,
                volume0=float(parts.volume.sum()),
                d_wet=wet_threshold(float(parts.depth0.max())),
                runup_extremes=np.full(2 if scenario.outputs.runup else 0, np.nan),
                land_at_low_x=bool(np.interp(scenario.domain.x[0], bed_x, bed_z)
                                   >= np.interp(scenario.domain.x[1], bed_x, bed_z)))
    return run


def wet_threshold(largest_initial_depth: float) -> float:
    """The depth below which gauges read dry and the shoreline ends (1D and 2D):
    min(1e-3 x the largest initial depth, 1 mm), at least 1e-6 m."""
    return max(min(WET_FRACTION_OF_DEPTH * largest_initial_depth, WET_DEPTH_CAP_M), 1e-6)


def kernel_moments(kernel: str, points: int = 4097, dim: int = 1) -> np.ndarray:
    """Rows C(q) = int_{-kappa}^{q} W(|t|, 1) dt and M(q) = int_{-kappa}^{q} t W(|t|, 1) dt on
    q in [-kappa, kappa] (unit h): the tables of tews.core.bed.smoothed_bed. ``dim = 1``: the
    1D kernel; ``dim = 2``: the 2D kernel's marginal along a line (tews.core.kernels.
    marginal_kernel_2d), which smooths a 2D bed uniform in y."""
    from tews.core.kernels import kernel_w, marginal_kernel_2d

    kappa = SUPPORT[kernel]
    q = np.linspace(-kappa, kappa, points)
    if dim == 2:
        w = marginal_kernel_2d(KERNEL_IDS[kernel], q)
    else:
        w = np.array([kernel_w(KERNEL_IDS[kernel], 1, abs(v), 1.0) for v in q])
    dq = np.diff(q)
    c = np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * dq)])
    tw = q * w
    m = np.concatenate([[0.0], np.cumsum(0.5 * (tw[1:] + tw[:-1]) * dq)])
    norm = c[-1]
    return np.vstack([c / norm, m / norm])


def _accelerations(run: Run1D) -> None:
    status, bad = ig.accelerations(run.state, run.n, run.config, run.flags, run.bed_x,
                                   run.bed_z, run.moments, run.slides, run.motion_t, run.motion_s,
                                   run.slide_buf, run.t, *run.ext, run.stats)
    if status != 0:
        _fail(run, status, bad)


def _fail(run: Run1D, status: int, bad: int):
    pid = int(run.ids[0, bad]) if 0 <= bad < run.n else -1
    pos = float(run.state[ig.X, bad]) if 0 <= bad < run.n else None
    raise SimulationError(ig.STATUS.get(status, f"status {status}"), run.t, run.steps, pid, pos)


def advance(run: Run1D, t_end: float, mode: int = ig.LAND) -> None:
    """Step the run to t_end (raises SimulationError on an invalid state). ``mode``: what the
    step that would pass t_end does (tews.core.integrator): LAND shortens it to end there,
    SHORT stops before it, PASS takes it and stops after it."""
    if "sleep_window" in run.extra:  # numerics.sleep (tews.core.sleep), set after settling
        from tews.core.sleep import advance_sleep_1d

        t, n, steps, status, bad = advance_sleep_1d(
            run.state, run.ids, run.n, run.config, run.flags, run.bed_x, run.bed_z, run.moments,
            run.slides, run.motion_t, run.motion_s, run.slide_buf, run.t, t_end, *run.ext,
            run.stats, run.extra["sleep_window"], run.extra["sleep_params"], run.runup_extremes,
            run.land_at_low_x, run.d_wet, mode)
        run.t, run.n = t, n
        run.steps += steps
        if status != 0:
            _fail(run, status, bad)
        return
    t, n, steps, status, bad = ig.advance_1d(
        run.state, run.ids, run.n, run.config, run.flags, run.bed_x, run.bed_z, run.moments,
        run.slides,
        run.motion_t, run.motion_s, run.slide_buf, run.t, t_end, *run.ext, run.stats,
        run.runup_extremes, run.land_at_low_x, run.d_wet, mode)
    run.t, run.n = t, n
    run.steps += steps
    if status != 0:
        _fail(run, status, bad)


def start_sleeping(run: Run1D) -> None:
    """Switch the run to tews.core.sleep's step (every particle awake at first: exact)."""
    tol = run.scenario.numerics.sleep_tolerance
    g = float(run.config[ig.C_G])
    dmax = float(run.state[ig.DEPTH, :run.n].max())
    run.extra["sleep_window"] = np.array([0, run.n, 0, 0], dtype=np.int64)
    run.extra["sleep_params"] = np.array([tol * math.sqrt(g * dmax), tol * g])


def is_still_water(scenario: Scenario) -> bool:
    """True when the initial water is one still level everywhere (no regions, field or velocity)."""
    w = scenario.water
    return not w.regions and w.initial is None and not (w.velocity and any(w.velocity))


def settle(run: Run1D, max_steps: int = 3000, chunk: int = 100, damping: float = 0.05) -> dict:
    """Settle still water into the discrete equilibrium before t = 0 (hydrostatic initialisation).

    Particles laid on a grid over an uneven bed are not exactly at the equilibrium of the
    discrete equations: the summation depth differs from the laid depth by O(h^2 d''), so water
    that should be at rest starts with small spurious accelerations (0.1 m/s^2 near a bed kink at
    spacing 0.05 m). Damped steps (v <- (1 - damping) v after each step) with the bed frozen at
    t = 0 (slides held at their start) remove them; then t, the step count and the velocities are
    reset. Only for scenarios whose water starts as one still level (``is_still_water``): a dam
    break or an initial wave is not an equilibrium to settle into. Records what it did, and
    what left through an open end meanwhile (``settle_outflow_kg``, warned: still water drains
    through an `open` end, which only lets water out, so the run starts from what is left).
    """
    t0 = time.perf_counter()
    volume0 = float(run.state[ig.VOL, :run.n].sum())
    slides, run.slides = run.slides, held_slides(run.slides, run.motion_t)
    run.config[ig.C_DAMP] = damping
    g = run.config[ig.C_G]
    speed_scale = np.sqrt(g * run.state[ig.DEPTH, :run.n].max())
    steps = 0
    speed = 0.0
    dt_probe = ig.cfl_step(run.state, run.n, g, run.config[ig.C_CFL])
    if run.config[ig.C_DT] > 0:
        dt_probe = run.config[ig.C_DT]
    try:
        while steps < max_steps:
            advance(run, run.t + chunk * dt_probe)
            steps = run.steps
            speed = float(np.abs(run.state[ig.U, :run.n]).max())
            if speed < 1e-7 * speed_scale:
                break
    finally:
        run.slides = slides
        run.config[ig.C_DAMP] = 0.0
    run.state[ig.U, :run.n] = 0.0
    run.t = 0.0
    run.steps = 0
    run.stats[:] = 0.0
    run.runup_extremes[:] = np.nan
    run.stats[ig.S_MIN_DEPTH] = np.inf
    _accelerations(run)
    # what the run starts from: settled to 1e-7 sqrt(g d_max), or stopped at the step cap with
    # the speed it had then (the velocities are zeroed either way)
    return {"settle_steps": int(steps), "settle_time_s": time.perf_counter() - t0,
            "settle_converged": bool(speed < 1e-7 * speed_scale), "settle_final_speed": speed,
            "settle_outflow_kg": settle_outflow(volume0, float(run.state[ig.VOL, :run.n].sum()))}


def settle_outflow(volume0: float, volume1: float, rho: float = RHO) -> float:
    """The mass that left while settling (1D and 2D), warned about when there is any; rho:
    the mass per unit of particle volume (tews.simulation2d.column_mass_per_volume in 2D)."""
    lost = max(volume0 - volume1, 0.0)
    if lost > 1e-12 * volume0:
        warnings.warn(f"settling the still water lost {rho * lost:.4g} kg "
                      f"({100 * lost / volume0:.3g} % of it) through an open end before t = 0: "
                      "an open end only lets water out, and the run starts from what is left "
                      "(the result's settle_outflow_kg)", RuntimeWarning, stacklevel=3)
    return rho * lost


def _update_slide_buf(run: Run1D) -> None:
    if run.slides.shape[0]:
        slide_state(run.slides, run.motion_t, run.motion_s, run.bed_x, run.bed_z, run.t,
                    run.slide_buf)


def surface(run: Run1D) -> np.ndarray:
    """eta_i = z_b(x_i, t) + d_i of each column, with the bed itself at the particle (static bed
    plus slides), not the kernel-smoothed bed the dynamics sees (tews.core.bed.smoothed_bed).

    Why: the summation depth d_i is already a kernel average, and at rest it is d_i + z_b(x_i)
    that the balanced forces keep flat. Measured on `lake-at-rest` (smooth 0.2 m bump, spacing
    0.05 m, 20 s): largest surface deviation 3.5e-5 m with z_b, 4.0e-4 m with the smoothed bed
    (the difference is h^2 z_b''/2 times the kernel's second moment at the bump's top).
    """
    _update_slide_buf(run)
    s, n = run.state, run.n
    zb = np.empty(n)
    bed_elevations(run.bed_x, run.bed_z, s[ig.X], n, zb)
    if run.slides.shape[0]:
        add_slide_elevations(run.slide_buf, s[ig.X], n, zb)
    return zb + s[ig.DEPTH, :n]


def energy(run: Run1D) -> tuple[float, float, float]:
    _update_slide_buf(run)
    return ig.energy_1d(run.state, run.n, run.config[ig.C_G], run.bed_x, run.bed_z, run.moments,
                        run.kernel_id, run.slide_buf, run.slides.shape[0] > 0, RHO)


# ------------------------------------------------------------------------- output writers
class GaugeWriter:
    """eta, depth, u at the scenario's gauges, every output interval."""

    def __init__(self, run: Run1D, n_times: int):
        gauges = run.scenario.outputs.gauges
        self.names = [g.name for g in gauges]
        self.x = np.array([g.x for g in gauges], dtype=np.float64)
        self.eta = np.full((len(gauges), n_times), np.nan)
        self.depth = np.full_like(self.eta, np.nan)
        self.u = np.full_like(self.eta, np.nan)

    def sample(self, run: Run1D) -> np.ndarray:
        """rows (eta, depth, u) at the gauges for the state in hand (NaN where dry)."""
        s = run.state
        out = np.empty((3, self.x.size))
        sample_gauges_1d(run.kernel_id, self.x, s[ig.X], s[ig.VOL], s[ig.DEPTH], s[ig.H],
                         s[ig.U], surface(run), run.n, run.d_wet, out[0], out[1], out[2])
        return out

    blend = staticmethod(lerp_outputs)

    def put(self, k: int, value: np.ndarray) -> None:
        self.eta[:, k], self.depth[:, k], self.u[:, k] = value

    def dataset(self) -> dict:
        dims = ("gauge", "time")
        return {
            "eta": (dims, self.eta, {"units": "m", "standard_name": "sea_surface_height_above_mean_sea_level",
                                     "long_name": "free-surface elevation at gauge"}),
            "depth": (dims, self.depth, {"units": "m", "standard_name": "sea_floor_depth_below_sea_surface",
                                         "long_name": "water depth at gauge (NaN where dry)"}),
            "u": (dims, self.u, {"units": "m s-1", "standard_name": "sea_water_x_velocity",
                                 "long_name": "depth-averaged x velocity at gauge"}),
        }


class RunupWriter:
    """Shoreline position and run-up (its bed elevation) every output interval; max_runup and
    min_runup are the extremes over every step (run.runup_extremes, kept by the step loop)."""

    def __init__(self, run: Run1D, n_times: int):
        self.x = np.full(n_times, np.nan)
        self.z = np.full(n_times, np.nan)

    def sample(self, run: Run1D) -> np.ndarray:
        """(shoreline x, run-up) of the state in hand."""
        s = run.state
        return np.array(shoreline_1d(s[ig.X], s[ig.DEPTH], run.n, run.land_at_low_x,
                                     run.d_wet, run.bed_x, run.bed_z, run.slide_buf,
                                     run.slides.shape[0] > 0), dtype=np.float64)

    blend = staticmethod(lerp_outputs)

    def put(self, k: int, value: np.ndarray) -> None:
        self.x[k], self.z[k] = value

    def dataset(self, extremes: np.ndarray) -> dict:
        """``extremes``: the run's runup_extremes, every step's end (so every output but the
        one at t = 0, hence fmax/fmin with the series')."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # never wet: NaN
            highest = float(np.fmax(np.nanmax(self.z), extremes[0]))
            lowest = float(np.fmin(np.nanmin(self.z), extremes[1]))
        return {
            "shoreline_x": (("time",), self.x, {"units": "m", "long_name": "shoreline position (most landward wet point)"}),
            "runup": (("time",), self.z, {"units": "m", "long_name": "shoreline elevation (run-up)"}),
            "max_runup": ((), highest, {"units": "m", "long_name": "maximum run-up (over every step)"}),
            "min_runup": ((), lowest, {"units": "m", "long_name": "maximum run-down (minimum shoreline elevation, over every step)"}),
        }


SNAPSHOT_FIELDS = ("x", "depth", "eta", "u")


class SnapshotWriter(dense.ParticleRecords):
    """Every particle at the scenario's snapshot times (NaN-padded past particles that left)."""

    FIELDS = SNAPSHOT_FIELDS

    def __init__(self, run: Run1D, times: list[float]):
        self.times = sorted(times)
        shape = (len(self.times), run.n0)
        self.fields = {k: np.full(shape, np.nan) for k in SNAPSHOT_FIELDS}

    def sample(self, run: Run1D) -> np.ndarray:
        """rows x, depth, eta, u by original particle index (NaN: left the domain)."""
        s, n = run.state, run.n
        return self.by_particle(run.ids[0, :n], run.n0,
                                (s[ig.X, :n], s[ig.DEPTH, :n], surface(run), s[ig.U, :n]))

    def dataset(self) -> dict:
        dims = ("snapshot_time", "particle")
        f = self.fields
        return {
            "particle_x": (dims, f["x"], {"units": "m", "long_name": "particle x position"}),
            "particle_depth": (dims, f["depth"], {"units": "m", "long_name": "particle water depth"}),
            "particle_eta": (dims, f["eta"], {"units": "m", "long_name": "particle free-surface elevation"}),
            "particle_u": (dims, f["u"], {"units": "m s-1", "long_name": "particle x velocity"}),
        }


def _output_times(scenario: Scenario) -> np.ndarray:
    dt_out = scenario.output_dt
    n = int(np.floor(scenario.duration / dt_out + 1e-9))
    times = np.arange(n + 1) * dt_out
    if times[-1] < scenario.duration - 1e-12:
        times = np.append(times, scenario.duration)
    else:  # n dt_out can miss the duration by an ulp (100 x 0.00875 = 0.8750000000000001):
        times[-1] = scenario.duration  # the run ends on its duration whatever the interval
    return times


def warmup() -> float:
    """Compile (or load from the Numba cache) every kernel of the solver; returns seconds."""
    if _COMPILED["done"]:
        return 0.0
    t0 = time.perf_counter()
    from tews.cases import get_case

    small = get_case("warmup")
    for kernel in ("quintic", "cubic", "wendland", "johnson"):
        small["numerics"]["kernel"] = kernel
        _run(load_scenario(small))
    _COMPILED["done"] = True
    _COMPILED["seconds"] = time.perf_counter() - t0
    return _COMPILED["seconds"]


def run(scenario: Scenario | dict | str, progress=None) -> xr.Dataset:
    """Run a scenario; returns the result Dataset (raises SimulationError if it goes unstable).

    ``progress(fraction)`` is called after every output interval with the fraction of the
    simulated time done.
    """
    return simulate(scenario, progress)[0]


def _compile_once() -> None:
    """Compile (or load from the Numba cache) every kernel of the 1D path with a tiny run of the
    same code (the ``warmup`` case), so that a run's ``wall_time_s`` holds no compiling and its
    ``compile_time_s`` says what it cost. The tiny run's result Dataset is not built: that is no
    Numba work, and the run that follows builds its own."""
    from tews.cases import get_case

    _loop(_prepare(load_scenario(get_case("warmup"))))
    _COMPILED["done"] = True


def simulate(scenario: Scenario | dict | str, progress=None, checkpoint_every: float | None = None,
             checkpoint_dir=None) -> tuple[xr.Dataset, Run1D]:
    """Like run(), and also returns the final state (for profiles and tests).

    ``checkpoint_every`` (simulated seconds) writes a checkpoint (tews.checkpoint) at the first
    output stop at or after each multiple, into ``checkpoint_dir``; ``resume(path)`` carries
    such a run on to the same, bitwise, result. Whether or not checkpoints are asked for, a run
    that goes unstable writes its last good state as a checkpoint and names it in the
    SimulationError (``checkpoint_dir``, else $TMPDIR/tews-checkpoints).
    """
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    from tews.estimate import resolve  # numerics.preset / deadline_s -> concrete settings
    scenario, choice = resolve(scenario)
    if scenario.dim == 2:
        from tews.simulation2d import simulate_2d
        return choice.annotate(simulate_2d(scenario, progress, checkpoint_every=checkpoint_every,
                                           checkpoint_dir=checkpoint_dir))
    compile_s = _ensure_compiled()
    return choice.annotate(_run(scenario, progress, compile_seconds=compile_s,
                                checkpoint_every=checkpoint_every,
                                checkpoint_dir=checkpoint_dir))


def _ensure_compiled() -> float:
    if _COMPILED["done"]:
        return 0.0
    t0 = time.perf_counter()
    _compile_once()
    return time.perf_counter() - t0


@dataclass
class _Loop:
    """The controller between output stops: what a checkpoint saves (tews.checkpoint)."""

    scenario: Scenario
    run: Run1D
    times: np.ndarray
    stops: np.ndarray
    gauge_w: "GaugeWriter | None"
    runup_w: "RunupWriter | None"
    snap_w: "SnapshotWriter | None"
    energy_series: np.ndarray
    e0: tuple  # (mass, kinetic, potential) at t = 0
    settled: dict
    k: int = 0  # index of the next stop
    loop_seconds: float = 0.0
    resumed_from: str = ""


def _prepare(scenario: Scenario, checkpointing: bool = False, settle_kwargs=None,
             checkpoint_dir=None) -> _Loop:
    run = build_run(scenario)
    _accelerations(run)
    settled = {"settle_steps": 0, "settle_time_s": 0.0}
    initial = None
    if scenario.numerics.settle and is_still_water(scenario):
        initial = _snapshot(run)
        try:
            settled = settle(run, **(settle_kwargs or {}))
        except SimulationError as exc:
            failed = exc
        else:
            failed = None
    if scenario.numerics.sleep and (initial is None or failed is None):
        start_sleeping(run)
    times = _output_times(scenario)
    outputs = scenario.outputs
    gauge_w = GaugeWriter(run, times.size) if outputs.gauges else None
    runup_w = RunupWriter(run, times.size) if outputs.runup else None
    snap_w = SnapshotWriter(run, outputs.snapshots_at) if outputs.snapshots_at else None
    snap_times = snap_w.times if snap_w else []
    # Stop points: every output time if a writer needs it (or checkpoints are asked for),
    # snapshot times, the end.
    if gauge_w is not None or runup_w is not None or checkpointing:
        stops = set(times.tolist())
    else:
        stops = {float(scenario.duration), 0.0}
    stops.update(snap_times)
    if initial is not None and failed is not None:
        # settling still water failed (e.g. it drained out of an open end): say so, and save the
        # initial state as the last good one
        _restore(run, initial)
        run.t, run.steps = 0.0, 0
        lp = _Loop(scenario, run, times, np.array(sorted(stops)), gauge_w, runup_w, snap_w,
                   np.full(times.size, np.nan), energy(run), settled)
        path = save_checkpoint(lp, checkpoint_dir, tag="failed")
        raise SimulationError(f"{failed.what} (while settling the initial still water, "
                              f"{failed.step} damped steps before t = 0)", 0.0, 0,
                              failed.particle, failed.position, checkpoint=str(path),
                              last_good_time=0.0) from None
    lp = _Loop(scenario, run, times, np.array(sorted(stops)), gauge_w, runup_w, snap_w,
               np.full(times.size, np.nan), energy(run), settled)
    return lp


def _snapshot(run: Run1D) -> tuple:
    return (run.state.copy(), run.ids.copy(), run.n, run.t, run.steps, run.stats.copy())


def _restore(run: Run1D, snap: tuple) -> None:
    state, ids, run.n, run.t, run.steps, stats = snap
    run.state[...] = state
    run.ids[...] = ids
    run.stats[...] = stats


class _Stepper1D:
    """What tews.outputs.dense.run_stops drives in 1D (advance_1d or the sleeping loop)."""

    def __init__(self, lp: _Loop, checkpoint_dir=None):
        self.lp, self.run, self.checkpoint_dir = lp, lp.run, checkpoint_dir

    def advance(self, t_end: float, mode: int) -> None:
        """advance, its time added to the loop's (wall_time_s: the stepping alone)."""
        t0 = time.perf_counter()
        try:
            advance(self.run, t_end, mode)
        finally:
            self.lp.loop_seconds += time.perf_counter() - t0

    def next_step(self) -> float:
        """The fixed dt, or the CFL step of the state in hand (the number the step loops take:
        ig.cfl_step over every particle, asleep or not)."""
        run = self.run
        fixed = float(run.config[ig.C_DT])
        if fixed > 0.0:
            return fixed
        return float(ig.cfl_step(run.state, run.n, run.config[ig.C_G], run.config[ig.C_CFL]))

    def observe(self, observers: dict) -> dict:
        if not observers:
            return {}
        _update_slide_buf(self.run)
        return {name: w.sample(self.run) for name, w in observers.items()}

    def good(self) -> tuple:
        return _snapshot(self.run)

    def restore(self, good: tuple) -> None:
        _restore(self.run, good)

    def checkpoint(self, tag: str):
        return save_checkpoint(self.lp, self.checkpoint_dir, tag=tag)


def _loop(lp: _Loop, progress=None, checkpoint_every: float | None = None,
          checkpoint_dir=None) -> None:
    """Advance from stop lp.k to the end, recording outputs and taking checkpoints, with dense
    output (tews.outputs.dense: the outputs change neither the run nor its number of steps).

    On a SimulationError the state of the last stop reached (the last good state) is written
    as a checkpoint and its path put in the error before it is raised again.
    """
    observers = {}
    if lp.gauge_w is not None:
        observers["gauges"] = lp.gauge_w
    if lp.runup_w is not None:
        observers["runup"] = lp.runup_w
    if observers:
        observers["energy"] = dense.EnergySeries(lp.energy_series,
                                                 lambda run: sum(energy(run)[1:]))
    if lp.snap_w is not None:
        observers[dense.SNAPSHOTS] = lp.snap_w
    record_index = {float(t): k for k, t in enumerate(lp.times)}
    snap_index = {float(t): k for k, t in enumerate(lp.snap_w.times)} if lp.snap_w else {}
    dense.run_stops(lp, observers, record_index, snap_index, _Stepper1D(lp, checkpoint_dir),
                    progress, checkpoint_every)


def _run(scenario: Scenario, progress=None, compile_seconds: float = 0.0,
         checkpoint_every: float | None = None, checkpoint_dir=None, settle_kwargs=None):
    lp = _prepare(scenario, checkpointing=bool(checkpoint_every), settle_kwargs=settle_kwargs,
                  checkpoint_dir=checkpoint_dir)
    _loop(lp, progress, checkpoint_every, checkpoint_dir)
    return _result(lp, compile_seconds)


def _result(lp: _Loop, compile_seconds: float = 0.0):
    scenario, run = lp.scenario, lp.run
    gauge_w, runup_w, snap_w = lp.gauge_w, lp.runup_w, lp.snap_w
    times = lp.times
    mass0, kin0, pot0 = lp.e0
    mass1, kin1, pot1 = energy(run)
    data_vars = {}
    coords = {}
    if gauge_w is not None or runup_w is not None:
        coords["time"] = ("time", times, {"units": "s", "standard_name": "time", "axis": "T"})
    if gauge_w is not None:
        coords["gauge"] = ("gauge", np.array(gauge_w.names, dtype=object),
                           {"cf_role": "timeseries_id", "long_name": "gauge name"})
        coords["gauge_x"] = ("gauge", gauge_w.x, {"units": "m", "long_name": "gauge x position"})
        data_vars.update(gauge_w.dataset())
        data_vars["energy"] = (("time",), lp.energy_series,
                               {"units": "J", "long_name": "total energy of the water (kinetic + potential)"})
    if runup_w is not None:
        data_vars.update(runup_w.dataset(lp.run.runup_extremes))
    if snap_w is not None:
        coords["snapshot_time"] = ("snapshot_time", np.array(snap_w.times, dtype=float), {"units": "s"})
        coords["particle"] = ("particle", np.arange(run.n0), {"long_name": "particle index"})
        data_vars.update(snap_w.dataset())
    stats = run.stats
    e0 = kin0 + pot0
    e1 = kin1 + pot1
    out_volume = float(stats[ig.S_OUT_VOL])
    settled = lp.settled
    attrs = {
        "Conventions": "CF-1.8",
        "title": f"tews SPH-NSWE result: {scenario.name}",
        "featureType": "timeSeries",
        "source": f"tews {tews.__version__} (SPH-NSWE, 1D)",
        "scenario": scenario.canonical_json(),
        "scenario_hash": scenario.content_hash(),
        "scenario_name": scenario.name,
        "tews_version": tews.__version__,
        "dim": 1,
        "n_particles": int(run.n0),
        "n_particles_final": int(run.n),
        "n_steps": int(run.steps),
        "wall_time_s": float(lp.loop_seconds),
        "compile_time_s": float(compile_seconds),
        "effects": json.dumps({k: v for k, v in scenario.effects.items()}, sort_keys=True),
        "effects_ran": ",".join(k for k, v in scenario.effects.items() if v),
        **_sleep_attrs(run),
        "kernel": scenario.numerics.kernel,
        "mass_initial_kg": float(mass0),
        "mass_final_kg": float(mass1),
        "mass_outflow_kg": RHO * out_volume,
        "mass_relative_error": float(abs(mass1 + RHO * out_volume - mass0) / mass0),
        "energy_initial_J": float(e0),
        "energy_final_J": float(e1),
        "energy_relative_change": float((e1 - e0) / max(abs(e0), 1e-300)),
        "settle_steps": settled["settle_steps"],
        "settle_time_s": float(settled["settle_time_s"]),
        "settle_converged": int(settled.get("settle_converged", True)),
        "settle_final_speed_m_s": float(settled.get("settle_final_speed", 0.0)),
        "settle_outflow_kg": float(settled.get("settle_outflow_kg", 0.0)),
        "newton_failures": int(stats[ig.S_NEWTON_FAIL]),
        "newton_mean_iterations": float(stats[ig.S_NEWTON_IT] / max(stats[ig.S_DEPTH_SOLVES], 1)),
        "depth_solves": int(stats[ig.S_DEPTH_SOLVES]),
        "h_held_count": int(stats[ig.S_H_HELD]),
        "wall_reflections": int(stats[ig.S_WALL_REFLECT]),
        "min_depth_m": float(stats[ig.S_MIN_DEPTH]),
        "max_speed_m_s": float(stats[ig.S_MAX_SPEED]),
    }
    attrs.update(_budget_attrs(lp, e0, e1, kin1, pot1, out_volume))
    if lp.resumed_from:
        attrs["resumed_from"] = lp.resumed_from
    return make_dataset(data_vars, coords, attrs), run


def _sleep_attrs(run: Run1D) -> dict:
    w = run.extra.get("sleep_window")
    if w is None:
        return {}
    return {"sleep": 1, "sleep_awake_fraction": float(w[2] / max(run.n0 * run.steps, 1)),
            "sleep_full_steps": int(w[3])}


def _budget_attrs(lp: _Loop, e0: float, e1: float, kin1: float, pot1: float,
                  out_volume: float) -> dict:
    """The energy budget of the water: E(t) - E(0) = -D_visc - D_fric + W_bed - E_out (J).

    Measured terms: the change of the energy the dynamics conserves (kinetic plus potential
    over the kernel-smoothed bed, tews.core.integrator.energy_1d), and the largest growth of the
    recorded energy series above its start (``energy_max_growth_relative``: zero or negative
    for a run that only dissipates). The dissipation is not integrated step by step (that would
    cost a pass over the pairs in the inner loop); with no slide and no open end, -(E1 - E0) is
    the energy dissipated by viscosity and friction, and is reported as such.
    """
    series = lp.energy_series[np.isfinite(lp.energy_series)]
    scale = max(abs(e0), 1e-300)
    growth = float((series.max() - e0) / scale) if series.size else float((e1 - e0) / scale)
    sc = lp.scenario
    closed = not sc.landslides and "open" not in (sc.walls.x_min, sc.walls.x_max)
    out = {
        "energy_kinetic_final_J": float(kin1),
        "energy_potential_final_J": float(pot1),
        "energy_max_growth_relative": growth,
        "volume_outflow_m3": float(out_volume),
    }
    if closed:
        out["energy_dissipated_J"] = float(e0 - e1)
    return out


def profile(run: Run1D, x) -> dict[str, np.ndarray]:
    """eta, depth, u of the run's current state at points x (Shepard interpolation; NaN dry)."""
    x = np.asarray(x, dtype=np.float64)
    eta, d, u = np.empty(x.size), np.empty(x.size), np.empty(x.size)
    s = run.state
    _update_slide_buf(run)
    sample_gauges_1d(run.kernel_id, x, s[ig.X], s[ig.VOL], s[ig.DEPTH], s[ig.H], s[ig.U],
                     surface(run), run.n, run.d_wet, eta, d, u)
    return {"eta": eta, "depth": d, "u": u}


# ------------------------------------------------------------------------- checkpoints
_RUN_ARRAYS = ("state", "ids", "stats")


def _writer_arrays(lp: _Loop) -> dict:
    out = {"energy_series": lp.energy_series}
    if lp.gauge_w is not None:
        out.update({"gauge_eta": lp.gauge_w.eta, "gauge_depth": lp.gauge_w.depth,
                    "gauge_u": lp.gauge_w.u})
    if lp.runup_w is not None:
        out.update({"runup_x": lp.runup_w.x, "runup_z": lp.runup_w.z,
                    "runup_extremes": lp.run.runup_extremes})
    if lp.snap_w is not None:
        out.update({f"snap_{k}": v for k, v in lp.snap_w.fields.items()})
    return out


def save_checkpoint(lp: _Loop, directory=None, tag: str = "") -> "Path":
    """Write the loop's current state as a checkpoint (tews.checkpoint); returns its path."""
    from tews import checkpoint as ck

    run, sc = lp.run, lp.scenario
    arrays = {"state": run.state, "ids": run.ids, "stats": run.stats, **_writer_arrays(lp)}
    meta = {"scenario": sc.canonical_json(), "scenario_hash": sc.content_hash(),
            "tews_version": tews.__version__, "t": run.t, "steps": run.steps, "n": run.n,
            "k": lp.k, "e0": list(lp.e0), "settled": lp.settled,
            "loop_seconds": lp.loop_seconds}
    arrays["stops"] = lp.stops
    path = ck.checkpoint_path(directory, sc.name, meta["scenario_hash"], run.t, tag)
    ck.write(path, arrays, meta)
    if not tag:
        ck.write(ck.checkpoint_path(directory, sc.name, meta["scenario_hash"], None, "latest"),
                 arrays, meta)
    return path


def load_checkpoint(path) -> _Loop:
    """The loop state saved in a checkpoint, ready for _loop (raises CheckpointError)."""
    from tews import checkpoint as ck

    arrays, meta = ck.read(path)
    scenario = load_scenario(meta["scenario"])
    if scenario.content_hash() != meta["scenario_hash"]:
        raise ck.CheckpointError(f"{path}: the scenario does not match its hash")
    lp = _prepare_for_resume(scenario)
    run = lp.run
    if arrays["state"].shape != run.state.shape:
        raise ck.CheckpointError(f"{path}: state shape {arrays['state'].shape} does not fit "
                                 f"this scenario's {run.state.shape}")
    run.state[...] = arrays["state"]
    run.ids[...] = arrays["ids"]
    run.stats[...] = arrays["stats"]
    run.n, run.t, run.steps = int(meta["n"]), float(meta["t"]), int(meta["steps"])
    lp.k = int(meta["k"])
    lp.e0 = tuple(meta["e0"])
    lp.settled = meta["settled"]
    lp.loop_seconds = float(meta["loop_seconds"])
    lp.energy_series[...] = arrays["energy_series"]
    if lp.gauge_w is not None:
        lp.gauge_w.eta[...] = arrays["gauge_eta"]
        lp.gauge_w.depth[...] = arrays["gauge_depth"]
        lp.gauge_w.u[...] = arrays["gauge_u"]
    if lp.runup_w is not None:
        lp.runup_w.x[...] = arrays["runup_x"]
        lp.runup_w.z[...] = arrays["runup_z"]
        lp.run.runup_extremes[...] = arrays["runup_extremes"]
    if lp.snap_w is not None:
        for key in lp.snap_w.fields:
            lp.snap_w.fields[key][...] = arrays[f"snap_{key}"]
    lp.stops = np.array(arrays["stops"], dtype=np.float64)  # those of the run that wrote it
    lp.resumed_from = str(path)
    return lp


def _prepare_for_resume(scenario: Scenario) -> _Loop:
    """Like _prepare, without the initial solve and settling (the checkpoint has the state)."""
    run = build_run(scenario)
    times = _output_times(scenario)
    outputs = scenario.outputs
    gauge_w = GaugeWriter(run, times.size) if outputs.gauges else None
    runup_w = RunupWriter(run, times.size) if outputs.runup else None
    snap_w = SnapshotWriter(run, outputs.snapshots_at) if outputs.snapshots_at else None
    return _Loop(scenario, run, times, np.empty(0), gauge_w, runup_w, snap_w,
                 np.full(times.size, np.nan), (0.0, 0.0, 0.0),
                 {"settle_steps": 0, "settle_time_s": 0.0})


def resume(checkpoint, progress=None, checkpoint_every: float | None = None,
           checkpoint_dir=None) -> tuple[xr.Dataset, Run1D]:
    """Carry on a run from a checkpoint file to its end: the same result, bitwise, as the run
    that wrote it would have given uninterrupted (same build, same thread count).

    A checkpoint is taken at output stops only; resuming one written with checkpoints on
    (``simulate(..., checkpoint_every=...)``) uses the same stops. A 2D checkpoint is carried
    on by tews.simulation2d.resume_2d.
    """
    from tews import checkpoint as ck

    if ck.peek(checkpoint)["format"] == ck.FORMAT_2D:
        from tews.simulation2d import resume_2d

        return resume_2d(checkpoint, progress, checkpoint_every, checkpoint_dir)
    compile_s = _ensure_compiled()
    lp = load_checkpoint(checkpoint)
    _loop(lp, progress, checkpoint_every, checkpoint_dir)
    return _result(lp, compile_s)

"""Before a run: its predicted wall time and error band, the presets, and deadlines (1D and 2D).

    tews estimate s.json                  # predicted wall time, steps, particles, error band
    est = estimate(scenario)              # the same as a dict (``quick_estimate`` + CLI fields)
    cal = calibrate()                     # this machine's unit costs (what a worker measures)
    est = quick_estimate(scenario, cal)   # the service's estimate on submission (tens of ms)
    scenario, choice = resolve(scenario)  # preset / deadline -> the concrete scenario to run

Cost model (``quick_estimate``). The loop's wall time is

    wall = steps x (A + gamma n_img + n (B + B_it (its - 1) [+ B_corr] + beta m_bed)) x (wall / CPU)

- ``A`` (CPU s per step) and ``B`` (CPU s per particle-step at one Newton iteration per depth
  solve) are this machine's, measured by ``calibrate()``: for each dimension and kernel a
  fixed-step flat-bed dam break (``probe_scenario``) at two particle counts (PROBE_SIZES) is
  timed in process CPU time, in interleaved rounds (median of PROBE_REPEATS), and the line
  through the two per-step costs gives A and B. A matters (a fixed cost per step, about 6 us in
  1D and 10-40 us in 2D, single thread, on the development machine): the per-particle-step cost
  of a 100-particle run is 1.5-2x that of a 10,000-particle one, which one throughput figure
  cannot say.
- ``B_it``: the cost of a further Newton iteration, from the probe against the same with a
  loose tolerance; ``its``, the scenario's Newton iterations per solve, counted by the twin
  below (1.0 for settled still water, up to 1.7 for a coarse dam break: a 1.7x cost at 120
  particles). Another ``h_factor``: B moves by the measured cost per neighbour (probes at
  h_factor 1.0 and 2.0, ``neighbours``); an uncalibrated kernel starts from a calibrated one.
- ``beta m_bed`` (1D): the kernel-smoothed bed (tews.core.bed.smoothed_bed) costs per bed
  segment under a particle's support; ``m_bed`` from the initial layout, ``beta`` from a probe
  over an 801-node bed (Thacker's 801-node bowl: 31 segments per support, 4x a flat bed).
- ``gamma n_img`` (2D): the structures' mirror images (tews.boundaries.structures): each costs
  its presence weights and its pairs, ``gamma`` per image-step from a probe with a box in the
  water; ``n_img`` the mean images per evaluation, counted by the twin below (the run's
  statistics, S_STRUCT_IMAGES) and scaled to the scenario's spacing (images line a face a
  fixed number of cells deep: n_img / n grows as the spacing, x 1 / f), else the images of
  the initial layout. A box the water has not reached costs next to nothing: the dam break
  on the column at 0.02 m has 4 images at t = 0 and the probe's wet box about 100 (quintic); with
  one cost per boundary particle (before) the dam break's was predicted 10x too high.
- ``wall / CPU``: with one solver thread (a service worker), the load factor (``load_factor``:
  wall over CPU time of a short single-threaded loop; 1 on an idle core, k on a core shared k
  ways) measured recently, ``cal["load_now"]``, else the one measured with the calibration.
  With several threads, the dimension's wall / CPU ratio at calibration times load now / then.
- ``steps``: a fixed ``dt`` gives the exact count (``fixed_steps``). CFL steps come from a
  coarse twin of the scenario (``count_steps``): spacing times f, no outputs, no settling, run
  inside a strict time budget (``budget_s``, default TWIN_BUDGET_S); steps = the twin's natural
  step rate x f x duration (the run records its output times inside steps, ``stop_times``:
  they cost no step). f is the smallest factor whose
  twin is predicted to fit the budget, but the twin keeps at least TWIN_MIN_PARTICLES particles
  (coarser twins miscount: Thacker 1D at 25 particles +30 %, 2D twins below ~80 particles -30
  to -40 %); a twin that cannot finish in the budget is stopped and its step rate extrapolated
  (``basis.steps.twin_fraction`` < 1 says so). 1D runs a second twin at 1.3x the spacing and
  keeps the lower count when the two disagree by more than TWIN_OUTLIER (one fast, thin particle
  can double a twin's steps). The initial CFL step alone undercounts a dam break's steps 5x
  (the bore compresses the shallow side's columns), which is why the twin runs.
- With ``numerics.sleep`` (1D) the particle terms are scaled by the twin's awake fraction.

Measured (tests/tews/test_estimate.py, tests/service/test_service_estimate.py): predicted /
measured loop wall time within a factor 1.5 on five scenarios (1D and 2D); the CPU-time model
alone within 0.8-1.2 of the measured loop CPU time on ten 1D cases, 1.1-1.6 on four 2D cases.
What the model does not see: how the machine's load changes between the estimate and the run
(a shared machine: the service measures the load on idle workers and corrects by its recent
jobs, service/estimates.py), jobs of one pool slowing each other on fewer cores than workers,
and steps set by rare events (the acceleration limit of 2D CFL steps at a thin shoreline:
thacker-2d's and conical-island's twins count 1.2-2.5x the run's steps).

Calibrations are plain JSON dicts (``calibrate``), merged across workers by
``merge_calibrations``; ``local_calibration()`` measures one in this process and caches it in
memory and in ``$XDG_CACHE_HOME/tews/calibration.json`` for CALIBRATION_TTL_S, keyed by machine,
tews version, Numba thread count and a hash of the solver's sources (an edited kernel is
measured again). ``set_calibration(cal)`` makes a calibration the process default (a worker
does, after measuring its own at start).

Error band: per preset, the smallest and largest headline error of the reference cases run at
that preset (``ERROR_BAND_PCT``, 1D from `tews bench study`; 2D from the 2D validation table at
the validated resolutions, ``standard`` only). A band, not a promise: an arbitrary scenario is
not a reference case.

The per-scenario probe of the first version (``predict``: the coarse twin at 4x the spacing,
timed, three runs, about 3/16 of the run's cost, 1D) is kept for comparison; the estimate and
deadlines no longer use it.

Presets (``numerics.preset``): ``standard`` runs the settings as written; ``screening`` and
``high`` multiply the spacing (and a fixed dt, keeping its Courant number) by
``tews.scenario.PRESET_SPACING_FACTOR`` (2 and 1/2): about 1/4 and 4x the cost in 1D (1/8 and
8x in 2D). The study measured the spacing as the one setting whose refinement lowers the error
on nearly every reference case (exceptions in the table: synolakis below 0.05 m converges to a
run-up 1.7 % above the run-up law, so its error against the law stops falling, which is why
its headline is the BP1 analytical solution), while kernel, h_factor, CFL, Newton tolerance and
gradient correction help some cases and hurt others (the cubic kernel: 0.8x the error on the
dam breaks, 26x on watts-c2); so the presets move along the spacing line of the Pareto front.

Deadlines (``numerics.deadline_s``): the finest preset (high, standard, screening) whose
predicted wall time fits runs; if none fits, screening runs and the reason says so. The result
records ``preset``, ``preset_reason`` and ``predicted_wall_time_s`` (Dataset attrs). The
prediction is ``quick_estimate``'s (one twin for the three presets), in 1D and 2D.
"""
from __future__ import annotations

import json
import math
import os
import platform
import statistics
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from tews.scenario import PRESET_SPACING_FACTOR, Scenario, load_scenario

PRESETS = ("screening", "standard", "high")  # coarse to fine

# Error bands per preset: the smallest and largest headline error (%) of the reference cases.
# 1D (stoker, ritter, thacker, synolakis, carrier-greenspan, watts-c2 with its gauge-series RMS)
# run at that preset from the case's base resolution, as measured by `tews bench study`
# (benchmarks/results/study.md, presets table); 2D (radial-dam-break 1.0-1.8 %, thacker-2d 1.8 %,
# dam-break-structure force RMS 20.0 %, conical-island mean run-up 20.3 % at 0.05 m; the stable
# kernels of tews.lattice, `tews validate`, session 10) at their validated resolutions (README,
# 2D table), for `standard` only: the 2D presets have not been studied. Copied by hand when the
# solver changes.
ERROR_BAND_PCT = {"screening": (0.2, 7.4), "standard": (0.08, 3.3), "high": (0.044, 1.7)}
ERROR_BAND_PCT_2D = {"standard": (1.0, 20.0)}


# ------------------------------------------------------------------------------ resolution

@dataclass
class Choice:
    preset: str
    reason: str
    predicted_wall_s: float | None = None

    def annotate(self, result):
        """Record the choice in the result: (Dataset, run) or a Dataset."""
        ds = result[0] if isinstance(result, tuple) else result
        ds.attrs["preset"] = self.preset
        ds.attrs["preset_reason"] = self.reason
        if self.predicted_wall_s is not None:
            ds.attrs["predicted_wall_time_s"] = float(self.predicted_wall_s)
        return result


def with_preset(scenario: Scenario, preset: str) -> Scenario:
    """The concrete scenario of ``preset`` (spacing and fixed dt scaled; runs as written)."""
    data = scenario.model_dump(mode="json")
    data["numerics"] = scenario.numerics.resolved(preset).model_dump(mode="json")
    return load_scenario(data)


def resolve(scenario: Scenario, calibration: dict | None = None,
            budget_s: float | None = None) -> tuple[Scenario, Choice]:
    """The scenario to run for this one's preset and deadline, and why (see the module doc).

    A deadline is met with ``quick_estimate``'s prediction (``calibration``, default: the
    process's, see ``current_calibration``)."""
    num = scenario.numerics
    if num.deadline_s is None:
        if num.preset == "standard":
            return scenario, Choice("standard", "default preset: the settings as written")
        return with_preset(scenario, num.preset), Choice(
            num.preset, f"numerics.preset = {num.preset}: spacing x "
                        f"{PRESET_SPACING_FACTOR[num.preset]:g}")
    preds = predict_presets(scenario, calibration, budget_s)
    tried = []
    for preset in reversed(PRESETS):  # finest first
        candidate, pred, note = preds[preset]
        tried.append(f"{preset}: {note}" if candidate is None else f"{preset} {pred:.3g} s")
        if candidate is not None and pred <= num.deadline_s:
            return candidate, Choice(preset, f"deadline {num.deadline_s:g} s: finest preset "
                                             f"predicted to fit ({'; '.join(tried)})", pred)
    preset = next(p for p in PRESETS if preds[p][0] is not None)
    candidate, pred, _ = preds[preset]
    return candidate, Choice(preset, f"deadline {num.deadline_s:g} s: no preset is "
                                     f"predicted to fit ({'; '.join(tried)}); ran the "
                                     "coarsest", pred)


def predict_presets(scenario: Scenario, calibration: dict | None = None,
                    budget_s: float | None = None
                    ) -> dict[str, tuple[Scenario | None, float, str]]:
    """{preset: (its concrete scenario or None if invalid, predicted wall, note)} from one
    estimate (of the scenario with its spacing as written): a preset with spacing factor g has
    its own layout (particles, bed segments) and the steps / g (CFL) or its own fixed dt."""
    base = with_preset(scenario, "standard")
    cal = calibration or current_calibration()
    p0 = quick_estimate(base, cal, budget_s=budget_s, resolve_preset=False)
    out = {}
    for preset in PRESETS:
        g = PRESET_SPACING_FACTOR[preset]
        try:
            sc = with_preset(scenario, preset)
        except ValueError as exc:
            out[preset] = (None, math.inf, f"invalid ({str(exc).splitlines()[0][:80]})")
            continue
        if preset == "standard":
            out[preset] = (sc, p0["predicted_wall_time_s"], "")
            continue
        steps = fixed_steps(sc) if sc.numerics.dt is not None else p0["n_steps"] / g
        feats = features(sc)
        st = p0["basis"]["steps"]
        its = st.get("newton_iterations")
        its = None if its is None else 1.0 + (its - 1.0) * g  # coarser: more iterations
        img = st.get("structure_images")
        img = None if img is None else img / g  # images line the faces: as 1 / spacing
        wall, _ = _wall(cal, sc, feats, steps, st.get("awake_fraction", 1.0), its, img)
        out[preset] = (sc, wall, "")
    return out


# ------------------------------------------------------------------------------ calibration

CALIBRATION_VERSION = 3  # 3: the structure cost per image (was per boundary particle)
PROBE_KERNELS = ("quintic", "cubic", "wendland", "johnson")
PROBE_H_FACTOR = 1.3   # the default h_factor: the probes' neighbourhoods
PROBE_H_ALTS = (1.0, 2.0)  # the h_factors of the probes that measure the neighbour costs
PROBE_SIZES = {1: (100, 800), 2: (100, 600)}   # particles of the two probes per kernel
PROBE_STEPS = {1: 300, 2: 30}                    # fixed steps per probe run
PROBE_REPEATS = 3
PROBE_BED_NODES = 801
PROBE_LOOSE_TOLERANCE = 1e-3  # the Newton probe: about one iteration per depth solve
CALIBRATION_TTL_S = 3600.0
_CAL_LOCK = threading.Lock()
_CAL: dict = {"current": None, "local": None}


def probe_scenario(dim: int, n: int, kernel: str = "quintic", h_factor: float = PROBE_H_FACTOR,
                   steps: int | None = None, bed_nodes: int = 0, structure: bool = False) -> dict:
    """The calibration probe: a flat-bed dam break (1.0 m onto 0.5 m, walls, viscosity 0.5)
    with about ``n`` particles and a fixed step a quarter of the stable one, for ``steps``
    steps (PROBE_STEPS). 1D: 10 m; 2D: a 4 m x 2 m basin, the deep half x < 2 m. With
    ``bed_nodes`` (1D) the bed is a table of that many nodes (a 1 cm ripple); with
    ``structure`` (2D) a 0.5 m x 0.8 m box stands in the shallow half."""
    steps = steps or PROBE_STEPS[dim]
    if dim == 1:
        sp = 10.0 / n
        sc = {"name": "probe", "dim": 1, "domain": {"x": [0.0, 10.0]}, "bed": {"kind": "flat"},
              "water": {"level": 0.5, "regions": [{"x": [0.0, 5.0], "level": 1.0}]}}
        if bed_nodes:
            xs = [round(10.0 * k / (bed_nodes - 1), 9) for k in range(bed_nodes)]
            sc["bed"] = {"kind": "points", "x": xs,
                         "z": [round(-0.01 * (1.0 + math.sin(3.0 * x)), 9) for x in xs]}
    else:
        sp = 2.0 * math.sqrt(2.0 / n)
        sc = {"name": "probe", "dim": 2, "domain": {"x": [0.0, 4.0], "y": [0.0, 2.0]},
              "bed": {"kind": "flat"},
              "water": {"level": 0.5, "regions": [{"x": [0.0, 2.0], "y": [0.0, 2.0],
                                                   "level": 1.0}]}}
    dt = 0.25 * h_factor * sp / (math.sqrt(9.81 * 1.0) + 1.0)
    if structure:
        sc["structures"] = [{"name": "box", "x": [2.5, 3.0], "y": [0.6, 1.4]}]
    sc.update({"physics": {"viscosity": {"alpha": 0.5, "epsilon": 0.01}},
               "numerics": {"spacing": sp, "kernel": kernel, "h_factor": h_factor, "dt": dt,
                            "settle": False},
               "duration": steps * dt, "outputs": {}})
    return sc


def _build(sc: Scenario):
    """(run, advance function) of a scenario's jitted loop, accelerations evaluated."""
    if sc.dim == 2:
        from tews import simulation2d as s2

        s2._compile_once()
        run = s2.build_run_2d(sc)
        s2.accelerations(run)
        return run, s2.advance
    from tews import simulation as s1

    s1.warmup()
    run = s1.build_run(sc)
    s1._accelerations(run)
    if sc.numerics.sleep:
        s1.start_sleeping(run)
    return run, s1.advance


def _loop_seconds(sc: Scenario, cpu: list | None = None) -> tuple[int, int, float]:
    """(particles, steps, wall seconds of the loop) of one run of a scenario, no outputs;
    appends (wall, process CPU seconds, Newton iterations per depth solve, structure images
    per particle and evaluation) to ``cpu``."""
    run, advance = _build(sc)
    c0 = time.process_time()
    t0 = time.perf_counter()
    advance(run, sc.duration)
    wall = time.perf_counter() - t0
    if cpu is not None:
        cpu.append((wall, time.process_time() - c0, newton_iterations(run),
                    structure_images(run)))
    return int(run.n0), int(run.steps), wall


def newton_iterations(run) -> float:
    """Mean Newton iterations per depth solve of a run so far (its statistics)."""
    from tews.core import integrator as ig1

    return float(run.stats[ig1.S_NEWTON_IT]) / max(float(run.stats[ig1.S_DEPTH_SOLVES]), 1.0)


def structure_images(run) -> float:
    """A 2D run's structure images per particle and evaluation so far (its statistics:
    S_STRUCT_IMAGES over S_DEPTH_SOLVES, both summed over evaluations); 0 in 1D."""
    if getattr(run.scenario, "dim", 1) != 2:
        return 0.0
    from tews.core import integrator2d as ig2

    return float(run.stats[ig2.S_STRUCT_IMAGES]) / max(float(run.stats[ig2.S_DEPTH_SOLVES]), 1.0)


def load_factor(seconds: float = 0.02) -> float:
    """Wall time over CPU time of a single-threaded loop (the 1D probe) run for about
    ``seconds``: 1 on an idle core, k when the core is shared k ways. A prediction made with a
    calibration measured at load factor L0 is scaled by L / L0 (``quick_estimate``)."""
    sc = load_scenario(probe_scenario(1, PROBE_SIZES[1][0], steps=100))
    _build(sc)
    pairs, t_end = [], time.perf_counter() + seconds
    while time.perf_counter() < t_end or not pairs:
        _loop_seconds(sc, pairs)
    return max(sum(p[0] for p in pairs) / max(sum(p[1] for p in pairs), 1e-9), 1.0)


def _fit_line(n1: int, t1: float, n2: int, t2: float) -> tuple[float, float]:
    """(A, B) with t = A + B n through two per-step costs; A >= 0, B > 0 (noise guards)."""
    b = (t2 - t1) / max(n2 - n1, 1)
    a = t1 - b * n1
    if b <= 0.0 or a < 0.0:
        a, b = (max(t1 - (t2 / n2) * n1, 0.0), t2 / n2) if b > 0.0 else (0.0, t2 / n2)
    return a, b


def neighbours(dim: int, kernel: str, h_factor: float) -> float:
    """Lattice neighbours inside a particle's support at rest: 2 s h_factor in 1D,
    pi (s h_factor)^2 in 2D (s the kernel's support in units of h)."""
    from tews.core.kernels import SUPPORT

    r = SUPPORT[kernel] * h_factor
    return 2.0 * r if dim == 1 else math.pi * r * r


class CalibrationAborted(Exception):
    """``calibrate(should_stop=...)`` gave up because ``should_stop()`` returned true."""


def calibrate(dims=(1, 2), kernels=PROBE_KERNELS, repeats: int = PROBE_REPEATS,
              should_stop: Callable[[], bool] | None = None) -> dict:
    """This machine's unit costs (see the module doc), measured in ``repeats`` interleaved
    rounds (each round times every probe once, so that a change of load during the
    calibration moves all of them; each figure is the median over the rounds):

    - per dimension and kernel, A (CPU s per step) and B (CPU s per particle-step at one
      Newton iteration per solve): the line through the per-step costs at the two PROBE_SIZES,
      less their Newton iterations beyond one;
    - per dimension, the cost of one more neighbour per particle-step, below and above the
      probes' neighbourhood (``B_per_neighbour_down``/``_up``): the first kernel at the
      h_factors PROBE_H_ALTS against PROBE_H_FACTOR, same particles (in 1D, going from 1.3 to
      1.0 saves a few per cent, going to 2.0 costs a third more: not one line);
    - per dimension, the cost of the gradient correction per particle-step
      (``correction_s``): the first kernel's large probe with it, against without;
    - per dimension, the cost of a further Newton iteration per particle
      (``B_per_newton_iteration``): both probes of the first kernel against the same with a
      loose tolerance;
    - 1D, the cost of one more bed segment under a support per particle-step
      (``bed_segment_s``): an 801-node bed against the flat one, same particles;
    - 2D, the cost of a structure's image per step (``structure_image_s``): a box in the
      basin's water against none, per mean image of the probe's run;
    - the wall / CPU ratio of each dimension's probes, and ``load_factor``, that of the 1D
      (single-threaded) ones.

    Loads the solver first. About 2-4 s on 2 shared cores, most of it the 2D probes.

    ``should_stop()`` is asked before every probe run, outside its timing (86 times a
    calibration; 0.07 s apart in the median, 0.4 s at most with the 2D kernels' load, measured
    at load average 6 on 2 cores); when it returns true the calibration raises
    ``CalibrationAborted`` and measures nothing more: a service worker calibrates only while
    idle and must give way to a job at once."""
    import numba

    from tews.core.kernels import SUPPORT

    t_start = time.perf_counter()
    out = {"version": CALIBRATION_VERSION, "measured_at": time.time(), "host": platform.node(),
           "pid": os.getpid(), "tews_version": _tews_version(), "source": source_hash(),
           "threads": int(numba.get_num_threads()), "repeats": repeats,
           "probe": "flat-bed dam breaks, fixed dt (tews.estimate.probe_scenario); process "
                    "CPU time per step at two particle counts per kernel, median of "
                    "interleaved rounds; wall / CPU per dimension", "dims": {}}
    cpu_pairs: list = []  # (wall, CPU) of the 1D probes: the load factor during calibration
    for dim in dims:
        n1, n2 = PROBE_SIZES[dim]
        k0 = kernels[0]
        probes = {}
        for k in kernels:
            probes[(k, "small")] = load_scenario(probe_scenario(dim, n1, k))
            probes[(k, "large")] = load_scenario(probe_scenario(dim, n2, k))
        for hf in PROBE_H_ALTS:
            probes[(k0, f"h{hf:g}")] = load_scenario(probe_scenario(dim, n2, k0, hf))
        corr = probe_scenario(dim, n2, k0)
        corr["numerics"]["gradient_correction"] = True
        probes[(k0, "correction")] = load_scenario(corr)
        if dim == 1:
            probes[(k0, "bed")] = load_scenario(probe_scenario(1, n2, k0,
                                                               bed_nodes=PROBE_BED_NODES))
        else:
            probes[(k0, "structure")] = load_scenario(probe_scenario(2, n2, k0, structure=True))
        for size, n_p in (("newton_small", n1), ("newton", n2)):
            loose = probe_scenario(dim, n_p, k0)
            loose["numerics"]["newton_tolerance"] = PROBE_LOOSE_TOLERANCE
            probes[(k0, size)] = load_scenario(loose)
        if should_stop is not None and should_stop():
            raise CalibrationAborted()
        _build(probes[(k0, "small")])  # load the kernels before timing
        per_step = {key: [] for key in probes}
        particles, its, images = {}, {}, {}
        dim_pairs: list = []
        for _ in range(repeats):
            for key, sc in probes.items():
                if should_stop is not None and should_stop():
                    raise CalibrationAborted()
                n, steps, _ = _loop_seconds(sc, dim_pairs)
                particles[key], its[key] = n, dim_pairs[-1][2]
                images[key] = dim_pairs[-1][3] * n
                per_step[key].append(dim_pairs[-1][1] / max(steps, 1))  # CPU s per step
        if dim == 1:
            cpu_pairs.extend(dim_pairs)
        entry = {"kernels": {}, "sizes": [n1, n2], "steps": PROBE_STEPS[dim]}
        m = particles[(k0, "large")]
        # the cost of a Newton iteration: both probes of the first kernel against the same
        # with a loose tolerance (about one iteration per solve), pooled (the small probe
        # has the larger difference in iterations, the large one the larger cost)
        pairs = [((k0, "small"), (k0, "newton_small")), ((k0, "large"), (k0, "newton"))]
        work = sum(particles[a] * (its[a] - its[b]) for a, b in pairs)
        b_it = 0.0
        if work > 1.0:
            b_it = max(statistics.median(
                sum(per_step[a][r] - per_step[b][r] for a, b in pairs) / work
                for r in range(repeats)), 0.0)
        entry["B_per_newton_iteration"] = b_it
        entry["newton_probe"] = {"tolerance": PROBE_LOOSE_TOLERANCE,
                                 "particles": [particles[b] for _, b in pairs],
                                 "iterations": [its[b] for _, b in pairs],
                                 "iterations_default": its[(k0, "large")]}
        # every probe's cost at one Newton iteration per solve
        one = {key: [c - particles[key] * b_it * (its[key] - 1.0) for c in cs]
               for key, cs in per_step.items()}
        for k in kernels:
            ab = [_fit_line(particles[(k, "small")], cs, particles[(k, "large")], cl)
                  for cs, cl in zip(one[(k, "small")], one[(k, "large")])]
            entry["kernels"][k] = {
                "A": statistics.median(x[0] for x in ab),
                "B": statistics.median(x[1] for x in ab), "h_factor": PROBE_H_FACTOR,
                "particles": [particles[(k, "small")], particles[(k, "large")]],
                "newton_iterations": [its[(k, "small")], its[(k, "large")]],
                "per_step_s": [statistics.median(per_step[(k, "small")]),
                               statistics.median(per_step[(k, "large")])]}
        per_step = one
        entry["h_probes"] = []
        for hf in PROBE_H_ALTS:
            key = (k0, f"h{hf:g}")
            d_nb = neighbours(dim, k0, hf) - neighbours(dim, k0, PROBE_H_FACTOR)
            slope = statistics.median((ca - cb) / (m * d_nb) for ca, cb in
                                      zip(per_step[key], per_step[(k0, "large")]))
            entry["B_per_neighbour_up" if d_nb > 0 else "B_per_neighbour_down"] = max(slope, 0.0)
            entry["h_probes"].append({"kernel": k0, "h_factor": hf, "particles": particles[key],
                                      "per_step_s": statistics.median(per_step[key])})
        entry["correction_s"] = max(statistics.median(
            (cc - cl) / particles[(k0, "correction")] for cc, cl in
            zip(per_step[(k0, "correction")], per_step[(k0, "large")])), 0.0)
        if dim == 1:
            seg = bed_segments(probes[(k0, "bed")])
            beta = statistics.median((cb - cf) / (m * max(seg, 1e-9)) for cb, cf in
                                     zip(per_step[(k0, "bed")], per_step[(k0, "large")]))
            entry["bed_segment_s"] = max(beta, 0.0)
            entry["bed_probe"] = {"nodes": PROBE_BED_NODES, "particles": m,
                                  "segments_per_particle": seg,
                                  "per_step_s": statistics.median(per_step[(k0, "bed")])}
        else:
            ms = particles[(k0, "structure")]
            n_img = images[(k0, "structure")]
            gamma = statistics.median((cs - cl * ms / m) / max(n_img, 1.0) for cs, cl in
                                      zip(per_step[(k0, "structure")], per_step[(k0, "large")]))
            entry["structure_image_s"] = max(gamma, 0.0)
            entry["structure_probe"] = {"particles": ms, "images": round(n_img, 2),
                                        "per_step_s": statistics.median(
                                            per_step[(k0, "structure")])}
        entry["supports"] = {k: SUPPORT[k] for k in kernels}
        entry["wall_over_cpu"] = (sum(p[0] for p in dim_pairs)
                                  / max(sum(p[1] for p in dim_pairs), 1e-9))
        out["dims"][str(dim)] = entry
    if cpu_pairs:
        out["load_factor"] = max(sum(p[0] for p in cpu_pairs)
                                 / max(sum(p[1] for p in cpu_pairs), 1e-9), 1.0)
    out["seconds"] = time.perf_counter() - t_start
    return out


def merge_calibrations(cals: list[dict]) -> dict | None:
    """One calibration from several (the workers of a service): per dimension and kernel the
    median of A, B, p and the bed cost; ``sources`` lists what was merged."""
    cals = [c for c in cals if c and c.get("version") == CALIBRATION_VERSION]
    if not cals:
        return None
    if len(cals) == 1:
        return dict(cals[0], sources=[_source(cals[0])])
    loads = [c["load_factor"] for c in cals if c.get("load_factor")]
    out = {"version": CALIBRATION_VERSION, "measured_at": min(c["measured_at"] for c in cals),
           "measured_at_newest": max(c["measured_at"] for c in cals),
           "load_factor": statistics.median(loads) if loads else None,
           "probe": cals[0].get("probe"), "threads": cals[0].get("threads"),
           "sources": [_source(c) for c in cals], "dims": {}}
    for dim in sorted({d for c in cals for d in c["dims"]}):
        es = [c["dims"][dim] for c in cals if dim in c["dims"]]
        entry = {"kernels": {}, "sizes": es[0].get("sizes"), "steps": es[0].get("steps")}
        for k in sorted({k for e in es for k in e["kernels"]}):
            ks = [e["kernels"][k] for e in es if k in e["kernels"]]
            entry["kernels"][k] = {"A": statistics.median(x["A"] for x in ks),
                                   "B": statistics.median(x["B"] for x in ks),
                                   "h_factor": ks[0].get("h_factor", PROBE_H_FACTOR)}
        for key in ("B_per_neighbour_up", "B_per_neighbour_down"):
            entry[key] = statistics.median(e.get(key, 0.0) for e in es)
        for key in ("bed_segment_s", "structure_image_s", "wall_over_cpu",
                    "B_per_newton_iteration", "correction_s"):
            vals = [e[key] for e in es if key in e]
            if vals:
                entry[key] = statistics.median(vals)
        entry["supports"] = {k: v for e in es for k, v in e.get("supports", {}).items()}
        out["dims"][dim] = entry
    return out


def _source(cal: dict) -> dict:
    return {k: cal.get(k) for k in ("host", "pid", "owner", "measured_at", "threads", "seconds",
                                    "load_factor") if cal.get(k) is not None}


def _tews_version() -> str:
    import tews

    return tews.__version__


def source_hash() -> str:
    """A hash of the solver's sources (tews/core, simulation, setup, boundaries, sources) and
    of this module (the probes): a cached calibration is measured again when any changes."""
    from tews._cache import digest

    root = Path(__file__).resolve().parent
    files = sorted([*root.glob("core/*.py"), *root.glob("boundaries/*.py"),
                    *root.glob("sources/*.py"), *root.glob("simulation*.py"),
                    *root.glob("setup*.py"), root / "estimate.py"])
    return digest(str(root), [str(f) for f in files])


def _cache_file() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "tews" / "calibration.json"


def _cache_key() -> str:
    import numba

    return (f"{platform.node()}|{platform.machine()}|{os.cpu_count()}|tews {_tews_version()}"
            f"|threads {numba.get_num_threads()}|src {source_hash()}")


def local_calibration(refresh: bool = False, max_age_s: float = CALIBRATION_TTL_S) -> dict:
    """A calibration measured in this process (``calibrate``), cached in memory and on disk
    (per machine, tews version, thread count and solver sources) for ``max_age_s``."""
    with _CAL_LOCK:
        now = time.time()
        mem = _CAL["local"]
        if not refresh and mem is not None and now - mem["measured_at"] < max_age_s \
                and mem.get("source") == source_hash():
            return mem
        path, key = _cache_file(), _cache_key()
        disk = {}
        try:
            disk = json.loads(path.read_text())
            entry = disk.get(key)
            if not refresh and entry and now - entry["measured_at"] < max_age_s \
                    and entry.get("version") == CALIBRATION_VERSION:
                _CAL["local"] = entry
                return entry
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            disk = {}
        cal = calibrate()
        _CAL["local"] = cal
        try:
            disk = {k: v for k, v in disk.items()
                    if isinstance(v, dict) and now - v.get("measured_at", 0) < 7 * 86400}
            disk[key] = cal
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".{os.getpid()}.tmp")
            tmp.write_text(json.dumps(disk))
            tmp.replace(path)
        except OSError:
            pass
        return cal


def set_calibration(cal: dict | None) -> None:
    """Make ``cal`` this process's calibration (a worker, after measuring its own)."""
    _CAL["current"] = cal


def current_calibration() -> dict:
    """The process's calibration: the one set by ``set_calibration``, else ``local_calibration``."""
    return _CAL["current"] or local_calibration()


def unit_costs(cal: dict, dim: int, kernel: str, h_factor: float) -> dict:
    """{"A", "B", "bed_segment_s", "note"} for a scenario's dimension, kernel and h_factor:
    the kernel's probe, B moved by ``B_per_neighbour_up``/``_down`` for each neighbour more or
    fewer than
    the probe's (``neighbours``); an uncalibrated kernel starts from the first calibrated one."""
    entry = cal["dims"].get(str(dim))
    if entry is None:
        raise KeyError(f"the calibration has no {dim}D probes")
    kernels = entry["kernels"]
    k0 = kernel if kernel in kernels else ("quintic" if "quintic" in kernels
                                          else next(iter(kernels)))
    k = kernels[k0]
    d_nb = neighbours(dim, kernel, h_factor) - neighbours(dim, k0, k.get("h_factor",
                                                                         PROBE_H_FACTOR))
    slope = float(entry.get("B_per_neighbour_up" if d_nb > 0 else "B_per_neighbour_down", 0.0))
    b = max(float(k["B"]) + slope * d_nb, 0.2 * float(k["B"]))
    note = f"{dim}D {k0} probe"
    if k0 != kernel:
        note = f"{dim}D: no {kernel} probe; the {k0} probe"
    if abs(d_nb) > 1e-9:
        note += f", B {'+' if d_nb > 0 else '-'} {abs(d_nb):.3g} neighbours x {slope * 1e9:.3g} ns"
    return {"A": float(k["A"]), "B": b,
            "bed_segment_s": float(entry.get("bed_segment_s", 0.0)) if dim == 1 else 0.0,
            "structure_image_s": float(entry.get("structure_image_s", 0.0)),
            "newton_s": float(entry.get("B_per_newton_iteration", 0.0)),
            "correction_s": float(entry.get("correction_s", 0.0)),
            "wall_over_cpu": float(entry.get("wall_over_cpu", 1.0)), "note": note}


# ------------------------------------------------------------------------------ features

def bed_segments(sc: Scenario, parts=None) -> float:
    """1D: the mean number of bed segments under a particle's kernel support at t = 0, minus
    one (0 for a flat or single-slope bed), what the smoothed bed costs per particle."""
    import numpy as np

    from tews.core.kernels import SUPPORT
    from tews.setup import bed_table, layout_1d

    parts = parts if parts is not None else layout_1d(sc)
    bx, _ = bed_table(sc)
    if bx.size <= 3:
        return 0.0
    reach = SUPPORT[sc.numerics.kernel] * parts.h_const / parts.depth0
    lo = np.searchsorted(bx, parts.x - reach)
    hi = np.searchsorted(bx, parts.x + reach)
    return float(np.mean(np.maximum(hi - lo - 1, 0))) if parts.x.size else 0.0


def initial_structure_images(sc: Scenario, parts, h) -> int:
    """2D: the structures' mirror images of the initial layout (the solver's own image
    builders, tews.boundaries.walls.build_images then structures.add_structure_images)."""
    if not sc.structures:
        return 0
    import numpy as np

    from tews.boundaries.structures import add_structure_images, pack_structures
    from tews.boundaries.walls import build_images
    from tews.core.kernels import KERNEL_IDS, SUPPORT

    n = int(parts.x.size)
    kind = KERNEL_IDS[sc.numerics.kernel]
    kappa = float(SUPPORT[sc.numerics.kernel])
    w = sc.walls
    is_wall = np.array([w.x_min == "wall", w.x_max == "wall", (w.y_min or "wall") == "wall",
                        (w.y_max or "wall") == "wall"], dtype=np.int64)
    bounds = np.array([*sc.domain.x, *sc.domain.y], dtype=np.float64)
    boxes = pack_structures(sc, float(np.min(parts.spacing)))[0]
    x, y = np.ascontiguousarray(parts.x, float), np.ascontiguousarray(parts.y, float)
    h = np.ascontiguousarray(h, float)
    cap = 2 * n + 64
    while True:
        tx, ty, tw = np.zeros(cap), np.zeros(cap), np.zeros(cap)
        tsrc, tcode = np.zeros(cap, np.int64), np.zeros(cap, np.int64)
        walls = build_images(x, y, h, n, bounds, is_wall, kappa, tx, ty, tsrc, tcode)
        total = walls
        if walls <= cap:
            total = add_structure_images(boxes, x, y, h, np.ascontiguousarray(parts.volume, float),
                                         np.ascontiguousarray(parts.depth0, float), n, kind, kappa,
                                         bounds, walls, tx, ty, tsrc, tcode, tw)
        if total <= cap:
            return int(total - walls)
        cap = 2 * total


def features(sc: Scenario) -> dict:
    """What the cost model reads from a scenario's initial layout (no run): particles,
    effective particles, extra bed segments (1D), the structures' images (2D) and the
    initial CFL step count (or the fixed step count)."""
    import numpy as np

    out = {"dim": sc.dim}
    if sc.dim == 1:
        from tews.setup import layout_1d

        parts = layout_1d(sc)
        n = int(parts.x.size)
        out.update(n_particles=n, n_eff=n, bed_segments=bed_segments(sc, parts))
        h = parts.h_const / parts.depth0
        speed = np.sqrt(sc.physics.gravity * parts.depth0) + np.abs(parts.u)
        dt0 = float(np.min(h / np.maximum(speed, 1e-12)))
    else:
        from tews.setup2d import layout_2d

        parts = layout_2d(sc)
        n = int(parts.x.size)
        h = np.minimum(parts.h_const / np.sqrt(parts.depth0), parts.h_max)
        out.update(n_particles=n, n_eff=n, bed_segments=0.0,
                   n_structure_images=initial_structure_images(sc, parts, h))
        speed = np.sqrt(sc.physics.gravity * parts.depth0) + np.hypot(parts.u, parts.v)
        dt0 = float(np.min(h / np.maximum(speed, 1e-12)))
    u_slide = max((s.ut or 0.0 for s in sc.landslides), default=0.0)
    if u_slide > 0:
        dt0 = min(dt0, float(np.min(h)) / (u_slide + float(np.max(speed))))
    out["initial_cfl_steps"] = int(math.ceil(sc.duration / max(sc.numerics.cfl * dt0, 1e-300)))
    return out


def stop_times(sc: Scenario):
    """The times at which the run's loop cuts a step short (the solver's rule): only the end,
    1D and 2D, as output and snapshot times are recorded inside steps (dense output,
    tews.outputs.dense)."""
    import numpy as np

    return np.array([0.0, float(sc.duration)])


def fixed_steps(sc: Scenario) -> int:
    """Steps of a fixed-dt run: ceil(interval / dt) for each interval between stops."""
    import numpy as np

    dt = sc.numerics.dt
    gaps = np.diff(stop_times(sc))
    gaps = gaps[gaps > 1e-12 * max(1.0, sc.duration)]
    return int(np.sum(np.ceil(gaps / dt - 1e-9)))


def wall_over_cpu(cal: dict, dim: int) -> tuple[float, str]:
    """Wall seconds per CPU second of the solver's loop now: (factor, how).

    One solver thread (a service worker): the load factor, ``cal["load_now"]`` (a recent
    ``load_factor``, put there by the caller), else the one measured with the calibration.
    Several threads (CPU time then adds up over threads): the dimension's wall / CPU ratio
    measured with the calibration, times load now / load then."""
    now, then = cal.get("load_now"), cal.get("load_factor")
    if (cal.get("threads") or 1) == 1 and (now or then):
        return float(now or then), "one thread: load factor " + (
            "now" if now else "at calibration (no recent one)")
    entry = cal["dims"].get(str(dim), {})
    base = float(entry.get("wall_over_cpu", 1.0))
    scale = min(max(now / then, 0.1), 10.0) if now and then else 1.0
    return base * scale, (f"{cal.get('threads')} threads: wall/CPU at calibration "
                          f"{base:.3g} x load now/then {scale:.3g}")


def _wall(cal: dict, sc: Scenario, feats: dict, steps: float, awake: float = 1.0,
          newton: float | None = None, images: float | None = None):
    """(predicted wall time, unit costs used) for ``steps`` steps; ``newton``: Newton
    iterations per depth solve (default: the probes' default-tolerance figure); ``images``:
    the structures' mean images per evaluation (default: the initial layout's)."""
    u = unit_costs(cal, sc.dim, sc.numerics.kernel, sc.numerics.h_factor)
    if newton is None:
        entry = cal["dims"].get(str(sc.dim), {})
        newton = float(entry.get("newton_probe", {}).get("iterations_default", 1.0))
    b = u["B"] + u["newton_s"] * max(newton - 1.0, 0.0)
    if sc.numerics.gradient_correction:
        b += u["correction_s"]
    if images is None:
        images = feats.get("n_structure_images", 0)
    per_step = (u["A"] + u["structure_image_s"] * images
                + awake * (b * feats["n_eff"]
                           + u["bed_segment_s"] * feats["n_particles"] * feats["bed_segments"]))
    factor, how = wall_over_cpu(cal, sc.dim)
    return steps * per_step * factor, dict(u, per_step_s=per_step * factor,
                                           cpu_per_step_s=per_step, wall_over_cpu_now=factor,
                                           wall_over_cpu_how=how, newton_iterations=newton,
                                           structure_images=images)


# ------------------------------------------------------------------------------ steps

TWIN_BUDGET_S = 0.04       # the step-counting twin's loop budget (s)
TWIN_MIN_PARTICLES = {1: 120, 2: 100}
TWIN_STEP_GROWTH = 3.0     # steps / initial-CFL steps assumed when choosing the twin's factor
TWIN_SECOND_FACTOR = 1.3   # 1D: a second twin at 1.3x the first one's spacing ...
TWIN_OUTLIER = 1.25        # ... and if one counts more than this times the other's steps, the
#                            lower count is used (a single fast, thin particle raises a twin's
#                            count: carrier-greenspan at 3.25x the spacing counts 2.1x the steps
#                            of 3x and 4.2x); otherwise the finer twin's


def twin_scenario(sc: Scenario, f: float) -> tuple[Scenario, float]:
    """The scenario with spacing (and a fixed dt) times f, no outputs, no settling, as written
    (preset standard, no deadline); f is lowered until the twin is valid. Returns (twin, f)."""
    data = sc.model_dump(mode="json")
    while True:
        num = dict(data["numerics"], spacing=sc.numerics.spacing * f, settle=False,
                   preset="standard", deadline_s=None)
        if sc.numerics.dt is not None:
            num["dt"] = sc.numerics.dt * f
        try:
            return load_scenario(dict(data, numerics=num, outputs={})), f
        except ValueError:
            if f <= 1.0:
                raise
            f = max(1.0, f / 1.5)


def count_steps(sc: Scenario, cal: dict, budget_s: float | None = None,
                feats: dict | None = None, threads: int | None = None) -> tuple[int, dict]:
    """(predicted steps, how) of a scenario: the exact count for a fixed step; for CFL steps a
    coarse twin run within ``budget_s`` (see the module doc). ``threads`` caps Numba's threads
    for the twin (the service runs it on one, beside its workers).

    Each stop of a loop (an output time, a piece of the twin) cuts one step short: a run of
    natural step rate r (steps per simulated second) over k intervals takes about
    r T + k / 2 steps, and at least k. The twin's rate is corrected for its own pieces, the
    prediction includes the scenario's stops (``stop_times``).

    The twin also counts Newton iterations per depth solve (a fixed-step scenario runs one for
    this alone). They grow as the spacing coarsens (the depth changes more per step):
    ``how["newton_iterations"]`` = 1 + (twin's - 1) / f, measured within about 0.15 of the
    run's on the reference cases at f = 2. And (2D) the structures' images per evaluation:
    ``how["structure_images"]`` = the twin's images per particle / f x the scenario's
    particles (a face's images are a fixed number of cells deep)."""
    feats = feats or features(sc)
    fixed = sc.numerics.dt is not None
    budget = TWIN_BUDGET_S if budget_s is None else budget_s
    n, dim = feats["n_particles"], sc.dim
    s0 = feats["initial_cfl_steps"]
    intervals = max(len(stop_times(sc)) - 1, 1)
    if fixed:
        steps_fixed = fixed_steps(sc)
        s0 = steps_fixed / TWIN_STEP_GROWTH  # what the twin's cost below assumes
    if budget <= 0:
        if fixed:
            return steps_fixed, {"method": "fixed dt", "initial_cfl_steps": None}
        return max(int(math.ceil(TWIN_STEP_GROWTH * s0)), intervals), {
            "method": "initial CFL x TWIN_STEP_GROWTH (no twin)", "initial_cfl_steps": s0}
    u = unit_costs(cal, dim, sc.numerics.kernel, sc.numerics.h_factor)
    f_max = max(1.0, (n / TWIN_MIN_PARTICLES[dim]) ** (1.0 / dim))

    def cost(f):
        return TWIN_STEP_GROWTH * s0 / f * (u["A"] + u["B"] * n / f ** dim)

    twins = 2 if dim == 1 and not fixed else 1
    f = f_max
    for cand in (1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 11.0, 16.0, 23.0, 32.0):
        if cand >= f_max:
            break
        if cost(cand) * (1.0 + (1.0 / TWIN_SECOND_FACTOR ** 2 if twins == 2 else 0.0)) <= budget:
            f = cand
            break
    info = {"method": "fixed dt" if fixed else "coarse twin",
            "initial_cfl_steps": None if fixed else s0, "budget_s": budget}
    # 1D: the coarser twin runs first (cheaper: it covers more of the duration), the finer one
    # gets the rest of the budget; over the time both covered, the one with fewer steps wins
    factors = [f] if twins == 1 else [f * TWIN_SECOND_FACTOR, f]
    runs, errors, t_start = [], [], time.perf_counter()
    for k, fk in enumerate(factors):
        left = budget - (time.perf_counter() - t_start)
        share = left if k == len(factors) - 1 else left * 0.4
        try:
            twin, fk = twin_scenario(sc, fk)
            r = _run_twin(twin, share, threads)
        except Exception as exc:  # an unstable or invalid twin
            errors.append(f"x{fk:.3g}: {type(exc).__name__}: {str(exc).splitlines()[0][:160]}")
            continue
        r["factor"] = fk
        runs.append(r)
    if errors:
        info["twin_errors"] = errors
    if not runs:  # no twin ran: the initial CFL count, said so
        if fixed:
            return steps_fixed, info
        info["method"] = "initial CFL x TWIN_STEP_GROWTH (the twin failed)"
        return max(int(math.ceil(TWIN_STEP_GROWTH * s0)), intervals), info
    best = runs[-1]
    if len(runs) > 1:
        t_c = min(r["t"] for r in runs)
        at = [_steps_at(r, t_c) * r["factor"] for r in runs]
        # agreeing twins: the finer one (the last); one far above the other: the lower one
        if max(at) > TWIN_OUTLIER * min(at):
            best = runs[int(min(range(len(runs)), key=lambda i: at[i]))]
        info["twins"] = [{"factor": round(r["factor"], 4), "particles": r["particles"],
                          "fraction": round(r["t"] / sc.duration, 4),
                          "full_steps_to_common_time": int(round(x))}
                         for r, x in zip(runs, at)]
        info["common_time_s"] = t_c
    info.update(twin_factor=round(best["factor"], 4), twin_particles=best["particles"],
                twin_steps=best["steps"], twin_pieces=best["pieces"],
                twin_fraction=round(best["t"] / sc.duration, 4),
                twin_s=round(sum(r["seconds"] for r in runs), 4), stops=intervals + 1,
                twin_newton_iterations=round(best["newton"], 4),
                newton_iterations=round(1.0 + max(best["newton"] - 1.0, 0.0) / best["factor"], 4))
    if dim == 2 and sc.structures:
        info["twin_structure_images_per_particle"] = round(best["images"], 6)
        info["structure_images"] = round(best["images"] / best["factor"] * n, 2)
    if best["awake"] < 1.0:
        info["awake_fraction"] = best["awake"]
    if fixed:
        return steps_fixed, info
    rate = best["factor"] * _natural_steps(best) / max(best["t"], 1e-300)
    steps = max(rate * sc.duration + 0.5 * (intervals - 1), intervals)
    return max(int(round(steps)), 1), info


def _natural_steps(r: dict) -> float:
    """A twin's steps less the half step each of its piece ends cut off (not the last)."""
    return max(r["steps"] - 0.5 * (r["pieces"] - 1), 0.5)


def _steps_at(r: dict, t: float) -> float:
    """A twin's natural steps up to time t (linear between its piece ends)."""
    ts, ss = [0.0], [0.0]
    for k, (tk, sk) in enumerate(r["trace"]):
        ts.append(tk)
        ss.append(max(sk - 0.5 * k, 0.0))
    for k in range(1, len(ts)):
        if t <= ts[k] + 1e-15:
            w = (t - ts[k - 1]) / max(ts[k] - ts[k - 1], 1e-300)
            return ss[k - 1] + w * (ss[k] - ss[k - 1])
    return ss[-1]


def _run_twin(twin: Scenario, budget: float, threads: int | None) -> dict:
    """Advance the twin to its end or until the budget is spent, in a few pieces sized from
    the cost so far (the first is 1/256 of the duration). Returns {"steps", "t" (time
    reached), "pieces", "trace" [(t, steps) at each piece end], "particles", "seconds",
    "awake" (fraction of particle-steps computed, numerics.sleep)}."""
    old = None
    if twin.dim == 2 and threads:
        import numba

        old = numba.get_num_threads()
        numba.set_num_threads(max(1, min(threads, old)))
    try:
        run, advance = _build(twin)
        T = twin.duration
        t0 = time.perf_counter()
        piece, trace = T / 256.0, []
        while run.t < T * (1.0 - 1e-12):
            target = T if T - run.t <= 1.05 * piece else run.t + piece
            advance(run, target)
            trace.append((float(run.t), int(run.steps)))
            spent = time.perf_counter() - t0
            if spent >= budget:
                break
            per_s = spent / max(run.t, 1e-300)  # wall seconds per simulated second
            piece = max(T / 256.0, min(4.0 * piece, 0.3 * (budget - spent) / max(per_s, 1e-300)))
        secs = time.perf_counter() - t0
        awake = 1.0
        w = run.extra.get("sleep_window") if isinstance(getattr(run, "extra", None), dict) else None
        if w is not None:
            awake = float(w[2]) / max(run.n0 * run.steps, 1)
        return {"steps": int(run.steps), "t": float(run.t), "pieces": len(trace), "trace": trace,
                "particles": int(run.n0), "seconds": secs, "awake": min(max(awake, 0.0), 1.0),
                "newton": newton_iterations(run), "images": structure_images(run)}
    finally:
        if old is not None:
            import numba

            numba.set_num_threads(old)


# ------------------------------------------------------------------------------ the estimate

def _as_scenario(s) -> Scenario:
    return s if isinstance(s, Scenario) else load_scenario(s)


def error_band(dim: int, preset: str) -> tuple[list[float] | None, str]:
    band = (ERROR_BAND_PCT if dim == 1 else ERROR_BAND_PCT_2D).get(preset)
    if band is None:
        return None, (f"not measured: the {dim}D reference cases have not been run at preset "
                      f"{preset}")
    if dim == 1:
        return list(band), ("range of the 1D reference cases' headline errors at this preset "
                            "(tews bench study); not a bound for an arbitrary scenario")
    return list(band), ("range of the 2D reference cases' headline errors at their validated "
                        "resolutions (README, 2D table); not a bound for an arbitrary scenario")


def quick_estimate(scenario, calibration: dict | None = None, budget_s: float | None = None,
                   threads: int | None = None, resolve_preset: bool = True) -> dict:
    """The predicted loop wall time, particles, steps and error band of a scenario, and the
    basis of the prediction, in tens of milliseconds (see the module doc). ``calibration``:
    unit costs (default: ``current_calibration()``); ``budget_s``: the step-counting twin's
    budget; the scenario's preset or deadline is resolved first unless ``resolve_preset`` is
    false."""
    t0 = time.perf_counter()
    sc = _as_scenario(scenario)
    cal = calibration or current_calibration()
    choice = None
    if resolve_preset:
        sc_run, choice = resolve(sc, cal, budget_s)
    else:
        sc_run = sc
    feats = features(sc_run)
    steps, how = count_steps(sc_run, cal, budget_s, feats, threads)
    wall, u = _wall(cal, sc_run, feats, steps, how.get("awake_fraction", 1.0),
                    how.get("newton_iterations"), how.get("structure_images"))
    preset = choice.preset if choice else sc_run.numerics.preset
    band, band_note = error_band(sc_run.dim, preset)
    age = time.time() - cal.get("measured_at_newest", cal.get("measured_at", time.time()))
    out = {
        "predicted_wall_time_s": wall,
        "n_particles": feats["n_particles"],
        "n_steps": steps,
        "step_s": sc_run.duration / max(steps, 1),
        "fixed_dt": sc_run.numerics.dt is not None,
        "dim": sc_run.dim,
        "preset": preset,
        "preset_reason": choice.reason if choice else None,
        "spacing_m": sc_run.numerics.spacing,
        "error_band_pct": band,
        "error_band_note": band_note,
        "basis": {
            "model": "wall = steps x (A + B x particles + beta x particles x extra bed "
                     "segments + gamma x structure images) x load scale (tews.estimate)",
            "unit_costs": {"A_s_per_step": u["A"], "B_s_per_particle_step": u["B"],
                           "bed_s_per_segment_particle_step": u["bed_segment_s"],
                           "s_per_structure_image_step": u["structure_image_s"],
                           "s_per_particle_newton_iteration": u["newton_s"],
                           "s_per_particle_step_gradient_correction": u["correction_s"]
                           if sc_run.numerics.gradient_correction else 0.0,
                           "newton_iterations_per_solve": u["newton_iterations"],
                           "cpu_s_per_step": u["cpu_per_step_s"],
                           "wall_over_cpu": u["wall_over_cpu_now"],
                           "wall_s_per_step": u["per_step_s"], "note": u["note"]},
            "features": {k: feats[k] for k in ("n_eff", "bed_segments") if k in feats}
            | ({"n_structure_images_initial": feats["n_structure_images"],
                "n_structure_images": u["structure_images"]}
               if sc_run.structures else {}),
            "steps": how,
            "calibration": {"measured_at": cal.get("measured_at"), "age_s": round(age, 1),
                            "probe": cal.get("probe"), "threads": cal.get("threads"),
                            "sources": cal.get("sources") or [_source(cal)]},
            "load": {"at_calibration": cal.get("load_factor"), "now": cal.get("load_now"),
                     "wall_over_cpu": u["wall_over_cpu_now"], "how": u["wall_over_cpu_how"],
                     "note": "load factor: wall / CPU time of a single-threaded loop (1 on an "
                             "idle core); the unit costs are CPU seconds"},
        },
    }
    out["elapsed_ms"] = round(1e3 * (time.perf_counter() - t0), 2)
    return out


def estimate(scenario, calibration: dict | None = None, budget_s: float | None = None) -> dict:
    """``quick_estimate`` with the CLI's fields (name, throughputs) for `tews estimate`."""
    sc = _as_scenario(scenario)
    cal = calibration or current_calibration()
    if "load_now" not in cal:
        cal = dict(cal, load_now=load_factor())
    e = quick_estimate(sc, cal, budget_s)
    ps = e["n_particles"] * e["n_steps"]
    return {"name": sc.name, **e,
            "throughput_particle_steps_per_s": ps / max(e["predicted_wall_time_s"], 1e-300),
            "machine_throughput_particle_steps_per_s": _probe_throughput(cal, sc),
            "initial_cfl_steps": e["basis"]["steps"].get("initial_cfl_steps")}


def _probe_throughput(cal: dict, sc: Scenario) -> float:
    """Particle-steps per wall second of the larger probe for the scenario's dimension,
    kernel and h_factor, at the calibration's load (or ``cal["load_now"]``)."""
    n = PROBE_SIZES[sc.dim][1]
    u = unit_costs(cal, sc.dim, sc.numerics.kernel, sc.numerics.h_factor)
    return n / ((u["A"] + u["B"] * n) * wall_over_cpu(cal, sc.dim)[0])


def format_estimate(e: dict) -> str:
    st = e["basis"]["steps"]
    if st["method"] == "coarse twin":
        how = (f"CFL, counted by a twin at {st['twin_factor']:g}x the spacing "
               f"({st['twin_particles']} particles, {100 * st['twin_fraction']:.0f} % of the "
               f"duration in {1e3 * st['twin_s']:.0f} ms)")
    else:
        how = st["method"]
    band = ("not measured" if e["error_band_pct"] is None else
            f"{e['error_band_pct'][0]:g}-{e['error_band_pct'][1]:g} %")
    u = e["basis"]["unit_costs"]
    cal = e["basis"]["calibration"]
    return (f"{e['name']}: {e['dim']}D, preset {e['preset']} ({e['preset_reason']})\n"
            f"  {e['n_particles']} particles, ~{e['n_steps']} steps ({how})\n"
            f"  predicted wall time {e['predicted_wall_time_s']:.3g} s (loop, once compiled): "
            f"{u['A_s_per_step'] * 1e6:.3g} us/step + {u['B_s_per_particle_step'] * 1e9:.3g} "
            f"ns/particle-step ({u['note']}; calibrated {cal['age_s']:.0f} s ago)\n"
            f"  expected error band {band} (headline measures of the reference cases)")


def main(path: str, as_json: bool = False) -> int:
    from tews.cli import _load

    sc = _load(path)
    if sc is None:
        return 2
    try:
        e = estimate(sc)
    except ValueError as exc:  # a layout with no water (tews run says the same, exit 2)
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(e, indent=2) if as_json else format_estimate(e))
    return 0


# ------------------------------------------------------------------------------ the first model

TWIN_FACTOR = 4.0        # the probe's spacing (and fixed dt) multiplier
TWIN_MIN_PARTICLES_PROBE = 100  # ... lowered so that the twin keeps at least this many particles
TWIN_RUNS = 3            # runs of the twin (median: a shared machine has spikes)


def particles_and_dt0(scenario: Scenario) -> tuple[int, float]:
    """Initial particle count and the first CFL step (or the fixed dt), from the layout."""
    f = features(scenario)
    if scenario.numerics.dt is not None:
        return f["n_particles"], float(scenario.numerics.dt)
    return f["n_particles"], scenario.duration / f["initial_cfl_steps"]


def coarse_twin(sc: Scenario) -> tuple[Scenario, float]:
    """The first model's probe: the scenario with spacing and a fixed dt times f (f =
    TWIN_FACTOR, or less to keep TWIN_MIN_PARTICLES_PROBE), no outputs, no settling."""
    n = particles_and_dt0(sc)[0]
    return twin_scenario(sc, max(1.0, min(TWIN_FACTOR, n / TWIN_MIN_PARTICLES_PROBE)))


def predict(scenario) -> dict:
    """The first model (kept for comparison; 1D): the coarse twin (``coarse_twin``) run over the
    whole duration TWIN_RUNS times and timed; steps = twin steps x f, seconds per
    particle-step = the twin's, wall = particles x steps x that. About 3/16 of the run's cost."""
    from tews.simulation import simulate, warmup

    sc = _as_scenario(scenario)
    n = particles_and_dt0(sc)[0]
    twin, f = coarse_twin(sc)
    warmup()
    walls, per_ps, steps_twin, n_twin = [], [], 0, 0
    while len(walls) < TWIN_RUNS:
        ds, _ = simulate(twin)
        w = float(ds.attrs["wall_time_s"])
        n_twin, steps_twin = int(ds.attrs["n_particles"]), int(ds.attrs["n_steps"])
        walls.append(w)
        per_ps.append(w / max(n_twin * steps_twin, 1))
    cost = statistics.median(per_ps)
    steps = fixed_steps(sc) if sc.numerics.dt is not None else int(round(steps_twin * f))
    return {"n_particles": n, "n_steps": steps, "step_s": sc.duration / max(steps, 1),
            "fixed_dt": sc.numerics.dt is not None, "throughput": 1.0 / cost,
            "predicted_wall_time_s": n * steps * cost,
            "probe": {"factor": f, "particles": n_twin, "steps": steps_twin,
                      "runs": len(walls), "wall_s": statistics.median(walls)}}


def predict_wall(scenario) -> float:
    return predict(scenario)["predicted_wall_time_s"]


def throughput(scenario: Scenario | None = None, refresh: bool = False) -> float:
    """Particle-steps per second of this machine's loop at the larger probe size for the
    scenario's dimension, kernel and h_factor (from ``local_calibration``)."""
    if scenario is None:
        from tews.cases import get_case

        scenario = load_scenario(get_case("stoker"))
    return _probe_throughput(local_calibration(refresh=refresh), scenario)

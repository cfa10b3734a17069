"""2D conservation and determinism: mass to round-off, momentum to round-off in a closed box
without bed slope or friction, results independent of the thread count, walls watertight.

Bounds: relative mass change 1e-13 (volumes are constant, only particles leaving through an open
side can change it, and they are counted); momentum change 1e-12 of sum m |v| (the pair
forces are equal and opposite; the walls are out of reach of the water during the run so only
pair forces act); 1 vs 2 threads: identical to 1e-13 relative (the sums are gathers in a fixed
order, so in practice bit for bit).
"""
from __future__ import annotations

import numba
import numpy as np
import pytest

from tews.core import integrator2d as ig
from tews.scenario import load_scenario
from tews.simulation2d import accelerations, advance, build_run_2d, energy, simulate_2d


def _blob(gradient_correction=False, kernel="wendland"):
    """A square of 0.3 m water over a 0.05 m film, far from the walls of a 4 x 4 m box."""
    return {
        "name": "blob", "dim": 2,
        "domain": {"x": [0.0, 4.0], "y": [0.0, 4.0]},
        "bed": {"kind": "flat", "z": 0.0},
        "water": {"level": 0.0, "regions": [
            {"x": [1.4, 2.6], "y": [1.5, 2.5], "level": 0.05, "velocity": [0.3, -0.1]},
            {"x": [1.7, 2.2], "y": [1.8, 2.3], "level": 0.3, "velocity": [-0.2, 0.4]}]},
        "walls": {"x_min": "wall", "x_max": "wall", "y_min": "wall", "y_max": "wall"},
        "physics": {"manning": 0.0, "viscosity": {"alpha": 0.5, "epsilon": 0.01}},
        "numerics": {"spacing": 0.04, "kernel": kernel, "gradient_correction": gradient_correction},
        "duration": 0.15,
    }


@pytest.mark.parametrize("correction", [False, True])
def test_mass_and_momentum_to_round_off(correction):
    run = build_run_2d(load_scenario(_blob(correction)))
    accelerations(run)
    m0, _, _, px0, py0 = energy(run)
    s, n = run.state, run.n
    scale = 1000.0 * np.sum(s[ig.VOL, :n] * np.hypot(s[ig.U, :n], s[ig.V, :n]))
    advance(run, 0.15)
    assert run.steps > 20
    m1, _, _, px1, py1 = energy(run)
    assert run.n == run.n0
    assert abs(m1 - m0) <= 1e-13 * m0
    assert abs(px1 - px0) <= 1e-12 * scale
    assert abs(py1 - py0) <= 1e-12 * scale
    # the water never came near a wall (so only pair forces acted)
    x, y = s[ig.X, :run.n], s[ig.Y, :run.n]
    assert x.min() > 0.5 and x.max() < 3.5 and y.min() > 0.5 and y.max() < 3.5
    assert run.stats[ig.S_REFLECT] == 0


def _on_one_and_two_threads(scenario, t_end: float) -> list:
    """The runs of ``scenario`` to ``t_end`` on 1 and on 2 threads."""
    before = numba.get_num_threads()
    runs = []
    try:
        for threads in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
            numba.set_num_threads(threads)
            run = build_run_2d(scenario)
            accelerations(run)
            advance(run, t_end)
            runs.append(run)
    finally:
        numba.set_num_threads(before)
    return runs


def test_results_independent_of_thread_count():
    a, b = (r.state[:, :r.n] for r in _on_one_and_two_threads(load_scenario(_blob(True)), 0.08))
    assert a.shape == b.shape
    rows = [ig.X, ig.Y, ig.U, ig.V, ig.DEPTH, ig.H]
    scale = np.abs(a[rows]).max(axis=1, keepdims=True)
    assert np.max(np.abs(a[rows] - b[rows]) / scale) <= 1e-13


def test_results_independent_of_thread_count_with_parallel_step_loops():
    """From tews.core.cells.PARALLEL_LOOPS particles up the step's own loops (kick, drift,
    checks, next CFL step, image copies, the wall guard, the pair buffers' sum) run in parallel
    chunks: a walled wet dam break (its water on all four walls, images everywhere, the
    correction on) of about 30k particles, 1 vs 2 threads, bit for bit."""
    from tews.bench.speed2d import throughput_scenario_2d
    from tews.core.cells import PARALLEL_LOOPS

    raw = throughput_scenario_2d(30_000, 6)
    raw["numerics"].update(dt=None, cfl=0.25, gradient_correction=True)
    scenario = load_scenario(raw)
    a, b = _on_one_and_two_threads(scenario, scenario.duration)
    assert a.n0 >= PARALLEL_LOOPS
    assert a.steps == b.steps >= 3
    assert np.array_equal(a.state[:, :a.n], b.state[:, :b.n])
    assert np.array_equal(a.stats, b.stats)


def test_walls_and_structure_stay_watertight_in_the_dam_break():
    """A dam break on a column at coarse resolution: the run completes (a particle inside the
    column stops it with status 6), every particle stays inside the tank, mass is kept, and the
    result carries the structure's force series."""
    from tews.cases import get_case

    ds, run = simulate_2d(get_case("dam-break-structure", spacing=0.02, duration=1.0))
    s, n = run.state, run.n
    assert n == run.n0
    x, y = s[ig.X, :n], s[ig.Y, :n]
    assert x.min() >= 0.0 and x.max() <= 1.6 and y.min() >= 0.0 and y.max() <= 0.61
    inside = (x > 0.9) & (x < 1.02) & (y > 0.24) & (y < 0.36)
    assert not inside.any()
    assert ds.attrs["mass_relative_error"] < 1e-13
    assert ds.attrs["dim"] == 2
    assert ds["force_x"].dims == ("structure", "time")
    assert list(ds["structure"].values) == ["column"]
    assert np.nanmax(ds["force_x"].values) > 5.0
    # the reflection fallback of the walls (counted) is rare: at most 1 in 1000 particles
    assert ds.attrs["wall_reflections"] <= max(1, run.n0 // 1000)


def test_2d_landslide_makes_a_trough_above_the_slide():
    """A semi-elliptical slide 0.4 m wide on a 15 degree slope (transfer none): the run is
    stable, keeps its mass (outflow counted), and the surface above the slide's start falls
    further than beside it (the classic trough over a submarine slide; Watts et al. 2001)."""
    sc = {"name": "slide2d", "dim": 2,
          "domain": {"x": [-0.1, 2.5], "y": [0.0, 0.8]},
          "bed": {"kind": "slope", "x0": 0.0, "z0": 0.0, "slope_deg": 15.0, "z_min": -0.6},
          "water": {"level": 0.0},
          "walls": {"x_min": "wall", "x_max": "open", "y_min": "wall", "y_max": "wall"},
          "landslides": [{"length": 0.5, "thickness": 0.05, "x0": 1.0, "slope_deg": 15.0,
                          "a0": 1.2, "ut": 1.0, "width": 0.4, "y0": 0.4}],
          "numerics": {"spacing": 0.03, "kernel": "wendland"},
          "duration": 0.8,
          "outputs": {"gauges": [{"name": "above", "x": 1.0, "y": 0.4},
                                 {"name": "side", "x": 1.0, "y": 0.05}], "gauge_dt": 0.02}}
    ds, run = simulate_2d(sc)
    assert "landslides" in ds.attrs["effects_ran"]
    assert ds.attrs["mass_relative_error"] < 1e-12
    above, side = np.nanmin(ds["eta"].values[0]), np.nanmin(ds["eta"].values[1])
    assert above < -2e-3 and above < 1.5 * side, (above, side)


def test_instability_raises_simulation_error():
    from tews.errors import SimulationError

    sc = _blob()
    sc["numerics"].update({"dt": 0.1, "unsafe_dt": True})  # 30 times the stable step
    sc["duration"] = 5.0
    with pytest.raises(SimulationError) as err:
        simulate_2d(sc)
    e = err.value
    assert e.step >= 0 and e.time > 0.0
    assert "t = " in str(e)

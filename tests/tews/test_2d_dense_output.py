"""Dense output in 2D (tews.simulation2d._loop_2d): the outputs do not change the run, and what
they record between two steps is close to what a step landed on the output time gives.

The step sequence is that of a run without outputs: the controller steps to the last state
before an output time, takes the next step in full and blends the two states' records. So the
final state must be bitwise the same whatever the outputs and checkpoints, and each record
must agree with the one a landed step gives to the integrator's accuracy over one step.
"""
from __future__ import annotations

import copy

import numpy as np
import pytest

from tews.cases import get_case
from tews.core import integrator2d as ig
from tews.scenario import load_scenario
from tews.simulation2d import (ForceWriter, GaugeWriter2D, accelerations, advance,
                               build_run_2d, lerp_outputs, simulate_2d)


def _column(**outputs) -> dict:
    sc = get_case("dam-break-structure", spacing=0.03, duration=0.6)
    sc["outputs"] = outputs
    return sc


def _final(sc, **kw):
    ds, run = simulate_2d(copy.deepcopy(sc), **kw)
    n = run.n
    return ds, run, run.state[:, :n].copy(), run.ids[0, :n].copy()


def test_outputs_and_checkpoints_do_not_change_the_steps(tmp_path):
    probe = [{"name": "p", "x": 0.814, "y": 0.305}]
    bare = _column()
    dense = _column(gauges=probe, gauge_dt=0.01, snapshots_at=[0.11, 0.44],
                    maxima={"x": [0.0, 1.6], "y": [0.0, 0.61], "spacing": 0.1},
                    transects=[{"name": "T", "x": [0.2, 1.5], "y": [0.1, 0.1]}])
    sparse = _column(gauges=probe, gauge_dt=0.15)
    _, run0, state0, ids0 = _final(bare)
    for sc, kw in ((dense, {}), (sparse, {}),
                   (sparse, {"checkpoint_every": 0.2, "checkpoint_dir": tmp_path})):
        ds, run, state, ids = _final(sc, **kw)
        assert run.steps == run0.steps
        assert run.t == run0.t == 0.6
        np.testing.assert_array_equal(ids, ids0)
        np.testing.assert_array_equal(state, state0)  # bitwise
        np.testing.assert_array_equal(run.impulse, run0.impulse)


def test_fixed_steps_stay_fixed_between_output_times():
    sc = _column(gauges=[{"name": "p", "x": 0.814, "y": 0.305}], gauge_dt=0.01)
    sc["numerics"]["dt"] = 7e-4  # 0.01 s is not a whole number of steps
    sc.pop("cfl", None)
    sc["numerics"].pop("cfl", None)
    ds, run = simulate_2d(copy.deepcopy(sc))
    # every step but the last (landed on the duration) is 7e-4 s: ceil(0.6 / 7e-4) steps,
    # not the 60 extra a landing on each 0.01 s would add
    assert run.steps == int(np.ceil(0.6 / 7e-4 - 1e-9))
    assert np.isfinite(ds["u"].values[0]).sum() > 40  # the probe is dry until the bore comes


def _landed_series(sc, times):
    """The old way, for comparison: a step lands on every output time."""
    run = build_run_2d(load_scenario(copy.deepcopy(sc)))
    accelerations(run)
    gauges = GaugeWriter2D(run, times.size)
    forces = ForceWriter(run, times.size)
    for k, t in enumerate(times):
        if t > run.t:
            advance(run, float(t))
        for w in (gauges, forces):
            w.put(k, w.sample(run))
    return gauges.data, forces.f, run


def test_blended_records_match_landed_steps():
    """Each record against the one a landed step gives from the same state: at every output
    time t_o the run stops at the last state before it (t_a), one copy takes the full step
    past it and blends, the other lands on t_o. (Two whole runs, one landing every 0.01 s,
    drift apart by truncation error through the impact, so their records differ by 2.5-12 %
    of the peak force, varying with the spacing and the layout: that measures the
    trajectories, not the blend.)"""
    sc = _column(gauges=[{"name": "p", "x": 0.814, "y": 0.305}], gauge_dt=0.01)
    ds, run = simulate_2d(copy.deepcopy(sc))
    _, _, landed = _landed_series(sc, ds["time"].values)
    assert landed.steps > run.steps  # the landings cost steps; dense output does not

    run = build_run_2d(load_scenario(copy.deepcopy(sc)))
    accelerations(run)
    gauges = GaugeWriter2D(run, 1)
    du, dimpulse, peak = [], [], 0.0
    for t_o in ds["time"].values[1:]:
        advance(run, float(t_o), ig.SHORT)
        if run.t >= t_o:
            continue
        other = copy.deepcopy(run)
        a = (gauges.sample(run), ForceWriter.sample(ForceWriter(run, 1), run))
        advance(run, float(t_o), ig.PASS)
        b = (gauges.sample(run), ForceWriter.sample(ForceWriter(run, 1), run))
        w = (t_o - a[1][0]) / (b[1][0] - a[1][0])
        gauge, (_, impulse, _) = lerp_outputs(a[0], b[0], w), ForceWriter.blend(a[1], b[1], w)
        advance(other, float(t_o), ig.LAND)
        du.append(abs(gauge[2, 0] - gauges.sample(other)[2, 0]))
        dimpulse.append(abs(impulse[0, 0] - other.impulse[0, 0]))
        peak = max(peak, abs(other.force[0, 0]))
    assert len(du) > 50 and peak > 10.0
    # measured 0.011 m/s at most (the bore's speed at the probe ~1.9 m/s)
    assert np.nanmax(du) < 0.02
    # a record is the interval mean of the force, impulse / gauge_dt: its error from the blend
    # measured 0.24 N at most, 0.5 % of the peak force (the force itself, within one step of
    # the impact, differs by up to 2.1 N)
    assert max(dimpulse) / 0.01 < 0.02 * peak


def test_interval_mean_forces_add_up_to_the_impulse():
    sc = _column(gauges=[{"name": "p", "x": 0.814, "y": 0.305}], gauge_dt=0.01)
    ds, run = simulate_2d(copy.deepcopy(sc))
    t = ds["time"].values
    f = ds["force_x"].values[0]
    assert np.sum(f[1:] * np.diff(t)) == pytest.approx(run.impulse[0, 0], rel=1e-12, abs=1e-12)


def test_force_blend_is_the_trapezoid_cut_at_the_output_time():
    fa, fb = np.array([[2.0, -1.0]]), np.array([[4.0, 1.0]])
    ia = np.array([[10.0, 0.0]])
    ib = ia + 0.5 * 0.1 * (fa + fb)  # one step of 0.1 s
    t, imp, f = ForceWriter.blend((1.0, ia, fa), (1.1, ib, fb), 0.25)
    assert t == pytest.approx(1.025)
    np.testing.assert_allclose(f, [[2.5, -0.5]])
    np.testing.assert_allclose(imp, ia + 0.025 * 0.5 * (fa + f))  # integral of the line
    _, imp1, _ = ForceWriter.blend((1.0, ia, fa), (1.1, ib, fb), 1.0)
    np.testing.assert_allclose(imp1, ib)


def test_lerp_takes_the_nearer_state_where_one_is_dry():
    a = np.array([1.0, np.nan, 3.0, np.nan])
    b = np.array([2.0, 5.0, np.nan, np.nan])
    np.testing.assert_array_equal(lerp_outputs(a, b, 0.25), [1.25, np.nan, 3.0, np.nan])
    np.testing.assert_array_equal(lerp_outputs(a, b, 0.75), [1.75, 5.0, np.nan, np.nan])

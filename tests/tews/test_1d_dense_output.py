"""Dense output in 1D (tews.outputs.dense, driven by tews.simulation._loop): the outputs do not
change the run, and what they record between two steps is close to what a step landed on the
output time gives.

The step sequence is that of a run without outputs: the controller steps to the last state
before an output time, takes the next step in full and blends the two states' records. So the
final state must be bitwise the same whatever the outputs and checkpoints, awake or asleep
(numerics.sleep), and each record must agree with the one a landed step gives to the
integrator's accuracy over one step.
"""
from __future__ import annotations

import copy

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tews.cases import get_case
from tews.scenario import load_scenario
from tews.simulation import (GaugeWriter, RunupWriter, _accelerations, advance, build_run,
                             simulate)

from same_run import assert_same_end
from test_stability_properties import PROFILED, valid_scenarios


def _final(sc, **kw):
    ds, run = simulate(copy.deepcopy(sc), **kw)
    n = run.n
    return ds, run, run.state[:, :n].copy(), run.ids[0, :n].copy()


def _bare(sc):
    sc = copy.deepcopy(sc)
    sc["outputs"] = {}
    return sc


SCENES = {
    # CFL steps, a dam break
    "stoker": lambda: get_case("stoker", spacing=0.05),
    # run-up, an open end (particles leave), an initial wave
    "carrier-greenspan": lambda: get_case("carrier-greenspan"),
    # the sleeping loop (tews.core.sleep), run-up on a beach
    "synolakis-asleep": lambda: {**get_case("synolakis"),
                                 "numerics": {**get_case("synolakis")["numerics"],
                                              "sleep": True}},
}


@pytest.mark.parametrize("scene", list(SCENES))
def test_outputs_and_checkpoints_do_not_change_the_steps(tmp_path, scene):
    sc = SCENES[scene]()
    _, run0, state0, ids0 = _final(_bare(sc))
    dense = copy.deepcopy(sc)
    dense["outputs"]["gauge_dt"] = round(sc["duration"] / 97.0, 9)  # no whole number of steps
    dense["outputs"]["snapshots_at"] = [round(0.123 * sc["duration"], 9),
                                        round(0.61 * sc["duration"], 9)]
    for s, kw in ((sc, {}), (dense, {}),
                  (sc, {"checkpoint_every": round(sc["duration"] / 3, 9),
                        "checkpoint_dir": tmp_path})):
        ds, run, state, ids = _final(s, **kw)
        assert run.steps == run0.steps
        assert run.t == run0.t == sc["duration"]
        np.testing.assert_array_equal(ids, ids0)
        np.testing.assert_array_equal(state, state0)  # bitwise
    if scene == "synolakis-asleep":
        assert ds.attrs["sleep_awake_fraction"] < 0.9  # the sleeping loop did run


def test_fixed_steps_stay_fixed_between_output_times():
    sc = get_case("stoker", spacing=0.05)
    sc["numerics"]["dt"] = 7e-4  # gauge_dt is not a whole number of steps
    sc["numerics"].pop("cfl", None)
    ds, run = simulate(copy.deepcopy(sc))
    dt_out = float(ds["time"].values[1] - ds["time"].values[0])
    assert abs(dt_out / 7e-4 - round(dt_out / 7e-4)) > 0.1
    # every step but the last (landed on the duration) is 7e-4 s, none cut at an output time
    assert run.steps == int(np.ceil(sc["duration"] / 7e-4 - 1e-9))


def _landed_series(sc, times):
    """The old way, for comparison: a step lands on every output time."""
    run = build_run(load_scenario(copy.deepcopy(sc)))
    _accelerations(run)
    gauges = GaugeWriter(run, times.size)
    runup = RunupWriter(run, times.size)
    for k, t in enumerate(times):
        if t > run.t:
            advance(run, float(t))
        for w in (gauges, runup):
            w.put(k, w.sample(run))
    return gauges, runup, run


def test_blended_records_match_landed_steps():
    """Synolakis' solitary wave up the 1:19.85 beach: gauge and run-up series from dense output
    against a run that lands a step on each output time."""
    sc = get_case("synolakis")
    sc["numerics"]["settle"] = False  # the two runs start from the same laid state
    ds, run = simulate(copy.deepcopy(sc))
    times = ds["time"].values
    gauges, runup, landed = _landed_series(sc, times)
    assert landed.steps > run.steps  # the landings cost steps; dense output does not
    H = 0.0185  # the wave's height over depth 1 (the case's units)
    eta_dense, eta_landed = ds["eta"].values, gauges.eta
    wet = np.isfinite(eta_dense) & np.isfinite(eta_landed)
    assert wet.sum() > 0.85 * wet.size
    # the two trajectories drift apart by truncation error: measured 1.8e-5 H (5025 steps
    # against 5179 landed)
    assert np.max(np.abs(eta_dense[wet] - eta_landed[wet])) < 2e-4 * H
    r_dense, r_landed = ds["runup"].values, runup.z
    ok = np.isfinite(r_dense) & np.isfinite(r_landed)
    assert ok.all()
    # measured 1.7e-5 of the largest run-up
    assert np.max(np.abs(r_dense - r_landed)) < 2e-4 * np.nanmax(r_landed)


@PROFILED
@given(sc=valid_scenarios(), gauge_dt=st.sampled_from([0.013, 0.05, 0.1]),
       snapshot=st.booleans())
def test_outputs_do_not_change_the_run(sc, gauge_dt, snapshot):
    """The same random 1D scenario without any output, and with gauges, run-up and maybe a
    snapshot at an odd time, ends in the bitwise same state after the same steps, or stops
    with the same error at the same step."""
    bare = _bare(sc)
    dense = copy.deepcopy(sc)
    dense["outputs"]["gauge_dt"] = gauge_dt
    dense["outputs"]["runup"] = True
    if snapshot:
        dense["outputs"]["snapshots_at"] = [round(0.37 * sc["duration"], 6)]
    assert_same_end([bare, dense], simulate)

"""Property-based stability in 2D (issue 3 with issue 6's rules): random valid 2D scenarios (a
basin with walls or open sides, a flat, sloping or random grid bed, still water with a raised
or lowered box of it, up to three structures (free, a pier from a wall, two side by side) or
none, any kernel, h_factor, step, layout and correction)
run a short time and keep the invariants, or stop with the solver's own SimulationError:

- every value finite, every depth positive, mass kept to round-off (counting what left through
  an open side);
- a run-up transect's extremes over every step (``max_runup``, ``min_runup``) hold its output
  series' extremes;
- watertight: no particle outside a wall, none inside a structure, after any step (the step
  checks each drift: a particle carried past a wall or into a structure is reflected back and
  counted, ``wall_reflections`` / ``structure_reflections``; one still inside a structure
  after that stops the run with its status, which would fail here). The nightly profile found
  two ways into a box, both kept as tests (tests/tews/test_2d_dam_break.py): round a corner
  diagonally (fixed by the corner's guard, tews.boundaries.structures) and creep at a face as
  a thin film (the reflection).

And the outputs do not change the run (dense output, tews.simulation2d._loop_2d): the same
scenario without outputs and with gauges, a transect and a snapshot at other times ends in the
bitwise same state after the same steps (this property found that the step reaching the end
was landed on the last output time before it, one step more than a run without outputs, and
that 100 x 0.00875 s ended a run an ulp after its duration).

Profiles as in test_stability_properties.py: ``fast`` (fixed seed, a handful of examples, in
``make test``) and ``nightly`` (TEWS_HYPOTHESIS_PROFILE=nightly).
"""
from __future__ import annotations

import copy
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from tews.core import integrator2d as ig
from tews.errors import SimulationError
from tews.scenario import load_scenario

settings.register_profile("tews2d-fast", max_examples=10, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
settings.register_profile("tews2d-nightly", max_examples=150, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
PROFILED = settings(settings.get_profile(
    "tews2d-nightly" if os.environ.get("TEWS_HYPOTHESIS_PROFILE") == "nightly" else "tews2d-fast"))

KERNELS = ["quintic", "cubic", "wendland", "johnson"]
SIDES = ("x_min", "x_max", "y_min", "y_max")


def _r(v, nd=4):
    return round(float(v), nd)


@st.composite
def valid_scenarios_2d(draw):
    lx = _r(draw(st.floats(1.0, 3.0)), 3)
    ly = _r(draw(st.floats(0.15, 1.2)), 3)  # down to narrow channels (both walls in reach)
    level = _r(draw(st.floats(0.05, 0.3)))
    bed_kind = draw(st.sampled_from(["flat", "slope", "grid"]))
    if bed_kind == "flat":
        bed = {"kind": "flat", "z": 0.0}
    elif bed_kind == "slope":  # rising toward x_max: a shoreline when it reaches the level
        deg = _r(draw(st.floats(1.0, 15.0)), 3)
        bed = {"kind": "slope", "x0": _r(lx), "z0": _r(draw(st.floats(0.0, 0.2))),
               "slope_deg": -deg, "z_min": 0.0}
    else:  # a random bumpy grid, below the level at its lowest node
        nxg, nyg = draw(st.integers(2, 5)), draw(st.integers(2, 5))
        xs = np.linspace(0.0, lx, nxg).round(4).tolist()
        ys = np.linspace(0.0, ly, nyg).round(4).tolist()
        z = [[_r(draw(st.floats(-0.05, 0.6 * level))) for _ in xs] for _ in ys]
        z[draw(st.integers(0, nyg - 1))][draw(st.integers(0, nxg - 1))] = -0.05
        bed = {"kind": "grid", "x": xs, "y": ys, "z": z}
    spacing = _r((lx * ly / draw(st.integers(300, 1200))) ** 0.5, 5)
    kernel = draw(st.sampled_from(KERNELS))
    sc = {
        "name": "random-2d", "dim": 2,
        "domain": {"x": [0.0, lx], "y": [0.0, ly]},
        "bed": bed,
        "water": {"level": level},
        "walls": {side: draw(st.sampled_from(["wall", "wall", "open"])) for side in SIDES},
        "physics": {"viscosity": {"alpha": _r(draw(st.floats(0.0, 1.0)), 3), "epsilon": 0.01},
                    "manning": draw(st.sampled_from([0.0, 0.0, 0.01]))},
        "numerics": {"spacing": spacing, "kernel": kernel,
                     "h_factor": _r(draw(st.floats(1.0, 1.6)), 3),
                     "cfl": _r(draw(st.floats(0.1, 0.4)), 3),
                     "volumes": draw(st.sampled_from(["equal", "variable"])),
                     "gradient_correction": draw(st.booleans()), "settle": False},
        "duration": _r(draw(st.floats(0.2, 1.0)), 3),
        "outputs": {"gauges": [{"name": "g", "x": _r(lx / 2), "y": _r(ly / 2)}],
                    "gauge_dt": 0.05},
    }
    # a run-up transect anywhere (two distinct points): its extremes over every step
    ends = [(_r(draw(st.floats(0.02, 0.98)) * lx), _r(draw(st.floats(0.02, 0.98)) * ly))
            for _ in range(2)]
    assume(abs(ends[0][0] - ends[1][0]) + abs(ends[0][1] - ends[1][1]) > 0.05)
    sc["outputs"]["transects"] = [{"name": "t", "x": [ends[0][0], ends[1][0]],
                                   "y": [ends[0][1], ends[1][1]]}]
    if draw(st.booleans()):  # a raised or lowered box of water: a dam break, or a hole
        a, b = draw(st.floats(0.0, 0.6)), draw(st.floats(0.0, 0.6))
        sc["water"]["regions"] = [{"x": [_r(a * lx), _r((a + 0.3) * lx)],
                                   "y": [_r(b * ly), _r((b + 0.4) * ly)],
                                   "level": _r(level + draw(st.floats(-0.04, 0.5)))}]
    boxes = []
    for k in range(draw(st.sampled_from([0, 0, 1, 1, 2, 3]))):
        # columns standing in the water, one of them perhaps from a wall (a pier) or
        # against the one before (a face shared: the box grid's neighbours)
        cx, cy = draw(st.floats(0.3, 0.7)), draw(st.floats(0.3, 0.7))
        w = draw(st.floats(0.05, 0.15))
        x = [_r((cx - w) * lx), _r((cx + w) * lx)]
        y = [_r((cy - w) * ly), _r((cy + w) * ly)]
        how = draw(st.sampled_from(["free", "free", "pier", "beside"]))
        if how == "pier":
            y = [y[0], _r(ly)]
        elif how == "beside" and boxes:
            x = [boxes[-1]["x"][1], _r(boxes[-1]["x"][1] + 2 * w * lx)]
            y = list(boxes[-1]["y"])
        boxes.append({"name": f"box{k}", "x": x, "y": y})
    if boxes:
        sc["structures"] = boxes
    # its seaward end first: a transect drawn from the land to the sea is refused
    # (tews.setup2d.check_transects)
    from tews.setup2d import TransectDirectionError, check_transects

    try:
        check_transects(load_scenario(copy.deepcopy(sc)))
    except TransectDirectionError:
        t = sc["outputs"]["transects"][0]
        t["x"], t["y"] = t["x"][::-1], t["y"][::-1]
    except ValueError:  # an invalid draw: the tests assume it away
        pass
    return sc


@pytest.mark.filterwarnings("ignore:kernel .*square lattice:RuntimeWarning")  # random h_factors
@PROFILED
@given(sc=valid_scenarios_2d())
def test_random_2d_scenarios_keep_the_invariants_or_stop_cleanly(sc):
    from tews.simulation2d import simulate_2d

    try:
        scenario = load_scenario(sc)
    except ValueError:  # e.g. a region or gauge that a box of water or a column makes invalid
        assume(False)
    try:
        ds, run = simulate_2d(scenario)
    except SimulationError as exc:  # the solver's own error, with its diagnosis
        event(f"stopped: {exc.what.split(' (')[0]}")
        assert exc.what and exc.step >= 0 and exc.time >= 0
        assert "structure" not in exc.what  # no particle may enter a structure
        return
    except ValueError as exc:  # no water at all in the layout: refused before the run
        assume("water" not in str(exc).lower())
        raise
    event(f"ran {run.steps // 50 * 50}+ steps")
    if sc.get("structures"):
        event(f"structure reflections: {min(ds.attrs['structure_reflections'], 3)}"
              + ("+" if ds.attrs["structure_reflections"] > 3 else ""))
    s, n = run.state, run.n
    assert np.isfinite(s[:, :n]).all()
    assert n == 0 or s[ig.DEPTH, :n].min() > 0.0
    assert ds.attrs["mass_relative_error"] <= 1e-12
    (x0, x1), (y0, y1) = sc["domain"]["x"], sc["domain"]["y"]
    x, y = s[ig.X, :n], s[ig.Y, :n]
    for side, bad in (("x_min", x < x0), ("x_max", x > x1), ("y_min", y < y0),
                      ("y_max", y > y1)):
        if sc["walls"][side] == "wall":
            assert not bad.any(), side
    for box in sc.get("structures", []):
        (bx0, bx1), (by0, by1) = box["x"], box["y"]
        assert not ((x > bx0) & (x < bx1) & (y > by0) & (y < by1)).any()
    # the run-up extremes over every step hold the output series' extremes, and exist when
    # any output saw the shoreline
    series = ds["runup"].values[0]
    highest, lowest = float(ds["max_runup"].values[0]), float(ds["min_runup"].values[0])
    if np.isfinite(series).any():
        assert highest >= np.nanmax(series) and lowest <= np.nanmin(series)
        assert lowest <= highest
        event("run-up: extremes above the series'" if highest > np.nanmax(series)
              else "run-up: extremes at an output")
    else:
        event("run-up: never wet at an output")


@pytest.mark.filterwarnings("ignore:kernel .*square lattice:RuntimeWarning")  # random h_factors
@PROFILED
@given(sc=valid_scenarios_2d(), gauge_dt=st.sampled_from([0.013, 0.05, 0.1]),
       snapshot=st.booleans())
def test_outputs_do_not_change_the_run(sc, gauge_dt, snapshot):
    """Dense output (tews.simulation2d._loop_2d): the same scenario without any output, and
    with gauges, a transect (and, maybe, a snapshot at an odd time) at another interval, ends
    in the bitwise same state after the same steps, or stops with the same error at the same
    step."""
    import copy

    from same_run import assert_same_end

    from tews.simulation2d import simulate_2d

    bare = copy.deepcopy(sc)
    bare["outputs"] = {}
    dense = copy.deepcopy(sc)
    dense["outputs"]["gauge_dt"] = gauge_dt
    if snapshot:
        dense["outputs"]["snapshots_at"] = [_r(0.37 * sc["duration"])]
    assert_same_end([bare, dense], simulate_2d)

"""Property-based stability (issue 6): random valid scenarios (beds through random points,
random slides, depths, spacings, kernels, viscosity, walls) run a short time and keep the
invariants, or stop with the solver's own SimulationError (with its diagnosis and checkpoint);
random invalid scenarios are rejected by validation (pydantic ValidationError) before any
solver code runs.

Profiles: ``fast`` (default; fixed seed, derandomize=True, a handful of examples, as in
``make test``) and ``nightly`` (many more, random): TEWS_HYPOTHESIS_PROFILE=nightly.
"""
from __future__ import annotations

import copy
import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from tews.core import integrator as ig
from tews.errors import SimulationError
from tews.scenario import load_scenario

settings.register_profile("tews-fast", max_examples=12, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
settings.register_profile("tews-nightly", max_examples=300, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
PROFILE = "tews-nightly" if os.environ.get("TEWS_HYPOTHESIS_PROFILE") == "nightly" else "tews-fast"
PROFILED = settings(settings.get_profile(PROFILE))
INVALID = settings(settings.get_profile(PROFILE), max_examples=(
    60 if PROFILE == "tews-fast" else 1000))

KERNELS = ["quintic", "cubic", "wendland", "johnson"]


@st.composite
def valid_scenarios(draw):
    """A short 1D scenario that validation accepts and that has water in it."""
    length = draw(st.floats(2.0, 12.0))
    n_pts = draw(st.integers(2, 6))
    xs = sorted(draw(st.lists(st.floats(0.01, 0.99), min_size=n_pts, max_size=n_pts, unique=True)))
    xs = [0.0] + [round(x * length, 4) for x in xs] + [round(length, 4)]
    xs = sorted(set(xs))
    zs = [round(draw(st.floats(-1.0, 0.3)), 4) for _ in xs]
    zs[draw(st.integers(0, len(zs) - 1))] = round(draw(st.floats(-1.0, -0.05)), 4)  # some water
    # bed slopes at most 2:1 (steeper beds gained energy while alpha was clipped; see
    # test_no_energy_gain_on_an_8_to_1_bed: could be widened now, not yet re-run at nightly size)
    for k in range(1, len(zs)):
        rise = 2.0 * (xs[k] - xs[k - 1])
        zs[k] = round(min(max(zs[k], zs[k - 1] - rise), zs[k - 1] + rise), 4)
    kernel = draw(st.sampled_from(KERNELS))
    spacing = round(length / draw(st.integers(40, 160)), 5)
    sc = {
        "name": "random",
        "domain": {"x": [0.0, round(length, 4)]},
        "bed": {"kind": "points", "x": xs, "z": zs},
        "water": {"level": 0.0},
        "walls": {"x_min": draw(st.sampled_from(["wall", "open"])),
                  "x_max": draw(st.sampled_from(["wall", "open"]))},
        "physics": {"viscosity": {"alpha": round(draw(st.floats(0.0, 1.0)), 3), "epsilon": 0.01},
                    "manning": draw(st.sampled_from([0.0, 0.0, 0.01, 0.03]))},
        "numerics": {"spacing": spacing, "kernel": kernel,
                     "h_factor": round(draw(st.floats(1.0, 2.0)), 3),
                     "cfl": round(draw(st.floats(0.1, 0.4)), 3),
                     "volumes": draw(st.sampled_from(["variable", "equal"])),
                     "gradient_correction": draw(st.booleans())},
        "duration": round(draw(st.floats(0.1, 0.6)), 3),
        "outputs": {"gauges": [{"name": "g", "x": round(length / 2, 4)}], "runup": draw(st.booleans()),
                    "snapshots_at": [0.0]},
    }
    if draw(st.booleans()):  # a raised (or lowered) box of water: a dam break or a wave
        a = draw(st.floats(0.0, 0.8))
        sc["water"]["regions"] = [{"x": [round(a * length, 4), round((a + 0.2) * length, 4)],
                                   "level": round(draw(st.floats(-0.3, 0.5)), 4)}]
    if draw(st.booleans()):  # a slide on a plane slope instead of the random bed
        theta = draw(st.floats(5.0, 30.0))
        tan = math.tan(math.radians(theta))
        sc["bed"] = {"kind": "slope", "x0": 0.0, "z0": 0.0, "slope_deg": round(theta, 3),
                     "z_min": -round(draw(st.floats(0.3, 1.0)), 3)}
        b = round(draw(st.floats(0.1, 0.5)), 3)
        depth_mid = draw(st.floats(0.05, 0.3))
        thick = round(draw(st.floats(0.2, 0.6)) * depth_mid, 4)
        x0 = round((depth_mid + thick) / tan, 4)
        sc["landslides"] = [{"length": b, "thickness": thick, "x0": x0, "slope_deg": round(theta, 3),
                             "a0": round(draw(st.floats(0.5, 4.0)), 3),
                             "ut": round(draw(st.floats(0.2, 1.5)) * math.sqrt(9.81 * depth_mid), 4)}]
        if draw(st.booleans()):  # Enet & Grilli's saucer instead of the semi-ellipse
            sc["landslides"][0].update(shape="saucer", epsilon=round(draw(st.floats(0.2, 0.9)), 3))
        half = 0.5 * b * math.cos(math.radians(theta))
        assume(x0 - half > 0.0 and x0 + half < length)
    return sc


MIN_PARTICLES = 30


def _resolved(sc) -> bool:
    """Water in it, over at least MIN_PARTICLES columns. Below that the energy bound does not
    hold: measured (before and after the issue-6 changes alike), a 2:1 wedge of 10
    equal-volume columns gained 6 % energy in 0.5 s without viscosity; the same wedge with
    variable volumes kept it to 2e-6."""
    from tews.setup import layout_1d

    try:
        return layout_1d(load_scenario(sc)).x.size >= MIN_PARTICLES
    except ValueError:  # no water at all: see test_a_dry_scenario_is_an_error_before_the_run
        return False


@PROFILED
@given(sc=valid_scenarios())
def test_random_valid_scenarios_keep_the_invariants_or_stop_cleanly(sc, tmp_path_factory):
    from tews.simulation import simulate

    scenario = load_scenario(sc)  # valid by construction: must not raise
    assume(_resolved(sc))
    try:
        ds, run = simulate(scenario, checkpoint_dir=tmp_path_factory.mktemp("ck"))
    except SimulationError as exc:  # the solver's own error, with its diagnosis
        assert exc.what and exc.step >= 0 and exc.time >= 0
        assert exc.checkpoint and os.path.exists(exc.checkpoint)
        return
    a = ds.attrs
    s, n = run.state, run.n
    assert np.isfinite(s[:, :n]).all()
    assert a["min_depth_m"] > 0.0 and (n == 0 or s[ig.DEPTH, :n].min() > 0.0)
    assert a["mass_relative_error"] <= 1e-12
    x0, x1 = sc["domain"]["x"]
    if n:
        if sc["walls"]["x_min"] == "wall":
            assert s[ig.X, :n].min() >= x0
        if sc["walls"]["x_max"] == "wall":
            assert s[ig.X, :n].max() <= x1
    # energy: may grow only by slide work, or by the integration error (bounded by a scale that
    # cannot vanish: |E0| plus the potential energy of the deepest column's mass). The
    # Bonet-Lok gradient correction is not variational and is exempt: measured by the nightly
    # profile, a dam break over a 2:1 bed without viscosity gained 75 J of 14566 with the
    # correction and 1.8 J without it.
    # Water that leaves through an open end takes its (negative, below z = 0) potential energy
    # with it, which raises the total: such runs are exempt too (found by the nightly profile).
    # And the bound needs MIN_PARTICLES columns in the state the run starts from, not only in
    # the layout: settling still water with an open end can drain the lake first (found by the
    # nightly profile in session 11: 4 columns left in a 6 cm pool, energy +3 %).
    if (not sc.get("landslides") and not sc["numerics"]["gradient_correction"]
            and a["mass_outflow_kg"] == 0.0 and n >= MIN_PARTICLES):
        e = ds["energy"].values
        scale = abs(a["energy_initial_J"]) + a["mass_initial_kg"] * 9.81 * 1.0
        assert np.nanmax(e) - e[0] <= 1e-3 * scale
    eta = ds["eta"].values
    assert np.all(np.isfinite(eta) | np.isnan(ds["depth"].values))  # NaN only where dry
    if "runup" in ds and np.isfinite(ds["runup"].values).any():
        # the extremes over every step hold the output series' extremes
        series = ds["runup"].values
        assert float(ds["max_runup"]) >= np.nanmax(series)
        assert float(ds["min_runup"]) <= np.nanmin(series)


# ------------------------------------------------------------------------------ invalid input
BASE = {
    "name": "base",
    "domain": {"x": [0.0, 10.0]},
    "bed": {"kind": "points", "x": [0.0, 10.0], "z": [-1.0, -0.5]},
    "water": {"level": 0.0},
    "numerics": {"spacing": 0.1},
    "duration": 1.0,
    "outputs": {"gauges": [{"name": "g", "x": 5.0}]},
}
NUM = st.floats(allow_nan=True, allow_infinity=True) | st.integers(-10, 10)


def _set(d, path, value):
    d = copy.deepcopy(d)
    cur = d
    for k in path[:-1]:
        cur = cur.setdefault(k, {})
    cur[path[-1]] = value
    return d


@st.composite
def invalid_scenarios(draw):
    kind = draw(st.sampled_from([
        "unknown_field", "negative_spacing", "nan", "gauge_outside", "region_outside",
        "bad_kernel", "bed_not_increasing", "bed_lengths", "duration", "dt_above_limit",
        "slide_outside", "snapshot_late", "coarse_spacing", "interval_order", "h_factor",
        "cfl", "wall_kind", "two_d_fields", "shape_parameter"]))
    b = BASE
    if kind == "unknown_field":
        where = draw(st.sampled_from([(), ("numerics",), ("water",), ("physics",), ("outputs",)]))
        return _set(b, (*where, draw(st.sampled_from(["bogus", "spacingg", "Level"]))), 1.0)
    if kind == "negative_spacing":
        return _set(b, ("numerics", "spacing"), -abs(draw(st.floats(0.0, 10.0))))
    if kind == "nan":
        path = draw(st.sampled_from([("water", "level"), ("duration",), ("numerics", "spacing"),
                                     ("domain", "x")]))
        bad = draw(st.sampled_from([float("nan"), float("inf"), -float("inf")]))
        return _set(b, path, [0.0, bad] if path == ("domain", "x") else bad)
    if kind == "gauge_outside":
        x = draw(st.floats(10.001, 1e6) | st.floats(-1e6, -0.001))
        return _set(b, ("outputs", "gauges"), [{"name": "g", "x": x}])
    if kind == "region_outside":
        return _set(b, ("water", "regions"), [{"x": [draw(st.floats(-5, -0.01)), 3.0], "level": 0.2}])
    if kind == "bad_kernel":
        return _set(b, ("numerics", "kernel"), draw(st.sampled_from(["gauss", "", "Quintic", 3])))
    if kind == "bed_not_increasing":
        return _set(b, ("bed",), {"kind": "points", "x": [0.0, 5.0, 5.0, 10.0], "z": [-1, -1, -1, -1]})
    if kind == "bed_lengths":
        return _set(b, ("bed",), {"kind": "points", "x": [0.0, 10.0], "z": [-1.0]})
    if kind == "duration":
        return _set(b, ("duration",), draw(st.floats(-100.0, 0.0)))
    if kind == "dt_above_limit":
        return _set(b, ("numerics",), {"spacing": 0.1, "dt": draw(st.floats(0.05, 10.0))})
    if kind == "slide_outside":
        return _set(b, ("landslides",), [{"length": 1.0, "thickness": 0.1, "slope_deg": 10.0,
                                          "x0": draw(st.floats(10.5, 100.0)), "a0": 1.0, "ut": 1.0}])
    if kind == "snapshot_late":
        return _set(b, ("outputs", "snapshots_at"), [draw(st.floats(1.001, 100.0))])
    if kind == "coarse_spacing":
        return _set(b, ("numerics", "spacing"), draw(st.floats(2.6, 100.0)))
    if kind == "interval_order":
        return _set(b, ("domain", "x"), [10.0, draw(st.floats(-10.0, 10.0))])
    if kind == "h_factor":
        return _set(b, ("numerics", "h_factor"), draw(st.floats(3.01, 50.0) | st.floats(-5.0, 0.79)))
    if kind == "cfl":
        return _set(b, ("numerics", "cfl"), draw(st.floats(1.01, 10.0) | st.floats(-1.0, 0.0)))
    if kind == "shape_parameter":  # a parameter of another shape, or epsilon outside (0, 1)
        slide = {"length": 1.0, "thickness": 0.1, "slope_deg": 10.0, "x0": 5.0, "a0": 1.0, "ut": 1.0}
        slide.update(draw(st.sampled_from([
            {"shape": "semi_ellipse", "epsilon": 0.5}, {"shape": "truncated_cosine", "period": 2.0,
                                                        "epsilon": 0.5},
            {"shape": "saucer", "period": 2.0}, {"shape": "saucer", "epsilon": 1.0},
            {"shape": "saucer", "epsilon": 0.0}, {"shape": "saucer", "epsilon": -0.3}])))
        return _set(b, ("landslides",), [slide])
    if kind == "wall_kind":
        return _set(b, ("walls",), {"x_min": draw(st.sampled_from(["mirror", "", "Wall"]))})
    return _set(b, ("structures",), [{"name": "s", "x": [1.0, 2.0], "y": [0.0, 1.0]}])


@INVALID
@given(sc=invalid_scenarios())
def test_random_invalid_scenarios_are_rejected_by_validation(sc):
    with pytest.raises(ValidationError):
        load_scenario(sc)


def test_the_base_of_the_invalid_scenarios_is_valid():
    load_scenario(BASE)


def test_a_dry_scenario_is_an_error_before_the_run(tmp_path, capsys):
    """No water anywhere passes the pydantic model (it needs the bed and the level together)
    but is refused while laying out the particles, naming the field, before any jitted code;
    `tews run` exits 2 as for any bad input."""
    import json

    from tews.cli import main
    from tews.simulation import simulate

    dry = _set(BASE, ("water", "level"), -2.0)
    with pytest.raises(ValueError, match="water"):
        simulate(dry)
    path = tmp_path / "dry.json"
    path.write_text(json.dumps(dry))
    assert main(["run", str(path), "-o", str(tmp_path / "r.nc")]) == 2
    assert "water" in capsys.readouterr().err


def test_the_depth_cap_is_taken_only_where_it_holds():
    """Found by the nightly profile (session 11): a still lake ending on a beach in a 2 m basin
    (its h capped at the basin's length, tews.setup.domain_h_cap), 30 equal-volume columns,
    no viscosity. The shoreline column's first Newton iterate passed the cap, and the 1D solve
    accepted the capped depth (0.106 m) although that depth asks for an h below the cap (its
    own root is 0.102 m, h 0.43 m against the cap's 0.67 m): the test for a consistent cap was
    the wrong way round (the 2D solve had it right). At the next step the column left the cap,
    and the energy jumped by 7.8 J (0.84 % of |E0|) and stayed. Now no column is capped at t =
    0 and the energy holds to 1e-8 of |E0|."""
    from tews.simulation import simulate

    sc = {"name": "random", "domain": {"x": [0.0, 2.0]},
          "bed": {"kind": "points", "x": [0.0, 0.25, 0.375, 1.5, 1.75, 1.875, 2.0],
                  "z": [-1.0, -0.5, -0.25, 0.0, 0.0, 0.0, 0.0]},
          "water": {"level": 0.0, "regions": [{"x": [0.0, 0.4], "level": 0.0}]},
          "walls": {"x_min": "wall", "x_max": "wall"},
          "physics": {"viscosity": {"alpha": 0.0, "epsilon": 0.01}, "manning": 0.0},
          "numerics": {"spacing": 0.05, "kernel": "quintic", "h_factor": 1.0, "cfl": 0.25,
                       "volumes": "equal", "gradient_correction": False},
          "duration": 0.5, "outputs": {"gauges": [{"name": "g", "x": 1.0}]}}
    ds, run = simulate(sc)
    e = ds["energy"].values
    assert np.nanmax(e) - e[0] <= 1e-7 * abs(e[0])  # measured 9e-9; 8.4e-3 before the fix
    assert ds.attrs["newton_failures"] == 0


def test_a_lake_drained_by_settling_says_so():
    """Found by the nightly profile (session 11): still water behind an open end drains out of
    it while the run settles it before t = 0 (an open end only lets water out), here all but a
    6 cm pool of 4 columns. The run goes on from what is left, and now says what left: a
    RuntimeWarning and the result's settle_outflow_kg."""
    import warnings

    from tews.setup import layout_1d
    from tews.simulation import RHO, simulate

    sc = {"name": "random", "domain": {"x": [0.0, 2.0]},
          "bed": {"kind": "points", "x": [0.0, 0.25, 0.5, 1.0, 1.5, 1.9375, 2.0],
                  "z": [-1.0, -0.5, 0.0, 0.0, 0.0, 0.0, -0.125]},
          "water": {"level": 0.0}, "walls": {"x_min": "open", "x_max": "wall"},
          "physics": {"viscosity": {"alpha": 0.0, "epsilon": 0.01}},
          "numerics": {"spacing": 0.01527, "h_factor": 2.0},
          "duration": 0.5, "outputs": {"gauges": [{"name": "g", "x": 1.0}]}}
    with pytest.warns(RuntimeWarning, match="settling the still water lost"):
        ds, run = simulate(sc)
    assert run.n < MIN_PARTICLES
    out = ds.attrs["settle_outflow_kg"]
    assert out > 0.0
    # what left and what is left add up to the laid water
    laid = RHO * float(layout_1d(load_scenario(sc)).volume.sum())
    assert out + ds.attrs["mass_initial_kg"] == pytest.approx(laid, rel=1e-12)
    # a closed basin loses nothing and says nothing
    closed = {**sc, "walls": {"x_min": "wall", "x_max": "wall"}}
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        ds2, _ = simulate(closed)
    assert ds2.attrs["settle_outflow_kg"] == 0.0


def test_no_energy_gain_on_an_8_to_1_bed():
    """Found by the nightly profile: a dam break over an 8:1 bed (1 m rise over 0.125 m) without
    viscosity, spacing 0.05 m, gained 1.1 % of |E0| (20 J) in 0.5 s while the grad-h factor was
    clipped at 0.5 (a non-variational force). With the exact factor (tews.core.depth) the energy
    only falls (measured growth 0)."""
    from tews.simulation import simulate

    sc = {"name": "random", "domain": {"x": [0.0, 2.0]},
          "bed": {"kind": "points", "x": [0.0, 0.125, 0.25, 0.5, 1.0, 1.75, 1.875, 2.0],
                  "z": [-1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0]},
          "water": {"level": 0.0, "regions": [{"x": [0.0, 0.4], "level": 0.5}]},
          "physics": {"viscosity": {"alpha": 0.0, "epsilon": 0.01}},
          "numerics": {"spacing": 0.05, "h_factor": 1.0},
          "duration": 0.5, "outputs": {"gauges": [{"name": "g", "x": 1.0}]}}
    ds, _ = simulate(sc)
    e = ds["energy"].values
    assert np.nanmax(e) - e[0] <= 1e-3 * (abs(e[0]) + ds.attrs["mass_initial_kg"] * 9.81)

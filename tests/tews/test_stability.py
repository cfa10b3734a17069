"""The hard cases stay numerically stable (issue 6): each case of tews.validation.stability
runs to its end and keeps its bounds: no NaN/Inf, depth never non-positive, mass to round-off,
energy never growing beyond the stated tolerance (with viscosity it may only fall), no particle
through a wall, no particle faster than the case's physical bound. The measured figures are
printed (``pytest -s``) and collected into the README table at the end.

Longer profiles (finer spacings) run only with TEWS_NIGHTLY=1 (or TEWS_HYPOTHESIS_PROFILE=nightly).
"""
from __future__ import annotations

import os

import numpy as np
import pytest

from tews.cases import get_case
from tews.validation import stability as st

NIGHTLY = os.environ.get("TEWS_NIGHTLY") == "1" or os.environ.get("TEWS_HYPOTHESIS_PROFILE") == "nightly"
nightly = pytest.mark.skipif(not NIGHTLY, reason="nightly profile: set TEWS_NIGHTLY=1")

_RESULTS: dict[str, dict] = {}


def _report(r: st.Result) -> None:
    d = r.as_dict()
    _RESULTS[r.case] = d
    print(f"\n{r.case}: {r.n_particles} particles, {r.n_steps} steps, mass error {r.mass_error:.1e}, "
          f"energy growth {r.energy_growth:+.2e} (bound {r.bounds.energy_growth}), "
          f"energy change {r.energy_change:+.2e}, smallest depth {r.min_depth_m:.3e} m, "
          f"fastest {r.max_speed_m_s:.3g} m/s (bound {r.bounds.max_speed_m_s}), "
          f"Newton failures {r.newton_failures}, h held {r.h_held}, extra {r.extra}")


@pytest.mark.parametrize("name", [c.name for c in st.CASES])
def test_hard_case_stays_stable(name):
    r = st.run_case(st.case(name))
    _report(r)
    assert r.failures() == [], f"{name}: {r.failures()}"


def test_lake_over_steep_bed_stays_at_rest_after_a_converged_settle():
    """The figures behind the bound: 200 s, surface moves by less than 1e-5 m."""
    d = _RESULTS.get("lake-at-rest-steep") or st.run_case(st.case("lake-at-rest-steep")).as_dict()
    assert d["surface_change_m"] < 1e-5
    assert d["settle_steps"] < 20000  # the settle converged (it stops early when at rest)
    assert d["settle_converged"] == 1 and d["settle_final_speed_m_s"] < 1e-7 * np.sqrt(9.81 * 1.0)


def test_a_settle_stopped_at_its_cap_says_so():
    """The default settle (3000 damped steps) stops short on the steep lake: the result says it
    did not converge and with what speed it stopped (then zeroed), not just its step count."""
    d = (_RESULTS.get("lake-at-rest-steep-default-settle")
         or st.run_case(st.case("lake-at-rest-steep-default-settle")).as_dict())
    assert d["settle_steps"] >= 3000
    assert d["settle_converged"] == 0 and d["settle_final_speed_m_s"] > 1e-4


def test_dry_bed_dam_break_in_a_narrow_channel_stays_one_dimensional():
    """1 m of water released down a 0.3 m channel: the front's h grows past half the width, so
    its particles reach both side walls; with images across both (tews.boundaries.walls) the
    flow stays one-dimensional, no particle is pushed into a wall. Before: 851 reflections."""
    d = _RESULTS.get("ritter-2d") or st.run_case(st.case("ritter-2d")).as_dict()
    assert d["wall_reflections"] == 0
    assert d["largest_lateral_speed_m_s"] < 1e-6


def test_short_basin_caps_h_at_its_length():
    """A thin film in a 1D basin shorter than its support (tews.setup.domain_h_cap): four
    columns of 5 cm spreading over a dry 0.1 m box. Uncapped its h reaches 0.0339 m, a support
    of 0.1017 m, longer than the box, where the images at the ends (one reflection each) no
    longer hold every partner; with the cap kappa h stays within the box, the run reaches the
    cap (it binds) and keeps its mass, inside the walls."""
    import tews.simulation as S
    from tews.core import integrator as ig
    from tews.scenario import load_scenario
    from tews.setup import domain_h_cap

    sc = load_scenario({
        "name": "short-box", "dim": 1, "domain": {"x": [0.0, 0.1]},
        "bed": {"kind": "flat", "z": 0.0},
        "water": {"level": 0.0, "regions": [{"x": [0.0, 0.02], "level": 0.05}]},
        "walls": {"x_min": "wall", "x_max": "wall"},
        "numerics": {"spacing": 0.005, "kernel": "quintic", "h_factor": 1.0, "cfl": 0.25},
        "duration": 0.5, "outputs": {"gauges": [{"name": "G", "x": 0.09}], "gauge_dt": 0.01}})
    cap = domain_h_cap(sc)
    assert cap == pytest.approx(0.1 / 3.0)
    lp = S._prepare(sc)
    run = lp.run
    assert np.all(run.state[ig.HMAX, :run.n] <= cap)
    largest, t = 0.0, 0.0
    while t < 0.5 - 1e-9:
        t = round(t + 0.01, 6)
        S.advance(run, t)
        n = run.n
        largest = max(largest, float(run.state[ig.H, :n].max()))
        assert np.all((run.state[ig.X, :n] >= 0.0) & (run.state[ig.X, :n] <= 0.1))
    assert 0.98 * cap <= largest <= cap * (1 + 1e-12)
    ds, _ = S.simulate(sc)
    assert ds.attrs["mass_relative_error"] < 1e-12


@pytest.mark.xfail(strict=True, reason=(
    "measured 1.04 m/s across the channel at 1 s (2026-12-17; the largest speed along it is "
    "4.0 m/s): round-off asymmetry grows exponentially in the expanding 2D dam-break flow "
    "(1e-13 m/s at 0.3 s, 0.02 m/s at 0.6 s in a dry-bed run) for every kernel tried, "
    "0.3-1.5 m/s by 1-2 s (quintic 0.9, wendland 0.96 / 1.3, cubic 1.3, Johnson 1.18 / 1.3 at "
    "1 s; quintic 1.3 on the dry bed stays at 1e-5 m/s at 1 s but reaches 0.34 m/s at spacing "
    "0.01 m, 0.40 m/s by 2 s and 0.75 m/s over the wet bed): a particle-disorder instability "
    "that needs a regularisation not yet in the solver (particle shifting cuts it on a dry "
    "bed, not over the wet one: branch shift-front-exp; XSPH made it worse: xsph-exp). "
    "Where (session 9): on a dry bed the front comes apart into rows farther apart than the "
    "kernel's reach, each a line whose y-chain goes unstable (h ~ d^-beta with beta 0.75 keeps "
    "them attached and the flow symmetric, but makes alpha negative where neighbours thin out: "
    "branch beta-exp); over this wet bed it is the 50x lighter bed particles clumping inside "
    "the bore, their h being their own area. Bound: 5 % of sqrt(g d0)"))
def test_channel_dam_break_stays_one_dimensional():
    """0.5 m onto a 1 cm wet bed down a 0.64 m channel: the depth-averaged flow is
    one-dimensional, so the speed across the channel must stay a small fraction of the wave
    speed (5 % of sqrt(g d0), 0.11 m/s)."""
    d = (_RESULTS.get("dam-break-channel-2d")
         or st.run_case(st.case("dam-break-channel-2d")).as_dict())
    assert d["largest_lateral_speed_m_s"] < 0.05 * np.sqrt(9.81 * 0.5)


def test_volume_ratio_is_1000x():
    d = _RESULTS.get("volumes-1000x") or st.run_case(st.case("volumes-1000x")).as_dict()
    assert d["volume_ratio"] >= 1000.0


def test_stoker_ratios_keep_the_shallow_side_positive():
    """The shallow side of 1:1000 keeps its depth: the smallest depth is the initial 1 mm."""
    d = _RESULTS.get("stoker-1:1000") or st.run_case(st.case("stoker-1:1000")).as_dict()
    assert 0.9e-3 < d["min_depth_m"] <= 1.0e-3 + 1e-9


def test_zzz_table_of_measured_figures():
    """Print the README table of whatever ran above (run alone, it runs every case)."""
    rows = [_RESULTS[c.name] for c in st.CASES if c.name in _RESULTS] or st.table()
    text = st.markdown_table(rows)
    print("\n" + text)
    assert text.count("\n") == len(rows) + 1
    assert all(r["stable"] for r in rows)


# --------------------------------------------------------------------------- nightly profile
@nightly
@pytest.mark.parametrize("ratio", [100, 1000])
def test_nightly_stoker_fine(ratio):
    case = st.HardCase(f"stoker-1:{ratio}-fine", "fine", lambda: get_case(
        "stoker", spacing=0.01, depth_right=1.0 / ratio), st.Bounds(
        energy_growth=1e-4, max_speed_m_s=2.0 * np.sqrt(9.81) * 1.05))
    r = st.run_case(case)
    _report(r)
    assert r.failures() == []


@nightly
def test_nightly_synolakis_breaking_fine():
    case = st.HardCase("synolakis-breaking-fine", "fine", lambda: get_case(
        "synolakis-breaking", spacing=0.025), st.Bounds(energy_growth=1e-3, max_speed_m_s=12.0))
    r = st.run_case(case)
    _report(r)
    assert r.failures() == []

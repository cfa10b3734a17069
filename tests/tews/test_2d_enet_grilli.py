"""enet-grilli (NTHMP BP3, Enet & Grilli 2007): the case's sourced numbers, the lab reader, and a
SMALL run (spacing 0.08 m, 1.2 s, tank cut at x = 3 m: ~1700 particles, about a second once
compiled) that must stay stable, keep its mass, move the slide and make waves at the gauges.
The full-resolution comparison with the lab is ``tews validate enet-grilli``
(tews.validation.enet_grilli); its figures are reported, not bounded.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from tews.cases import enet_grilli as E
from tews.cases import get_case, list_cases
from tews.validation import enet_grilli as V


def test_listed_valid_and_every_submergence_builds():
    from tews.scenario import load_scenario

    assert "enet-grilli" in list_cases()
    for d in E.SUBMERGENCES:
        sc = load_scenario(get_case("enet-grilli", d=d))
        assert sc.dim == 2 and sc.landslides[0].x0 == E.X0[d]
        names = [g.name for g in sc.outputs.gauges]
        assert names == (["g1", "g2", "g3", "g4"] if "3" in E.RECORDED[d] else ["g1", "g2", "g4"])
        assert sc.outputs.gauges[0].x == E.X0[d]  # g1 above the slide's initial middle
    with pytest.raises(ValueError, match="d = 62"):
        get_case("enet-grilli", d=62)


def test_saucer_volume_and_matched_slide():
    # the saucer formula (GeoClaw bp03 maketopo.py) gives the data README's 7.72e-3 m^3
    assert E.saucer_volume() == pytest.approx(E.SAUCER_VOLUME, rel=2e-3)
    sl = get_case("enet-grilli")["landslides"][0]
    assert (sl["shape"], sl["length"], sl["width"], sl["epsilon"]) == (
        "saucer", E.LENGTH, E.WIDTH, E.EPSILON)
    # the saucer's default epsilon is written out: the canonical JSON (the hash) names it
    from tews.scenario import SAUCER_EPSILON, load_scenario

    sc = get_case("enet-grilli")
    del sc["landslides"][0]["epsilon"]
    assert load_scenario(sc).landslides[0].epsilon == SAUCER_EPSILON == E.EPSILON
    sl = get_case("enet-grilli", shape="semi_ellipse")["landslides"][0]
    volume = math.pi ** 2 / 16 * sl["thickness"] * sl["length"] * sl["width"]
    assert volume == pytest.approx(E.SAUCER_VOLUME, rel=1e-3)
    assert sl["width"] / sl["length"] == pytest.approx(E.WIDTH / E.LENGTH, rel=1e-3)
    # the top of the slide at its middle is d deep within 2 mm (contract geometry, table x0)
    for d in E.SUBMERGENCES:
        top = E.X0[d] * math.tan(math.radians(E.SLOPE_DEG)) - E.THICKNESS / math.cos(
            math.radians(E.SLOPE_DEG))
        assert abs(top - d / 1000) < 2.5e-3, (d, top)


def test_the_solvers_saucer_is_the_labs():
    """The scenario model's saucer, as the solver lays it (the quadrature nodes of
    tews.sources.landslide2d times the peak), has the lab slide's volume, and its point rise is
    the formula of GeoClaw's bp03 maketopo.py on the slope (x scaled by cos(theta), the rise by
    1 / cos(theta)); it is continuous: zero on its footprint's edge."""
    from tews.scenario import load_scenario
    from tews.simulation2d import build_run_2d
    from tews.sources.landslide2d import slide_elevation_2d

    run = build_run_2d(load_scenario(get_case("enet-grilli", spacing=0.08, x_max=3.0,
                                                transfer="none")))
    cos_t = math.cos(math.radians(E.SLOPE_DEG))
    peak = E.THICKNESS / cos_t
    assert run.slide_nodes.sum() * peak == pytest.approx(E.saucer_volume(), rel=5e-3)
    state, sy = run.slide_buf, run.slides_y
    x_c = state[0, 0]
    c = math.acosh(1.0 / E.EPSILON)
    for xi, yi in ((0.0, 0.0), (0.05, 0.1), (-0.12, -0.2), (0.15, 0.25), (0.19, 0.0)):
        along = xi / cos_t  # the slide's own coordinate along the slope
        want = peak / (1 - E.EPSILON) * max(
            1 / (math.cosh(2 * c * along / E.LENGTH) * math.cosh(2 * c * yi / E.WIDTH))
            - E.EPSILON, 0.0)
        assert slide_elevation_2d(state, sy, x_c + xi, yi) == pytest.approx(want, abs=1e-12)
    half = 0.5 * E.LENGTH * cos_t
    assert slide_elevation_2d(state, sy, x_c + half * (1 - 1e-9), 0.0) < 1e-8 * peak
    assert slide_elevation_2d(state, sy, x_c, 0.5 * E.WIDTH * (1 - 1e-9)) < 1e-8 * peak


def test_motion_constants_refit_kinematics_file():
    path = V.data_dir() / V.FOLDER / "kinematics.txt"
    k = np.genfromtxt(path, skip_header=1)
    for j, d in enumerate(E.SUBMERGENCES):
        s0, t0 = E.MOTION[d]
        fit = s0 * np.log(np.cosh(k[:, 0] / t0))
        assert np.max(np.abs(fit - k[:, j + 1])) < 1.5e-3, d
        a0, ut = E.kinematics(d)
        assert ut / a0 == pytest.approx(t0) and ut ** 2 / a0 == pytest.approx(s0)


def test_lab_reader_and_trough_rule():
    t, lab = V.lab_gauges(61)
    assert set(lab) == {"g1", "g2", "g3", "g4"} and np.all(np.diff(t) > 0)
    (lo, t_lo), (hi, t_hi) = V.trough_and_crest(t, lab["g1"], 3.0)
    assert lo == pytest.approx(-0.0131, abs=2e-4) and t_lo == pytest.approx(0.46, abs=0.01)
    assert t_lo < t_hi <= t_lo + V.CREST_WINDOW and hi > 0
    t149, lab149 = V.lab_gauges(149)  # one run only for g2, g4: the reader averages what it has
    assert set(lab149) == {"g1", "g2", "g4"} and np.isfinite(lab149["g4"]).all()


@pytest.fixture(scope="module")
def small():
    from tews.validation.cases2d import _simulate

    sc = get_case("enet-grilli", spacing=0.08, duration=1.2, x_max=3.0)
    ds, run, wall = _simulate(sc)
    return sc, ds


def test_small_run_is_stable_and_keeps_mass(small):
    sc, ds = small
    assert ds.attrs["newton_failures"] == 0
    assert ds.attrs["n_particles_final"] == ds.attrs["n_particles"]
    assert abs(ds.attrs["mass_relative_error"]) < 1e-12
    assert abs(ds.attrs["energy_relative_change"]) < 0.01
    assert np.isfinite(ds["eta"].values).all()
    assert ds.attrs["max_speed_m_s"] < 1.5  # the slide runs at ~1.0 m/s by 1.2 s


def test_small_run_slide_moves_under_g1(small):
    sc, ds = small
    depth = ds["depth"].sel(gauge="g1").values
    still = E.X0[61] * math.tan(math.radians(E.SLOPE_DEG))  # 0.148 m without the slide
    # at t = 0 g1 stands over the slide's middle: 62.7 mm of water over it, 79 mm once the
    # Tinti factor thins the slide, more at this coarse spacing (94 mm measured); by 1.2 s the
    # slide (0.29 m long along x) has moved 0.8 m down the slope and the bed under g1 is bare
    assert depth[0] < still - 0.03
    assert depth[-1] > still - 0.01 and depth[-1] - depth[0] > 0.03


def test_small_run_makes_waves_at_the_gauges(small):
    sc, ds = small
    eta = {str(g): ds["eta"].sel(gauge=g).values for g in ds["gauge"].values}
    t = ds["time"].values
    # the first trough (lab: -13.1 mm at 0.46 s); at this spacing a later one, at 1.15 s, is
    # deeper (-10.3 mm with the saucer, -9.6 mm with the matched semi-ellipse)
    k = int(np.argmin(np.where(t < 0.8, eta["g1"], np.inf)))
    assert eta["g1"][k] < -0.005 and 0.3 < t[k] < 0.7
    for g in ("g2", "g3", "g4"):
        assert np.max(np.abs(eta[g])) > 5e-4, g
        assert np.max(np.abs(eta[g][t < 0.2])) < 5e-4, g  # nothing before the wave can arrive


def test_check_rows_on_a_coarse_run():
    rows = V.check_enet_grilli(spacing=0.1, duration=1.0)
    measures = [r["measure"] for r in rows]
    assert "g1 first trough (m)" in measures and "g4 RMS over 0-1 s (m)" in measures
    assert all(r["bound"] is None and r["passed"] is None for r in rows)
    assert all(np.isfinite(r["value"]) for r in rows)


def test_validate_plots_draw_the_checked_run(tmp_path):
    """`tews validate enet-grilli --plots DIR` draws the gauges of the run the check made (no
    second run): plots.draw takes the check's dataset."""
    from tews.validation import enet_grilli as eg
    from tews.validation import plots
    from tews.validation.runner import _as_check

    rows = eg.check_enet_grilli(spacing=0.08, duration=1.2)
    written = plots.draw([_as_check("enet-grilli", rows)], tmp_path)
    assert [p.name for p in written] == ["enet_grilli_d61.png"]
    assert written[0].stat().st_size > 10_000

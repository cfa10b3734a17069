"""2D still water over uneven table beds stays at rest (sph-nswe.md "Hard cases": lake at rest).

The bed the columns see is the bed smoothed by the 2D kernel (tews.core.integrator2d.
bed_forces, via the kernel's marginal), mirrored across x walls, and still water is settled
before t = 0 (tews.simulation2d.settle_2d). Measured before either (quintic, spacing 0.05 m,
5 s): a Gaussian ridge 7.2e-3 m/s, a ramp with two slope kinks 6.6e-3 m/s; after, with the
damped settle: 4e-8 and 1e-6 m/s; with FIRE (the settle's default since): 6e-11 and 2e-8
m/s (the cut slope 2e-8). Bounds: largest speed 1e-5 m/s over 5 s (the 1D lake's bound is
1e-3 m/s over 20 s), surface change 1e-4 m.
"""
import math

import numpy as np
import pytest

from tews import simulation2d as s2
from tews.core import integrator2d as ig
from tews.core.kernels import KERNEL_IDS, marginal_kernel_2d, kernel_w
from tews.scenario import Scenario
from tews.simulation import kernel_moments


def lake(bed: dict, duration: float = 5.0, walls: str = "wall", **numerics) -> dict:
    return {"name": "lake-2d", "dim": 2, "domain": {"x": [0.0, 4.0], "y": [0.0, 1.0]},
            "bed": bed, "water": {"level": 0.0},
            "walls": {"x_min": walls, "x_max": walls, "y_min": "wall", "y_max": "wall"},
            "numerics": {"spacing": 0.05, "kernel": "quintic", "h_factor": 1.3, "cfl": 0.25,
                         **numerics},
            "duration": duration,
            "outputs": {"gauges": [{"name": "G", "x": 2.0, "y": 0.5}], "gauge_dt": 0.5}}


RIDGE = {"kind": "points", "x": [0.0] + [1.0 + 0.01 * k for k in range(201)] + [4.0],
         "z": [-0.5] + [round(-0.5 + 0.2 * math.exp(-((1.0 + 0.01 * k - 2.0) / 0.3) ** 2), 12)
                        for k in range(201)] + [-0.5]}
RAMP = {"kind": "points", "x": [0.0, 1.5, 2.5, 4.0], "z": [-0.5, -0.5, -0.3, -0.3]}
# a slope cut by both x walls: the smoothed bed is mirrored there (simulation2d.mirrored_table)
CUT_SLOPE = {"kind": "points", "x": [0.0, 4.0], "z": [-0.3, -0.6]}


def test_marginal_kernel_has_unit_integral_and_matches_the_2d_kernel_along_a_line():
    for name, kid in KERNEL_IDS.items():
        q = np.linspace(-3.0, 3.0, 6001)
        w = marginal_kernel_2d(kid, q)
        assert abs(np.trapezoid(w, q) - 1.0) < 1e-5, name
        assert np.allclose(w, w[::-1])  # even
        # at q = 0.4: a direct fine sum of W_2D along the line
        t = np.linspace(-3.0, 3.0, 60001)
        direct = np.trapezoid([kernel_w(kid, 2, math.hypot(0.4, v), 1.0) for v in t], t)
        assert abs(marginal_kernel_2d(kid, np.array([0.4]))[0] - direct) < 1e-5 * max(direct, 1)
        m = kernel_moments(name, dim=2)
        assert m[0, 0] == 0.0 and abs(m[0, -1] - 1.0) < 1e-12 and abs(m[1, -1]) < 1e-12


def test_the_smoothed_table_bed_equals_a_direct_2d_convolution():
    """bed_forces' d zbar/dx against a brute-force 2D convolution of the ramp with W."""
    from tews.core.bed import smoothed_bed

    kid = KERNEL_IDS["quintic"]
    moments = kernel_moments("quintic", dim=2)
    bx = np.array(RAMP["x"], dtype=float)
    bz = np.array(RAMP["z"], dtype=float)
    x = np.array([1.45, 1.5, 1.62, 2.49, 3.0])
    h = np.full(x.size, 0.065)
    z = np.empty(x.size)
    gx = np.empty(x.size)
    gh = np.empty(x.size)
    smoothed_bed(bx, bz, x, h, x.size, z, gx, gh, moments, 3.0)
    s = np.linspace(-0.2, 0.2, 801)
    sx, sy = np.meshgrid(s, s)
    w = np.vectorize(lambda r: kernel_w(kid, 2, r, 0.065))(np.hypot(sx, sy))
    da = (s[1] - s[0]) ** 2
    for k, xi in enumerate(x):
        direct = np.sum(np.interp(xi + sx, bx, bz) * w) * da
        assert abs(z[k] - direct) < 2e-6
        dd = (np.sum(np.interp(xi + 1e-4 + sx, bx, bz) * w)
              - np.sum(np.interp(xi - 1e-4 + sx, bx, bz) * w)) * da / 2e-4
        assert abs(gx[k] - dd) < 1e-3


def settle_and_check_rest(run, seconds: float = 5.0, max_speed: float = 1e-5,
                          max_surface_change: float = 1e-4, level_within: float | None = None):
    """Settle a built run (settle_2d must converge; with ``level_within``, the settled surface
    must be within it of the level 0), then hold it to the module's bounds over ``seconds``:
    largest speed and surface change. Returns (vmax, deta)."""
    s2.accelerations(run)
    settled = s2.settle_2d(run)
    assert settled["settle_converged"], settled
    if level_within is not None:
        assert np.abs(s2.surface(run)).max() < level_within, np.abs(s2.surface(run)).max()
    vmax, deta = s2.rest_drift(run, seconds)
    assert vmax < max_speed, vmax
    assert deta < max_surface_change, deta
    return vmax, deta


@pytest.mark.parametrize("bed", [RIDGE, RAMP, CUT_SLOPE], ids=["ridge", "ramp", "cut-slope"])
def test_still_water_over_an_uneven_table_bed_stays_at_rest(bed):
    sc = Scenario.model_validate(lake(bed))
    run = s2.build_run_2d(sc)
    assert run.flags[ig.F_BED] == ig.BED_SMOOTHED
    settle_and_check_rest(run)


def test_without_settling_the_laid_lattice_moves_and_the_result_says_if_it_settled():
    """The settle is what brings the ridge to rest (the laid lattice is 1 % off balance), and
    simulate_2d records it."""
    sc = Scenario.model_validate(lake(RIDGE, duration=1.0, settle=False))
    run = s2.build_run_2d(sc)
    s2.accelerations(run)
    s2.advance(run, 1.0)
    n = run.n
    assert np.hypot(run.state[ig.U, :n], run.state[ig.V, :n]).max() > 1e-3
    ds, _ = s2.simulate_2d(lake(RIDGE, duration=0.5))
    assert ds.attrs["settle_steps"] > 0 and ds.attrs["settle_converged"] == 1


def test_a_flat_bed_costs_no_bed_force_and_no_settling():
    sc = Scenario.model_validate(lake({"kind": "flat", "z": -0.5}))
    run = s2.build_run_2d(sc)
    assert run.flags[ig.F_BED] == ig.BED_FLAT
    ds, _ = s2.simulate_2d(lake({"kind": "flat", "z": -0.5}, duration=0.5))
    # the laid lattice is at rest already (accelerations ~1e-13 m/s^2): no damped step
    assert ds.attrs["settle_steps"] == 0 and ds.attrs["settle_converged"] == 1


@pytest.mark.parametrize("shape", ["semi_ellipse", "saucer"])
def test_the_smoothed_slide_force_is_the_gradient_of_its_smoothed_rise(shape):
    """A 2D slide acts by its kernel-smoothed rise zbar_s(x, h) (tews.sources.landslide2d): the
    force and the h-derivative are the exact derivatives of that one function (finite
    differences of the quadrature agree to 1e-6 relative), and the quadrature integrates the
    slide's volume; for the semi-ellipse and for the saucer (Enet & Grilli 2007)."""
    from tews.sources.landslide import SHAPE_CODES
    from tews.sources.landslide2d import (add_smoothed_slides_2d, slide_nodes_2d,
                                          smoothed_slide_rise_2d)

    kid = KERNEL_IDS["wendland"]
    # one slide: x_c 1.0, half footprint 0.15, peak 0.08, y0 0, width 0.5 (saucer: eps 0.717)
    eps = 0.717
    state = np.array([[1.0, 0.15, 0.08, SHAPE_CODES[shape], eps if shape == "saucer" else 0.0]])
    sy, w = slide_nodes_2d(np.array([[0.0, 0.5]]), state, h_min=0.026)
    vol = 0.08 * w.sum()
    if shape == "semi_ellipse":  # separable: the mean of sqrt(1 - q^2) over [-1, 1] is pi / 4
        mean = (math.pi / 4) ** 2
    else:  # the mean of (sech(C q) sech(C p) - eps)+ / (1 - eps) over the square, midpoints
        c = math.acosh(1 / eps)
        q = -1 + (np.arange(4000) + 0.5) / 2000
        sech = 1 / np.cosh(c * q)
        mean = np.clip(np.outer(sech, sech) - eps, 0, None).mean() / (1 - eps)
    exact = 0.08 * 0.3 * 0.5 * mean
    assert abs(vol - exact) < 2e-3 * exact
    pts = np.array([[1.0, 0.0], [1.14, 0.05], [1.16, -0.2], [0.9, 0.26], [0.82, 0.0]])
    h = 0.034
    n = pts.shape[0]
    ax, ay, dzdh = np.zeros(n), np.zeros(n), np.zeros(n)
    add_smoothed_slides_2d(kid, state, sy, w, pts[:, 0].copy(), pts[:, 1].copy(),
                           np.full(n, h), n, ax, ay, dzdh, 1.0)
    e = 1e-6
    for i, (x, y) in enumerate(pts):
        def z(a, b, hh):
            return smoothed_slide_rise_2d(kid, state, sy, w, a, b, hh)
        gx = (z(x + e, y, h) - z(x - e, y, h)) / (2 * e)
        gy = (z(x, y + e, h) - z(x, y - e, h)) / (2 * e)
        gh = (z(x, y, h + e) - z(x, y, h - e)) / (2 * e)
        scale = max(abs(gx), abs(gy), 1e-3)
        assert abs(-ax[i] - gx) < 1e-6 * scale + 1e-9
        assert abs(-ay[i] - gy) < 1e-6 * scale + 1e-9
        assert abs(dzdh[i] - gh) < 1e-6 * max(abs(gh), 1e-3) + 1e-9


@pytest.mark.xfail(strict=True, reason=(
    "measured 0.098 m/s at 5 s (session 16; 4.8e-4 at 1 s, 0.0022 at 2 s, 0.0145 at 3 s, "
    "0.2 m/s by 10 s): the settled shoreline (first wet row 2 mm deep) is linearly unstable, "
    "about x4.5 a second, the growing columns the last wet rows; from round-off alone, not "
    "nudged, the settled beach reaches 9e-9 m/s at 8 s, 1e-5 at 12 s, 0.17 m/s at 20 s; "
    "viscosity alpha 0.5 "
    "(0.039 m/s at 5 s) does not cure it. It also stalls the settle round a pier on this "
    "beach once the pier's convex corners are damped (docs/validation.md)"))
def test_a_settled_shoreline_nudged_by_noise_stays_at_rest():
    """A plane 6 degree beach with its shoreline (2.5 x 1 m, spacing 0.025 m, quintic 1.3),
    settled (FIRE converges in about 500 steps: 2.5e-10 m/s), then every column nudged by
    1e-4 m/s a component (seed 1): the noise must not grow (bound 1.5e-4 m/s at 5 s; in
    deep still water it decays, tests/tews/test_2d_dam_break.py's seeded basin)."""
    from tews.scenario import load_scenario

    run = s2.build_run_2d(load_scenario({
        "name": "beach", "dim": 2, "domain": {"x": [0, 2.5], "y": [0, 1.0]},
        "bed": {"kind": "slope", "x0": 0.0, "z0": 0.15, "slope_deg": 6.0, "z_min": -0.3},
        "water": {"level": 0.0}, "numerics": {"spacing": 0.025}, "duration": 5.0,
        "outputs": {}}))
    s2.accelerations(run)
    assert s2.settle_2d(run)["settle_converged"]
    n = run.n
    s2.nudge(run, 1e-4)
    s2.advance(run, 5.0)
    assert np.hypot(run.state[ig.U, :n], run.state[ig.V, :n]).max() < 1.5e-4

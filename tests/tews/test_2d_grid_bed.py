"""2D grid beds act by their kernel-smoothed bed, and still water over them stays at rest.

The bed a column feels is zbar(x, y, h), the bilinear grid bed (mirrored across walls) smoothed
by the column's 2D kernel at its own h, tabulated once per run and interpolated in the step
(tews.core.gridbed2d: bicubic B-spline in x, y, Catmull-Rom in ln h); the force is -g grad F
and dF/dh goes into the pressure weights, the exact derivatives of the interpolant F.
Measured before (the point slope of the bilinear bed; quintic 1.3, spacing 0.05 m, 5 s after
settling): a 0.2 m 2D Gaussian bump in mid-basin 0.025 m/s, the same bump meeting a y wall
0.055 m/s (settling never converged; the laid state was kept). After: 7e-8 and 1.7e-7 m/s.
"""
import math

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

from tews import simulation2d as s2
from tews.core import gridbed2d as gb
from tews.core import integrator2d as ig
from tews.scenario import Scenario
from tests.tews.test_2d_lake_at_rest import settle_and_check_rest

SPACING, H_FACTOR = 0.05, 1.3
H0 = SPACING * H_FACTOR


def bump_bed(length_y: float, yc: float, width2: float, grid: float = 0.02):
    """z = -0.5 + 0.2 exp(-((x - 2)^2 + (y - yc)^2) / width2) on a grid of ``grid`` m."""
    gx = np.round(np.linspace(0.0, 4.0, int(round(4.0 / grid)) + 1), 9)
    gy = np.round(np.linspace(0.0, length_y, int(round(length_y / grid)) + 1), 9)
    X, Y = np.meshgrid(gx, gy)
    gz = (-0.5 + 0.2 * np.exp(-((X - 2.0) ** 2 + (Y - yc) ** 2) / width2)).round(12)
    return gx, gy, gz


# mid-basin: a bump of width 0.3 m in a 4 x 2 m basin, nowhere near a wall
CENTRE = (2.0, 1.0, 0.09)
# the bump centred in a 4 x 1 m basin meets both y walls with a slope of 0.16 across them
AT_WALL = (1.0, 0.5, 0.1)


def lake(bump, duration: float = 5.0, **numerics) -> dict:
    gx, gy, gz = bump_bed(*bump)
    return {"name": "grid-lake-2d", "dim": 2,
            "domain": {"x": [0.0, 4.0], "y": [0.0, float(gy[-1])]},
            "bed": {"kind": "grid", "x": gx.tolist(), "y": gy.tolist(), "z": gz.tolist()},
            "water": {"level": 0.0},
            "walls": {"x_min": "wall", "x_max": "wall", "y_min": "wall", "y_max": "wall"},
            "numerics": {"spacing": SPACING, "kernel": "quintic", "h_factor": H_FACTOR,
                         "cfl": 0.25, **numerics},
            "duration": duration,
            "outputs": {"gauges": [{"name": "G", "x": 2.0, "y": float(gy[-1]) / 2}],
                        "gauge_dt": 0.5}}


@pytest.fixture(scope="module")
def centre_tables():
    gx, gy, gz = bump_bed(*CENTRE)
    levels, coef = gb.smoothed_grid_tables("quintic", gx, gy, gz, (0.0, 4.0), (0.0, 2.0),
                                           (True, True, True, True), H0, 10.0 * H0)
    return (gx, gy, gz), levels, coef


def _quintic_w(r, h):
    q = r / h
    f = (np.clip(3.0 - q, 0.0, None) ** 5 - 6.0 * np.clip(2.0 - q, 0.0, None) ** 5
         + 15.0 * np.clip(1.0 - q, 0.0, None) ** 5)
    return 7.0 / (478.0 * math.pi) / (h * h) * f


def _reflect(v, lo, hi):
    v = np.where(v < lo, 2.0 * lo - v, v)
    return np.where(v > hi, 2.0 * hi - v, v)


def _direct(bed, x, y, h, n=601):
    """int int z_e W dx' dy' by the trapezoid rule on n x n points over the kernel's square
    (z_e: the bilinear bed by scipy, mirrored across the four walls of the 4 x 2 m basin)."""
    gx, gy, gz = bed
    interp = RegularGridInterpolator((gy, gx), gz, method="linear")
    s = np.linspace(-3.0 * h, 3.0 * h, n)
    sx, sy = np.meshgrid(s, s)
    w = _quintic_w(np.hypot(sx, sy), h)
    tw = np.ones(n)
    tw[[0, -1]] = 0.5
    w = w * np.outer(tw, tw) * (s[1] - s[0]) ** 2
    pts = np.column_stack([_reflect(y + sy.ravel(), 0.0, 2.0), _reflect(x + sx.ravel(), 0.0, 4.0)])
    return float(np.sum(interp(pts) * w.ravel()))


def _table(levels, coef, x, y, h):
    out = np.empty((4, 1))
    gb.grid_bed_at(levels, coef, np.array([x]), np.array([y]), np.array([h]), out)
    return out[:, 0]


@pytest.mark.parametrize("h_over_h0", [1.0, 1.2, 2.5])
def test_the_tabulated_smoothed_bed_matches_a_direct_2d_convolution(centre_tables, h_over_h0):
    """zbar and its derivatives from the tables against a direct convolution of the bilinear
    bed (on the bump's top, its flanks, and 0.03 m from a wall). Bounds: zbar 1.5e-4 m
    (measured up to 9e-5 m between levels, 1e-5 m on a level), grad zbar 1e-3 (measured
    6e-4; the slopes reach 0.43), d zbar/dh 8 % + 2e-3 (Catmull-Rom's derivative across a
    factor sqrt 2 of h; measured up to 6 % on the bump's top)."""
    bed, levels, coef = centre_tables
    h = h_over_h0 * H0
    e = 1e-4
    for x, y in ((2.0, 1.0), (2.13, 1.07), (1.8, 0.77), (2.0, 0.03)):
        z, zx, zy, zh = _table(levels, coef, x, y, h)
        direct = _direct(bed, x, y, h)
        dx = (_direct(bed, x + e, y, h) - _direct(bed, x - e, y, h)) / (2 * e)
        dy = (_direct(bed, x, y + e, h) - _direct(bed, x, y - e, h)) / (2 * e)
        dh = (_direct(bed, x, y, h * (1 + 1e-3)) - _direct(bed, x, y, h * (1 - 1e-3))) / (2e-3 * h)
        assert abs(z - direct) < 1.5e-4, (x, y, z, direct)
        assert abs(zx - dx) < 1e-3 and abs(zy - dy) < 1e-3, (x, y, zx, dx, zy, dy)
        assert abs(zh - dh) < 0.08 * abs(dh) + 2e-3, (x, y, zh, dh)


def test_a_flat_grid_is_reproduced_and_walls_mirror_the_bed(centre_tables):
    """The kernel weights sum to 1 (a flat bed comes back flat, to float32 rounding), and
    across a wall the smoothed bed is mirrored: no slope across it, where the bed itself
    slopes across the wall (the AT_WALL bump)."""
    gx, gy, gz = bump_bed(*CENTRE)
    levels, coef = gb.smoothed_grid_tables("quintic", gx, gy, np.full_like(gz, -0.5),
                                           (0.0, 4.0), (0.0, 2.0), (True,) * 4, H0, 10.0 * H0)
    for h in (0.4 * H0, H0, 3.3 * H0, 12.0 * H0):
        z, zx, zy, zh = _table(levels, coef, 1.234, 0.56, h)
        assert abs(z + 0.5) < 1e-7 and abs(zx) < 1e-5 and abs(zy) < 1e-5 and abs(zh) < 1e-5
    gx, gy, gz = bump_bed(*AT_WALL)
    levels, coef = gb.smoothed_grid_tables("quintic", gx, gy, gz, (0.0, 4.0), (0.0, 1.0),
                                           (True,) * 4, H0, 10.0 * H0)
    for x in (1.9, 2.0, 2.2):
        for h in (H0, 2.0 * H0):
            assert abs(_table(levels, coef, x, 0.0, h)[2]) < 2e-4  # the point slope: 0.16
            assert abs(_table(levels, coef, x, 1.0, h)[2]) < 2e-4
    # open sides: clamped, so the tables exist and the slope across y = 0 is not mirrored away
    levels, coef = gb.smoothed_grid_tables("quintic", gx, gy, gz, (0.0, 4.0), (0.0, 1.0),
                                           (True, True, False, False), H0, 10.0 * H0)
    assert _table(levels, coef, 2.0, 0.0, H0)[2] > 0.05


def test_the_force_is_the_exact_gradient_of_the_interpolant(centre_tables):
    """grid_bed_point's d/dx, d/dy and d/dh against central differences of its own zbar, at
    h on a level (h0), between levels, near the thin-film cap, and clamped below and above
    the table (d/dh = 0 there): the force is the gradient of one C1 function of (x, y, h),
    so an energy exists and settling can find its minimum. Bounds: 1e-6 relative in x, y
    (measured 6e-9), 2e-5 in h (measured 2e-6; at a level F is C1, not C2)."""
    _, levels, coef = centre_tables
    e = 1e-6
    for x, y in ((2.0, 1.0), (2.113, 1.071), (1.8, 0.77), (2.31, 0.02), (0.01, 1.5)):
        for h_over_h0 in (0.3, 1.0, 1.37, 2.0, 9.9, 40.0):
            h = h_over_h0 * H0
            z, zx, zy, zh = _table(levels, coef, x, y, h)
            fx = (_table(levels, coef, x + e, y, h)[0] - _table(levels, coef, x - e, y, h)[0]) / (2 * e)
            fy = (_table(levels, coef, x, y + e, h)[0] - _table(levels, coef, x, y - e, h)[0]) / (2 * e)
            fh = (_table(levels, coef, x, y, h * (1 + e))[0]
                  - _table(levels, coef, x, y, h * (1 - e))[0]) / (2 * e * h)
            tol = 1e-6 * max(abs(zx), abs(zy), 1e-2)
            assert abs(zx - fx) < tol and abs(zy - fy) < tol, (x, y, h_over_h0, zx, fx, zy, fy)
            # C1, not C2, in h at a level (h0, 2 h0): there the difference straddles two cubics
            assert abs(zh - fh) < 2e-5 * max(abs(zh), 1e-2), (x, y, h_over_h0, zh, fh)
            if h_over_h0 in (0.3, 40.0):
                assert zh == 0.0


def test_grid_beds_are_smoothed_by_default_and_flat_grids_cost_nothing():
    sc = Scenario.model_validate(lake(CENTRE))
    run = s2.build_run_2d(sc)
    assert run.flags[ig.F_BED] == ig.BED_GRID_SMOOTHED
    levels, coef = run.bed[7], run.bed[8]
    # levels from h0 / 2 to past the thin-film cap h0 / sqrt(0.01)
    assert abs(levels[0, gb.L_H] - 0.5 * H0) < 1e-12 and levels[-2, gb.L_H] >= 10.0 * H0
    # memory: ~190 bytes per particle here (3200 particles), float32 coefficients
    assert gb.table_bytes(levels, coef) < 250 * run.n
    flat = lake(CENTRE)
    flat["bed"]["z"] = np.full((len(flat["bed"]["y"]), len(flat["bed"]["x"])), -0.5).tolist()
    run = s2.build_run_2d(Scenario.model_validate(flat))
    assert run.flags[ig.F_BED] == ig.BED_FLAT and run.bed[8].size == 0


@pytest.mark.parametrize("bump", [CENTRE, AT_WALL], ids=["mid-basin", "meeting-a-wall"])
def test_still_water_over_a_2d_grid_bump_stays_at_rest(bump):
    """After settle_2d (FIRE), 5 s of still water: largest speed below 1e-5 m/s, surface change
    below 1e-4 m (measured 7e-8 m/s, 1e-8 m in mid-basin; 1.7e-7 m/s, 3e-8 m at the wall;
    settled in 2000 steps each).

    The settled surface zbar + d (column_bed) is not exactly the level: the equilibrium of the
    pressure weights (1 + 2 beta) / alpha is 1 % shallower over the bump's top, -3.4 mm
    (z_b + d reads +4.9 mm there); the laid lattice, before settling, reads zbar + d = level
    to 4e-5 m (3e-4 m by a wall). Bound 5e-3 m."""
    run = s2.build_run_2d(Scenario.model_validate(lake(bump)))
    settle_and_check_rest(run, level_within=5e-3)


def test_still_water_on_a_plane_grid_beach_with_its_shoreline_stays_at_rest():
    """A 1:6.7 beach as a grid bed, its shoreline at x = 3.33 m (the thin columns laid there
    have h down to 0.5 h0): FIRE settles it in about 500 steps, where 3000 damped steps left
    1.6e-6 m/s and the laid state ran 0.06 m/s at the shoreline. Bounds as above (measured
    4e-8 m/s over 5 s)."""
    gx = np.round(np.linspace(0.0, 4.0, 201), 9)
    gy = np.round(np.linspace(0.0, 1.0, 51), 9)
    sc = lake(AT_WALL)
    sc["bed"] = {"kind": "grid", "x": gx.tolist(), "y": gy.tolist(),
                 "z": np.tile(np.round(-0.5 + 0.15 * gx, 12), (gy.size, 1)).tolist()}
    sc["domain"]["y"] = [0.0, 1.0]
    run = s2.build_run_2d(Scenario.model_validate(sc))
    settle_and_check_rest(run)


def test_a_grid_bed_run_warms_the_grid_kernels_in_its_compile_time():
    """The first run over a grid bed in a process warms the grid bed's kernels with a tiny run
    counted in its ``compile_time_s`` (tews.simulation2d._compile_once); a run over another bed
    does not pay for them. A fresh process, so that nothing before has warmed them."""
    import json
    import subprocess
    import sys

    code = (
        "import json, warnings; warnings.simplefilter('ignore')\n"
        "import tews.simulation2d as s2\n"
        "from tews.cases import get_case\n"
        "flat, _ = s2.simulate_2d(get_case('radial-dam-break', spacing=0.08))\n"
        "after_flat = bool(s2._COMPILED.get('grid'))\n"
        "grid, _ = s2.simulate_2d(get_case('thacker-2d', spacing=0.2))\n"
        "print(json.dumps({'after_flat': after_flat, 'after_grid': bool(s2._COMPILED.get('grid')),"
        " 'grid_compile': grid.attrs['compile_time_s']}))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got == {**got, "after_flat": False, "after_grid": True}
    assert got["grid_compile"] > 0.0  # the grid warm-up, counted (the 2D kernels were warm)

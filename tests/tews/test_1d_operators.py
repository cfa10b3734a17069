"""Unit tests of the 1D operators: kernels, neighbour walk, depth summation, variational forces,
conservation. Fast (each well under a second once compiled)."""
from __future__ import annotations

import numpy as np
import pytest

from tews.cases import get_case
from tews.core import integrator as ig
from tews.core.depth import depth_sums_1d
from tews.core.kernels import KERNEL_IDS, SUPPORT, kernel, kernel_w
from tews.core.neighbours import build_extended, neighbours_brute
from tews.scenario import load_scenario
from tews.simulation import _accelerations, build_run, energy, simulate

KERNELS = list(KERNEL_IDS)


@pytest.mark.parametrize("name", KERNELS)
def test_kernel_normalised_in_1d(name):
    kid, kappa = KERNEL_IDS[name], SUPPORT[name]
    for h in (0.3, 1.0, 2.7):
        r = np.linspace(0.0, kappa * h, 20001)
        w = np.array([kernel_w(kid, 1, v, h) for v in r])
        integral = 2.0 * np.trapezoid(w, r)  # both sides of the origin
        assert integral == pytest.approx(1.0, abs=2e-7)


@pytest.mark.parametrize("name", KERNELS)
def test_kernel_compact_support_and_positivity(name):
    kid, kappa = KERNEL_IDS[name], SUPPORT[name]
    h = 0.7
    assert kernel_w(kid, 1, kappa * h, h) < 1e-30  # zero up to the round-off of r / h
    assert kernel_w(kid, 1, kappa * h * 1.01, h) == 0.0
    r = np.linspace(0.0, kappa * h * 0.999, 500)
    assert all(kernel_w(kid, 1, v, h) > 0.0 for v in r)
    # monotone decreasing in r
    w = [kernel_w(kid, 1, v, h) for v in r]
    assert np.all(np.diff(w) <= 1e-15)


@pytest.mark.parametrize("name", KERNELS)
def test_kernel_derivatives_match_finite_differences(name):
    kid, kappa = KERNEL_IDS[name], SUPPORT[name]
    h, eps = 0.9, 1e-6
    for q in np.linspace(0.05, kappa - 0.05, 37):
        r = q * h
        w, dwdr, dwdh = kernel(kid, 1, r, h)
        fd_r = (kernel_w(kid, 1, r + eps, h) - kernel_w(kid, 1, r - eps, h)) / (2 * eps)
        fd_h = (kernel_w(kid, 1, r, h + eps) - kernel_w(kid, 1, r, h - eps)) / (2 * eps)
        assert dwdr == pytest.approx(fd_r, rel=1e-5, abs=1e-7)
        assert dwdh == pytest.approx(fd_h, rel=1e-5, abs=1e-7)
        # the scaling identity dW/dh = -(D W + r dW/dr) / h for D = 1
        assert dwdh == pytest.approx(-(w + r * dwdr) / h, rel=1e-12, abs=1e-14)


@pytest.mark.parametrize("name", KERNELS)
def test_kernel_gradient_consistency_on_a_lattice(name):
    """sum_j V_j (x_j - x_i) dW/dx_i(x_i - x_j) = 1 on a uniform lattice (the first-moment
    condition behind the pressure gradient: -int r W'(r) dr = int W dr = 1)."""
    kid, kappa = KERNEL_IDS[name], SUPPORT[name]
    dx, h = 0.1, 0.3  # h = 3 dx: the lattice error of the sum is below 1e-3 for every kernel
    x = np.arange(-50, 51) * dx
    total = 0.0
    for xj in x:
        r = abs(-xj)
        if 0.0 < r < kappa * h:
            _, dwdr, _ = kernel(kid, 1, r, h)
            # dW/dx_i at x_i = 0 for the pair (0, xj): dW/dr * (0 - xj) / r
            total += dx * (xj - 0.0) * dwdr * (0.0 - xj) / r
    if name != "johnson":
        assert total == pytest.approx(1.0, abs=1e-3)
    else:
        # Johnson's quadratic has a cusp at r = 0 (dW/dr(0) != 0): the lattice sum of its first
        # moment converges only as O(dx / h). Measured 0.972 at h = 3 dx.
        assert total == pytest.approx(1.0, abs=0.03)


def _extended(x, h, vol, x_lo, x_hi, walls=(True, True)):
    n = x.size
    cap = 3 * n + 16
    ext = [np.zeros(cap) for _ in range(4)] + [np.zeros(cap, dtype=np.int64)]
    offset, total = build_extended(x, np.zeros(n), vol, h, n, x_lo, x_hi, walls[0], walls[1],
                                   True, True, 3.0, *ext)
    return ext, offset, total


def test_neighbour_walk_equals_brute_force():
    """The sorted walk of the depth sums visits exactly the brute-force neighbour set."""
    rng = np.random.default_rng(3)
    x = np.sort(rng.uniform(1.0, 9.0, 400))
    h = rng.uniform(0.02, 0.08, x.size)
    vol = rng.uniform(0.5, 2.0, x.size) * 0.01
    kid = KERNEL_IDS["quintic"]
    ext, offset, total = _extended(x, h, vol, 0.0, 10.0, walls=(False, False))
    ext_x, ext_vol = ext[0], ext[2]
    for i in range(0, x.size, 7):
        k = offset + i
        walk, _ = depth_sums_1d(kid, ext_x, ext_vol, total, k, h[i])
        nbr = [j for j in range(total) if j != k and abs(ext_x[k] - ext_x[j]) < 3.0 * h[i]]
        brute = vol[i] * kernel_w(kid, 1, 0.0, h[i]) + sum(
            ext_vol[j] * kernel_w(kid, 1, abs(ext_x[k] - ext_x[j]), h[i]) for j in nbr)
        assert walk == pytest.approx(brute, rel=1e-13)
    # and the symmetric brute-force set (used for pairs) is what a full scan finds
    nb = neighbours_brute(x, h, x.size, 3.0, 200)
    assert set(nb) == {j for j in range(x.size)
                       if j != 200 and abs(x[200] - x[j]) < 3.0 * max(h[200], h[j])}


@pytest.mark.parametrize("name", KERNELS)
def test_depth_summation_reproduces_uniform_depth(name):
    """Still water 0.8 m on a flat bed: the solved depth equals 0.8 m to 1e-6 in the interior
    (the lattice-sum calibration of the volumes, tews.setup.layout_1d)."""
    sc = get_case("lake-at-rest")
    sc.update({"bed": {"kind": "flat", "z": 0.0}, "water": {"level": 0.8}, "duration": 0.01,
               "outputs": {"gauges": []}})
    sc["numerics"].update({"kernel": name, "spacing": 0.1, "settle": False,
                           "h_factor": 1.0 if name == "quintic" else 1.3})
    run = build_run(load_scenario(sc))
    _accelerations(run)
    d = run.state[ig.DEPTH, :run.n]
    x = run.state[ig.X, :run.n]
    interior = (x > 2.0) & (x < 23.0)
    assert np.max(np.abs(d[interior] - 0.8)) < 1e-6
    # the walls' ghost images keep it uniform right up to the wall too (to 1e-6 as well)
    assert np.max(np.abs(d - 0.8)) < 1e-6


def _still_box(kernel_name="quintic", correction=False, viscosity=None, bed_amplitude=0.1):
    sc = get_case("lake-at-rest")
    rng = np.random.default_rng(5)
    xs = np.linspace(0.0, 25.0, 26)
    sc.update({"bed": {"kind": "points", "x": xs.tolist(),
                       "z": (bed_amplitude * np.sin(xs / 3.0)).round(6).tolist()},
               "water": {"level": 0.5, "initial": {"x": xs.tolist(),
                                                   "eta": (0.5 + 0.02 * rng.standard_normal(26)).round(6).tolist()}},
               "duration": 0.5, "outputs": {"gauges": []}})
    sc["physics"] = {"viscosity": viscosity}
    sc["numerics"].update({"kernel": kernel_name, "spacing": 0.25, "settle": False,
                           "newton_tolerance": 1e-13, "newton_max_iterations": 60,
                           "gradient_correction": correction})
    return sc


@pytest.mark.parametrize("bed_amplitude, rel, abs_g", [(0.0, 1e-6, 1e-7), (0.1, 1e-3, 2e-6)])
def test_forces_are_the_gradient_of_the_energy(bed_amplitude, rel, abs_g):
    """Variational SPH: m_i a_i = -dE/dx_i with E = sum m g (zbar_b + d/2) (kinetic part zero
    at rest). Central differences of the potential energy against the accelerations. On a flat
    bed to 1e-6; on an uneven bed to 1e-3, the accuracy of the tabulated kernel moments of the
    smoothed bed (tews.simulation.kernel_moments, 4097 points)."""
    run = build_run(load_scenario(_still_box(bed_amplitude=bed_amplitude)))
    _accelerations(run)
    acc = run.state[ig.ACC, :run.n].copy()
    mass = 1000.0 * run.state[ig.VOL, :run.n]
    x0 = run.state[ig.X, :run.n].copy()
    eps = 1e-6
    checked = 0
    for i in range(5, run.n - 5, 9):
        e = []
        for s in (+1, -1):
            run.state[ig.X, :run.n] = x0
            run.state[ig.X, i] = x0[i] + s * eps
            _accelerations(run)
            e.append(energy(run)[2])
        force = -(e[0] - e[1]) / (2 * eps)
        assert force / mass[i] == pytest.approx(acc[i], rel=rel, abs=abs_g * 9.81)
        checked += 1
    assert checked > 5


def test_energy_conserved_without_viscosity():
    """No viscosity, no friction: velocity Verlet keeps the energy to O(dt^2) over 0.5 s."""
    ds, _ = simulate(_still_box())
    assert abs(ds.attrs["energy_relative_change"]) < 1e-5
    assert ds.attrs["mass_relative_error"] < 1e-13


def test_momentum_conserved_on_flat_bed_without_walls_contact():
    """Pair forces are antisymmetric: on a flat bed, water away from the walls keeps its total
    momentum to round-off over a short run."""
    sc = get_case("stoker", duration=0.2)
    sc["domain"]["x"] = [-5.0, 15.0]
    sc["water"] = {"level": 0.0, "regions": [{"x": [2.0, 8.0], "level": 0.5},
                                            {"x": [4.0, 6.0], "level": 1.0}]}
    ds, run = simulate(sc)
    u = run.state[ig.U, :run.n]
    m = 1000.0 * run.state[ig.VOL, :run.n]
    momentum = float(np.sum(m * u))
    scale = float(np.sum(m * np.abs(u)))
    assert scale > 1.0  # it moved
    assert abs(momentum) < 1e-12 * scale * run.steps


@pytest.mark.parametrize("case", ["stoker", "ritter", "thacker", "watts-c2"])
def test_mass_conserved_to_round_off(case):
    overrides = {"duration": 0.3}
    if case == "thacker":
        overrides = {"periods": 0.2}
    ds, _ = simulate(get_case(case, **overrides))
    assert ds.attrs["mass_relative_error"] < 1e-13


def test_graded_layout_keeps_a_deep_beach_at_rest():
    """numerics.grading_depth: spacing * max(1, sqrt(d / d_g)). On a 1:10 beach 500 m deep the
    columns are 20x fewer than a uniform layout, their depth is the still depth to 1e-3 before
    settling, and the water stays at rest (largest speed below 1e-3 m/s over 50 s)."""
    from tews.setup import graded_spacing

    sc = get_case("carrier-greenspan", duration=50.0)
    sc["water"].pop("initial")
    sc["outputs"]["snapshots_at"] = []
    sc["domain"]["x"] = [-600.0, 5000.0]
    run = build_run(load_scenario(sc))
    _accelerations(run)
    x, d = run.state[ig.X, :run.n], run.state[ig.DEPTH, :run.n]
    inner = (x > 100.0) & (x < 4500.0)
    assert np.max(np.abs(d[inner] - 0.1 * x[inner]) / (0.1 * x[inner])) < 1e-3
    assert run.n < 5000.0 / 2.5 / 3
    assert graded_spacing(np.array([1.0, 10.0, 1000.0]), 2.5, 10.0).tolist() == [2.5, 2.5, 25.0]
    ds, _ = simulate(sc)
    assert ds.attrs["max_speed_m_s"] < 1e-3
    assert ds.attrs["mass_relative_error"] < 1e-13


def _pair_collapse():
    """A film of unit columns (spacing 1, volume 1) with a light particle (volume 0.55, a
    1.8x heavier partner) closing in on the middle column geometrically, r = 0.5 * 0.7^k, one
    depth solve per position with the last solved depth as the first guess: each root is
    within the jump bounds of the one before, so only the spike test can see the collapse.
    Returns the light particle's (depth, bound) after each solve."""
    from tews.core.depth import depth_solve_1d

    h_factor, kind = 1.3, KERNEL_IDS["quintic"]
    film = np.arange(21, dtype=np.float64)
    vol = np.r_[np.ones(21), 0.55]
    h_const = h_factor * vol
    h_max = 100.0 * h_factor * vol
    depth = np.ones(vol.size)
    h = h_const / depth
    alpha = np.ones(vol.size)
    bound = np.zeros(vol.size)
    out = []
    for k in range(25):
        x = np.r_[film, 10.0 + 0.5 * 0.7 ** k]
        order = np.argsort(x, kind="mergesort")
        xs, vs = x[order], vol[order]
        d, hh, a, b = depth[order], h[order], alpha[order], bound[order]
        depth_solve_1d(kind, xs, vs, xs.size, 0, xs.size, h_const[order], h_max[order], d, hh,
                       a, b, 1e-10, 30)
        depth[order], h[order], alpha[order], bound[order] = d, hh, a, b
        out.append((depth[-1], bound[-1]))
    return out


def test_depth_solve_holds_a_gradually_collapsing_pair():
    """The collapsed root of an overlapping pair (tews.core.depth, "Degenerate roots"): a
    light particle sitting on a heavier one has a root with h ~ their separation, and its
    depth grows as 1 / r. Reached gradually the root passes the jump test at every solve;
    the spike test (depth more than SPIKE_MAX times both adjacent particles') holds h, so
    the depth stays a few times the film's instead of growing without bound."""
    out = _pair_collapse()
    depths = np.array([d for d, _ in out])
    bounds = np.array([b for _, b in out])
    # apart, its own root: the film's depth plus its own volume's share
    assert bounds[0] == 0 and 1.0 < depths[0] < 1.6
    assert (bounds[-10:] == 2).all()  # held while it overlaps (measured from r = 0.059)
    # the explicit sum at the held h: bounded (measured 5.7 x the film's depth; without the
    # spike test the depth grows as 1 / r, past 10^3 at r = 1e-4)
    assert depths.max() < 8.0

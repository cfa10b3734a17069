"""Run-up in 1D and along 2D transects (tews.outputs.runup, tews.simulation.RunupWriter,
tews.simulation2d.TransectWriter).

The shoreline column's pick against a brute-force search, independent of the particles'
storage order; the step loop's tracking restricted to candidates picks the same column; and
on a bore running up a beach, ``max_runup`` is the maximum over every step: a run with one
output every 0.1 s gives the highest run-up that a run sampling every step records (in 1D
too, with and without quiet water asleep).
"""
from __future__ import annotations

import copy

import numpy as np
import pytest

from tews.core.bed2d import TABLE
from tews.outputs import runup2d as runup  # the 2D run-up functions

BED = (TABLE, np.array([0.0, 1.0]), np.array([-0.2, 0.2]), np.zeros(2), np.zeros(2),
       np.zeros((2, 2)))  # a plane beach rising 0.4 m over x in [0, 1]
NO_SLIDES = (np.zeros((1, 5)), np.zeros((0, 7)))


def _lines():
    """Three transects: along x, diagonal, and one landward toward -x."""
    rows = []
    for (x0, y0), (x1, y1) in (((0.0, 0.5), (1.0, 0.5)), ((0.1, 0.1), (0.9, 0.8)),
                               ((0.9, 0.3), (0.2, 0.3))):
        length = np.hypot(x1 - x0, y1 - y0)
        rows.append((x0, y0, (x1 - x0) / length, (y1 - y0) / length, length, 0.05))
    return np.array(rows)


def _cloud(seed, n=600):
    rng = np.random.default_rng(seed)
    # a lattice part (ties in the distance along the x transect) and a random part
    gx, gy = np.meshgrid(np.arange(0.0, 1.0, 0.05), np.arange(0.4, 0.6, 0.025))
    x = np.concatenate([gx.ravel(), rng.uniform(-0.1, 1.1, n)])
    y = np.concatenate([gy.ravel(), rng.uniform(-0.1, 1.1, n)])
    depth = rng.choice([0.0, 1e-7, 0.01, 0.05], x.size)
    return x, y, depth


def _brute_force(x, y, depth, pid, lines, d_wet):
    out = []
    for x0, y0, ex, ey, length, band in lines:
        along = (x - x0) * ex + (y - y0) * ey
        across = -(x - x0) * ey + (y - y0) * ex
        ok = (depth > d_wet) & (np.abs(across) <= band) & (along >= -band) & (along <= length + band)
        if not ok.any():
            out.append(-1)
            continue
        best = along[ok].max()
        tied = np.nonzero(ok & (along == best))[0]
        out.append(int(tied[np.argmin(pid[tied])]))
    return np.array(out)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_shoreline_column_is_the_most_landward_wet_particle_in_the_band(seed):
    x, y, depth = _cloud(seed)
    lines = _lines()
    pid = np.arange(x.size)
    column = np.empty(lines.shape[0], dtype=np.int64)
    runup.shoreline_columns_2d(x, y, depth, pid, x.size, lines, 1e-6, column)
    np.testing.assert_array_equal(column, _brute_force(x, y, depth, pid, lines, 1e-6))
    assert (column >= 0).all()
    # the same particles stored in another order: the same particles are picked
    perm = np.random.default_rng(seed + 10).permutation(x.size)
    column_p = np.empty_like(column)
    runup.shoreline_columns_2d(x[perm], y[perm], depth[perm], pid[perm], x.size, lines, 1e-6,
                               column_p)
    np.testing.assert_array_equal(perm[column_p], column)


@pytest.mark.parametrize("seed", [0, 1])
def test_tracking_among_candidates_finds_the_full_search_column(seed):
    """The step loop's search among runup_candidates_2d (chosen before the particles moved,
    here in another storage order and with a few particles gone) gives the run-up of the
    full search, and folds it into (highest, lowest)."""
    x, y, depth = _cloud(seed)
    lines = _lines()
    n0 = x.size
    pid = np.arange(n0)
    ptr, cand = runup.runup_candidates_2d(x, y, pid, n0, lines, 0.1)
    rng = np.random.default_rng(seed)
    # the particles move by at most 0.1 m, are stored in another order, and the last 50 left
    x1 = x + rng.uniform(-0.07, 0.07, n0)
    y1 = y + rng.uniform(-0.07, 0.07, n0)
    perm = rng.permutation(n0)
    n = n0 - 50
    x1, y1, d1, pid1 = x1[perm], y1[perm], depth[perm], pid[perm]
    column = np.empty(lines.shape[0], dtype=np.int64)
    runup.shoreline_columns_2d(x1, y1, d1, pid1, n, lines, 1e-6, column)
    want = np.array([runup.column_runup_2d(x1, y1, d1, i, *BED, *NO_SLIDES) for i in column])
    extremes = np.full((lines.shape[0], 2), np.nan)
    slot = np.full(n0, 10 ** 9, dtype=np.int64)
    runup.track_runup_2d(x1, y1, d1, pid1, n, lines, 1e-6, ptr, cand, slot, *BED, *NO_SLIDES,
                         extremes)
    np.testing.assert_array_equal(extremes[:, 0], want)
    np.testing.assert_array_equal(extremes[:, 1], want)
    # a later, lower step lowers only the lowest
    runup.track_runup_2d(x1, y1, 0.5 * d1, pid1, n, lines, 1e-6, ptr, cand, slot, *BED,
                         *NO_SLIDES, extremes)
    np.testing.assert_array_equal(extremes[:, 0], want)
    assert (extremes[:, 1] < want).all()
    # candidates far too few (no reach, before the move): the band's members then, not now
    ptr0, cand0 = runup.runup_candidates_2d(x, y, pid, n0, lines, 0.0)
    assert ptr0[-1] < ptr[-1]


BEACH = {
    "name": "bore-on-a-beach", "dim": 2,
    "domain": {"x": [0.0, 1.6], "y": [0.0, 0.3]},
    # the beach rises toward x = 0 from the still shoreline at x = 0.6; a raised strip in the
    # 0.1 m deep water falls into a bore that runs up it
    "bed": {"kind": "slope", "x0": 0.6, "z0": 0.0, "slope_deg": 30.0, "z_min": -0.1},
    "water": {"level": 0.0, "regions": [{"x": [1.35, 1.6], "y": [0.0, 0.3], "level": 0.05}]},
    "numerics": {"spacing": 0.025, "dt": 0.002},
    "duration": 1.6,
    "outputs": {"gauge_dt": 0.1,
                "transects": [{"name": "centre", "x": [1.0, 0.0], "y": [0.15, 0.15]},
                              {"name": "side", "x": [1.0, 0.0], "y": [0.05, 0.05]}]},
}


@pytest.fixture(scope="module")
def beach_runs():
    from tews.simulation import simulate

    coarse, _ = simulate(copy.deepcopy(BEACH))
    fine_sc = copy.deepcopy(BEACH)
    fine_sc["outputs"]["gauge_dt"] = BEACH["numerics"]["dt"]  # an output after every step
    fine, _ = simulate(fine_sc)
    return coarse, fine


def test_max_runup_is_over_every_step_not_the_output_times(beach_runs):
    """With a fixed step the output times do not change the steps, so the run with one output
    every 0.1 s has the steps of the run with one after every step: its max_runup (and
    min_runup) must be the fine run's series' extremes, which its own series misses."""
    coarse, fine = beach_runs
    assert coarse.attrs["n_steps"] == fine.attrs["n_steps"] == 800
    fine_max = np.nanmax(fine["runup"].values, axis=1)
    fine_min = np.nanmin(fine["runup"].values, axis=1)
    np.testing.assert_allclose(coarse["max_runup"].values, fine_max, rtol=0, atol=1e-9)
    np.testing.assert_allclose(coarse["min_runup"].values, fine_min, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fine["max_runup"].values, fine_max, rtol=0, atol=1e-12)
    # the scene is one where sampling every 0.1 s misses the top: the bore's tongue is brief
    coarse_series_max = np.nanmax(coarse["runup"].values, axis=1)
    assert (coarse_series_max < fine_max - 1e-4).any(), (coarse_series_max, fine_max)
    assert (coarse_series_max <= coarse["max_runup"].values + 1e-12).all()
    assert (fine_max > 0.0).all()  # the bore ran up the beach


BEACH_1D = {
    "name": "bore-on-a-beach-1d",
    "domain": {"x": [0.0, 1.6]},
    "bed": BEACH["bed"],
    "water": {"level": 0.0, "regions": [{"x": [1.35, 1.6], "level": 0.05}]},
    "numerics": {"spacing": 0.01, "dt": 0.001},
    "duration": 1.6,
    "outputs": {"gauge_dt": 0.1, "runup": True},
}


@pytest.mark.parametrize("sleep", [False, True])
def test_1d_max_runup_is_over_every_step(sleep):
    """The 1D form of the test above, through both step loops (awake, and with quiet water
    asleep: tews.core.sleep)."""
    from tews.simulation import simulate

    coarse_sc = copy.deepcopy(BEACH_1D)
    coarse_sc["numerics"]["sleep"] = sleep
    fine_sc = copy.deepcopy(coarse_sc)
    fine_sc["outputs"]["gauge_dt"] = BEACH_1D["numerics"]["dt"]
    coarse, _ = simulate(coarse_sc)
    fine, _ = simulate(fine_sc)
    assert coarse.attrs["n_steps"] == fine.attrs["n_steps"] == 1600
    fine_max = float(np.nanmax(fine["runup"].values))
    fine_min = float(np.nanmin(fine["runup"].values))
    assert float(coarse["max_runup"]) == pytest.approx(fine_max, abs=1e-9)
    assert float(coarse["min_runup"]) == pytest.approx(fine_min, abs=1e-9)
    assert float(np.nanmax(coarse["runup"].values)) < fine_max - 1e-4
    assert fine_max > 0.0


def test_a_transect_needs_two_distinct_points():
    from tews.scenario import load_scenario

    sc = copy.deepcopy(BEACH)
    sc["outputs"]["transects"] = [{"name": "dot", "x": [0.5, 0.5], "y": [0.1, 0.1]}]
    with pytest.raises(ValueError, match="transect dot: its two points are the same"):
        load_scenario(sc)

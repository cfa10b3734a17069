"""The 2D step's O(n) loops have a serial form (below tews.core.cells.PARALLEL_LOOPS) and a
chunked parallel one (from it up). The 1-vs-2-thread test (test_2d_conservation.py) runs the
chunked form both times, so it cannot see a chunked form that is wrong in the same way on any
thread count: here each chunked form is checked against its serial range loop over the same
state, bit for bit, at 30k particles of a real run (walls, images, moving water)."""
from __future__ import annotations

import numpy as np
import pytest

from tews.boundaries import walls
from tews.core import cells, integrator2d as ig
from tews.scenario import load_scenario
from tews.simulation2d import accelerations, advance, build_run_2d


@pytest.fixture(scope="module")
def moving():
    from tews.bench.speed2d import throughput_scenario_2d

    sc = load_scenario(throughput_scenario_2d(30_000, 4))
    run = build_run_2d(sc)
    accelerations(run)
    advance(run, sc.duration)  # water moving, some particles against the walls
    assert run.n >= cells.PARALLEL_LOOPS
    return run


def test_drift_and_kick_chunks_equal_the_serial_loops(moving):
    run = moving
    bounds = run.config[ig.C_XLO:ig.C_YHI + 1]
    dt = 1e-3
    a, b = run.state.copy(), run.state.copy()
    assert ig._drift_chunks(a, run.n, dt, bounds) == ig._drift_range(b, 0, run.n, dt, bounds)
    assert np.array_equal(a, b)
    for kick in (True, False):
        a, b = run.state.copy(), run.state.copy()
        got = ig._measure_chunks(a, run.n, dt, kick, 9.81)
        want = ig._measure_range(b, 0, run.n, dt, kick, 9.81)
        assert got == want and np.array_equal(a, b)
    # the first bad particle is the first in state order, whichever chunk holds it
    a = run.state.copy()
    a[ig.X, [run.n - 5, 17_000]] = np.nan
    assert ig._drift_chunks(a, run.n, 0.0, bounds)[0] == 17_000
    a[ig.DEPTH, [20_000, 25_000]] = -1.0
    assert ig._depths_chunks(a[ig.DEPTH], run.n)[:2] == (2, 20_000)


def test_sorted_copies_depth_check_and_wall_guard_chunks(moving):
    run = moving
    st, n = run.state, run.n
    status, bad, total, meta, nx, ny, cell_start = ig.sort_and_solve(
        st, n, run.config, run.flags, run.ext_f, run.ext_i, run.stats, run.boxes)
    assert status == 0 and total > n  # images along the walls
    for chunked, serial in ((ig._fill_chunks, ig._fill_range),):
        ef_a, ei_a = run.ext_f.copy(), run.ext_i.copy()
        ef_b, ei_b = run.ext_f.copy(), run.ext_i.copy()
        chunked(st, ef_a, ei_a, total)
        serial(st, ef_b, ei_b, 0, total)
        assert np.array_equal(ef_a, ef_b) and np.array_equal(ei_a, ei_b)
    for corr in (False, True):
        ef_a, ef_b = run.ext_f.copy(), run.ext_f.copy()
        ig._images_chunks(ef_a, run.ext_i, total, corr)
        ig._images_range(ef_b, run.ext_i, 0, total, corr)
        assert np.array_equal(ef_a, ef_b)
    assert ig._depths_chunks(st[ig.DEPTH], n) == ig._depths_range(st[ig.DEPTH], 0, n)
    bounds = run.config[ig.C_XLO:ig.C_YHI + 1]
    is_wall = run.flags[ig.F_WALL_XLO:ig.F_WALL_YHI + 1]
    ax_a, ay_a = st[ig.AX].copy(), st[ig.AY].copy()
    ax_b, ay_b = st[ig.AX].copy(), st[ig.AY].copy()
    walls._wall_guard_chunks(st[ig.X], st[ig.Y], st[ig.U], st[ig.V], st[ig.H], n, bounds,
                             is_wall, ax_a, ay_a)
    walls.wall_guard_range(st[ig.X], st[ig.Y], st[ig.U], st[ig.V], st[ig.H], 0, n, bounds,
                           is_wall, ax_b, ay_b)
    assert np.array_equal(ax_a, ax_b) and np.array_equal(ay_a, ay_b)
    assert not np.array_equal(ax_a, st[ig.AX])  # the guard acted: water runs at the walls


def test_cell_reach_chunks_equal_the_serial_filter(moving):
    run = moving
    st, n = run.state, run.n
    _, _, total, meta, nx, ny, cell_start = ig.sort_and_solve(
        st, n, run.config, run.flags, run.ext_f, run.ext_i, run.stats, run.boxes)
    sh = run.ext_f[ig.EH]
    out = []
    for h in (sh, 3.0 * sh):  # ring 1 (no filter) and a wider reach (the separable filter)
        for fn in ("chunks", "serial"):
            hmax, ring, dil = np.empty(nx * ny), np.empty(nx * ny, np.int64), np.empty(nx * ny, np.int64)
            if fn == "chunks":
                big = cells._cell_reach_chunks(h, cell_start, nx, ny, 2.0, meta[cells.G_INVC],
                                               hmax, ring, dil)
            else:  # the serial path: below PARALLEL_LOOPS points
                big = cells.cell_reach(h, cells.PARALLEL_LOOPS - 1, cell_start, nx, ny, 2.0,
                                       meta[cells.G_INVC], hmax, ring, dil)
            out.append((big, hmax.copy(), ring.copy(), dil.copy()))
    for (b1, *a1), (b2, *a2) in (out[0:2], out[2:4]):
        assert b1 == b2 and all(np.array_equal(x, y) for x, y in zip(a1, a2))
    assert out[2][0] > 1  # the wide reach did go through the filter

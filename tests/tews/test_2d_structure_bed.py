"""The bed mirrored into each structure (tews.boundaries.structure_bed): still water round a
pier on a beach stays at rest, the quadrature's force is the exact gradient of its rise, and a
flat bed costs nothing."""
import numpy as np
import pytest

from tews.boundaries.structure_bed import (BLOCK, add_box_bed_2d, box_bed_nodes,
                                           box_bed_rise_2d)


def _slope(b):
    return lambda x, y: 0.15 - b * np.asarray(x, dtype=float) + 0.0 * np.asarray(y)


def test_a_flat_bed_has_no_nodes_and_a_slope_mirrors_each_face():
    boxes = np.array([[1.0, 1.3, 0.0, 1.0, 0.0125]])  # wall to wall in y: two wet faces
    bounds = (0.0, 3.0, 0.0, 1.0)
    walls = np.ones(4, dtype=bool)
    assert box_bed_nodes(boxes, bounds, walls, lambda x, y: np.full(np.size(x), -0.2),
                         0.03).size == 0
    b = 0.1
    packed = box_bed_nodes(boxes, bounds, walls, _slope(b), 0.03)
    n_blocks = int(packed[0])
    assert n_blocks == 3  # the box and its mirrors across the two walls it stands against
    meta = packed[1:1 + BLOCK]
    nx, ny, dx, dy = int(meta[4]), int(meta[5]), meta[6], meta[7]
    start = 1 + BLOCK * n_blocks  # the first block's weights: the box itself
    dz = packed[start:start + nx * ny].reshape(ny, nx) / (dx * dy)
    xs = 1.0 + (np.arange(nx) + 0.5) * dx
    # near the face x0 the mirror across it alone: z_b(2 x0 - x) - z_b(x) = 2 b (x - x0)
    near = xs < 1.05  # where the other face's share exp(-(d1 - d0) / eps) is below 1e-7
    assert np.allclose(dz[:, near], 2 * b * (xs[near] - 1.0), rtol=1e-5)
    # near x1 across x1: 2 b (x - x1), negative
    far = xs > 1.25
    assert np.allclose(dz[:, far], 2 * b * (xs[far] - 1.3), rtol=1e-5)


def test_a_box_against_walls_is_mirrored_across_them():
    bounds = (0.0, 3.0, 0.0, 1.0)
    walls = np.ones(4, dtype=bool)
    pier = np.array([[1.0, 1.1, 0.0, 0.5, 0.0125]])
    corner = np.array([[0.0, 0.2, 0.0, 0.3, 0.0125]])
    assert int(box_bed_nodes(pier, bounds, walls, _slope(0.1), 0.03)[0]) == 2
    assert int(box_bed_nodes(corner, bounds, walls, _slope(0.1), 0.03)[0]) == 4
    open_sides = np.array([True, True, False, True])  # y_lo open: no mirror there
    assert int(box_bed_nodes(pier, bounds, open_sides, _slope(0.1), 0.03)[0]) == 1


@pytest.mark.parametrize("kind", [0, 3])
def test_the_force_is_the_exact_gradient_of_the_smoothed_rise(kind):
    """ax = -g d zbar/dx, ay = -g d zbar/dy, dzdh = d zbar/dh, against central differences of
    box_bed_rise_2d (the same quadrature)."""
    boxes = np.array([[1.0, 1.2, 0.3, 0.6, 0.0125], [0.0, 0.3, 0.0, 0.2, 0.0125]])
    bed = lambda x, y: 0.1 - 0.08 * np.asarray(x) + 0.03 * np.sin(3 * np.asarray(y))  # noqa: E731
    packed = box_bed_nodes(boxes, (0.0, 3.0, 0.0, 1.0), np.ones(4, dtype=bool), bed, 0.03)
    rng = np.random.default_rng(5)
    n = 200
    x = np.concatenate([rng.uniform(0.85, 1.35, n // 2), rng.uniform(0.0, 0.45, n // 2)])
    y = np.concatenate([rng.uniform(0.15, 0.75, n // 2), rng.uniform(0.0, 0.35, n // 2)])
    inside = ((x > 1.0) & (x < 1.2) & (y > 0.3) & (y < 0.6)) | ((x < 0.3) & (y < 0.2))
    x, y = x[~inside], y[~inside]
    n = x.size
    h = rng.uniform(0.03, 0.06, n)
    ax, ay, dzdh = np.zeros(n), np.zeros(n), np.zeros(n)
    add_box_bed_2d(kind, packed, x, y, h, n, ax, ay, dzdh, 1.0)

    def rise(px, py, ph):
        z = np.zeros(n)
        box_bed_rise_2d(kind, packed, px, py, ph, n, z)
        return z

    e = 1e-6
    ddx = (rise(x + e, y, h) - rise(x - e, y, h)) / (2 * e)
    ddy = (rise(x, y + e, h) - rise(x, y - e, h)) / (2 * e)
    ddh = (rise(x, y, h + e) - rise(x, y, h - e)) / (2 * e)
    scale = np.abs(ddx).max() + np.abs(ddy).max()
    assert scale > 0.0 and np.abs(dzdh).max() > 0.0
    assert np.abs(-ax - ddx).max() < 1e-6 * scale
    assert np.abs(-ay - ddy).max() < 1e-6 * scale
    assert np.abs(dzdh - ddh).max() < 1e-6 * np.abs(ddh).max()


def _pier_on_a_beach(pier=True):
    return {"name": "pier-on-beach", "dim": 2, "domain": {"x": [0, 2.5], "y": [0, 1.0]},
            "bed": {"kind": "slope", "x0": 0.0, "z0": 0.15, "slope_deg": 6.0, "z_min": -0.3},
            "water": {"level": 0.0},
            "structures": [{"name": "pier", "kind": "box", "x": [1.8, 1.9], "y": [0.0, 0.5]}]
            if pier else [],
            "numerics": {"spacing": 0.025}, "duration": 1.0, "outputs": {}}


def test_still_water_round_a_pier_on_a_beach_stays_at_rest():
    """A pier from a wall into 4.4 cm of still water on a 6 degree beach (spacing 0.025 m,
    the laid state, no settling): over 1 s the water near the pier moves no faster than the
    same beach's without the pier (the shoreline's own lattice noise, 0.0059 m/s). With the
    bed under the box left as it runs on (the images' water then stands on the wrong bed)
    it reached 0.056 m/s and ran into the pier (measured; the control below)."""
    from tews import simulation2d as s2
    from tews.core import integrator2d as ig
    from tews.scenario import load_scenario

    def top_speed(pier, mirrored=True):
        run = s2.build_run_2d(load_scenario(_pier_on_a_beach(pier)))
        if not mirrored:
            run.box_bed = np.zeros(0)
        s2.accelerations(run)
        top = 0.0
        for t in np.arange(0.1, 1.01, 0.1):
            s2.advance(run, t)
            st, n = run.state, run.n
            near = (np.abs(st[ig.X, :n] - 1.85) < 0.2) & (st[ig.Y, :n] < 0.65)
            top = max(top, float(np.hypot(st[ig.U, :n], st[ig.V, :n])[near].max()))
        return top, run

    beach, _ = top_speed(False)
    with_pier, run = top_speed(True)
    assert run.box_bed.size > 0
    assert run.stats[ig.S_STRUCT_REFLECT] == 0
    assert with_pier < 1.3 * beach
    unmirrored, _ = top_speed(True, mirrored=False)
    assert unmirrored > 5.0 * beach  # the control: what the mirrored bed removes

"""Gauge sampling with the walls' images (tews.outputs.sample2d.sample_walled_2d): mirroring
the sample points across the sides gives the sums of the images that build_images makes,
without building them (on random clouds with walls and open sides, near sides and corners)."""
from __future__ import annotations

import numpy as np
import pytest

from tews.boundaries.walls import build_images, image_signs_array
from tews.outputs.sample2d import PARALLEL_POINTS, sample_points_2d, sample_walled_2d


def _with_images(kind, qx, qy, x, y, vol, depth, h, u, v, zb, bounds, is_wall, d_wet):
    """The reference: the particles' images built as the dynamics builds them, then summed."""
    kappa = 3.0 if kind == 0 else 2.0
    n = x.size
    cap = 9 * n
    tx, ty = np.empty(cap), np.empty(cap)
    src, code = np.empty(cap, dtype=np.int64), np.empty(cap, dtype=np.int64)
    total = build_images(x, y, h, n, bounds, is_wall, kappa, tx, ty, src, code)
    src, code = src[:total], code[:total]
    su, sv = image_signs_array(code)
    out = np.empty((5, qx.size))
    sample_points_2d(kind, qx, qy, tx[:total].copy(), ty[:total].copy(), vol[src], depth[src],
                     h[src], su * u[src], sv * v[src], zb[src], total, d_wet, out)
    return out


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("kind", [0, 3])
def test_mirrored_points_equal_the_built_images(seed, kind):
    rng = np.random.default_rng(seed)
    bounds = np.array([0.0, 1.0, 0.0, 0.3 + 0.4 * rng.random()])
    is_wall = rng.integers(0, 2, 4).astype(np.int64)
    n = 400
    x = rng.uniform(bounds[0], bounds[1], n)
    y = rng.uniform(bounds[2], bounds[3], n)
    depth = rng.uniform(0.02, 0.3, n)
    vol = depth * (bounds[1] - bounds[0]) * (bounds[3] - bounds[2]) / n  # plan area ~1
    # h up to a quarter of the narrower extent (kappa h within it, as tews.setup2d caps it)
    h = rng.uniform(0.3, 1.0, n) * (bounds[3] - bounds[2]) / 12.0
    u, v = rng.normal(size=n), rng.normal(size=n)
    zb = rng.uniform(-0.5, -0.2, n)
    m = 3 * PARALLEL_POINTS  # both the serial and the parallel path
    for count in (5, m):
        qx = rng.uniform(bounds[0], bounds[1], count)
        qy = rng.uniform(bounds[2], bounds[3], count)
        qx[:4] = [bounds[0], bounds[1], bounds[0] + 1e-3, bounds[1] - 1e-3]  # sides, corners
        qy[:4] = [bounds[2], bounds[3], bounds[3] - 1e-3, bounds[2] + 1e-3]
        ref = _with_images(kind, qx, qy, x, y, vol, depth, h, u, v, zb, bounds, is_wall, 1e-3)
        got = np.empty((5, count))
        sample_walled_2d(kind, qx, qy, x, y, vol, depth, h, u, v, zb, n, bounds, is_wall, 1e-3,
                         got)
        np.testing.assert_array_equal(np.isnan(got), np.isnan(ref))
        np.testing.assert_allclose(got[np.isfinite(got)], ref[np.isfinite(ref)], rtol=1e-12,
                                   atol=1e-13)
        if count == m:  # mostly wet: the comparison compares something
            assert np.isfinite(got[0]).sum() >= count // 2

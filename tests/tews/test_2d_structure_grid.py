"""The structures' box grid (tews.boundaries.structures.box_grid): which points are near which
box, the guard's and the watertightness pass through it, against brute force on random boxes
(overlapping, touching, long and thin, a domain full of them) and random clouds."""
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tews.boundaries.structures import (BP_S, add_structure_repulsion, inside_structure,
                                        points_near_boxes, reflect_from_structures)


def _boxes(rng, count, span=5.0):
    x0 = rng.uniform(0.0, span, count)
    y0 = rng.uniform(0.0, span, count)
    # mostly buildings, some breakwaters (long in x or y)
    wx = np.where(rng.random(count) < 0.2, rng.uniform(1.0, 3.0, count),
                  rng.uniform(0.02, 0.3, count))
    wy = np.where(rng.random(count) < 0.2, rng.uniform(1.0, 3.0, count),
                  rng.uniform(0.02, 0.3, count))
    return np.column_stack([x0, x0 + wx, y0, y0 + wy, np.full(count, 0.01)])


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), count=st.integers(1, 60),
       pad=st.floats(0.0, 0.5), n=st.integers(0, 400), extra=st.integers(0, 100))
def test_points_near_boxes_is_the_brute_force_list(seed, count, pad, n, extra):
    rng = np.random.default_rng(seed)
    boxes = _boxes(rng, count)
    total = n + extra
    x = rng.uniform(-1.0, 9.0, n)
    y = rng.uniform(-1.0, 9.0, n)
    tx = np.zeros(total)
    ty = np.zeros(total)
    tx[n:] = rng.uniform(-1.0, 9.0, extra)  # points beyond the reals: the walls' images
    ty[n:] = rng.uniform(-1.0, 9.0, extra)
    start, index = points_near_boxes(boxes, pad, x, y, n, tx, ty, total)
    px = np.concatenate([x, tx[n:]])
    py = np.concatenate([y, ty[n:]])
    for s in range(count):
        inside = ((px > boxes[s, 0] - pad) & (px < boxes[s, 1] + pad)
                  & (py > boxes[s, 2] - pad) & (py < boxes[s, 3] + pad))
        assert index[start[s]:start[s + 1]].tolist() == np.flatnonzero(inside).tolist()


def _reflect_brute(boxes, x, y, u, v, bounds):
    """The loop before the grid: every particle against every box in order."""
    count = 0
    big = np.inf
    for i in range(x.size):
        for s in range(boxes.shape[0]):
            x0, x1, y0, y1 = boxes[s, :4]
            xi, yi = x[i], y[i]
            if not (x0 < xi < x1 and y0 < yi < y1):
                continue
            count += 1
            d = [xi - x0 if x0 > bounds[0] else big, x1 - xi if x1 < bounds[1] else big,
                 yi - y0 if y0 > bounds[2] else big, y1 - yi if y1 < bounds[3] else big]
            m = min(d)
            if m == big:
                continue
            if m == d[0]:
                x[i], u[i] = 2 * x0 - xi, -abs(u[i])
            elif m == d[1]:
                x[i], u[i] = 2 * x1 - xi, abs(u[i])
            elif m == d[2]:
                y[i], v[i] = 2 * y0 - yi, -abs(v[i])
            else:
                y[i], v[i] = 2 * y1 - yi, abs(v[i])
    return count


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), count=st.integers(1, 40), n=st.integers(1, 300))
def test_reflection_through_the_grid_is_the_brute_force_one(seed, count, n):
    rng = np.random.default_rng(seed)
    boxes = _boxes(rng, count)
    bounds = np.array([0.0, 6.0, 0.0, 6.0])
    x = rng.uniform(0.0, 6.0, n)
    y = rng.uniform(0.0, 6.0, n)
    u = rng.normal(size=n)
    v = rng.normal(size=n)
    xb, yb, ub, vb = x.copy(), y.copy(), u.copy(), v.copy()
    count_grid, _ = reflect_from_structures(boxes, x, y, u, v, n, bounds)
    assert count_grid == _reflect_brute(boxes, xb, yb, ub, vb, bounds)
    assert np.array_equal(x, xb) and np.array_equal(y, yb)
    assert np.array_equal(u, ub) and np.array_equal(v, vb)
    still = [i for i in range(n) if any(b[0] < x[i] < b[1] and b[2] < y[i] < b[3]
                                        for b in boxes)]
    assert inside_structure(boxes, x, y, n) == (still[0] if still else -1)


def test_the_guard_sees_each_box_own_boundary_particles():
    """Two boxes, water arriving at the first one: the guard's push and the first box's force
    are the same as with the first box alone (the second's boundary particles are not the
    first's), and the second box, out of reach, feels nothing."""
    from tews.boundaries.structures import pack_structures
    from tews.scenario import load_scenario

    def scene(boxes):
        return load_scenario({"name": "two", "dim": 2, "domain": {"x": [0, 4], "y": [0, 2]},
                              "bed": {"kind": "flat"}, "water": {"level": 0.2},
                              "structures": boxes, "numerics": {"spacing": 0.05},
                              "duration": 0.1})

    a = {"name": "a", "x": [1.0, 1.3], "y": [0.8, 1.2]}
    b = {"name": "b", "x": [3.0, 3.3], "y": [0.2, 0.5]}
    rng = np.random.default_rng(7)
    n = 200
    x = rng.uniform(0.8, 1.0, n)  # just upstream of a's face x = 1.0
    y = rng.uniform(0.7, 1.3, n)
    u = np.full(n, 2.0)  # toward the face
    v = rng.normal(0.0, 0.3, n)
    h = np.full(n, 0.06)
    vol = np.full(n, 0.05 * 0.05 * 0.2)
    out = []
    for boxes in ([a], [a, b]):
        bx, bp = pack_structures(scene(boxes), 0.05)
        assert np.all(np.diff(bp[:, BP_S]) >= 0)  # box by box: the guard relies on it
        ax, ay, force = np.zeros(n), np.zeros(n), np.zeros((len(boxes), 2))
        add_structure_repulsion(bx, bp, 1000.0, x, y, u, v, h, vol, n, ax, ay, force)
        out.append((ax, ay, force))
    assert np.abs(out[0][0]).max() > 0.0  # the guard pushes
    assert np.array_equal(out[0][0], out[1][0]) and np.array_equal(out[0][1], out[1][1])
    assert np.array_equal(out[0][2][0], out[1][2][0])
    assert np.all(out[1][2][1] == 0.0)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), count=st.integers(2, 12),
       n=st.sampled_from([1500, 16000]))
def test_each_box_images_are_its_own_whatever_the_other_boxes(seed, count, n):
    """The images of boxes built together (through the grid's near lists) are those of each
    box built alone, box after box: same points, parents, weights, and codes but for the box's
    tag (its index + 1 in the high bits). With 16,000 points the boxes are imaged in parallel
    (from PARALLEL_IMAGES points near them), and on one thread and two alike."""
    import numba

    from tews.boundaries.structures import (BOX_CODE_SHIFT, IMAGE_MARGIN, PARALLEL_IMAGES,
                                            add_structure_images)

    rng = np.random.default_rng(seed)
    boxes = _boxes(rng, count, span=3.0)
    boxes[:, 4] = 0.025  # the blending length: half a spacing of 0.05 m
    x = rng.uniform(0.0, 4.0, n)
    y = rng.uniform(0.0, 4.0, n)
    h = rng.uniform(0.04, 0.08, n)
    depth = rng.uniform(0.01, 0.3, n)
    vol = depth * 0.05 ** 2
    bounds = np.array([0.0, 4.0, 0.0, 4.0])

    def build(bx):
        cap = 40 * n
        tx, ty, tw = np.zeros(cap), np.zeros(cap), np.zeros(cap)
        tsrc, tcode = np.zeros(cap, np.int64), np.zeros(cap, np.int64)
        k = add_structure_images(bx, x, y, h, vol, depth, n, 3, 2.0, bounds, n, tx, ty, tsrc,
                                 tcode, tw)
        assert k <= cap
        return tx[n:k], ty[n:k], tsrc[n:k], tcode[n:k], tw[n:k]

    start, _ = points_near_boxes(boxes, IMAGE_MARGIN * 2.0 * h.max(), x, y, n, x, y, n)
    if n == 16000 and count >= 10:
        assert start[-1] >= PARALLEL_IMAGES  # the parallel path (few small boxes: serial)
    together = build(boxes)
    threads = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one_thread = build(boxes)
    finally:
        numba.set_num_threads(threads)
    assert all(np.array_equal(a, b) for a, b in zip(together, one_thread))
    alone = [build(boxes[s:s + 1]) for s in range(count)]
    for field in range(3):
        assert np.array_equal(together[field], np.concatenate([a[field] for a in alone]))
    assert np.array_equal(together[4], np.concatenate([a[4] for a in alone]))
    low = (1 << BOX_CODE_SHIFT) - 1
    assert np.array_equal(together[3] & low, np.concatenate([a[3] & low for a in alone]))
    tags = np.concatenate([np.full(a[3].size, s + 1) for s, a in enumerate(alone)])
    assert np.array_equal(together[3] >> BOX_CODE_SHIFT, tags)
    assert together[0].size > 0


def test_the_guard_in_chunks_is_the_serial_guard():
    """From PARALLEL_LOOPS particles up the guard runs in chunks in parallel: each particle's
    push is the serial loop's, bitwise, and each box's force its sum in chunk order (within
    round-off of the serial order, and the same on one thread and two)."""
    import numba

    from tews.boundaries.structures import _repulsion_range, box_grid, pack_structures
    from tews.core.cells import PARALLEL_LOOPS
    from tews.scenario import load_scenario

    boxes = [{"name": f"b{i}", "x": [0.5 + 0.6 * i, 0.8 + 0.6 * i], "y": [0.4, 0.7]}
             for i in range(5)]
    sc = load_scenario({"name": "guard", "dim": 2, "domain": {"x": [0, 4], "y": [0, 1.1]},
                        "bed": {"kind": "flat"}, "water": {"level": 0.2}, "structures": boxes,
                        "numerics": {"spacing": 0.05}, "duration": 0.1})
    bx, bp = pack_structures(sc, 0.05)
    rng = np.random.default_rng(3)
    n = PARALLEL_LOOPS + 5000
    x = rng.uniform(0.3, 3.4, n)
    y = rng.uniform(0.2, 0.9, n)
    u = rng.normal(0.0, 2.0, n)
    v = rng.normal(0.0, 2.0, n)
    h = rng.uniform(0.03, 0.08, n)
    vol = np.full(n, 0.05 * 0.05 * 0.2)
    ax0, ay0 = rng.normal(size=n), rng.normal(size=n)

    def guard():
        ax, ay, force = ax0.copy(), ay0.copy(), np.zeros((len(boxes), 2))
        add_structure_repulsion(bx, bp, 1000.0, x, y, u, v, h, vol, n, ax, ay, force)
        return ax, ay, force

    first = np.zeros(len(boxes) + 1, dtype=np.int64)
    np.add.at(first, bp[:, BP_S].astype(np.int64) + 1, 1)
    first = np.cumsum(first)
    meta, cstart, members = box_grid(bx, 2.0 * h.max())
    ax_s, ay_s, force_s = ax0.copy(), ay0.copy(), np.zeros((len(boxes), 2))
    _repulsion_range(bx, bp, first, meta, cstart, members, 1000.0, x, y, u, v, h, vol, 0, n,
                     ax_s, ay_s, force_s)
    ax, ay, force = guard()
    assert np.abs(ax - ax0).max() > 0.0 and np.all(np.abs(force) > 0.0)
    assert np.array_equal(ax, ax_s) and np.array_equal(ay, ay_s)
    assert np.allclose(force, force_s, rtol=1e-12, atol=0.0)
    threads = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = guard()
    finally:
        numba.set_num_threads(threads)
    assert all(np.array_equal(a, b) for a, b in zip((ax, ay, force), one))

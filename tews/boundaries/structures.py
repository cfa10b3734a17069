"""Structures (boxes): mirror images hold the water, boundary particles guard the faces, and
the force of the water on each box.

Images (``add_structure_images``, since session 12). A box has no water inside it, so a
column beside a face would sum its depth over a support the box cuts, read it too shallow,
and still water would be pushed at the box. As at a wall (tews.boundaries.walls), the water
beside each face is mirrored across it into the box, normal velocity negated; the four faces'
families of images overlap inside, and each image's volume is weighted by a smooth partition
of unity over the faces (``add_structure_images`` has the rule). The water's pressure on the
box is the push of its images on the real columns,

    F_s = - sum_i m_i sum_{j image of s} a_ij,   m_i = rho V_i

(booked by the pair loop, tews.core.momentum2d.pair_forces_2d), plus the reaction of the guard
below. The images balance the water when its first row stands half a cell off each face, as
at a wall, so the layout fits its cells to the faces (tews.setup2d._axis_cells). Then 0.1 m
of still water round a 0.2 m box stays at rest (6e-5 m/s over 2 s with the box on the
domain's lattice, 0.0017 m/s 0.4-0.6 spacings off it, where the cells stretch by 2.5 %) and
the box feels no net force; before the images, the boundary
particles' static push held the water off the faces, the columns beside them read 31 mm too
shallow, and the water reached 1.0 m/s within 0.5 s (found by a user's-eye test; tests/tews/
test_2d_dam_break.py). A face the layout cannot fit (within half a spacing of another face
line or of a domain side) leaves its first row too near or too far from its mirrors
(tews.setup2d.structure_face_offsets: reported, and warned about with the box on the nearest
cell edges).

The guard: the outline of each structure carries boundary particles (the paper's "new
method", sph-nswe.md; Monaghan & Kos 1999) that push on water coming at a face fast, as the
walls' guard does (tews.boundaries.walls.wall_guard). Boundary particles sit along each edge at
spacing dp (about half the water spacing), corners included, each with its edge's outward
normal n_k and tangent t_k. A water particle i at normal distance y = (x_i - x_k) . n_k > 0 and
tangential offset x = (x_i - x_k) . t_k moving toward the face (u_n = v_i . n_k < 0) feels

    a = n_k R(y) P(x),   R = BETA u_n^2 / h_i (1 - q) / sqrt(q),  q = y / (2 h_i) < 1,
    P = (1 + cos(pi x / dp)) / 2  for |x| < dp,

(Monaghan & Kos 1999, eq. 3.2-3.4) so that along a straight edge the raised cosines sum to one.
The work of the push over its range 2 h, (8/3) BETA u_n^2, exceeds the kinetic energy u_n^2 / 2
of a particle arriving with a bore; zero at rest and for water moving along or away from the
face, it does less work on the way out than on the way in: an impact is inelastic, as a bore's
is. q is floored at Q_MIN so the push stays finite. Until session 12 R also had a static part,
BETA g d_i / h_i, which balanced the cut depth sum at rest; with the images it would push the
still water off the faces, and it was not the gradient of any energy (still water round a box
gained 3.8 % of its energy in 0.5 s).

Corners. The raised cosines of an edge sum to one only along it: beyond a box's corner, in
the quadrant outside both edges that meet there, the two edges' end particles reach only dp
along the diagonal, so a particle coming in diagonally felt next to nothing until about dp
from the corner, however long its range 2 h_i (found by the nightly hypothesis profile: a
0.5 m dam break against a box, a thin-film particle of h 0.096 m rounded the corner at 2 m/s
and entered the box 0.4 mm past it; tests/tews/test_2d_dam_break.py keeps the case). In a
corner quadrant a particle moving toward the corner is therefore also pushed by the corner,
along the unit vector n from the corner to it, by the dynamic part of R alone,

    a = n BETA u_n^2 / h_i (1 - q) / sqrt(q),   q = |x_i - corner| / (2 h_i),  u_n = v_i . n < 0,

the wall guard's form (tews.boundaries.walls.wall_guard): zero at rest and for a particle
moving away, so still water and its hydrostatic force are as before. Its reaction counts in
the structure's force. The full push (static part g d_i too) was measured and not kept: it
holds every particle near a corner off it, which widens the column the flow sees (the dam
break's quasi-steady force 27.3 -> 30.9 N, peak 38.0 -> 40.4 N); with the dynamic part only
they are 27.2 and 37.4 N (force RMS 19.7 -> 18.9 %, half the measured peak reached at 0.268
instead of 0.279 s, Stoker's bore 0.265 s; the peak 0.01 s later, at 0.47 s).

Convex corners (session 16). There the images cannot be reciprocal: a column beside one face
meets the image of a column beside the other face while that column meets its image, at
distances equal on the lattice and different to first order once either moves, so the pair
forces are not the gradient of any energy and still water round the corner was slowly
unstable with the default quintic 1.3 (1e-4 m/s of noise round a pier grew to 0.0073 m/s in
5 s; quintic 1.25 too, Johnson 1.18, Wendland 0.96, cubic 0.88 and quintic 0.9 not). There
the artificial viscosity is raised within CORNER_REACH smoothing lengths of each convex corner
(``corner_viscosity_factors``, physics.viscosity.corner_alpha, tews.lattice.CORNER_ALPHA): the
same noise then decays as without the pier.

Watertightness is guaranteed after every step, as at the walls (tews.core.integrator2d.
_check_sides): a particle that a drift carried into a box (the push failed to stop it within
the step) is put back at its mirror across the face it is nearest to, its normal velocity
reversed, and counted (``structure_reflections`` in the result; ``reflect_from_structures``).
Only a particle still inside a box after that (one mirrored into another box) stops the run
(integrator status 6). Found by the nightly hypothesis profile (tests/tews/test_2d_properties.py):
a thin-film particle (d 9 mm, h 0.077 m) sliding along a box's face at 1.5 m/s crept toward
it at 0.1 m/s from 0.25 mm away, where the push is capped (q floored at Q_MIN) at about
9.9 (g d + u_n^2) / h_i = 11 m/s^2, which takes 25 steps to stop it: it entered by 7 um. The
built-in cases' validation runs counted no reflection while the static push held the water
off the faces; with the images (the water comes up to the faces) the dam break on the column
counts 5 at 0.01 m and 6 at 0.02 m, at the upstream face's corners, bore-on-column-2d 10.

Measured before the images (session 11 and earlier; tests/tews/test_2d_dam_break.py, the dam
break on the column of tews.cases.dam_break_structure): a wall-to-wall box holding 0.1 m of water
at rest felt 9.70-10.08 N against the hydrostatic 9.81 N (spacings 0.01-0.02 m). In the dam break the
water ahead of the upstream face stands 0.009 m off it at spacing 0.01 (h about 0.021 m),
about half a particle spacing, where a wall's mirror images would put it: the layer does not
widen the column. Its range 2 h_i is long for the thin wet bed's particles (h about 0.07 m at
spacing 0.01 with equal volumes, so the bed stands 0.045 m off the column at rest), but that
is not what starts the force early in the dam break: ranges of 1 h_i and 0.77 h_i (the strength
scaled to keep the work (8/3) BETA (g d + u_n^2)) start it at the same 0.18-0.19 s, and make the
impact at spacing 0.02 m spikier (peak 52-55 N against 43 N). Deep-water particles arriving
ahead of the bore start it (tews.cases.dam_break_structure). The alternative, the hydrostatic
difference across the column (ANUGA's force), depends on where the depth is read next to a
boundary without images: 0.02 m off the faces it gives 60 % of this force.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from tews.boundaries.walls import _put_image
from tews.core.cells import PARALLEL_LOOPS, STEP_CHUNKS, chunk_span
from tews.core.kernels import kernel_w

BETA = 1.0
Q_MIN = 0.01
# boundary particle rows
BP_X, BP_Y, BP_NX, BP_NY, BP_S, BP_DP = range(6)


def pack_structures(scenario, spacing: float):
    """(boxes[n_s, 5] = x0, x1, y0, y1, the images' blending length; boundary particles
    [n_bp, 6], box by box in the boxes' order: add_structure_repulsion relies on it).

    Each edge of length L gets ceil(L / dp) + 1 particles (dp = spacing / 2), ends included,
    at the edge's own spacing L / ceil(L / dp) (row BP_DP), so the raised cosines P of one edge
    sum to exactly one along it.
    """
    dp = 0.5 * spacing
    boxes, rows = [], []
    for s, st in enumerate(scenario.structures):
        x0, x1 = st.x
        y0, y1 = st.y
        boxes.append([x0, x1, y0, y1, IMAGE_BLEND_SPACINGS * spacing])
        for (ax, ay), (bx, by), (nx_, ny_) in (
                (((x0, y0), (x1, y0), (0.0, -1.0))), (((x1, y0), (x1, y1), (1.0, 0.0))),
                (((x1, y1), (x0, y1), (0.0, 1.0))), (((x0, y1), (x0, y0), (-1.0, 0.0)))):
            length = math.hypot(bx - ax, by - ay)
            m = max(int(math.ceil(length / dp)), 1)
            for k in range(m + 1):
                f = k / m
                rows.append([ax + f * (bx - ax), ay + f * (by - ay), nx_, ny_, float(s),
                             length / m])
    boxes = np.array(boxes, dtype=np.float64).reshape(-1, 5)
    bp = np.array(rows, dtype=np.float64).reshape(-1, 6)
    return boxes, bp


# ------------------------------------------------------------------ which points are near a box
# A scene with many boxes (a harbour's buildings) must not test every particle against every
# box: a 5 m x 5 m basin of 40,000 columns (0.3 m of still water, spacing 0.025 m, Johnson, one
# thread) with 100 boxes of 0.1 m took 81 ms a step against 28 ms without them (two passes
# over every particle per box for the images, one for the guard, which also tested every
# boundary particle of every box, one for the watertightness check); with the box grid
# below and each box's own boundary particles, 36-40 ms (1.26-1.38x; its 4,800 images, 12 %
# more points, are most of the rest), 16 boxes 1.05-1.09x, one box as before
# (benchmarks/many_structures.py).
GRID_MAX_CELLS_PER_BOX = 64  # the lookup grid's cells per box at most (box_grid)


@nb.njit(cache=True)
def box_grid(boxes, pad):
    """A uniform grid over the boxes grown by ``pad`` on every side, each cell listing (in
    increasing order) the boxes whose grown rectangle meets it: (meta = [x_lo, y_lo, 1 / cell,
    nx, ny], start[nx ny + 1], members). A cell is about the size of a grown box, the mean of
    their larger sides plus 2 pad, and the grid has at most GRID_MAX_CELLS_PER_BOX cells per
    box (a long breakwater spans many cells, a building one to four)."""
    ns = boxes.shape[0]
    if ns == 0:
        return np.array([0.0, 0.0, 1.0, 0.0, 0.0]), np.zeros(1, dtype=np.int64), \
            np.empty(0, dtype=np.int64)
    x_lo, x_hi, y_lo, y_hi = math.inf, -math.inf, math.inf, -math.inf
    size = 0.0
    for s in range(ns):
        x_lo = min(x_lo, boxes[s, 0] - pad)
        x_hi = max(x_hi, boxes[s, 1] + pad)
        y_lo = min(y_lo, boxes[s, 2] - pad)
        y_hi = max(y_hi, boxes[s, 3] + pad)
        size += max(boxes[s, 1] - boxes[s, 0], boxes[s, 3] - boxes[s, 2]) / ns
    cell = max(size + 2.0 * pad, 1e-12)
    width = max(x_hi - x_lo, 1e-12)
    height = max(y_hi - y_lo, 1e-12)
    cell = max(cell, math.sqrt(width * height / (GRID_MAX_CELLS_PER_BOX * ns)))
    nx = max(int(math.ceil(width / cell)), 1)
    ny = max(int(math.ceil(height / cell)), 1)
    inv = 1.0 / cell
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    members = np.empty(0, dtype=np.int64)
    fill = np.empty(0, dtype=np.int64)
    for sweep in range(2):
        if sweep == 1:
            for c in range(nx * ny):
                start[c + 1] += start[c]
            members = np.empty(start[nx * ny], dtype=np.int64)
            fill = start[:-1].copy()
        for s in range(ns):
            cx0 = min(max(int((boxes[s, 0] - pad - x_lo) * inv), 0), nx - 1)
            cx1 = min(max(int((boxes[s, 1] + pad - x_lo) * inv), 0), nx - 1)
            cy0 = min(max(int((boxes[s, 2] - pad - y_lo) * inv), 0), ny - 1)
            cy1 = min(max(int((boxes[s, 3] + pad - y_lo) * inv), 0), ny - 1)
            for cy in range(cy0, cy1 + 1):
                for cx in range(cx0, cx1 + 1):
                    c = cy * nx + cx
                    if sweep == 0:
                        start[c + 1] += 1
                    else:
                        members[fill[c]] = s
                        fill[c] += 1
    meta = np.array([x_lo, y_lo, inv, float(nx), float(ny)])
    return meta, start, members


@nb.njit(cache=True, inline="always")
def _grid_cell(x_lo, y_lo, inv, nx, ny, px, py):
    """The lookup grid's cell of a point, or -1 outside the grid (near no box). The grid's
    meta comes as scalars: read from its array inside a loop that stores to x and u, it was
    reloaded at every particle (the stores might alias it), 6x slower with one box."""
    fx = (px - x_lo) * inv
    fy = (py - y_lo) * inv
    if fx < 0.0 or fy < 0.0 or fx >= nx or fy >= ny:
        return -1
    return int(fy) * nx + int(fx)


@nb.njit(cache=True)
def points_near_boxes(boxes, pad, x, y, n, tx, ty, total):
    """For each box, the points within ``pad`` of it (its rectangle grown by pad), in
    increasing index: (start[n_boxes + 1], index), box s's points index[start[s]:start[s + 1]].
    Points j < n are (x[j], y[j]), the others (tx[j], ty[j]) up to ``total`` (the walls'
    images). One lookup in the box grid per point, a rectangle test per box of its cell."""
    ns = boxes.shape[0]
    meta, cstart, members = box_grid(boxes, pad)
    g_x, g_y, g_inv, g_nx, g_ny = meta[0], meta[1], meta[2], int(meta[3]), int(meta[4])
    start = np.zeros(ns + 1, dtype=np.int64)
    index = np.empty(0, dtype=np.int64)
    fill = np.empty(0, dtype=np.int64)
    for sweep in range(2):
        if sweep == 1:
            for s in range(ns):
                start[s + 1] += start[s]
            index = np.empty(start[ns], dtype=np.int64)
            fill = start[:-1].copy()
        for j in range(total):
            px = x[j] if j < n else tx[j]
            py = y[j] if j < n else ty[j]
            c = _grid_cell(g_x, g_y, g_inv, g_nx, g_ny, px, py)
            if c < 0:
                continue
            for m in range(cstart[c], cstart[c + 1]):
                s = members[m]
                if (px > boxes[s, 0] - pad and px < boxes[s, 1] + pad and
                        py > boxes[s, 2] - pad and py < boxes[s, 3] + pad):
                    if sweep == 0:
                        start[s + 1] += 1
                    else:
                        index[fill[s]] = j
                        fill[s] += 1
    return start, index


@nb.njit(cache=True, inline="always")
def _repulsion(xi, yi, hi, ui, vi, bx, by, bnx, bny, dp):
    """(a_x, a_y) on a water particle from one boundary particle (scalars only)."""
    rx = xi - bx
    ry = yi - by
    y = rx * bnx + ry * bny
    if y <= 0.0:
        return 0.0, 0.0
    q = y / (2.0 * hi)
    if q >= 1.0:
        return 0.0, 0.0
    xt = -rx * bny + ry * bnx
    if abs(xt) >= dp:
        return 0.0, 0.0
    p = 0.5 * (1.0 + math.cos(math.pi * xt / dp))
    un = ui * bnx + vi * bny
    if un >= 0.0:  # dynamic only: at rest the images hold the water (module doc)
        return 0.0, 0.0
    a = _push(un * un, hi, q) * p
    return a * bnx, a * bny


@nb.njit(cache=True, inline="always")
def _push(scale, hi, q):
    """R = BETA scale / h_i (1 - q) / sqrt(q), q floored at Q_MIN (module doc)."""
    q = max(q, Q_MIN)
    return BETA * scale / hi * (1.0 - q) / math.sqrt(q)


@nb.njit(cache=True, inline="always")
def _corner_guard(xi, yi, hi, ui, vi, cx, cy):
    """(a_x, a_y) on a water particle in a corner quadrant from the corner (cx, cy): the
    dynamic part of R with y the distance to the corner, along the direction from it, if the
    particle moves toward it (module doc)."""
    rx = xi - cx
    ry = yi - cy
    dist = math.sqrt(rx * rx + ry * ry)
    q = dist / (2.0 * hi)
    if q >= 1.0 or dist <= 0.0:
        return 0.0, 0.0
    bnx = rx / dist
    bny = ry / dist
    un = ui * bnx + vi * bny
    if un >= 0.0:
        return 0.0, 0.0
    a = _push(un * un, hi, q)
    return a * bnx, a * bny


@nb.njit(cache=True)
def add_structure_repulsion(boxes, bp, rho, x, y, u, v, h, vol, n, ax, ay,
                            force):
    """ax, ay += repulsion on every water particle near a structure; force[s] = (F_x, F_y).

    A particle is tested against structure s only when it lies within 2 h_i of s's box (the
    boxes of its cell in box_grid, in order), and against its boundary particles within
    2 h_i (box test); in a corner quadrant (outside both edges meeting at a corner) the
    corner's guard acts too (``_corner_guard``). The force is the sum of the reactions
    -m_i a_i in particle order; from PARALLEL_LOOPS particles up the particles go in
    STEP_CHUNKS chunks in parallel, each chunk's reactions summed in chunk order (the same
    force on any number of threads; 100 boxes in 40,000 columns: 1.2 ms on one thread). Serial
    below: the loop is a grid lookup for nearly every particle (~30 us at 2,673 particles),
    cheaper than waking a second thread (~170 us measured when it was a parallel loop).
    """
    ns = boxes.shape[0]
    # the rows of box s are first[s] .. first[s + 1] (pack_structures lays them box by box):
    # a particle near a box visits its rows only (every box's, when there are 100 boxes,
    # had the pairs grow as boxes squared)
    first = np.zeros(ns + 1, dtype=np.int64)
    for k in range(bp.shape[0]):
        first[int(bp[k, BP_S]) + 1] += 1
    for s in range(ns):
        first[s + 1] += first[s]
    h_top = 0.0
    for i in range(n):
        h_top = max(h_top, h[i])
    meta, cstart, members = box_grid(boxes, 2.0 * h_top)
    force[:ns] = 0.0
    if n >= PARALLEL_LOOPS:
        # per chunk, summed in chunk order: the same force on any number of threads
        partial = np.zeros((STEP_CHUNKS, ns, 2))
        _repulsion_chunks(boxes, bp, first, meta, cstart, members, rho, x, y, u, v, h, vol,
                          n, ax, ay, partial)
        for c in range(STEP_CHUNKS):
            for s in range(ns):
                force[s, 0] += partial[c, s, 0]
                force[s, 1] += partial[c, s, 1]
    else:
        _repulsion_range(boxes, bp, first, meta, cstart, members, rho, x, y, u, v, h, vol, 0,
                         n, ax, ay, force)


@nb.njit(cache=True, parallel=True)
def _repulsion_chunks(boxes, bp, first, meta, cstart, members, rho, x, y, u, v, h, vol, n, ax,
                      ay, partial):
    for c in nb.prange(STEP_CHUNKS):
        lo, hi = chunk_span(c, n, STEP_CHUNKS)
        _repulsion_range(boxes, bp, first, meta, cstart, members, rho, x, y, u, v, h, vol, lo,
                         hi, ax, ay, partial[c])


@nb.njit(cache=True)
def _repulsion_range(boxes, bp, first, meta, cstart, members, rho, x, y, u, v, h, vol, i_lo,
                     i_hi, ax, ay, force):
    """add_structure_repulsion over particles i_lo .. i_hi - 1, its reactions added into
    force."""
    g_x, g_y, g_inv, g_nx, g_ny = meta[0], meta[1], meta[2], int(meta[3]), int(meta[4])
    for i in range(i_lo, i_hi):
        xi = x[i]
        yi = y[i]
        c = _grid_cell(g_x, g_y, g_inv, g_nx, g_ny, xi, yi)
        if c < 0:
            continue
        hi = h[i]
        reach = 2.0 * hi
        mass = rho * vol[i]
        for slot in range(cstart[c], cstart[c + 1]):
            s = members[slot]
            x0, x1, y0, y1 = boxes[s, 0], boxes[s, 1], boxes[s, 2], boxes[s, 3]
            if xi < x0 - reach or xi > x1 + reach or yi < y0 - reach or yi > y1 + reach:
                continue
            sx = 0.0
            sy = 0.0
            if (xi < x0 or xi > x1) and (yi < y0 or yi > y1):
                sx, sy = _corner_guard(xi, yi, hi, u[i], v[i], x0 if xi < x0 else x1,
                                       y0 if yi < y0 else y1)
            for k in range(first[s], first[s + 1]):
                if abs(xi - bp[k, BP_X]) >= reach + bp[k, BP_DP] or \
                        abs(yi - bp[k, BP_Y]) >= reach + bp[k, BP_DP]:
                    continue
                fx, fy = _repulsion(xi, yi, hi, u[i], v[i], bp[k, BP_X],
                                    bp[k, BP_Y], bp[k, BP_NX], bp[k, BP_NY], bp[k, BP_DP])
                sx += fx
                sy += fy
            ax[i] += sx
            ay[i] += sy
            force[s, 0] += -mass * sx
            force[s, 1] += -mass * sy


# image codes of a structure's mirrors (tews.boundaries.walls codes in bits 0-3): box s's
# images carry (s + 1) << BOX_CODE_SHIFT, so that the pair loop can book their push on the box
BOX_CODE_SHIFT = 4
IMAGE_MARGIN = 1.2  # as the walls' (tews.boundaries.walls.MARGIN): h grows in the depth solve
IMAGE_MIN_WEIGHT = 1e-6  # lighter images are not made (add_structure_images)
# a box's blending length for its images' weights (add_structure_images), in spacings
IMAGE_BLEND_SPACINGS = 0.5
# a face's presence (add_structure_images): full from a Shepard sum of 1/2 (the water's edge)
PRESENCE_HALF = 0.5
PRESENCE_SKIP = 1e-9  # a face's softmin term below this (relative) needs no presence
# boxes are imaged in parallel from this many points near them (add_structure_images): 362
# near the dam break's one column, about 10,000 near the harbour's 30 buildings
PARALLEL_IMAGES = 2_000


@nb.njit(cache=True, inline="always")
def _face_weight(px, py, x0, x1, y0, y1, face, eps, wet):
    """Softmin weight of ``face`` (0: x0, 1: x1, 2: y0, 3: y1) at a point (px, py) inside the
    box: exp(-d_f / eps) / sum_g exp(-d_g / eps), d_g the point's distance to face g, over the
    faces that can have water beside them (``wet[g]`` 1; a face on the domain's side has
    none, and its share would be a hole)."""
    d0 = px - x0
    d1 = x1 - px
    d2 = py - y0
    d3 = y1 - py
    # the nearest wet face: a point beyond a dry side (a wall ghost's image, below) is nearer
    # that side than any wet face, and measured from it every weight could underflow
    dmin = math.inf
    for d, ok in ((d0, wet[0]), (d1, wet[1]), (d2, wet[2]), (d3, wet[3])):
        if ok > 0.0:
            dmin = min(dmin, d)
    if dmin == math.inf:
        return 0.0
    e0 = wet[0] * math.exp(-(d0 - dmin) / eps)
    e1 = wet[1] * math.exp(-(d1 - dmin) / eps)
    e2 = wet[2] * math.exp(-(d2 - dmin) / eps)
    e3 = wet[3] * math.exp(-(d3 - dmin) / eps)
    mine = e0 if face == 0 else (e1 if face == 1 else (e2 if face == 2 else e3))
    return mine / (e0 + e1 + e2 + e3)


@nb.njit(cache=True, inline="always")
def _mirror_point(face, px, py, x0, x1, y0, y1):
    """p's mirror across ``face`` (0: x0, 1: x1, 2: y0, 3: y1)."""
    if face == 0:
        return 2.0 * x0 - px, py
    if face == 1:
        return 2.0 * x1 - px, py
    if face == 2:
        return px, 2.0 * y0 - py
    return px, 2.0 * y1 - py


@nb.njit(cache=True, inline="always")
def _source_image(face, xj, yj, x0, x1, y0, y1, wet, from_wall):
    """(beside, distance to the face, mirror x, mirror y) of a source point for ``face``: a
    real column beside the face (its projection within the face), or (``from_wall``) a wall's
    image beyond a side of the domain the box stands against, beside the face's extension."""
    if face < 2:
        if from_wall:
            ok = (yj <= y0 and wet[2] == 0.0) or (yj >= y1 and wet[3] == 0.0)
        else:
            ok = yj > y0 and yj < y1
        dist = x0 - xj if face == 0 else xj - x1
    else:
        if from_wall:
            ok = (xj <= x0 and wet[0] == 0.0) or (xj >= x1 and wet[1] == 0.0)
        else:
            ok = xj > x0 and xj < x1
        dist = y0 - yj if face == 2 else yj - y1
    gx, gy = _mirror_point(face, xj, yj, x0, x1, y0, y1)
    return ok, dist, gx, gy


@nb.njit(cache=True)
def _presence(kind, kappa, face, px, py, x0, x1, y0, y1, count, fx, fy, farea, fh, reach,
              band, depth_in):
    """P_g at image point p: min(1, s_g(q) / PRESENCE_HALF), the Shepard sum of face g's
    sources at q, p's mirror across g (add_structure_images). The sources (positions fx, fy,
    plan areas farea, smoothing lengths fh: row g of the face tables) are in order along the
    face; only those within ``reach`` of q along it can count. They are summed outward from
    q, nearest along the face first, and the sum stops once it reaches PRESENCE_HALF (every
    term is >= 0, so P is then 1 exactly): water beside the face is found within its first
    few columns (tews.estimate's probe box, quintic, 96 images: one image build 185 -> 98 us,
    the sum from the window's start to its end before). A source farther across the face's
    normal from q than its support kappa h_j adds nothing and is passed over, and a q beyond
    every source's support (``depth_in``, p's depth inside the box behind g, at least
    ``band``, the sources' largest distance from the face plus support) has P = 0 at once:
    exact, and worth little: 30 buildings of 2-7 spacings in a harbour, 2,251 images, 6.3 ->
    6.1 ms an image build (benchmarks/many_structures.py --harbour; 0.9 ms without the
    presence: it is most of a small box's cost, about 2.4 us an image)."""
    if depth_in >= band:
        return 0.0
    qx, qy = _mirror_point(face, px, py, x0, x1, y0, y1)
    q_along = qy if face < 2 else qx
    lo, hi = 0, count  # the first source at or beyond q_along
    while lo < hi:
        mid = (lo + hi) // 2
        if (fy[face, mid] if face < 2 else fx[face, mid]) < q_along:
            lo = mid + 1
        else:
            hi = mid
    up = lo  # next source upward (along >= q_along)
    down = lo - 1  # next source downward
    total = 0.0
    while total < PRESENCE_HALF:
        d_up = math.inf
        if up < count:
            d_up = (fy[face, up] if face < 2 else fx[face, up]) - q_along
        d_down = math.inf
        if down >= 0:
            d_down = q_along - (fy[face, down] if face < 2 else fx[face, down])
        if d_up <= d_down:
            if d_up > reach:
                break
            m = up
            up += 1
        else:
            if d_down > reach:
                break
            m = down
            down -= 1
        across = abs(fx[face, m] - qx) if face < 2 else abs(fy[face, m] - qy)
        if across >= kappa * fh[face, m]:
            continue
        r = math.hypot(fx[face, m] - qx, fy[face, m] - qy)
        total += farea[face, m] * kernel_w(kind, 2, r, fh[face, m])
    return min(1.0, total / PRESENCE_HALF)


@nb.njit(cache=True)
def _box_images(s, boxes, x, y, h, vol, depth, n, kind, kappa, bounds, tx, ty, tsrc, tcode,
                near_start, near_all, out_x, out_y, out_src, out_code, out_w, base):
    """Box s's images (add_structure_images) into out_* from slot ``base``; returns how many.
    At most four per point near the box (one per face)."""
    x0, x1, y0, y1, eps = boxes[s, 0], boxes[s, 1], boxes[s, 2], boxes[s, 3], boxes[s, 4]
    h_near = 0.0
    for m in range(near_start[s], near_start[s + 1]):
        i = near_all[m]
        if i >= n:
            break  # the walls' images follow the reals
        r = IMAGE_MARGIN * kappa * h[i]
        if x[i] > x0 - r and x[i] < x1 + r and y[i] > y0 - r and y[i] < y1 + r:
            h_near = max(h_near, h[i])
    tag = (s + 1) << BOX_CODE_SHIFT
    tol = 1e-9 * (bounds[1] - bounds[0] + bounds[3] - bounds[2])
    wet = np.array([1.0 if x0 > bounds[0] + tol else 0.0,
                    1.0 if x1 < bounds[1] - tol else 0.0,
                    1.0 if y0 > bounds[2] + tol else 0.0,
                    1.0 if y1 < bounds[3] - tol else 0.0])
    made = 0
    # the sources beside each face (reals, then the walls' images beyond a side the box
    # stands against): the points near the box first, then counted and listed per face
    near = np.empty(near_start[s + 1] - near_start[s], dtype=np.int64)
    n_near = 0
    for m in range(near_start[s], near_start[s + 1]):
        j = near_all[m]
        i = j if j < n else tsrc[j]
        xj = x[j] if j < n else tx[j]
        yj = y[j] if j < n else ty[j]
        reach = IMAGE_MARGIN * kappa * max(h[i], h_near)
        if xj > x0 - reach and xj < x1 + reach and yj > y0 - reach and yj < y1 + reach:
            near[n_near] = j
            n_near += 1
    counts = np.zeros(4, dtype=np.int64)
    src = np.empty((4, 1), dtype=np.int64)
    for sweep in range(2):
        if sweep == 1:
            src = np.empty((4, max(counts.max(), 1)), dtype=np.int64)
            counts[:] = 0
        for m in range(n_near):
            j = near[m]
            i = j if j < n else tsrc[j]
            xj = x[j] if j < n else tx[j]
            yj = y[j] if j < n else ty[j]
            reach = IMAGE_MARGIN * kappa * max(h[i], h_near)
            for face in range(4):
                if wet[face] == 0.0:
                    continue
                ok, dist, _, _ = _source_image(face, xj, yj, x0, x1, y0, y1, wet, j >= n)
                width = x1 - x0 if face < 2 else y1 - y0
                if ok and dist > 0.0 and dist < min(reach, width):
                    if sweep == 1:
                        src[face, counts[face]] = j
                    counts[face] += 1
    # each face's sources in order along it (a presence sums a window of them: a long
    # breakwater has thousands), with their positions, plan areas V / d and smoothing
    # lengths, and the face's largest reach
    width_src = src.shape[1]
    fx = np.empty((4, width_src))
    fy = np.empty((4, width_src))
    farea = np.empty((4, width_src))
    fh = np.empty((4, width_src))
    along = np.empty(width_src)
    reach_of = np.zeros(4)
    band_of = np.zeros(4)  # the sources' largest distance from the face plus support
    for face in range(4):
        c = counts[face]
        for m in range(c):
            j = src[face, m]
            if face < 2:
                along[m] = y[j] if j < n else ty[j]
            else:
                along[m] = x[j] if j < n else tx[j]
        order = np.argsort(along[:c])
        src[face, :c] = src[face, :c][order]
        for m in range(c):
            j = src[face, m]
            i = j if j < n else tsrc[j]
            fx[face, m] = x[j] if j < n else tx[j]
            fy[face, m] = y[j] if j < n else ty[j]
            farea[face, m] = vol[i] / depth[i] if depth[i] > 0.0 else 0.0
            fh[face, m] = h[i]
            reach_of[face] = max(reach_of[face], kappa * h[i])
            _, off, _, _ = _source_image(face, fx[face, m], fy[face, m], x0, x1, y0, y1,
                                         wet, j >= n)
            band_of[face] = max(band_of[face], off + kappa * h[i])
    for face in range(4):
        for m in range(counts[face]):
            j = src[face, m]
            i = j if j < n else tsrc[j]
            _, _, gx, gy = _source_image(face, fx[face, m], fy[face, m], x0, x1, y0, y1,
                                         wet, j >= n)
            w = _face_weight(gx, gy, x0, x1, y0, y1, face, eps, wet)
            if w < 1.0 - PRESENCE_SKIP:  # another face's family competes here
                w = _weight_with_presence(kind, kappa, gx, gy, x0, x1, y0, y1, face, eps,
                                          wet, counts, fx, fy, farea, fh, reach_of,
                                          band_of)
            if w < IMAGE_MIN_WEIGHT:
                continue
            # the box's mirror composed with the source's own (a wall's image): the axis
            # and velocity bits toggle
            own = 0 if j < n else tcode[j] & ((1 << BOX_CODE_SHIFT) - 1)
            code = tag | (own ^ (5 if face < 2 else 10))
            out_w[base + made] = w
            _put_image(i, gx, gy, code, base + made, out_x, out_y, out_src, out_code)
            made += 1
    return made


@nb.njit(cache=True, parallel=True)
def _images_of_boxes(boxes, x, y, h, vol, depth, n, kind, kappa, bounds, tx, ty, tsrc, tcode,
                     near_start, near_all, out_x, out_y, out_src, out_code, out_w, base, made):
    """``_box_images`` of every box, the boxes in parallel (each into its own scratch)."""
    for s in nb.prange(boxes.shape[0]):
        made[s] = _box_images(s, boxes, x, y, h, vol, depth, n, kind, kappa, bounds, tx, ty,
                              tsrc, tcode, near_start, near_all, out_x, out_y, out_src,
                              out_code, out_w, base[s])


@nb.njit(cache=True)
def add_structure_images(boxes, x, y, h, vol, depth, n, kind, kappa, bounds, k, tx, ty, tsrc,
                         tcode, tw):
    """Append each box's mirror images of the water near it to tx, ty, tsrc, tcode (and their
    volume weights to tw) from slot k; returns the new total (possibly beyond the arrays'
    capacity: the caller grows and retries).

    A box has no water inside it, so without images a column next to a face sums its depth
    over a support cut by the box, reads it too shallow, and the water at rest is pushed
    toward the box (measured before: 0.1 m of still water round a 0.2 m box, spacing
    0.025 m, stood 31 mm low at the face at t = 0 and reached 1.0 m/s within 0.5 s). As at a
    wall, the water within reach of a face (and beside it: its projection on the face's line
    within the face) is mirrored across it into the box, its normal velocity negated (no flow
    through the face). Every point inside the box is the mirror of a point beside each of the
    four faces, so the four families of images overlap; each image carries its parent's
    volume times w_f(p), a softmin partition of unity over the faces at its point p,
    w_f = exp(-d_f / eps) / sum_g exp(-d_g / eps) (d_g the distance to face g, eps the box's
    blending length, boxes[s, 4]): the interior is filled once, with the nearest face's mirror
    where the faces are far apart against eps, and the weights vary smoothly as water moves
    (a hard nearest-face cut made the force jump whenever a particle crossed a box's diagonal
    or rounded a corner). Reach: within IMAGE_MARGIN kappa max(h_i, h_max) of the face, h_max
    the largest h of the water within its own reach of the box (a partner of larger h reaches
    farther). Images of weight below IMAGE_MIN_WEIGHT are not made.

    A box against a side of the domain also mirrors the walls' images beyond that side
    (slots n .. k on entry, tews.boundaries.walls.build_images) across the faces that meet
    it: the double mirrors at the corner, as the box continues in the walls' mirror. Their
    codes compose the two reflections (the axis and velocity bits toggle). Measured: still
    water against a wall-to-wall box stays at rest (2e-10 m/s; 0.24 m/s without them) and
    the box's force is the hydrostatic one to 0.01 % (-7.7 % without them, quintic, spacing
    0.02 m).

    A face with no water beside it has no family, and must not take a share: each face's term
    in the softmin is weighted by its water's presence at the image's mirror across it,
    P_g(p) = min(1, s_g(q_g) / PRESENCE_HALF), s_g(q) = sum_j (V_j / d_j) W(|x_j - q|, h_j)
    over the water beside g (the Shepard sum: about 1 inside water, 1/2 at its edge, 0 away
    from it), q_g the mirror of p across g. So w_f = e_f P_f / sum_g e_g P_g, e_g =
    exp(-d_g / eps): unchanged where every face is wet (still water round a box: the
    families coincide on the fitted lattice, any partition holds it at rest), and a thin box
    with water on one side only keeps its images whole (measured before this, 0.1 m of water
    against a wall-to-wall box 1 / 2 / 5 spacings thick, quintic, spacing 0.02 m: the force
    -46 / -41 / 0.0 % of the hydrostatic one, the water 0.24 / 0.16 / 0.0026 m/s). The
    presence moves smoothly as water comes (a kernel sum of the columns' last depths and
    smoothing lengths); P is taken as 1 where the face's term is negligible anyway
    (e_g < PRESENCE_SKIP e_f), so boxes thick against eps cost nothing more.

    Each box looks only at the points near it (points_near_boxes: one lookup in the box grid
    per point), so many boxes cost as the water beside them. Boxes are imaged in parallel
    (``_box_images``, from PARALLEL_IMAGES points near them) into scratch and copied in box
    order: the same images in the same slots on any number of threads (100 buildings in a
    basin of 40,000 columns: 4.3 ms an image build on one thread).
    """

    cap = tx.shape[0]
    n_walls = min(k, cap)  # the walls' images end here (tews.boundaries.walls.build_images)
    h_top = 0.0
    for i in range(n):
        h_top = max(h_top, h[i])
    # every point within any reach below of a box (a reach is at most IMAGE_MARGIN kappa h_top)
    near_start, near_all = points_near_boxes(boxes, IMAGE_MARGIN * kappa * h_top, x, y, n,
                                             tx, ty, n_walls)
    count = boxes.shape[0]
    # each box writes its own stretch of scratch (at most four images per point near it), so
    # the boxes can be imaged in parallel; they are then copied in box order: the same
    # images in the same slots on any number of threads
    base = np.empty(count + 1, dtype=np.int64)
    base[0] = 0
    for s in range(count):
        base[s + 1] = base[s] + 4 * (near_start[s + 1] - near_start[s])
    out_x = np.empty(base[count])
    out_y = np.empty(base[count])
    out_w = np.empty(base[count])
    out_src = np.empty(base[count], dtype=np.int64)
    out_code = np.empty(base[count], dtype=np.int64)
    made = np.zeros(count, dtype=np.int64)
    if count > 1 and near_start[count] >= PARALLEL_IMAGES:
        _images_of_boxes(boxes, x, y, h, vol, depth, n, kind, kappa, bounds, tx, ty, tsrc,
                         tcode, near_start, near_all, out_x, out_y, out_src, out_code, out_w,
                         base, made)
    else:
        for s in range(count):
            made[s] = _box_images(s, boxes, x, y, h, vol, depth, n, kind, kappa, bounds, tx,
                                  ty, tsrc, tcode, near_start, near_all, out_x, out_y, out_src,
                                  out_code, out_w, base[s])
    for s in range(count):
        for m in range(base[s], base[s] + made[s]):
            if k < cap:
                tw[k] = out_w[m]
                k = _put_image(out_src[m], out_x[m], out_y[m], out_code[m], k, tx, ty, tsrc,
                               tcode)
            else:
                k += 1
    return k


@nb.njit(cache=True)
def _weight_with_presence(kind, kappa, px, py, x0, x1, y0, y1, face, eps, wet, counts, fx,
                          fy, farea, fh, reach_of, band_of):
    """w_f = e_f P_f / sum_g e_g P_g at p (add_structure_images), P_g = 1 where e_g is
    negligible against the largest term."""
    dist = (px - x0, x1 - px, py - y0, y1 - py)  # a tuple: no allocation per image
    dmin = math.inf
    for g in range(4):
        if wet[g] > 0.0:
            dmin = min(dmin, dist[g])
    mine = 0.0
    total = 0.0
    for g in range(4):
        if wet[g] == 0.0:
            continue
        e = math.exp(-(dist[g] - dmin) / eps)
        if e > PRESENCE_SKIP:
            e *= _presence(kind, kappa, g, px, py, x0, x1, y0, y1, counts[g], fx, fy, farea,
                           fh, reach_of[g], band_of[g], dist[g])
        total += e
        if g == face:
            mine = e
    return mine / total if total > 0.0 else 0.0


# the artificial viscosity's reach round a box's convex corners (corner_viscosity_factors), in
# smoothing lengths of the column
CORNER_REACH = 2.5


@nb.njit(cache=True)
def corner_viscosity_factors(boxes, bounds, x, y, h, total, factor, out):
    """out[k] = ``factor`` for the points within CORNER_REACH h_k of a box's convex corner (a
    corner whose two faces have water beside them: not on a side of the domain), else 1: the
    multiplier of the artificial viscosity's alpha there (tews.core.momentum2d.pair_forces_2d
    takes the larger of a pair's two).

    Why: the mirror images cannot be exactly reciprocal at a convex corner. A column i beside
    one face meets the image of a column a beside the other face while a meets i's image, at
    distances equal on the lattice and different to first order once either moves (the
    mirror of the box across one face reaches into the water beyond the other), so the pair
    forces there are not the gradient of any energy, and still water round the corner is
    slowly unstable: 1e-4 m/s of noise round a pier 1 x 0.5 m from a wall, 0.2 m deep, spacing
    0.025 m, grew about 2x every 100 steps, to 0.0073 m/s in 5 s and into the pier from 6 s,
    where the same noise without the pier or round a wall-to-wall box decays (6.9e-5 m/s at
    5 s). Viscosity alpha 1.0 everywhere damped it, 0.3 only slowed it, alpha 0.5 on the pairs
    with images only slowed it (0.0010 m/s at 5 s); alpha 1.0 within 0.08 m (2.5 h) of the two
    corners damped it to 3.5e-5 m/s at 13 s, then it regrew slowly (1.3e-4 m/s at 20 s); 2.0
    (tews.lattice.CORNER_ALPHA) keeps it decaying as if the pier were not there (6.9e-5 m/s at
    5 s, 2e-5 at 30 s). Only the quintic in its upper window needs it (tews.lattice.
    convex_corners_need_viscosity). Session 16; an energy-consistent image scheme that would
    cure it at the source is on branch consistent-images-exp (docs/validation.md)."""
    h_top = 0.0
    for k in range(total):
        h_top = max(h_top, h[k])
    meta, cstart, members = box_grid(boxes, CORNER_REACH * h_top)
    if total >= PARALLEL_LOOPS:
        _corner_chunks(boxes, bounds, x, y, h, total, factor, out, meta, cstart, members)
    else:
        _corner_range(boxes, bounds, x, y, h, factor, out, meta, cstart, members, 0, total)


@nb.njit(cache=True, parallel=True)
def _corner_chunks(boxes, bounds, x, y, h, total, factor, out, meta, cstart, members):
    for c in nb.prange(STEP_CHUNKS):
        lo, hi = chunk_span(c, total, STEP_CHUNKS)
        _corner_range(boxes, bounds, x, y, h, factor, out, meta, cstart, members, lo, hi)


@nb.njit(cache=True, inline="always")
def _corner_range(boxes, bounds, x, y, h, factor, out, meta, cstart, members, lo, hi):
    """corner_viscosity_factors over points lo .. hi - 1."""
    g_x, g_y, g_inv, g_nx, g_ny = meta[0], meta[1], meta[2], int(meta[3]), int(meta[4])
    tol = 1e-9 * (bounds[1] - bounds[0] + bounds[3] - bounds[2])
    for k in range(lo, hi):
        out[k] = 1.0
        c = _grid_cell(g_x, g_y, g_inv, g_nx, g_ny, x[k], y[k])
        if c < 0:
            continue
        reach2 = (CORNER_REACH * h[k]) ** 2
        for m in range(cstart[c], cstart[c + 1]):
            s = members[m]
            x0, x1, y0, y1 = boxes[s, 0], boxes[s, 1], boxes[s, 2], boxes[s, 3]
            wet_x0 = x0 > bounds[0] + tol
            wet_x1 = x1 < bounds[1] - tol
            wet_y0 = y0 > bounds[2] + tol
            wet_y1 = y1 < bounds[3] - tol
            for cx, cy, convex in ((x0, y0, wet_x0 and wet_y0), (x1, y0, wet_x1 and wet_y0),
                                   (x0, y1, wet_x0 and wet_y1), (x1, y1, wet_x1 and wet_y1)):
                if convex and (x[k] - cx) ** 2 + (y[k] - cy) ** 2 < reach2:
                    out[k] = factor


@nb.njit(cache=True)
def inside_structure(boxes, x, y, n):
    """Index of the first particle strictly inside a box, or -1."""
    meta, cstart, members = box_grid(boxes, 0.0)
    g_x, g_y, g_inv, g_nx, g_ny = meta[0], meta[1], meta[2], int(meta[3]), int(meta[4])
    for i in range(n):
        c = _grid_cell(g_x, g_y, g_inv, g_nx, g_ny, x[i], y[i])
        if c < 0:
            continue
        for m in range(cstart[c], cstart[c + 1]):
            s = members[m]
            if boxes[s, 0] < x[i] < boxes[s, 1] and boxes[s, 2] < y[i] < boxes[s, 3]:
                return i
    return -1


@nb.njit(cache=True)
def reflect_from_structures(boxes, x, y, u, v, n, bounds):
    """Put every particle found strictly inside a box back at its mirror across the nearest
    face, its velocity's normal component pointing out (module doc). A face on (or beyond) a
    side of the domain, ``bounds`` = (x_lo, x_hi, y_lo, y_hi), is not one water can have come
    through, and its mirror would be outside the domain: it is not a candidate (a box built
    from wall to wall). The boxes are taken in order, each against the particle's position
    after the ones before (found through the box grid: the first box from s on whose
    rectangle holds it).

    Returns (reflections, the first particle still inside a box afterwards or -1).
    """
    meta, cstart, members = box_grid(boxes, 0.0)
    g_x, g_y, g_inv, g_nx, g_ny = meta[0], meta[1], meta[2], int(meta[3]), int(meta[4])
    count = 0
    big = math.inf
    for i in range(n):
        if _grid_cell(g_x, g_y, g_inv, g_nx, g_ny, x[i], y[i]) < 0:
            continue  # near no box (most particles)
        s_from = 0
        while True:
            s = -1
            c = _grid_cell(g_x, g_y, g_inv, g_nx, g_ny, x[i], y[i])
            if c >= 0:
                for m in range(cstart[c], cstart[c + 1]):
                    b = members[m]
                    if (b >= s_from and boxes[b, 0] < x[i] < boxes[b, 1] and
                            boxes[b, 2] < y[i] < boxes[b, 3]):
                        s = b
                        break
            if s < 0:
                break
            s_from = s + 1
            x0, x1, y0, y1 = boxes[s, 0], boxes[s, 1], boxes[s, 2], boxes[s, 3]
            xi = x[i]
            yi = y[i]
            count += 1
            # depth past each face: the nearest is the one the particle came through
            d_lo_x = xi - x0 if x0 > bounds[0] else big
            d_hi_x = x1 - xi if x1 < bounds[1] else big
            d_lo_y = yi - y0 if y0 > bounds[2] else big
            d_hi_y = y1 - yi if y1 < bounds[3] else big
            nearest = min(min(d_lo_x, d_hi_x), min(d_lo_y, d_hi_y))
            if nearest == big:  # a box filling the domain: nowhere to put it
                continue
            if nearest == d_lo_x:
                x[i] = 2.0 * x0 - xi
                u[i] = -abs(u[i])
            elif nearest == d_hi_x:
                x[i] = 2.0 * x1 - xi
                u[i] = abs(u[i])
            elif nearest == d_lo_y:
                y[i] = 2.0 * y0 - yi
                v[i] = -abs(v[i])
            else:
                y[i] = 2.0 * y1 - yi
                v[i] = abs(v[i])
    # the second pass only when something moved (most steps: nothing entered)
    return count, inside_structure(boxes, x, y, n) if count else -1

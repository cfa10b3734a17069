"""The bed mirrored into each structure, as the water is.

A box's mirror images (tews.boundaries.structures.add_structure_images) carry the depth of the
water they mirror, so inside the box the water the columns near a face sum is the water
beside the face, reflected. Over a sloping bed that water stands on the bed beside the face,
not on the bed under the box: still water's image surface is level only over the bed
mirrored with it. A column near the face feels the bed through its kernel (the smoothed bed
zbar of tews.core.integrator2d.bed_forces), and without this module that kernel averages the
bed as it runs on under the box. The mismatch is a pressure the bed does not balance. Found by
a user's-eye test (a pier 0.1 x 0.8 m from a wall into 4 cm of still water on a 6.84 degree
beach, spacing 0.025 m): the water near the pier reached 0.077 m/s within 0.8 s and ran into
it 84 times in 2 s; on a flat bed the same pier keeps the water at rest (below 5e-4 m/s).
The walls do the same for their images: the bed is mirrored across them
(tews.simulation2d.mirrored_table, tews.core.gridbed2d).

So each box's interior gets the bed its images stand on: at a point p inside, the mirrors of
the bed across its faces blended with the images' own partition of unity,

    z_in(p) = sum_f w_f(p) z_b(m_f(p)),   w_f = e_f / sum_g e_g,  e_g = exp(-d_g(p) / eps)

(m_f the mirror across face f, d_g the distance to face g, eps the box's blending length,
faces on a side of the domain excluded: the same weights as the images', without the
presence, which is 1 where water surrounds a box; a face without water has no images near
it to balance). The difference dz = z_in - z_b is added to the bed the columns feel as a
kernel-smoothed rise, by quadrature on a fixed grid of nodes inside each box (NODES_PER_H per
smoothing length: a slide's quadrature, tews.sources.landslide2d, at half its density):

    zbar(x, h) += sum_q w_q W(|x - x_q|, h),   w_q = dz(x_q) times the node's area,

and the force is its exact gradient -g grad, its h-derivative joining the pressure weights
(tews.core.integrator2d.pressure_weights). A flat bed mirrors into itself: no nodes, nothing
computed (the dam break on the column is unchanged, bitwise). The surface the outputs report
(tews.simulation2d.column_bed) adds the same smoothed rise, so still water beside a box reads
level.

Not covered: a slide's rise is not mirrored (the static bed only); the blend has no presence,
so a box thinner than two supports with water on one side gets the dry face's mirror share in
its far half (the images do not); and the FIRE settle still stalls round a pier on a beach
with its shoreline, so such a run starts from the laid state: session 16 traced the stall to
the pier's convex corners (now damped: tews.boundaries.structures.corner_viscosity_factors)
and then to the shoreline's own instability (docs/validation.md).
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from tews.boundaries.structures import _grid_cell, box_grid
from tews.sources.landslide2d import node_grid_sum

# nodes per smoothing length (the slides' 4, tews.sources.landslide2d, is not needed: dz is
# smooth, and its kernel sum is what the images balance). Measured, still water round a pier
# on a beach (tests/tews/test_2d_structure_bed.py, 1 s) and in a bay (2 s): the largest speed
# near the pier 0.00564 / 0.0115 m/s at 4 nodes per h, 0.00564 / 0.0114 at 2, 0.0057 / 0.0112
# at 1; the harbour of benchmarks/many_structures.py: 8.3 ms an evaluation at 4 (one thread,
# 17 % of it), a quarter of the nodes at 2
NODES_PER_H = 2.0
# the packed array: [blocks, then per block x_lo, x_hi, y_lo, y_hi, nx, ny, dx, dy, first node
# (from the weights' start), then the weights]: one flat array, so the step takes one more
BLOCK = 9  # argument and the boxes keep their rows (tews.boundaries.structures)
B_XLO, B_XHI, B_YLO, B_YHI, B_NX, B_NY, B_DX, B_DY, B_FIRST = range(BLOCK)


def box_bed_nodes(boxes: np.ndarray, bounds, is_wall, point_bed, h_min: float) -> np.ndarray:
    """The packed quadrature of dz of every box (module docstring); empty when no box's
    interior differs from its mirrors (a flat bed).

    ``point_bed(x, y)`` gives the bed z_b at arrays of points; ``bounds`` (x_lo, x_hi, y_lo,
    y_hi) are the domain's sides and ``is_wall`` says which are walls. Nodes at the cell
    centres of a regular grid over the box, about h_min / NODES_PER_H apart. A box against a
    wall also gets its mirror across the wall (and across both at a corner), with the same
    dz: its images are mirrored there too (the walls' images' double mirrors,
    tews.boundaries.structures.add_structure_images), over the walls' mirrored bed."""
    tol = 1e-9 * (bounds[1] - bounds[0] + bounds[3] - bounds[2])
    blocks, weights = [], []
    first = 0  # the next block's first node among the weights
    for s in range(boxes.shape[0]):
        x0, x1, y0, y1, eps = boxes[s, :5]
        nx = max(int(math.ceil((x1 - x0) * NODES_PER_H / h_min)), 2)
        ny = max(int(math.ceil((y1 - y0) * NODES_PER_H / h_min)), 2)
        dx, dy = (x1 - x0) / nx, (y1 - y0) / ny
        gx, gy = np.meshgrid(x0 + (np.arange(nx) + 0.5) * dx, y0 + (np.arange(ny) + 0.5) * dy)
        px, py = gx.ravel(), gy.ravel()
        against = [x0 <= bounds[0] + tol, x1 >= bounds[1] - tol, y0 <= bounds[2] + tol,
                   y1 >= bounds[3] - tol]
        wet = np.array([not a for a in against], dtype=float)
        if wet.sum() == 0.0:
            continue
        dist = np.stack([px - x0, x1 - px, py - y0, y1 - py])
        mirrors = [(2 * x0 - px, py), (2 * x1 - px, py), (px, 2 * y0 - py), (px, 2 * y1 - py)]
        dmin = np.min(np.where(wet[:, None] > 0, dist, np.inf), axis=0)
        e = wet[:, None] * np.exp(-(dist - dmin) / eps)
        w = e / e.sum(axis=0)
        z_in = sum(w[f] * point_bed(*mirrors[f]) for f in range(4) if wet[f] > 0)
        z_here = point_bed(px, py)
        dz = z_in - z_here
        dz[np.abs(dz) <= 1e-12 * (np.abs(z_here) + 1.0)] = 0.0  # the weights' round-off
        if not np.any(dz != 0.0):
            continue
        grid = dz.reshape(ny, nx) * dx * dy
        mine = [((x0, x1, y0, y1), grid, (False, False))]  # mirrored in x, in y yet
        for side in range(4):
            if not (against[side] and is_wall[side]):
                continue
            wall = bounds[side]
            for (a0, a1, b0, b1), g, (in_x, in_y) in list(mine):
                # once per axis: a box from wall to wall needs no mirror of a mirror
                if side < 2 and not in_x:  # mirrored in x: the columns reverse
                    mine.append(((2 * wall - a1, 2 * wall - a0, b0, b1), g[:, ::-1],
                                 (True, in_y)))
                elif side >= 2 and not in_y:
                    mine.append(((a0, a1, 2 * wall - b1, 2 * wall - b0), g[::-1, :],
                                 (in_x, True)))
        for (a0, a1, b0, b1), g, _ in mine:
            blocks.append([a0, a1, b0, b1, nx, ny, dx, dy, first])
            weights.append(np.ascontiguousarray(g).ravel())
            first += g.size
    if not blocks:
        return np.zeros(0)
    return np.concatenate([[len(blocks)], np.array(blocks, dtype=np.float64).ravel(),
                           *weights])


@nb.njit(cache=True)
def _block_grid(box_bed, h, n, kappa):
    """The box grid (tews.boundaries.structures.box_grid) over the packed blocks, grown by the
    largest support: each particle then visits only the blocks listed in its cell (in
    increasing order, the order of a scan over all of them), not every block."""
    n_blocks = int(box_bed[0])
    rects = np.zeros((n_blocks, 5))
    for k in range(n_blocks):
        rects[k, :4] = box_bed[1 + BLOCK * k:5 + BLOCK * k]
    h_top = 0.0
    for i in range(n):
        h_top = max(h_top, h[i])
    return box_grid(rects, kappa * h_top)


@nb.njit(cache=True, parallel=True)
def add_box_bed_2d(kind, box_bed, x, y, h, n, ax, ay, dzdh, gravity):
    """ax, ay += -g grad zbar_box; dzdh += d zbar_box / dh (where dzdh has room), at each
    particle's own h: the smoothed dz of every block whose nodes its support reaches (found
    through ``_block_grid``), over the nodes within that support only (module docstring;
    ``box_bed`` from box_bed_nodes). 100 boxes on a slope in 40,000 columns, one thread: 4.7
    ms an evaluation scanning every block for every particle."""
    kappa = 3.0 if kind == 0 else 2.0
    n_blocks = int(box_bed[0])
    start = 1 + BLOCK * n_blocks  # the weights
    with_dh = dzdh.shape[0] >= n
    meta, cstart, members = _block_grid(box_bed, h, n, kappa)
    g_x, g_y, g_inv, g_nx, g_ny = meta[0], meta[1], meta[2], int(meta[3]), int(meta[4])
    for i in nb.prange(n):
        xi = x[i]
        yi = y[i]
        c = _grid_cell(g_x, g_y, g_inv, g_nx, g_ny, xi, yi)
        if c < 0:
            continue  # no block within reach
        hi = h[i]
        reach = kappa * hi
        gx = 0.0
        gy = 0.0
        gh = 0.0
        for slot in range(cstart[c], cstart[c + 1]):
            k = members[slot]
            m = 1 + BLOCK * k
            x_lo, x_hi, y_lo, y_hi = box_bed[m], box_bed[m + 1], box_bed[m + 2], box_bed[m + 3]
            if xi <= x_lo - reach or xi >= x_hi + reach or yi <= y_lo - reach \
                    or yi >= y_hi + reach:
                continue
            _, sx, sy, sh = node_grid_sum(kind, xi, yi, hi, reach, x_lo, y_lo,
                                          int(box_bed[m + B_NX]), int(box_bed[m + B_NY]),
                                          box_bed[m + B_DX], box_bed[m + B_DY], box_bed,
                                          start + int(box_bed[m + B_FIRST]), 1.0)
            gx += sx
            gy += sy
            gh += sh
        ax[i] -= gravity * gx
        ay[i] -= gravity * gy
        if with_dh:
            dzdh[i] += gh


@nb.njit(cache=True, parallel=True)
def box_bed_rise_2d(kind, box_bed, x, y, h, n, z_out):
    """z_out[i] += zbar_box at each particle (the outputs' surface: tews.simulation2d.
    column_bed), the same quadrature as ``add_box_bed_2d``."""
    kappa = 3.0 if kind == 0 else 2.0
    n_blocks = int(box_bed[0])
    start = 1 + BLOCK * n_blocks
    meta, cstart, members = _block_grid(box_bed, h, n, kappa)
    g_x, g_y, g_inv, g_nx, g_ny = meta[0], meta[1], meta[2], int(meta[3]), int(meta[4])
    for i in nb.prange(n):
        xi = x[i]
        yi = y[i]
        c = _grid_cell(g_x, g_y, g_inv, g_nx, g_ny, xi, yi)
        if c < 0:
            continue
        reach = kappa * h[i]
        z = 0.0
        for slot in range(cstart[c], cstart[c + 1]):
            m = 1 + BLOCK * members[slot]
            x_lo, x_hi, y_lo, y_hi = box_bed[m], box_bed[m + 1], box_bed[m + 2], box_bed[m + 3]
            if xi <= x_lo - reach or xi >= x_hi + reach or yi <= y_lo - reach \
                    or yi >= y_hi + reach:
                continue
            zq, _, _, _ = node_grid_sum(kind, xi, yi, h[i], reach, x_lo, y_lo,
                                        int(box_bed[m + B_NX]), int(box_bed[m + B_NY]),
                                        box_bed[m + B_DX], box_bed[m + B_DY], box_bed,
                                        start + int(box_bed[m + B_FIRST]), 1.0)
            z += zq
        z_out[i] += z

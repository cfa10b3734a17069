"""The momentum equation in 2D: variational pressure term, Monaghan viscosity, Bonet-Lok matrix.

From the Lagrangian L = sum_i m_i (|v_i|^2 / 2 - g zbar_b(x_i, h_i) - g d_i / 2) (sph-nswe.md):

    Dv_i/Dt = -(g/2) sum_j V_j [ L_i grad_i W_ij(h_i) w_i + L_j grad_i W_ij(h_j) w_j ]
              - sum_j V_j Pi_ij grad_i W_ij(h_ij)  - g grad zbar_b(x_i, h_i, t)

with the pressure weight w_i = (1 + 2 beta_i) / alpha_i: beta_i is the smoothed bed's
h-derivative term (tews.core.integrator2d.bed_forces; 0 on a flat bed, where
w_i = 1 / alpha_i). zbar_b is the kernel-smoothed bed: exact for a table bed, interpolated
from per-run tables for a grid bed (tews.core.gridbed2d); slides add their kernel-smoothed
rise (tews.sources.landslide2d).

with grad_i W_ij(h) = dW/dr(r_ij, h) x_ij / r_ij, x_ij = x_i - x_j. L_i is the 2 x 2 Bonet & Lok
(1999) matrix (identity when the switch is off). Since grad_j W_ij = -grad_i W_ij, the pair
forces m_i a_i and m_j a_j are equal and opposite, with or without L: momentum is conserved to
round-off where no wall, structure or bed acts.

Viscosity (Monaghan 1992), depth in place of density, approaching pairs only:
    Pi_ij = -a c_ij mu_ij / d_ij,  mu_ij = h_ij v_ij . x_ij / (r_ij^2 + eps h_ij^2),  c = sqrt(g d)
with pair means c_ij, d_ij, h_ij; grad W_ij(h_ij) is the mean of grad W_ij(h_i) and grad W_ij(h_j)
(as in 1D, equal to O(dh^2)).

Each pair once (Newton's third law in the code, not only in the sums). The bracket
B_ij = L_i grad_i W_ij(h_i) w_i + L_j grad_i W_ij(h_j) w_j is antisymmetric (B_ji =
-B_ij), as are x_ij / r_ij and the viscous term, so one evaluation of the two kernels serves both
particles: a_i += -(g/2) V_j B_ij - V_j P_ij e_ij and a_j += (g/2) V_i B_ij + V_i P_ij e_ij, with
P_ij = Pi_ij grad W(h_ij). The real particle of lower sorted slot owns a real pair; a pair with a
wall image (tews.boundaries.walls) acts on the real particle only. That halves the kernel
evaluations of the former gather loop (each particle summing all its partners, every pair seen
twice) and m_i a_i + m_j a_j = 0 holds per pair to round-off (V_i (V_j f) against
V_j (V_i f)).

Parallel and deterministic: the sorted slots are cut into ``N_CHUNKS`` contiguous chunks (a
fixed number, not the thread count), run in parallel with ``prange``; a chunk adds its pairs'
contributions into its own buffer, in its fixed walk order, and the buffers are summed in chunk
order. A chunk's buffer covers only the slots it can write to: its own and its real partners',
which lie in the cell rows within reach above its last particle (``_chunk_windows``). Results
are therefore bitwise the same on any number of threads. Partners are found by the cell walk
of tews.core.cells (r < kappa max(h_i, h_j)). ``rate`` gets
(Dd/Dt)_i = (1 / alpha_i) sum_j V_j (v_i - v_j) . grad_i W_ij(h_i), the continuity equation,
used only as the first guess of the next depth solve.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from tews.boundaries.structures import BOX_CODE_SHIFT
from tews.core.cells import (G_C, G_INVC, G_XMIN, G_YMIN, N_CHUNKS, PARALLEL_LOOPS,
                             STEP_CHUNKS, cell_distance2, chunk_bounds, chunk_span)
from tews.core.kernels import kernel, kernel_dr

BOX_CODE_MIN = 1 << BOX_CODE_SHIFT  # a structure's images (add_structure_images) from here up

# The pair loop runs over the fixed chunks of tews.core.cells (N_CHUNKS), each adding into its
# own window of three flat buffers, over the slots it can write to (``_chunk_windows``).

# Bonet-Lok guard: where the smaller eigenvalue of the correction matrix's inverse is below this
# (the support is about half empty, at a front or free edge) L is the identity.
CORRECTION_MIN_EIGENVALUE = 0.5


@nb.njit(cache=True, inline="always")
def pair_exchange_2d(kind, visc_alpha, visc_eps, use_viscosity, dx, dy, h_i, h_j, inv_h_i,
                     inv_h_j, du, dv, d_i, d_j, c_i, c_j, pw_i, pw_j,
                     l00i, l01i, l10i, l11i, l00j, l01j, l10j, l11j, half_g, vol_i, vol_j):
    """(a_ix, a_iy, a_jx, a_jy, rate_i, rate_j): what the pair (i, j) adds to each (scalars).

    du, dv = v_i - v_j; dx, dy = x_i - x_j, with r2 = |x_ij|^2 > 0. The per-particle 1 / h,
    c = sqrt(g d) and 1 / alpha come precomputed (tews.core.depth2d): one square root and,
    for an approaching pair, one division per pair. pw_i is the pressure weight
    (1 + 2 beta_i) / alpha_i of the bracket (tews.core.integrator2d.bed_forces: beta_i, the
    smoothed bed's h-derivative term, is 0 on a flat bed, where pw_i is 1 / alpha_i itself).
    The rates come without their 1 / alpha factor, which the caller applies once per sum (the
    call stays within 30 arguments: CPython packs a longer call into *args, which Numba cannot
    inline).
    """
    r2 = dx * dx + dy * dy
    inv_r = 1.0 / math.sqrt(r2)
    r = r2 * inv_r
    dwi = kernel_dr(kind, 2, r, inv_h_i)
    dwj = kernel_dr(kind, 2, r, inv_h_j)
    ex = dx * inv_r
    ey = dy * inv_r
    gix = dwi * ex
    giy = dwi * ey
    gjx = dwj * ex
    gjy = dwj * ey
    bx = (l00i * gix + l01i * giy) * pw_i + (l00j * gjx + l01j * gjy) * pw_j
    by = (l10i * gix + l11i * giy) * pw_i + (l10j * gjx + l11j * gjy) * pw_j
    fx = -half_g * bx
    fy = -half_g * by
    if use_viscosity:
        # Pi_ij grad W(h_ij) = -a c_ij mu_ij / d_ij (dW_i + dW_j) / 2 along e_ij, as one
        # quotient, for approaching pairs only: min(vx, 0) rather than a branch, which half the
        # pairs would take and the branch predictor could not guess
        vx = min(du * dx + dv * dy, 0.0)
        hm = 0.5 * (h_i + h_j)
        pg = (-visc_alpha * 0.5 * (c_i + c_j) * hm * vx * 0.5 * (dwi + dwj)
              / ((r2 + visc_eps * hm * hm) * 0.5 * (d_i + d_j)))
        fx -= pg * ex
        fy -= pg * ey
    rate_i = vol_j * (du * gix + dv * giy)
    rate_j = vol_i * (du * gjx + dv * gjy)
    return vol_j * fx, vol_j * fy, -vol_i * fx, -vol_i * fy, rate_i, rate_j


@nb.njit(cache=True, parallel=True, error_model="numpy", fastmath={"reassoc", "contract"})
def pair_forces_2d(kind, gravity, visc_alpha, visc_eps, use_viscosity, use_correction, ex, ey,
                   eu, ev, evol, eh, ed, einv_h, ecelerity, einv_alpha, epw, e00, e01, e10, e11,
                   ecode, esrc, ecell, total, nx, ny, meta, cell_start, cell_hmax, dilated,
                   reach_rows, ax, ay, rate, box_push, corner_viscosity, evf):
    """ax[i], ay[i] += pressure and viscous accelerations of each real i; rate[i] = Dd/Dt;
    box_push[b] = -sum V_i a_ij over the pairs of real i with an image of structure b (the
    image code's bits from BOX_CODE_SHIFT, tews.boundaries.structures.add_structure_images):
    the water's push on the box, over rho (summed per chunk, then in chunk order).

    ``use_correction`` (a run constant): read the Bonet-Lok matrices e00..e11, else L = I (the
    matrices are not even loaded). ``corner_viscosity``: a pair's viscosity alpha is times the
    larger of its two slots' factors ``evf`` (raised round the structures' convex corners,
    tews.boundaries.structures.corner_viscosity_factors), else ``evf`` is not read.
    ``cell_hmax``, ``dilated`` and ``reach_rows`` (the largest ring, K) come from
    tews.core.cells.cell_reach, ``meta`` from cell_grid.

    The walk around i: the cells i reaches itself, as one run of the sorted order per row,
    then, out to the dilated ring, only the single cells whose largest h reaches i
    (cell_distance2 < (kappa h_max(cell))^2). Its candidates go to a partner list without a
    branch, evaluated in a second loop (see tews.core.cells).
    """
    kappa = 3.0 if kind == 0 else 2.0
    half_g = 0.5 * gravity
    x0 = meta[G_XMIN]
    y0 = meta[G_YMIN]
    c_side = meta[G_C]
    inv_c = meta[G_INVC]
    ncell = nx * ny
    # images before each cell (prefix counts): a cell sorted before i's own holds no partner of
    # i that i owns unless it holds wall images, so most of the half-stencil below is skipped
    images = np.zeros(ncell + 1, dtype=np.int64)
    if total >= PARALLEL_LOOPS:
        for c in nb.prange(STEP_CHUNKS):
            lo, hi = chunk_span(c, ncell, STEP_CHUNKS)
            _image_counts(ecode, cell_start, images, lo, hi)
    else:
        _image_counts(ecode, cell_start, images, 0, ncell)
    for c in range(ncell):
        images[c + 1] += images[c]
    win_lo, win_hi, first = _chunk_windows(ecell, total, nx, ny, cell_start, reach_rows)
    # the chunks' windows end to end, one flat array per sum (contiguous: a 2D slice of one
    # buffer made the writes strided)
    acc_x = np.empty(first[N_CHUNKS])
    acc_y = np.empty(first[N_CHUNKS])
    acc_r = np.empty(first[N_CHUNKS])
    pushes = np.zeros((N_CHUNKS, box_push.shape[0], 2))
    for c in nb.prange(N_CHUNKS):
        # by its own thread: zeroing the buffers is not serial work
        acc_x[first[c]:first[c + 1]] = 0.0
        acc_y[first[c]:first[c + 1]] = 0.0
        acc_r[first[c]:first[c + 1]] = 0.0
        shift = first[c] - win_lo[c]  # slot s of this chunk's window is at s + shift
        # the partner list of the particle in hand (slots), filled without unpredictable
        # branches, then evaluated in a second loop; fewer candidates than points
        part = np.empty(total, dtype=np.int64)
        lo, hi_slot = chunk_bounds(c, total)
        for k in range(lo, hi_slot):
            if ecode[k] != 0:
                continue
            xi = ex[k]
            yi = ey[k]
            ui = eu[k]
            vi = ev[k]
            hi = eh[k]
            ihi = einv_h[k]
            di = ed[k]
            ci_ = ecelerity[k]
            iai = einv_alpha[k]
            pwi = epw[k]
            vol_i = evol[k]
            vf_i = evf[k] if corner_viscosity else 1.0
            if use_correction:
                l00, l01, l10, l11 = e00[k], e01[k], e10[k], e11[k]
            else:
                l00, l01, l10, l11 = 1.0, 0.0, 0.0, 1.0
            ci = ecell[k]
            cx = ci % nx
            cy = ci // nx
            radius_i = kappa * hi
            ki = int(math.ceil(radius_i * inv_c))
            kk = max(ki, dilated[ci])
            m = 0
            gx0 = max(cx - kk, 0)
            gx1 = min(cx + kk, nx - 1) + 1
            ia = max(cx - ki, 0)  # the cells i reaches itself: never skipped by reach
            ib = min(cx + ki, nx - 1) + 1
            for gy in range(max(cy - kk, 0), min(cy + kk, ny - 1) + 1):
                row = gy * nx
                if gy < cy and images[row + gx1] == images[row + gx0]:
                    continue  # a row wholly before i's cell, without images: no partner i owns
                inner = abs(gy - cy) <= ki
                gx = gx0
                while gx < gx1:
                    if inner and gx == ia:
                        c0 = row + ia
                        c1 = row + ib
                        gx = ib
                    else:
                        c0 = row + gx
                        c1 = c0 + 1
                        if c1 <= ci and images[c1] == images[c0]:
                            gx += 1
                            continue  # before i's cell, no images: skipped before the reach test
                        reach_c = kappa * cell_hmax[c0]
                        d2 = cell_distance2(xi, yi, gx, gy, x0, y0, c_side)
                        gx += 1
                        if d2 >= reach_c * reach_c:
                            continue
                    s0 = cell_start[c0]
                    s1 = cell_start[c1]
                    if c1 <= ci:  # wholly before i's cell: only images can be partners
                        if images[c1] == images[c0]:
                            continue
                    elif c0 <= ci and images[ci + 1] == images[c0]:
                        s0 = k + 1  # i's cell (and earlier ones) without images: after i
                    for s in range(s0, s1):
                        dx = xi - ex[s]
                        dy = yi - ey[s]
                        r2 = dx * dx + dy * dy
                        hj = eh[s]
                        reach = kappa * (hi if hi > hj else hj)
                        # a real partner of lower slot owns the pair (and i is not its own)
                        keep = (r2 < reach * reach) & (r2 > 0.0) & ((ecode[s] != 0) | (s > k))
                        part[m] = s
                        m += 1 if keep else 0
            sx = 0.0
            sy = 0.0
            sr = 0.0
            for t in range(m):
                s = part[t]
                dx = xi - ex[s]
                dy = yi - ey[s]
                if use_correction:
                    m00, m01, m10, m11 = e00[s], e01[s], e10[s], e11[s]
                else:
                    m00, m01, m10, m11 = 1.0, 0.0, 0.0, 1.0
                va = visc_alpha * max(vf_i, evf[s]) if corner_viscosity else visc_alpha
                fix, fiy, fjx, fjy, ri, rj = pair_exchange_2d(
                    kind, va, visc_eps, use_viscosity, dx, dy, hi,
                    eh[s], ihi, einv_h[s], ui - eu[s], vi - ev[s], di, ed[s], ci_, ecelerity[s],
                    pwi, epw[s], l00, l01, l10, l11, m00, m01, m10, m11,
                    half_g, vol_i, evol[s])
                sx += fix
                sy += fiy
                sr += ri
                if ecode[s] == 0:
                    acc_x[s + shift] += fjx
                    acc_y[s + shift] += fjy
                    acc_r[s + shift] += rj * einv_alpha[s]
                elif ecode[s] >= BOX_CODE_MIN:
                    b = (ecode[s] >> BOX_CODE_SHIFT) - 1
                    pushes[c, b, 0] -= vol_i * fix
                    pushes[c, b, 1] -= vol_i * fiy
            acc_x[k + shift] += sx
            acc_y[k + shift] += sy
            acc_r[k + shift] += sr * iai
    for c in range(N_CHUNKS):
        for b in range(box_push.shape[0]):
            box_push[b, 0] += pushes[c, b, 0]
            box_push[b, 1] += pushes[c, b, 1]
    if total >= PARALLEL_LOOPS:
        for c in nb.prange(STEP_CHUNKS):
            lo, hi = chunk_span(c, total, STEP_CHUNKS)
            _sum_buffers(acc_x, acc_y, acc_r, win_lo, win_hi, first, ecode, esrc, lo, hi, ax,
                         ay, rate)
    else:
        _sum_buffers(acc_x, acc_y, acc_r, win_lo, win_hi, first, ecode, esrc, 0, total, ax,
                     ay, rate)


@nb.njit(cache=True)
def _chunk_windows(ecell, total, nx, ny, cell_start, reach_rows):
    """(win_lo, win_hi, first): chunk c's buffer holds slots win_lo[c] .. win_hi[c] - 1, at
    entries first[c] .. first[c + 1] - 1 of the shared buffers.

    A chunk writes only to its own slots and to real partners of higher slot (the owner rule),
    which lie in cell rows at most ``reach_rows`` (K of cell_reach) above its last particle's:
    its window ends where that row ends. Until 2026-12-17 each chunk had a buffer over every
    slot (N_CHUNKS x 3 x total doubles: 125 MB at 1M particles), all zeroed and summed every
    step; on the dam break on the column the windows save little (a synthetic write-then-sum of
    its shape: 29 -> 26 us), at large counts they save the memory traffic.
    """
    win_lo = np.empty(N_CHUNKS, dtype=np.int64)
    win_hi = np.empty(N_CHUNKS, dtype=np.int64)
    first = np.zeros(N_CHUNKS + 1, dtype=np.int64)
    for c in range(N_CHUNKS):
        lo, hi = chunk_bounds(c, total)
        end = hi
        if hi > lo:
            row = ecell[hi - 1] // nx + reach_rows + 1
            end = total if row >= ny else max(cell_start[row * nx], hi)
        win_lo[c] = lo
        win_hi[c] = end
        first[c + 1] = first[c] + end - lo
    return win_lo, win_hi, first


@nb.njit(cache=True, inline="always")
def _image_counts(ecode, cell_start, images, lo, hi):
    """images[c + 1] = the number of wall images in cell c, for cells lo .. hi - 1."""
    for c in range(lo, hi):
        n_img = 0
        for s in range(cell_start[c], cell_start[c + 1]):
            n_img += 1 if ecode[s] != 0 else 0
        images[c + 1] = n_img


@nb.njit(cache=True, inline="always")
def _sum_buffers(acc_x, acc_y, acc_r, win_lo, win_hi, first, ecode, esrc, lo, hi, ax, ay,
                 rate):
    """The chunks' buffers (``_chunk_windows``) summed in chunk order into the real particles
    at slots lo .. hi - 1 (the same sum on any thread count), over the chunks whose window
    holds the slot."""
    for k in range(lo, hi):
        if ecode[k] != 0:
            continue
        i = esrc[k]
        fx = 0.0
        fy = 0.0
        fr = 0.0
        for c in range(N_CHUNKS):
            if win_lo[c] <= k < win_hi[c]:
                q = first[c] + k - win_lo[c]
                fx += acc_x[q]
                fy += acc_y[q]
                fr += acc_r[q]
        ax[i] += fx
        ay[i] += fy
        rate[i] = fr


@nb.njit(cache=True, parallel=True, error_model="numpy")
def gradient_correction_2d(kind, ex, ey, evol, eh, ed, ecode, ecell, total, nx, ny, inv_c,
                           cell_start, e00, e01, e10, e11):
    """Bonet-Lok L_i = [sum_j (V_j / d_j) grad_i W_ij(h_i) (x) (x_j - x_i)]^-1 at sorted slots.

    M_ab = -sum_j A_j dW/dr x_ij,a x_ij,b / r_ij (symmetric, about the identity in full
    support). Guard: where its smaller eigenvalue is below CORRECTION_MIN_EIGENVALUE, L = I.
    """
    kappa = 3.0 if kind == 0 else 2.0
    for k in nb.prange(total):
        if ecode[k] != 0:
            continue
        xi = ex[k]
        yi = ey[k]
        hi = eh[k]
        ci = ecell[k]
        cx = ci % nx
        cy = ci // nx
        reach = kappa * hi
        ring = int(math.ceil(reach * inv_c))
        m00 = 0.0
        m01 = 0.0
        m11 = 0.0
        for gy in range(max(cy - ring, 0), min(cy + ring, ny - 1) + 1):
            for gx in range(max(cx - ring, 0), min(cx + ring, nx - 1) + 1):
                cc = gy * nx + gx
                for s in range(cell_start[cc], cell_start[cc + 1]):
                    dx = xi - ex[s]
                    dy = yi - ey[s]
                    r2 = dx * dx + dy * dy
                    if r2 >= reach * reach or r2 == 0.0:
                        continue
                    r = math.sqrt(r2)
                    _, dw, _ = kernel(kind, 2, r, hi)
                    c = -evol[s] / ed[s] * dw / r
                    m00 += c * dx * dx
                    m01 += c * dx * dy
                    m11 += c * dy * dy
        tr = 0.5 * (m00 + m11)
        disc = math.sqrt(max(0.25 * (m00 - m11) ** 2 + m01 * m01, 0.0))
        det = m00 * m11 - m01 * m01
        if tr - disc < CORRECTION_MIN_EIGENVALUE or det <= 0.0:
            e00[k] = 1.0
            e01[k] = 0.0
            e10[k] = 0.0
            e11[k] = 1.0
        else:
            e00[k] = m11 / det
            e01[k] = -m01 / det
            e10[k] = -m01 / det
            e11[k] = m00 / det

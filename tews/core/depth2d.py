"""Depth by summation in 2D with a variable smoothing length: Newton-Raphson per particle.

    d_i = sum_j V_j W(|x_i - x_j|, h_i),   h_i = h_const_i / d_i^(1/2)     (sph-nswe.md, D = 2)
    F(d)  = d - sum_j V_j W(r_ij, h(d))
    F'(d) = 1 + (h / (2 d)) sum_j V_j dW/dh(r_ij, h)
    d    <- d - F / F'        until (delta d / d)^2 <= tol F'   (or |delta d| <= tol d)

The stop test uses Newton's quadratic convergence: the error left in the updated d is about
(F'' / 2 F') delta d^2 with F'' ~ 1 / d, so once (delta d / d)^2 <= tol F' the update itself is
within tol d and the confirming sum the plain test |delta d| <= tol d needed is skipped. With the
continuity first guess (error ~1e-4 d) that is one sum per step instead of two: dam break on the
column 2.12 -> 1.47 sums per solve, thacker-2d 1.88 -> 1.01. The grad-h factor alpha is F' at
the last iterate, so it carries a relative error of order delta d / d <= sqrt(tol) (1e-3 at the
default 1e-6) where the plain test left 1e-6: measured when the test was introduced, thacker-2d's
surface error went 1.68 -> 1.49 % and the radial dam break's profiles did not change in three
digits.

At the root F' is the grad-h factor alpha_i, returned for the momentum equation. The thin-film
guard is the 1D one (tews.core.depth): h is bounded by h_max_i = h0_i / min_depth_factor^(1/2),
a bounded particle's depth is the explicit sum at h_max and alpha = 1. Steps are limited to a
factor 2 either way; a particle not converged after ``max_iter`` iterations is counted.

Degenerate roots: the 1D hold rule (tews.core.depth, where the "pair collapse" is described and
measured). A particle whose Newton iteration did not converge, whose F' is below FP_HOLD or whose
root lies outside [JUMP_MIN, JUMP_MAX] times the continuity first guess keeps the smoothing
length of its last solve (``h_prev``, the state row HPREV) for this step: its depth is the
explicit sum at that h and alpha = 1 (a fixed-h SPH particle, whose pair forces are the exact
gradient of the energy). Not at a run's first solve (h_prev = 0: the laid-out depth is no
continuity guess) and not for a particle at its thin-film cap (its h is fixed already). Held
solves are counted (``h_held_count``). Seen on the conical island before the rule: a column
left with one neighbour on the dry slope let h shrink and its depth jump 12 -> 72 mm in a step.

Each solve first lists its partners: every candidate of the cells around i (tews.core.cells) is
written to the list and kept by the count when r < kappa h_i, with no branch (whether a
candidate is in is a coin toss for the branch predictor, and mispredictions were most of the
sweep's time); the sums then run over the list. A later Newton iterate with a smaller h reuses
the list (W is zero beyond its support); a larger one rebuilds it. Measured (2026-12-14, dam
break on the column at t = 0.6 s, thread CPU time on one thread): a sweep 0.90 -> 0.69 ms.

The loop runs in parallel over the fixed chunks of tews.core.cells (N_CHUNKS) of the extended,
cell-sorted arrays (images are skipped: they copy their parent's result afterwards). Each
particle gathers its own sum over the cells around it, in the fixed sorted order, so the result
does not depend on the number of threads. The walk (``_list_partners``) is inlined at compile
time (``inline="always"``): no call taking arrays inside the loop.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from tews.core.cells import G_INVC, N_CHUNKS, chunk_bounds
from tews.core.depth import FP_HOLD, JUMP_MAX, JUMP_MIN
from tews.core.kernels import kernel


@nb.njit(cache=True, inline="always")
def _list_partners(xi, yi, cx, cy, radius, inv_c, nx, ny, ex, ey, cell_start, part_s, part_r2):
    """Slots and r^2 of the points with r < radius around (xi, yi), in the cells' sorted order,
    into part_s / part_r2; returns their count. Every candidate is written and kept by the
    count: no unpredictable branch (module notes)."""
    r2max = radius * radius
    m = 0
    ring = int(math.ceil(radius * inv_c))
    gxa = max(cx - ring, 0)
    gxb = min(cx + ring, nx - 1) + 1
    for gy in range(max(cy - ring, 0), min(cy + ring, ny - 1) + 1):
        for s in range(cell_start[gy * nx + gxa], cell_start[gy * nx + gxb]):
            dx = xi - ex[s]
            dy = yi - ey[s]
            r2 = dx * dx + dy * dy
            part_s[m] = s
            part_r2[m] = r2
            m += 1 if r2 < r2max else 0
    return m


@nb.njit(cache=True, parallel=True, error_model="numpy", fastmath={"reassoc", "contract"})
def depth_solve_2d(kind, ex, ey, evol, ecode, esrc, ecell, total, nx, ny, meta, cell_start,
                   h_const, h_max, depth, h, alpha, h_prev, tol, max_iter, gravity, ed, eh, ea,
                   einv_h, ecelerity, einv_alpha):
    """Solve every real particle's depth (``depth[i]`` holds the first guess on entry).

    ``h_prev[i]`` is the smoothing length of i's last solve (0 before the first one), which a
    degenerate root holds (module notes); the solve sets it to this solve's h.

    Writes depth, h, alpha of real particle i (state order) and ed, eh, ea at its sorted slot,
    with what the momentum equation divides by: 1 / h, c = sqrt(g d) and 1 / alpha (einv_h,
    ecelerity, einv_alpha), computed here once per particle rather than twice per pair.
    ``meta`` is the grid of tews.core.cells.cell_grid.
    Returns (particles not converged, total Newton iterations, particles whose h was held).
    """
    kappa = 3.0 if kind == 0 else 2.0
    inv_c = meta[G_INVC]
    failures = 0
    iterations = 0
    held = 0
    for chunk in nb.prange(N_CHUNKS):
        # the partner list of the particle in hand: slot and r^2 (see the module docstring);
        # a particle has fewer candidates than there are points
        part_s = np.empty(total, dtype=np.int64)
        part_r2 = np.empty(total)
        lo, hi_slot = chunk_bounds(chunk, total)
        for k in range(lo, hi_slot):
            if ecode[k] != 0:
                continue
            i = esrc[k]
            xi = ex[k]
            yi = ey[k]
            cx = ecell[k] % nx
            cy = ecell[k] // nx
            d = depth[i]
            guess = d
            hc = h_const[i]
            hm = h_max[i]
            converged = False
            its = 0
            a_i = 1.0
            list_r2 = -1.0
            m = 0
            for it in range(max_iter):
                its += 1
                hi = hc / math.sqrt(d)
                capped = hi >= hm
                if capped:
                    hi = hm
                radius = kappa * hi
                r2max = radius * radius
                if r2max > list_r2:
                    # (re)build the list at this radius: a later iterate with a smaller h
                    # reuses it (the kernel is zero beyond its support)
                    list_r2 = r2max
                    m = _list_partners(xi, yi, cx, cy, radius, inv_c, nx, ny, ex, ey,
                                       cell_start, part_s, part_r2)
                sw = 0.0
                sdh = 0.0
                for t in range(m):
                    w, _, dwh = kernel(kind, 2, math.sqrt(part_r2[t]), hi)
                    v = evol[part_s[t]]
                    sw += v * w
                    sdh += v * dwh
                if capped:
                    d = sw
                    a_i = 1.0
                    if hc / math.sqrt(d) >= hm:
                        converged = True
                        break
                    continue
                f = d - sw
                fp = 1.0 + 0.5 * hi / d * sdh
                if fp < 0.05:
                    fp = 0.05
                d_new = d - f / fp
                if d_new < 0.5 * d:
                    d_new = 0.5 * d
                elif d_new > 2.0 * d:
                    d_new = 2.0 * d
                a_i = fp
                step = abs(d_new - d) / d
                # Newton converges quadratically: the error left in d_new is about
                # (F'' / 2 F') step^2 d, with F'' ~ 1 / d here (measured: a 1e-2 guess error leaves
                # 1e-4, then 1e-8), so step^2 / F' <= tol already bounds it by tol d: no further sum
                if step * step <= tol * fp or step <= tol:
                    d = d_new
                    converged = True
                    break
                d = d_new
            if not converged:
                failures += 1
            iterations += its
            hi = hc / math.sqrt(d)
            if hi > hm:
                hi = hm
            hp = h_prev[i]
            # a degenerate root (F' below FP_HOLD, no convergence, or a root outside
            # [JUMP_MIN, JUMP_MAX] x the continuity guess; the guess is not one at a run's first
            # solve, h_prev = 0): h keeps its previous value, d is the explicit sum there
            if hp > 0.0 and hi < hm and (not converged or a_i < FP_HOLD or
                                         not JUMP_MIN * guess <= d <= JUMP_MAX * guess):
                held += 1
                hi = hp
                radius = kappa * hi
                if radius * radius > list_r2:
                    m = _list_partners(xi, yi, cx, cy, radius, inv_c, nx, ny, ex, ey,
                                       cell_start, part_s, part_r2)
                d = 0.0
                for t in range(m):
                    w, _, _ = kernel(kind, 2, math.sqrt(part_r2[t]), hi)
                    d += evol[part_s[t]] * w
                a_i = 1.0
            depth[i] = d
            h[i] = hi
            h_prev[i] = hi
            alpha[i] = a_i
            ed[k] = d
            eh[k] = hi
            ea[k] = a_i
            einv_h[k] = 1.0 / hi
            ecelerity[k] = math.sqrt(gravity * d)
            einv_alpha[k] = 1.0 / a_i
    return failures, iterations, held


def depth_sum_brute(kind, x, y, vol, h, i):
    """NumPy twin: sum_j V_j W(r_ij, h_i) over all j (self included), for tests."""
    import numpy as np

    from tews.core.kernels import kernel_w

    r = np.hypot(x[i] - x, y[i] - y)
    return float(sum(vol[j] * kernel_w(kind, 2, float(r[j]), float(h[i])) for j in range(len(x))))

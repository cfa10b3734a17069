"""Depth by summation with a variable smoothing length: the Newton-Raphson solve (sph-nswe.md).

    d_i = sum_j V_j W(|x_i - x_j|, h_i),   h_i = h_const_i / d_i^(1/D)

Each particle's equation involves only its own d_i (the neighbours' positions and volumes are
fixed during the solve), so the solve is a scalar Newton iteration per particle:

    F(d)  = d - sum_j V_j W(r_ij, h(d))
    F'(d) = 1 + (h / (D d)) sum_j V_j dW/dh(r_ij, h)
    d    <- d - F / F'          until |delta d| / d < tol

At the root F' equals the grad-h factor alpha_i = -(1 / (D d_i)) sum_j V_j r_ij dW/dr, which the
momentum equation needs; it is returned as ``alpha``.

Thin films (sph-nswe.md "Hard cases"): h grows as d^(-1/D) as a column thins. It is bounded by
h_max_i = h0_i / min_depth_factor^(1/D) (numerics.min_depth_factor, default 0.01: h at most
100 h0 in 1D). A capped particle's depth is the explicit sum at h_max and alpha = 1 (h no longer
depends on d). Effect on accuracy: none until a column thins below min_depth_factor of its
initial depth; below that its depth is the kernel average over a fixed window of radius
3 h_max = 300 h0 (quintic), so a film of such particles is smoothed at that scale and its depth is no longer the
particle's own (it reads its neighbours'), which only matters for films 100x thinner than they
started (run-up tongues); the variational form stays exact (h constant is a valid Lagrangian).

The cap is taken only where it holds: the depth summed at h_max must still ask for an h at or
above it (h_const / d >= h_max), else the iteration goes on below the cap, where the particle's
own root is. Until session 11 the 1D test was the wrong way round (the 2D solve had it right):
a column whose iterate passed the cap on its way to a root below it kept the capped depth, and
a film truly at the cap never converged (it was held instead). Found by the nightly property
test: a shoreline column in a 2 m basin (cap 0.67 m, the basin's length) took 0.106 m at the cap
instead of its root 0.102 m at h = 0.43 m, left the cap at the next step, and the energy jumped
by 0.84 % (tests/tews/test_stability_properties.py::test_the_depth_cap_is_taken_only_where_it_
holds). No validation or hard-case figure moved with the fix.

Degenerate roots, the rule that keeps thin films stable (``bound`` = 2, "held"):
the depth equation F(d) = 0 need not have a root near the particle's previous depth. When a
particle i overlaps a heavier neighbour j (r_ij << h_i, V_j > (1/f0 - 1) V_i with f0 =
V_i W(0, h_i) / d_i the self share of the sum, 0.42 for the quintic at h = 1.3 dx: a neighbour
about 1.4x heavier), the self and pair terms grow
like 1/h as fast as d does, so the root on the particle's own branch vanishes (a fold, F' -> 0)
and Newton follows d up until h_i ~ r_ij: the "pair collapse". Measured on synolakis-breaking
(H/d = 0.3, spacing 0.05 d): two film particles of the backwash and of the returning bore met at
8 m/s relative speed, one particle's depth went 0.04 -> 2.3 m in 85 steps (h 0.17 -> 0.003 m),
its F' fell below 0.1 (alpha clipped), the pair force reached 2000 m/s^2 and was no longer the
gradient of the energy: +5000 J in 2 ms, the particle left at 36 m/s (with CFL steps 8-11 m/s)
and ran up past the landward wall 2 d above still water. The rule: a particle whose converged
F' is below FP_HOLD (0.1), whose Newton iteration did not converge, or whose root lies outside
[JUMP_MIN, JUMP_MAX] = [1/2, 2] times the continuity first guess, keeps the smoothing length of
the previous step for this step; its depth is the explicit sum at that h and alpha = 1 (the
jump test is skipped at the first solve of a run, whose guess is only the laid-out depth). With h
fixed the pair forces of that particle are the exact gradient of the energy again (a fixed-h
SPH particle), and the overlap costs only the bounded fixed-h repulsion. Held particles are
counted (``h_held_count`` in a result's attrs).

The collapse can also come on gradually (found in session 11, when 1D dense output changed
the step sequence of synolakis-breaking): where the partner is heavy enough (for the quintic
at h = 1.3 dx, V_j > 1.6 V_i) the pair has a second root with h ~ r_ij / q*, q* the root of
h W(q h, h) = (h_factor - f0 h_factor) V_i / V_j, so d_i grows as 1 / r_ij as they close, by
less than the jump bounds per step when they close slowly. Measured there: a film particle
overtaking a 1.7x heavier one went 1.3e-3 -> 1.3 m deep in 25 steps (h 0.35 -> 3.4e-4 m), the
CFL step fell to 1.8e-5 s, and that column's run-up (its bed plus its depth) read R/d = 1.23
for one step; zhou-teng's shoreline had the same at 60x its partner's depth. Such a depth is
a spike over its neighbours, which a smoothed depth field never has (the largest ratio of a
particle's depth to both adjacent particles' in the 1D cases' runs: 1.21, at Stoker's bore),
so a root deeper than SPIKE_MAX = 4 times both adjacent particles' first guesses is held
too. After it, the ratio stays below 6 on synolakis-breaking and 12.5 on zhou-teng (483 and
157 before), and no other case's figures moved (tests/tews/test_1d_operators.py has the
pair). The 2D solve, parallel over particles, has only the jump and F' tests (its neighbours'
depths are being written as it runs); no 2D case has shown the gradual collapse: the largest
ratio of a particle's depth to every neighbour's within 2 h, at 200 times of each run, is
1.26 on dam-break-structure, 1.38 on bore-on-column-2d and 1.01 on thick-fast-slide-2d, 1.0 on
bore-on-beach-2d, ritter-2d, the radial dam break and the conical island at 0.1 m.

Effect on accuracy: none where F' >= 0.1 (the
bulk has F' ~ 1, contact fronts of Stoker 0.18-0.5: never held there, Stoker L1 unchanged at
0.310 %); on synolakis-breaking 388 of 6.6 million depth solves are held (122 before the spike
test and dense output), the run completes, energy falls by 1.8 % (viscosity), the fastest
particle moves at 4.6 m/s (the bore's u + 2 sqrt(g d) bound is about 6 m/s) and the run-up is
R/d = 0.96 (lab 0.54; frictionless
NSWE run-up of a collapsing bore is ballistic, U^2 / 2g).

An earlier bound on the grad-h factor (alpha >= 0.5, introduced when zhou-teng shot a film
particle 0.6 m up the beach with F' at the Newton floor 0.05) is gone: the hold rule catches
that particle first, and every other particle keeps its exact alpha = F' (the variational form).
The bound had a cost: with it, a dam break over an 8:1 bed without viscosity gained 1.1 % of its
energy in 0.5 s; without it the energy only falls (tests/tews/test_stability_properties.py).

Steps are limited to a factor 2 either way so that a poor first guess cannot make d negative.
A particle that has not converged after ``max_iter`` iterations is counted (returned), never
silently accepted: it is held as above.
"""
from __future__ import annotations

import numba as nb

from tews.core.kernels import kernel

FP_HOLD = 0.1  # a converged F' below this is a degenerate root: h is held (module notes)
# A root whose depth is more than this many times both adjacent particles' (their first
# guesses) is the collapsed root of an overlapping pair, reached gradually (module notes)
SPIKE_MAX = 4.0
FP_NEWTON_FLOOR = 0.05  # floor of F' inside the Newton iteration only (a step size, not a force)
# A root further than this from the continuity first guess is not the particle's own root.
JUMP_MIN = 0.5
JUMP_MAX = 2.0


@nb.njit(cache=True, inline="always")
def _sums_1d(kind, ext_x, ext_vol, total, k, h):
    """(sum V W, sum V dW/dh) around extended particle k at smoothing length h (self included)."""
    radius = (3.0 if kind == 0 else 2.0) * h
    xi = ext_x[k]
    w0, _, dwh0 = kernel(kind, 1, 0.0, h)
    sw = ext_vol[k] * w0
    sdh = ext_vol[k] * dwh0
    j = k - 1
    while j >= 0:
        r = xi - ext_x[j]
        if r >= radius:
            break
        w, _, dwh = kernel(kind, 1, r, h)
        sw += ext_vol[j] * w
        sdh += ext_vol[j] * dwh
        j -= 1
    j = k + 1
    while j < total:
        r = ext_x[j] - xi
        if r >= radius:
            break
        w, _, dwh = kernel(kind, 1, r, h)
        sw += ext_vol[j] * w
        sdh += ext_vol[j] * dwh
        j += 1
    return sw, sdh


@nb.njit(cache=True)
def depth_sums_1d(kind, ext_x, ext_vol, total, k, h):
    """Public, testable form of the sums of the depth solve at particle k."""
    return _sums_1d(kind, ext_x, ext_vol, total, k, h)


@nb.njit(cache=True, inline="always")
def _explicit_sum_1d(kind, ext_x, ext_vol, total, k, hi):
    """sum_j V_j W(r_kj, hi) around extended particle k (self included), at a fixed h."""
    radius = (3.0 if kind == 0 else 2.0) * hi
    xi = ext_x[k]
    sw = ext_vol[k] * kernel(kind, 1, 0.0, hi)[0]
    j = k - 1
    while j >= 0 and xi - ext_x[j] < radius:
        sw += ext_vol[j] * kernel(kind, 1, xi - ext_x[j], hi)[0]
        j -= 1
    j = k + 1
    while j < total and ext_x[j] - xi < radius:
        sw += ext_vol[j] * kernel(kind, 1, ext_x[j] - xi, hi)[0]
        j += 1
    return sw


@nb.njit(cache=True)
def depth_solve_1d(kind, ext_x, ext_vol, total, offset, n, h_const, h_max, depth, h, alpha,
                   bound, tol, max_iter):
    """Solve every real particle's depth in place (``depth`` holds the first guess on entry,
    ``h`` the smoothing lengths of the previous step).

    ``bound[i]`` is set to 0 (h = h_const / d, the implicit solve), 1 (h capped at h_max) or
    2 (h held at its previous value: the degenerate root, see the module notes). On entry a
    negative ``bound[i]`` marks the first solve (the laid-out depth is no continuity guess, so
    the jump test does not apply).
    Returns (particles not converged, total Newton iterations, particles whose h was held).
    """
    kappa = 3.0 if kind == 0 else 2.0
    failures = 0
    iterations = 0
    held = 0
    before = 0.0  # the first guess of particle i - 1 (its own is overwritten by then)
    for i in range(n):
        k = offset + i
        xi = ext_x[k]
        guess = depth[i]
        # the adjacent particles' depths as this solve starts (their first guesses)
        adjacent = before
        if i + 1 < n and depth[i + 1] > adjacent:
            adjacent = depth[i + 1]
        before = guess
        d = guess
        fp = 1.0
        converged = False
        capped = False
        for it in range(max_iter):
            iterations += 1
            hi = h_const[i] / d
            capped = hi >= h_max[i]
            if capped:
                hi = h_max[i]
            # the sums (inlined by hand: a call taking arrays costs more than the sums)
            radius = kappa * hi
            w0, _, dwh0 = kernel(kind, 1, 0.0, hi)
            sw = ext_vol[k] * w0
            sdh = ext_vol[k] * dwh0
            j = k - 1
            while j >= 0 and xi - ext_x[j] < radius:
                w, _, dwh = kernel(kind, 1, xi - ext_x[j], hi)
                sw += ext_vol[j] * w
                sdh += ext_vol[j] * dwh
                j -= 1
            j = k + 1
            while j < total and ext_x[j] - xi < radius:
                w, _, dwh = kernel(kind, 1, ext_x[j] - xi, hi)
                sw += ext_vol[j] * w
                sdh += ext_vol[j] * dwh
                j += 1
            if capped:
                d = sw
                fp = 1.0
                # the cap holds if the depth it gives still asks for an h at or above it; if not,
                # the next iterate is uncapped (the particle's own root lies below the cap)
                converged = h_const[i] / d >= hi
                if converged:
                    break
                continue
            f = d - sw
            fp = 1.0 + hi / d * sdh
            step = f / (fp if fp > FP_NEWTON_FLOOR else FP_NEWTON_FLOOR)
            d_new = d - step
            if d_new < 0.5 * d:
                d_new = 0.5 * d
            elif d_new > 2.0 * d:
                d_new = 2.0 * d
            if abs(d_new - d) <= tol * d:
                d = d_new
                converged = True
                break
            d = d_new
        if not converged:
            failures += 1
        if capped and converged:
            bound[i] = 1
            alpha[i] = 1.0
            depth[i] = d
            h[i] = h_max[i]
        elif converged and fp >= FP_HOLD and (bound[i] < 0.0 or (
                JUMP_MIN * guess <= d <= JUMP_MAX * guess
                and (adjacent <= 0.0 or d <= SPIKE_MAX * adjacent))):
            bound[i] = 0
            alpha[i] = fp
            depth[i] = d
            hi = h_const[i] / d
            h[i] = hi if hi < h_max[i] else h_max[i]
        else:
            # degenerate root (or none): hold h, take the explicit sum (alpha = 1 exactly)
            hi = h[i]
            bound[i] = 2
            held += 1
            alpha[i] = 1.0
            depth[i] = _explicit_sum_1d(kind, ext_x, ext_vol, total, k, hi)
    return failures, iterations, held

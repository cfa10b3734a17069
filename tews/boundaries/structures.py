"""Structures (boxes) by repulsive boundary particles, and the force of the water on them.

The paper's "new method" (sph-nswe.md): the outline of each structure carries boundary
particles that push on the water particles coming close (Monaghan & Kos 1999), and the force of
the water on the structure is minus the sum of the repulsive forces they exert,

    F_s = - sum_i m_i a_rep,i    over the water particles i near structure s,  m_i = rho V_i.

Boundary particles sit along each edge at spacing dp (about half the water spacing), corners
included, each with its edge's outward normal n_k and tangent t_k. A water particle i at normal
distance y = (x_i - x_k) . n_k > 0 and tangential offset x = (x_i - x_k) . t_k feels

    a = n_k R(y) P(x),   R = A (1 - q) / sqrt(q),  q = y / (2 h_i) < 1,
    P = (1 + cos(pi x / dp)) / 2  for |x| < dp,

(Monaghan & Kos 1999, eq. 3.2-3.4) so that along a straight edge the raised cosines sum to one
and the push does not depend on where the particle is along the edge. The strength is the
shallow-water pressure scale plus the approaching normal speed,
A = BETA (g d_i + max(-v_i . n_k, 0)^2) / h_i (their 0.01 c^2 / h with c^2 = g d, plus a dynamic
part): at rest the repulsion balances the depth gradient at the edge, so the total equals the
hydrostatic force 0.5 rho g d^2 per unit length whatever BETA is; BETA sets only the stand-off
distance. The dynamic part is there because the work of the push over its range 2 h,
(8/3) BETA (g d + u_n^2), must exceed the kinetic energy u_n^2 / 2 of a particle arriving with
a bore, or it enters the structure (measured: the dam break on the column at spacing 0.02 m
put a thin-bed particle inside at t = 0.24 s with the static scale alone). It does less work
on the way out than on the way in: an impact is inelastic, as a bore's is.
q is floored at Q_MIN so the push stays finite.

Watertightness is checked, not assumed: a particle found inside a box stops the run
(integrator status 6).

Measured (tests/tews/test_2d_dam_break.py, the dam break on the column of
tews.cases.dam_break_structure): a wall-to-wall box holding 0.1 m of water at rest feels
9.70-10.08 N against the hydrostatic 9.81 N (spacings 0.01-0.02 m). In the dam break the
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

BETA = 1.0
Q_MIN = 0.01
# boundary particle rows
BP_X, BP_Y, BP_NX, BP_NY, BP_S, BP_DP = range(6)


def pack_structures(scenario, spacing: float):
    """(boxes[n_s, 4] = x0, x1, y0, y1; boundary particles [n_bp, 6]).

    Each edge of length L gets ceil(L / dp) + 1 particles (dp = spacing / 2), ends included,
    at the edge's own spacing L / ceil(L / dp) (row BP_DP), so the raised cosines P of one edge
    sum to exactly one along it.
    """
    dp = 0.5 * spacing
    boxes, rows = [], []
    for s, st in enumerate(scenario.structures):
        x0, x1 = st.x
        y0, y1 = st.y
        boxes.append([x0, x1, y0, y1])
        for (ax, ay), (bx, by), (nx_, ny_) in (
                (((x0, y0), (x1, y0), (0.0, -1.0))), (((x1, y0), (x1, y1), (1.0, 0.0))),
                (((x1, y1), (x0, y1), (0.0, 1.0))), (((x0, y1), (x0, y0), (-1.0, 0.0)))):
            length = math.hypot(bx - ax, by - ay)
            m = max(int(math.ceil(length / dp)), 1)
            for k in range(m + 1):
                f = k / m
                rows.append([ax + f * (bx - ax), ay + f * (by - ay), nx_, ny_, float(s),
                             length / m])
    boxes = np.array(boxes, dtype=np.float64).reshape(-1, 4)
    bp = np.array(rows, dtype=np.float64).reshape(-1, 6)
    return boxes, bp


@nb.njit(cache=True, inline="always")
def _repulsion(xi, yi, hi, di, ui, vi, gravity, bx, by, bnx, bny, dp):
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
    if q < Q_MIN:
        q = Q_MIN
    p = 0.5 * (1.0 + math.cos(math.pi * xt / dp))
    un = ui * bnx + vi * bny
    scale = gravity * di + (un * un if un < 0.0 else 0.0)
    a = BETA * scale / hi * (1.0 - q) / math.sqrt(q) * p
    return a * bnx, a * bny


@nb.njit(cache=True)
def add_structure_repulsion(boxes, bp, gravity, rho, x, y, u, v, h, depth, vol, n, ax, ay,
                            force):
    """ax, ay += repulsion on every water particle near a structure; force[s] = (F_x, F_y).

    A particle is tested against structure s only when it lies within 2 h_i of s's box, and
    against its boundary particles within 2 h_i (box test). The force is the sum of the
    reactions -m_i a_i in particle order. Serial: the loop is a box test for nearly every
    particle (~30 us at 2,673 particles), cheaper than waking a second thread (~170 us
    measured when it was a parallel loop).
    """
    ns = boxes.shape[0]
    nbp = bp.shape[0]
    for s in range(ns):
        fxs = 0.0
        fys = 0.0
        for i in range(n):
            xi = x[i]
            yi = y[i]
            hi = h[i]
            reach = 2.0 * hi
            if (xi < boxes[s, 0] - reach or xi > boxes[s, 1] + reach or
                    yi < boxes[s, 2] - reach or yi > boxes[s, 3] + reach):
                continue
            sx = 0.0
            sy = 0.0
            for k in range(nbp):
                if int(bp[k, BP_S]) != s:
                    continue
                if abs(xi - bp[k, BP_X]) >= reach + bp[k, BP_DP] or \
                        abs(yi - bp[k, BP_Y]) >= reach + bp[k, BP_DP]:
                    continue
                fx, fy = _repulsion(xi, yi, hi, depth[i], u[i], v[i], gravity, bp[k, BP_X],
                                    bp[k, BP_Y], bp[k, BP_NX], bp[k, BP_NY], bp[k, BP_DP])
                sx += fx
                sy += fy
            ax[i] += sx
            ay[i] += sy
            m = rho * vol[i]
            fxs += -m * sx
            fys += -m * sy
        force[s, 0] = fxs
        force[s, 1] = fys


@nb.njit(cache=True)
def inside_structure(boxes, x, y, n):
    """Index of the first particle strictly inside a box, or -1."""
    ns = boxes.shape[0]
    for i in range(n):
        for s in range(ns):
            if boxes[s, 0] < x[i] < boxes[s, 1] and boxes[s, 2] < y[i] < boxes[s, 3]:
                return i
    return -1

"""From a scenario to the initial particle arrays: bed table, initial water, particle layout.

Particles are water columns laid on a regular grid of spacing dx over the wet part of the domain
(cell centres x_k = x_min + (k + 1/2) dx; dry cells get none). With ``numerics.volumes =
"variable"`` (the paper's "particles with different volumes") column k carries
V_k = d0_k dx / S, so resolution is the same in shallow and deep water. With ``"equal"`` every
column has the same volume and the spacing follows the depth (dx_k proportional to 1 / d0_k).

S is the kernel sum of the infinite uniform lattice, sum_j dx W(j dx, h_factor dx). Dividing by
it makes the depth summation reproduce d0 exactly in uniform water. Without it, the lattice bias
of the kernel (PySPH's cubic spline at h = 1.5 dx: +0.46 %) would appear as a spurious initial
depth, which is the bias measured in the peer code.

Smoothing length (sph-nswe.md): h_i = h0_i (d0_i / d_i)^(1/D) with h0_i = h_factor dx_i, stored as
the per-particle constant ``h_const_i = h0_i d0_i^(1/D)`` so that h_i = h_const_i / d_i^(1/D).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tews.core.kernels import KERNEL_IDS, SUPPORT
from tews.scenario import FlatBed, PointsBed, Scenario, SlopeBed

DRY_DEPTH = 1e-9  # columns thinner than this at t = 0 are dry ground (no particle)


def bed_table(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """The static 1D bed as piecewise-linear nodes (bed_x, bed_z), exact for every 1D bed kind."""
    x0, x1 = scenario.domain.x
    margin = 10.0 * (x1 - x0) + 1.0
    lo, hi = x0 - margin, x1 + margin
    bed = scenario.bed
    if isinstance(bed, FlatBed):
        xs, zs = [lo, hi], [bed.z, bed.z]
    elif isinstance(bed, SlopeBed):
        tan = math.tan(math.radians(bed.slope_deg))
        z_of = lambda x: bed.z0 - (x - bed.x0) * tan  # noqa: E731
        xs, zs = [lo], [z_of(lo)]
        x_floor = bed.x0 + (bed.z0 - bed.z_min) / tan
        if lo < x_floor < hi:
            xs.append(x_floor)
            zs.append(bed.z_min)
        xs.append(hi)
        zs.append(max(z_of(hi), bed.z_min))
        zs = [max(z, bed.z_min) for z in zs]
    elif isinstance(bed, PointsBed):
        xs, zs = list(bed.x), list(bed.z)
    else:  # pragma: no cover - validation rejects grid beds in 1D
        raise ValueError(f"bed kind {bed.kind} is not a 1D bed")
    return np.asarray(xs, dtype=np.float64), np.asarray(zs, dtype=np.float64)


def bed_function(scenario: Scenario):
    """z_b(x) of the static bed, vectorised (numpy)."""
    bx, bz = bed_table(scenario)
    return lambda x: np.interp(np.asarray(x, dtype=np.float64), bx, bz)


def initial_fields(scenario: Scenario, x: np.ndarray, bed_z: np.ndarray):
    """(surface level, velocity) at points x from water.level, regions, velocity and initial."""
    water = scenario.water
    level = np.full_like(x, water.level)
    u = np.full_like(x, water.velocity[0] if water.velocity else 0.0)
    for r in water.regions:
        inside = (x >= r.x[0]) & (x <= r.x[1])
        level[inside] = r.level
        if r.velocity:
            u[inside] = r.velocity[0]
    if water.initial is not None:
        ini = water.initial
        inside = (x >= ini.x[0]) & (x <= ini.x[-1])
        level[inside] = np.interp(x[inside], ini.x, ini.eta)
        if ini.u is not None:
            u[inside] = np.interp(x[inside], ini.x, ini.u)
    return level, u


def lattice_sum(kernel: str, h_factor: float, dim: int = 1) -> float:
    """S = sum over the infinite unit lattice of W(|j|, h_factor) (times dx^D = 1)."""
    from tews.core.kernels import kernel_w

    kid = KERNEL_IDS[kernel]
    reach = int(math.ceil(SUPPORT[kernel] * h_factor)) + 1
    j = np.arange(-reach, reach + 1, dtype=np.float64)
    if dim == 1:
        return float(sum(kernel_w(kid, 1, abs(r), h_factor) for r in j))
    jx, jy = np.meshgrid(j, j)
    return float(sum(kernel_w(kid, 2, float(r), h_factor) for r in np.hypot(jx, jy).ravel()))


@dataclass
class Particles1D:
    """Initial particle arrays (structure of arrays), all of length n."""

    x: np.ndarray
    u: np.ndarray
    volume: np.ndarray
    depth0: np.ndarray
    h_const: np.ndarray  # h0_i * d0_i
    h_max: np.ndarray  # thin-film bound of the smoothing length
    spacing: np.ndarray


def _slide_rise(scenario: Scenario, x: np.ndarray, bed_x, bed_z) -> np.ndarray:
    if not scenario.landslides:
        return np.zeros_like(x)
    from tews.sources.landslide import pack_slides, slide_elevation, slide_state

    slides, mt, ms = pack_slides(scenario, bed_x, bed_z)
    state = np.zeros((slides.shape[0], 5))
    slide_state(slides, mt, ms, bed_x, bed_z, 0.0, state)
    return np.array([slide_elevation(state, xi) for xi in x])


def graded_spacing(depth, spacing: float, grading_depth: float):
    """Column spacing where the still depth is ``depth``: ``spacing * max(1, sqrt(d / d_g))``.

    Points per wavelength stay constant (a long wave's length scales as sqrt(g d) T), and so
    does the CFL step h / c: deep water, which costs a uniform layout most particles and the
    smallest steps, costs a graded one little. Water shallower than ``grading_depth`` (d_g)
    keeps the finest ``spacing``. The change from one column to the next is
    (dx / 2d) |dd/dx| of the spacing, small on any realistic bathymetry, so the kernel sums stay
    lattice-like (the lattice-sum calibration of the volumes holds locally).
    """
    return spacing * np.maximum(1.0, np.sqrt(np.maximum(depth, 0.0) / grading_depth))


def _graded_columns(scenario: Scenario, dx: float, bed_x, bed_z):
    """Column centres and widths of a graded layout (``numerics.grading_depth``): the cell
    edges are placed by integrating 1 / spacing(x) over the domain."""
    x0, x1 = scenario.domain.x
    fine = max(int(round((x1 - x0) / dx)) * 4, 16)
    xf = np.linspace(x0, x1, fine + 1)
    zf = np.interp(xf, bed_x, bed_z)
    lf, _ = initial_fields(scenario, xf, zf)
    still = np.maximum(np.maximum(lf, scenario.water.level) - zf, 0.0)
    local = graded_spacing(still, dx, scenario.numerics.grading_depth)
    cells = np.concatenate([[0.0], np.cumsum(0.5 * (1.0 / local[1:] + 1.0 / local[:-1]) * np.diff(xf))])
    n = max(int(round(cells[-1])), 1)
    edges = np.interp(np.linspace(0.0, cells[-1], n + 1), cells, xf)
    return 0.5 * (edges[1:] + edges[:-1]), np.diff(edges)


def _columns_at(scenario: Scenario, x, bed_x, bed_z):
    """Initial depth (not below 0) and velocity of columns centred at x."""
    zb = np.interp(x, bed_x, bed_z) + _slide_rise(scenario, x, bed_x, bed_z)
    level, u = initial_fields(scenario, x, zb)
    return np.maximum(level - zb, 0.0), u


def domain_h_cap(scenario: Scenario) -> float:
    """The largest smoothing length whose support fits in the domain: kappa h <= its length
    (the 1D twin of tews.setup2d.basin_h_cap).

    The images at the two ends (tews.core.neighbours.build_extended) are one reflection each;
    with kappa h <= L, the distance between the ends, that set is complete, as every mirror of
    a mirror lies at least L from every real particle. A thinning film's h grows as h0 d0 / d
    toward the thin-film cap (h0 / min_depth_factor: 100 h0 by default), which in a short basin
    can be longer than the basin: four columns of 5 cm spreading over a dry 0.1 m box
    (tests/tews/test_stability.py::test_short_basin_caps_h_at_its_length) reach kappa h =
    0.102 m uncapped.
    Cases whose domain is long against h never reach it (the built-in cases: their validated
    figures did not move).
    """
    x0, x1 = scenario.domain.x
    return (x1 - x0) / SUPPORT[scenario.numerics.kernel]


def layout_1d(scenario: Scenario) -> Particles1D:
    """Lay water columns on the grid over the wet part of the domain (see module docstring)."""
    num = scenario.numerics
    x0, x1 = scenario.domain.x
    dx = num.spacing
    n_cells = max(int(round((x1 - x0) / dx)), 1)
    dx = (x1 - x0) / n_cells
    xc = x0 + (np.arange(n_cells) + 0.5) * dx
    bed_x, bed_z = bed_table(scenario)
    zb = np.interp(xc, bed_x, bed_z) + _slide_rise(scenario, xc, bed_x, bed_z)
    level, u = initial_fields(scenario, xc, zb)
    depth = np.maximum(level - zb, 0.0)
    wet = depth > DRY_DEPTH
    if not wet.any():
        raise ValueError("water: the scenario has no water in the domain (every column is dry)")
    norm = lattice_sum(num.kernel, num.h_factor)
    if num.grading_depth is not None:
        x, spacing = _graded_columns(scenario, dx, bed_x, bed_z)
        d0, u0 = _columns_at(scenario, x, bed_x, bed_z)
        keep = d0 > DRY_DEPTH
        x, spacing, d0, u0 = x[keep], spacing[keep], d0[keep], u0[keep]
    elif num.volumes == "variable":
        x, d0, u0 = xc[wet], depth[wet], u[wet]
        spacing = np.full(x.size, dx)
    else:
        # equal volumes: invert the cumulative volume so each column holds the same share;
        # the count matches the grid's so the finest spacing is that of the deepest water.
        fine = 16
        xf = x0 + (np.arange(n_cells * fine) + 0.5) * dx / fine
        zf = np.interp(xf, bed_x, bed_z) + _slide_rise(scenario, xf, bed_x, bed_z)
        lf, uf = initial_fields(scenario, xf, zf)
        df = np.maximum(lf - zf, 0.0)
        cum = np.concatenate([[0.0], np.cumsum(df) * dx / fine])
        edges_x = np.concatenate([[x0], xf + 0.5 * dx / fine])
        n = int(wet.sum())
        targets = (np.arange(n) + 0.5) * cum[-1] / n
        x = np.interp(targets, cum, edges_x)
        bounds = np.interp(np.arange(n + 1) * cum[-1] / n, cum, edges_x)
        spacing = np.diff(bounds)
        d0, u0 = _columns_at(scenario, x, bed_x, bed_z)
        d0 = np.maximum(d0, DRY_DEPTH)
    volume = d0 * spacing / norm
    h0 = num.h_factor * spacing
    h_const = h0 * d0
    floor = max(num.min_depth_factor, 1e-12)
    h_max = np.minimum(h0 / floor, domain_h_cap(scenario))
    return Particles1D(x=x.astype(np.float64), u=u0.astype(np.float64), volume=volume,
                       depth0=d0, h_const=h_const, h_max=h_max, spacing=spacing)

"""From a 2D scenario to the initial particle arrays: initial water, particle layout, volumes.

Particles are water columns on a lattice over the wet part of the domain, minus the footprints
of the structures (cell centres x = x_min + (k + 1/2) dx, y likewise; dry cells get none).

The lattice is fitted to the structures (``_axis_cells``, since session 13): the faces of the
structures within reach of a lattice's box cut each axis into intervals, and each interval
gets a whole number of cells, round(width / spacing), its dx (or dy) stretched or squeezed to
fit. So every face is a cell edge and the first row of water stands half a cell off it, as at a
wall, which is where the structure's mirror images (tews.boundaries.structures) balance it.
Measured: 0.1 m of still water round a 0.2 x 0.15 m box 0.4-0.6 spacings off the domain's
lattice (spacing 0.025 m) keeps under 0.0017 m/s over 2 s (the cells' widths jump by 2.5 % at
the face lines), against 0.31 m/s within 0.5 s on the unfitted lattice; the dam break's 1 cm
wet bed on its own (spacing 0.055 m), 0.0094 m/s within 0.5 s against 0.084 m/s. Each column's
volume carries its cell's area, so "equal" volumes differ by the cells' areas (the dam
break's bed: -12 to +20 %). A face line within half a spacing of another (or of the box's
side) is dropped rather than leave cells thinner than that; structure_face_offsets reports
such a face. Without structures the lattice is the plain one, bitwise.

- ``numerics.volumes = "variable"`` (the default): one lattice of spacing ``numerics.spacing``
  (adjusted to fit the domain a whole number of times in x and in y), each column carrying
  V_k = d0_k dx dy / S, so resolution is the same in shallow and deep water (the paper's
  "particles with different volumes").
- ``"equal"`` (the paper's dam break: "particles with constant volume"): the domain is split in
  zones of the initial water, the background ``water.level`` and each box of ``water.regions``
  (a later region overrides an earlier one, as for the levels). Zone z gets its own lattice of
  spacing s_z = spacing sqrt(d_max / d_z) (d_z the zone's largest depth, d_max the largest of
  all), over its box, keeping the points that belong to it. Columns of uniform depth then carry
  the same volume d s^2 / S; the lattices of two zones do not match at their common edge.

S is the kernel sum of the infinite lattice, sum_jk dx dy W(|(j dx, k dy)|, h0), so the depth
summation reproduces d0 exactly in uniform water (as in tews.setup for 1D).

Smoothing length h_i = h0_i (d0_i / d_i)^(1/2), h0_i = h_factor sqrt(dx dy), stored as
h_const_i = h0_i d0_i^(1/2); thin-film bound h_max_i = h0_i / min_depth_factor^(1/2), and no
more than the basin allows (``basin_h_cap``: the support fits between opposite sides).

Still water on the square lattice. For most (kernel, h_factor) the lattice itself is linearly
unstable: still water on a flat bed does not stay still. Round-off grows as e^(sigma t),
sigma = r sqrt(g d) / spacing with r up to 0.85 (mostly 0.01-0.3), rows (or columns) sliding
alternately until the lattice rearranges toward a hexagonal one (0.06-0.2 m/s, 5-10 mm of
surface noise).
tews.lattice holds the windows of h_factor where it is stable (``SQUARE_LATTICE_STABLE``);
``square_lattice_stable`` is what a 2D result's ``lattice_stable`` attribute records.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tews.core.bed2d import bed_arrays_2d, bed_fields_2d
from tews.core.kernels import KERNEL_IDS, SUPPORT, kernel_w
from tews.scenario import Scenario

DRY_DEPTH = 1e-9


@dataclass
class Particles2D:
    x: np.ndarray
    y: np.ndarray
    u: np.ndarray
    v: np.ndarray
    volume: np.ndarray
    depth0: np.ndarray
    h_const: np.ndarray
    h_max: np.ndarray
    spacing: np.ndarray  # sqrt(dx dy) of the particle's lattice cell
    spacing_x: np.ndarray  # the cell's dx and dy
    spacing_y: np.ndarray


def bed_elevation_2d(scenario: Scenario, x, y) -> np.ndarray:
    """Static bed z_b at points (x, y) (NumPy arrays), from the scenario's bed."""
    kind, bx, bz, gx, gy, gz = bed_arrays_2d(scenario)
    x = np.ascontiguousarray(x, dtype=np.float64).ravel()
    y = np.ascontiguousarray(y, dtype=np.float64).ravel()
    z, dzx, dzy = np.empty(x.size), np.empty(x.size), np.empty(x.size)
    bed_fields_2d(kind, bx, bz, gx, gy, gz, x, y, x.size, z, dzx, dzy, 1.0, True)
    return z


def lattice_sum_2d(kernel: str, dx: float, dy: float, h: float) -> float:
    """S = sum over the infinite (dx, dy) lattice of W(r, h) dx dy."""
    kid = KERNEL_IDS[kernel]
    reach = SUPPORT[kernel] * h
    jx = np.arange(-int(reach / dx) - 1, int(reach / dx) + 2) * dx
    jy = np.arange(-int(reach / dy) - 1, int(reach / dy) + 2) * dy
    r = np.hypot(*np.meshgrid(jx, jy)).ravel()
    return float(sum(kernel_w(kid, 2, float(q), h) for q in r) * dx * dy)


def initial_fields_2d(scenario: Scenario, x, y):
    """(surface level, u, v) at points from water.level/velocity, regions and water.initial."""
    water = scenario.water
    level = np.full_like(x, water.level)
    vel = water.velocity or [0.0, 0.0]
    u = np.full_like(x, vel[0])
    v = np.full_like(x, vel[1] if len(vel) > 1 else 0.0)
    for r in water.regions:
        inside = (x >= r.x[0]) & (x <= r.x[1]) & (y >= r.y[0]) & (y <= r.y[1])
        level[inside] = r.level
        if r.velocity:
            u[inside] = r.velocity[0]
            v[inside] = r.velocity[1] if len(r.velocity) > 1 else 0.0
    ini = water.initial
    if ini is not None:
        from scipy.interpolate import RegularGridInterpolator

        inside = (x >= ini.x[0]) & (x <= ini.x[-1]) & (y >= ini.y[0]) & (y <= ini.y[-1])
        pts = np.column_stack([y[inside], x[inside]])
        for name, target in (("eta", level), ("u", u), ("v", v)):
            table = getattr(ini, name)
            if table is None:
                continue
            f = RegularGridInterpolator((np.asarray(ini.y), np.asarray(ini.x)),
                                        np.asarray(table, dtype=float))
            target[inside] = f(pts)
    return level, u, v


def _zone_of(scenario: Scenario, x, y) -> np.ndarray:
    """0 for the background, k + 1 for water.regions[k] (the last region containing the point)."""
    zone = np.zeros(x.shape, dtype=np.int64)
    for k, r in enumerate(scenario.water.regions):
        inside = (x >= r.x[0]) & (x <= r.x[1]) & (y >= r.y[0]) & (y <= r.y[1])
        zone[inside] = k + 1
    return zone


FACE_OFFSET_TOLERANCE = 0.05  # spacings: a face farther than this off the lattice is reported
# a structure thinner than this many of the cells beside it is reported (structure_face_offsets)
THIN_CELLS = 2.0


def structure_face_offsets(scenario: Scenario, parts: Particles2D) -> list[dict]:
    """Per structure: ``offset``, the largest offset in lattice spacings of one of its faces
    from where a wall's first row would stand (|delta / s - 1/2| over the columns beside the
    face in its first row, delta their distance to the face, s their spacing), and ``x``, ``y``,
    the box with each face moved there (the cell edge half a spacing beyond the first row).

    A box's mirror images (tews.boundaries.structures.add_structure_images) hold still water
    at rest when the first row stands half a cell off each face, as at a wall: a face on the
    lattice's cell edges, which the layout makes every face it can fit (the module
    docstring; s is then the cell's width across the face). A face it cannot fit (within
    half a spacing of another face line) has its first row anywhere from a quarter to 1.25
    spacings off, the columns there and their mirrors are too close or too far apart, and
    still water beside the face starts out of balance (measured on the unfitted lattice:
    0.1 m round a 0.2 x 0.15 m box 0.4-0.6 spacings off, spacing 0.025 m: 0.31 m/s within
    0.5 s). tews.simulation2d warns.

    ``thin``: the box is thinner than THIN_CELLS of the cells beside it, across x or y. Its
    images hold water on one side only if it is at least two cells thick (with the faces'
    presence weights, tews.boundaries.structures.add_structure_images: a wall-to-wall box
    holding 0.1 m of water, dry beyond, quintic, spacing 0.02 m, 2 cells thick: +0.01 % of
    the hydrostatic force, 0.0021 m/s; 1 cell: -39 %, 0.17 m/s), since a face mirrors only
    the water within the box's thickness of it. With water on both sides at one level it
    holds at any thickness. tews.simulation2d warns.
    """
    out = []
    x, y, sx, sy = parts.x, parts.y, parts.spacing_x, parts.spacing_y
    for st in scenario.structures:
        (x0, x1), (y0, y1) = st.x, st.y
        in_y = (y > y0) & (y < y1)
        in_x = (x > x0) & (x < x1)
        worst, fitted, cells = 0.0, [x0, x1, y0, y1], [0.0, 0.0]
        for f, (dist, band, coord, sign, sp) in enumerate((
                (x0 - x, in_y, x, 1.0, sx), (x - x1, in_y, x, -1.0, sx),
                (y0 - y, in_x, y, 1.0, sy), (y - y1, in_x, y, -1.0, sy))):
            row = band & (dist > 0.0) & (dist < 1.25 * sp)
            if row.any():
                worst = max(worst, float(np.max(np.abs(dist[row] / sp[row] - 0.5))))
                fitted[f] = float(np.median(coord[row] + sign * 0.5 * sp[row]))
                cells[f // 2] = max(cells[f // 2], float(np.max(sp[row])))
        # (two cells are enough: the tolerance keeps a box of exactly two, as the dam break's
        # column in its bed's cells, from round-off)
        thin = ((x1 - x0 < (THIN_CELLS - 0.05) * cells[0])
                or (y1 - y0 < (THIN_CELLS - 0.05) * cells[1]))
        out.append({"name": st.name, "offset": worst, "x": fitted[:2], "y": fitted[2:],
                    "thin": bool(thin)})
    return out


def transect_ends(scenario: Scenario) -> list[dict]:
    """Per transect of ``outputs.transects``: its name and the initial depth of water at its
    seaward (first) and landward (second) points (0 where dry)."""
    out = []
    for t in scenario.outputs.transects:
        d = _depths(scenario, np.asarray(t.x, dtype=float), np.asarray(t.y, dtype=float))
        out.append({"name": t.name, "sea_depth": float(d[0]), "land_depth": float(d[1])})
    return out


class TransectDirectionError(ValueError):
    """A transect drawn from the land to the sea; ``index`` is its place in
    outputs.transects."""

    def __init__(self, index: int, message: str):
        super().__init__(message)
        self.index = index


def check_transects(scenario: Scenario) -> list[str]:
    """Refuse a transect drawn from the land to the sea; return the warnings for the others
    whose run-up will not be a shoreline's at t = 0.

    A transect's run-up is that of its most landward wet column (tews.outputs.runup2d), so
    its first point must be the seaward one. Drawn the other way, dry first point and wet
    second, it would report the surface at the sea end as the run-up, a plausible-looking
    number (found by a user's-eye test, session 12): TransectDirectionError, naming it. With both ends
    under water the shoreline is beyond the landward end, and the run-up is the surface
    there until the water falls below it; with both dry it is NaN until water comes: each is
    a warning, not an error (a line across a harbour, or along a road the water may reach).
    """
    notes = []
    for k, e in enumerate(transect_ends(scenario)):
        sea_wet, land_wet = e["sea_depth"] > DRY_DEPTH, e["land_depth"] > DRY_DEPTH
        if land_wet and not sea_wet:
            raise TransectDirectionError(k,
                f"outputs.transects.{k} ({e['name']}): its first point is dry and its second "
                f"under water ({e['land_depth']:.4g} m) at t = 0; a transect runs from the sea "
                "(first point) to the land (second): swap its points")
        if sea_wet and land_wet:
            notes.append(f"transect {e['name']}: both ends are under water at t = 0 (landward "
                         f"end {e['land_depth']:.4g} m deep), so its shoreline is beyond the "
                         "landward end and its run-up is the surface there until the water "
                         "falls below it; extend it inland to see the shoreline")
        elif not sea_wet and not land_wet:
            notes.append(f"transect {e['name']}: both ends are dry at t = 0; its run-up is "
                         "NaN until water reaches it")
    return notes


def _outside_structures(scenario: Scenario, x, y, margin: float = 0.0) -> np.ndarray:
    """False for points inside a structure's box grown by ``margin`` on every side.

    The layout uses margin = spacing / 4: a lattice point on (or just outside) a face would
    start where the repulsive particles do not push yet (normal distance 0) and enter the box
    in the first step (measured: spacing 0.012 m put a wet-bed column exactly on the column's
    face at x = 0.9 m). Points at half a spacing from a face, the usual aligned case, are kept.
    """
    keep = np.ones(x.shape, dtype=bool)
    for s in scenario.structures:
        keep &= ~((x > s.x[0] - margin) & (x < s.x[1] + margin) & (y > s.y[0] - margin)
                  & (y < s.y[1] + margin))
    return keep


def _axis_cells(lo: float, hi: float, spacing: float, cuts=()):
    """Cell centres and widths along one axis of [lo, hi]: each interval between consecutive
    ``cuts`` (the structures' faces inside it) gets a whole number of cells, round(width /
    spacing) and at least one, so every cut is a cell edge. A cut nearer than half a spacing
    to the previous one (or to hi) is dropped: it would make cells thinner than half a
    spacing."""
    edges = [lo]
    for c in sorted(cuts):
        if c - edges[-1] >= 0.5 * spacing and hi - c >= 0.5 * spacing:
            edges.append(float(c))
    edges.append(hi)
    centres, widths = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        n = max(int(round((b - a) / spacing)), 1)
        d = (b - a) / n
        centres.append(a + (np.arange(n) + 0.5) * d)
        widths.append(np.full(n, d))
    return np.concatenate(centres), np.concatenate(widths)


def _lattice(box_x, box_y, spacing, cuts_x=(), cuts_y=()):
    """Cell centres of a lattice over the box, its cells fitted to the box's sides and to the
    ``cuts`` lines (``_axis_cells``): per point x, y, and its cell's dx, dy."""
    xs, wx = _axis_cells(box_x[0], box_x[1], spacing, cuts_x)
    ys, wy = _axis_cells(box_y[0], box_y[1], spacing, cuts_y)
    gx, gy = np.meshgrid(xs, ys)
    dx, dy = np.meshgrid(wx, wy)
    return gx.ravel(), gy.ravel(), dx.ravel(), dy.ravel()


def _structure_cuts(scenario: Scenario, box_x, box_y, spacing):
    """The x and y lines of the faces of the structures within reach of the box (a kernel's
    support of 3 spacings): the lines the box's lattice fits its cells to, so the first row of
    water stands half a cell off each face, as at a wall (structure_face_offsets)."""
    reach = 3.0 * spacing
    cuts_x, cuts_y = [], []
    for st in scenario.structures:
        if (st.x[1] > box_x[0] - reach and st.x[0] < box_x[1] + reach
                and st.y[1] > box_y[0] - reach and st.y[0] < box_y[1] + reach):
            cuts_x += [c for c in st.x if box_x[0] < c < box_x[1]]
            cuts_y += [c for c in st.y if box_y[0] < c < box_y[1]]
    return cuts_x, cuts_y


def layout_2d(scenario: Scenario) -> Particles2D:
    """Lay the water columns of a 2D scenario (see the module docstring)."""
    num = scenario.numerics
    dom_x, dom_y = scenario.domain.x, scenario.domain.y
    lattices = []  # (x, y, dx, dy) per zone
    if num.volumes == "variable":
        x, y, dx, dy = _lattice(dom_x, dom_y, num.spacing,
                                *_structure_cuts(scenario, dom_x, dom_y, num.spacing))
        lattices.append((x, y, dx, dy))
    else:
        boxes = [(dom_x, dom_y)] + [(r.x, r.y) for r in scenario.water.regions]
        depth_of = []
        for k, (bxs, bys) in enumerate(boxes):
            x, y, _, _ = _lattice(bxs, bys, num.spacing)
            keep = _zone_of(scenario, x, y) == k
            d = _depths(scenario, x[keep], y[keep])
            depth_of.append(float(d.max()) if d.size else 0.0)
        d_max = max(depth_of)
        if d_max <= DRY_DEPTH:
            raise ValueError("water: the scenario has no water in the domain (every column is dry)")
        for k, (bxs, bys) in enumerate(boxes):
            if depth_of[k] <= DRY_DEPTH:
                continue
            s = num.spacing * math.sqrt(d_max / depth_of[k])
            x, y, dx, dy = _lattice(bxs, bys, s, *_structure_cuts(scenario, bxs, bys, s))
            keep = _zone_of(scenario, x, y) == k
            lattices.append((x[keep], y[keep], dx[keep], dy[keep]))
    parts = {k: [] for k in ("x", "y", "u", "v", "volume", "depth0", "h_const", "h_max",
                             "spacing", "spacing_x", "spacing_y")}
    floor = max(num.min_depth_factor, 1e-12)
    h_fit = basin_h_cap(scenario)
    for x, y, dx, dy in lattices:
        if x.size == 0:
            continue
        keep = _outside_structures(scenario, x, y, 0.25 * float(min(dx.min(), dy.min())))
        x, y, dx, dy = x[keep], y[keep], dx[keep], dy[keep]
        zb = bed_elevation_2d(scenario, x, y) + _slide_rise(scenario, x, y)
        level, u, v = initial_fields_2d(scenario, x, y)
        d0 = np.maximum(level - zb, 0.0)
        wet = d0 > DRY_DEPTH
        dx, dy = dx[wet], dy[wet]
        h0 = num.h_factor * np.sqrt(dx * dy)
        norm = np.empty(dx.size)
        cells, which = np.unique(np.stack([dx, dy]), axis=1, return_inverse=True)
        for c in range(cells.shape[1]):
            cdx, cdy = float(cells[0, c]), float(cells[1, c])
            norm[which == c] = lattice_sum_2d(num.kernel, cdx, cdy,
                                              num.h_factor * math.sqrt(cdx * cdy))
        d0 = d0[wet]
        parts["x"].append(x[wet])
        parts["y"].append(y[wet])
        parts["u"].append(u[wet])
        parts["v"].append(v[wet])
        parts["volume"].append(d0 * dx * dy / norm)
        parts["depth0"].append(d0)
        parts["h_const"].append(h0 * np.sqrt(d0))
        parts["h_max"].append(np.minimum(h0 / math.sqrt(floor), h_fit))
        parts["spacing"].append(np.sqrt(dx * dy))
        parts["spacing_x"].append(dx)
        parts["spacing_y"].append(dy)
    out = {k: np.concatenate(v).astype(np.float64) for k, v in parts.items()}
    if out["x"].size == 0:
        raise ValueError("water: the scenario has no water in the domain (every column is dry)")
    return Particles2D(**out)


def basin_h_cap(scenario: Scenario) -> float:
    """The largest smoothing length whose support fits across the basin: kappa h <= the
    domain's smaller extent.

    The walls' images (tews.boundaries.walls.build_images) are one reflection per side within
    reach (both sides of an axis in a narrow basin) and one per corner. With kappa h <= W, the
    distance between two opposite sides, that set is complete: every image of a higher order
    (a mirror of a mirror) lies at least W from every real particle, beyond any pair's reach.
    A thinning film's h grows as h0 (d0 / d)^(1/2) toward the thin-film cap (10 h0 by
    default), which in a narrow channel can be wider than the channel: in a 0.3 m channel
    (spacing 0.04 m, quintic 1.3) the front of a dry-bed dam break reaches h 0.113 m uncapped,
    a support of 0.34 m, by 0.6 s (tews.validation.stability's ``ritter-2d``; capped at 0.1 m
    its leading particle ends 7 cm behind, 3.17 against 3.24 m). Cases whose basin is wide
    against h never reach it.
    """
    (x0, x1), (y0, y1) = scenario.domain.x, scenario.domain.y
    return min(x1 - x0, y1 - y0) / SUPPORT[scenario.numerics.kernel]


def _depths(scenario, x, y):
    zb = bed_elevation_2d(scenario, x, y) + _slide_rise(scenario, x, y)
    level, _, _ = initial_fields_2d(scenario, x, y)
    return np.maximum(level - zb, 0.0)


def _slide_rise(scenario: Scenario, x, y) -> np.ndarray:
    if not scenario.landslides:
        return np.zeros_like(x)
    from tews.setup import bed_table
    from tews.sources.landslide import pack_slides, slide_state
    from tews.sources.landslide2d import pack_slides_y, slide_elevation_2d

    bx, bz = bed_table(scenario)
    slides, mt, ms = pack_slides(scenario, bx, bz)
    state = np.zeros((slides.shape[0], 5))
    slide_state(slides, mt, ms, bx, bz, 0.0, state)
    sy = pack_slides_y(scenario)
    return np.array([slide_elevation_2d(state, sy, a, b) for a, b in zip(x, y)])


def max_depth_and_speed_2d(scenario: Scenario) -> tuple[float, float]:
    """Upper bounds of the initial depth and speed on a 201 x 201 sample of the domain."""
    xs = np.linspace(*scenario.domain.x, 201)
    ys = np.linspace(*scenario.domain.y, 201)
    gx, gy = (a.ravel() for a in np.meshgrid(xs, ys))
    for r in scenario.water.regions:  # make sure every region is sampled
        rx = np.linspace(*r.x, 11)
        ry = np.linspace(*r.y, 11)
        ax, ay = (a.ravel() for a in np.meshgrid(rx, ry))
        gx, gy = np.concatenate([gx, ax]), np.concatenate([gy, ay])
    d = _depths(scenario, gx, gy)
    _, u, v = initial_fields_2d(scenario, gx, gy)
    return float(d.max()), float(np.hypot(u, v).max())

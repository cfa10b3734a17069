"""Run-up along 2D transects: the 1D definition (tews.outputs.runup) along each line.

The shoreline column of a transect is the most landward particle, in a band around the line,
whose depth exceeds d_wet (shoreline_columns_2d); its surface z_b + d is the run-up. The step
loop keeps the extremes over every step (track_runup_2d, tews.core.integrator2d.advance_2d):
it searches only the particles that could reach the band before the next output
(runup_candidates_2d), so tracking costs one pass over the particles per output and one over
the candidates per step.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from tews.core.bed2d import bed_at
from tews.outputs.runup import fold_extremes
from tews.sources.landslide2d import slide_elevation_2d

# A transect as the 2D run-up functions take it, one row of ``lines`` (tews.simulation2d
# .TransectWriter): the seaward end (x0, y0), the unit direction landward (ex, ey), the length,
# and the half-width of the band of particles projected on it.
RL_X0, RL_Y0, RL_EX, RL_EY, RL_LENGTH, RL_BAND = range(6)
N_RL = 6


@nb.njit(cache=True, inline="always")
def _on_line(lines, j, x, y):
    """(along, inside the band) of the point (x, y) for transect j."""
    dx = x - lines[j, RL_X0]
    dy = y - lines[j, RL_Y0]
    ex = lines[j, RL_EX]
    ey = lines[j, RL_EY]
    along = dx * ex + dy * ey
    band = lines[j, RL_BAND]
    inside = (abs(-dx * ey + dy * ex) <= band and along >= -band
              and along <= lines[j, RL_LENGTH] + band)
    return along, inside


@nb.njit(cache=True, inline="always")
def _more_landward(along, pid, best_along, best_pid):
    """The shoreline column's order: farther along the transect, ties to the smaller original
    index (so the pick does not depend on the particles' storage order)."""
    return along > best_along or (along == best_along and pid < best_pid)


@nb.njit(cache=True)
def shoreline_columns_2d(x, y, depth, pid, n, lines, d_wet, column):
    """column[j] = the index of transect j's shoreline column, the most landward particle in
    its band whose depth exceeds d_wet (-1 if none): the 2D form of the 1D definition (module
    docstring), over every particle. O(n T)."""
    nt = lines.shape[0]
    best_along = np.full(nt, -np.inf)
    for j in range(nt):
        column[j] = -1
    for i in range(n):
        if depth[i] <= d_wet:
            continue
        for j in range(nt):
            along, inside = _on_line(lines, j, x[i], y[i])
            if inside and (column[j] < 0 or _more_landward(along, pid[i], best_along[j],
                                                           pid[column[j]])):
                best_along[j] = along
                column[j] = i


@nb.njit(cache=True)
def column_runup_2d(x, y, depth, i, bed_kind, bed_x, bed_z, grid_x, grid_y, grid_z,
                    slide_buf, slides_y):
    """R = z_b(x_i, y_i, t) + d_i, the run-up of column i: the point bed (not the kernel-
    smoothed one the dynamics feels; the water's edge is on the real bed) plus the slides'
    rise at the time slide_buf holds."""
    zb = bed_at(bed_kind, bed_x, bed_z, grid_x, grid_y, grid_z, x[i], y[i])[0]
    return zb + slide_elevation_2d(slide_buf, slides_y, x[i], y[i]) + depth[i]


@nb.njit(cache=True, inline="always")
def _near(box, wide, j, x, y):
    """(x, y) in transect j's widened band, its bounding box tested first (four comparisons
    turn most particles away)."""
    return (box[j, 0] <= x <= box[j, 1] and box[j, 2] <= y <= box[j, 3]
            and _on_line(wide, j, x, y)[1])


@nb.njit(cache=True, parallel=True)
def runup_candidates_2d(x, y, pid, n, lines, reach):
    """(ptr, candidates): for each transect j, the original indices candidates[ptr[j]:ptr[j +
    1]] of the particles within ``reach`` of its band now (the ones that can be in the band
    before the particles move farther than ``reach``); the transects run in parallel."""
    nt = lines.shape[0]
    wide = lines.copy()
    box = np.empty((nt, 4))
    for j in range(nt):
        wide[j, RL_BAND] += reach
        x0, y0 = wide[j, RL_X0], wide[j, RL_Y0]
        x1 = x0 + wide[j, RL_LENGTH] * wide[j, RL_EX]
        y1 = y0 + wide[j, RL_LENGTH] * wide[j, RL_EY]
        pad = 1.5 * wide[j, RL_BAND]  # > sqrt(2) band: the band's corners past each end
        box[j, 0], box[j, 1] = min(x0, x1) - pad, max(x0, x1) + pad
        box[j, 2], box[j, 3] = min(y0, y1) - pad, max(y0, y1) + pad
    counts = np.zeros(nt, dtype=np.int64)
    for j in nb.prange(nt):
        count = 0
        for i in range(n):
            if _near(box, wide, j, x[i], y[i]):
                count += 1
        counts[j] = count
    ptr = np.zeros(nt + 1, dtype=np.int64)
    for j in range(nt):
        ptr[j + 1] = ptr[j] + counts[j]
    candidates = np.empty(ptr[nt], dtype=np.int64)
    for j in nb.prange(nt):
        k = ptr[j]
        for i in range(n):
            if _near(box, wide, j, x[i], y[i]):
                candidates[k] = pid[i]
                k += 1
    return ptr, candidates


@nb.njit(cache=True)
def track_runup_2d(x, y, depth, pid, n, lines, d_wet, ptr, candidates, slot, bed_kind,
                   bed_x, bed_z, grid_x, grid_y, grid_z, slide_buf, slides_y, extremes):
    """Fold this step's run-up of every transect into extremes[j] = (highest, lowest) so far.

    The shoreline column is shoreline_columns_2d's, searched among the candidates only
    (runup_candidates_2d: every particle that can be in the band since they were chosen), so
    the pick is the same. ``slot`` (one entry per original particle) is overwritten with each
    particle's storage index: the cell sort reorders the particles at every evaluation. The
    lab's run-up is the highest water line ever reached; the output times alone (every 0.04 s
    at the conical island) miss a run-up tongue shorter than that.
    """
    nt = lines.shape[0]
    if nt == 0:
        return
    for i in range(n):
        slot[pid[i]] = i
    for j in range(nt):
        best = -1
        best_along = -np.inf
        for c in range(ptr[j], ptr[j + 1]):
            p = candidates[c]
            i = slot[p]
            if i >= n or pid[i] != p or depth[i] <= d_wet:  # left the domain, or dry
                continue
            along, inside = _on_line(lines, j, x[i], y[i])
            if inside and (best < 0 or _more_landward(along, p, best_along, pid[best])):
                best_along = along
                best = i
        if best >= 0:
            r = column_runup_2d(x, y, depth, best, bed_kind, bed_x, bed_z, grid_x, grid_y,
                                grid_z, slide_buf, slides_y)
            extremes[j, 0], extremes[j, 1] = fold_extremes(extremes[j, 0], extremes[j, 1], r)

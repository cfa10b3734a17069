"""Shoreline and run-up in 1D: where the water surface meets the beach.

The land side is the end of the domain where the bed is higher. The most landward wet column is
the particle nearest the land whose depth exceeds the wet threshold d_wet (1e-3 of the largest
initial depth, at least 1e-6 m; thinner columns at a front are a film, not a shoreline, the
role of GeoClaw's dry tolerance). Its surface R = z_b(x_i) + d_i is the run-up (the elevation
of the shoreline), and the shoreline position is where the bed reaches R, walking landward from
x_i along the bed. At rest on a plane beach this is exactly the still shoreline (R = 0), with no
offset of half a particle spacing. max_runup and min_runup are the extremes over the run.

The 2D form, along transects, is tews.outputs.runup2d.
"""
from __future__ import annotations

import numba as nb

from tews.core.bed import bed_elevation
from tews.sources.landslide import slide_elevation


@nb.njit(cache=True)
def shoreline_1d(x, depth, n, land_at_low_x, d_wet, bed_x, bed_z, slide_buf, use_slides):
    """(x_shore, runup R); NaN if no particle is wet. Particles sorted by x."""
    for k in range(n):
        i = k if land_at_low_x else n - 1 - k
        if depth[i] > d_wet:
            zb = bed_elevation(bed_x, bed_z, x[i])
            if use_slides:
                zb += slide_elevation(slide_buf, x[i])
            runup = zb + depth[i]
            # walk landward along the static bed to where it reaches the surface
            x_s = x[i]
            z_prev = zb
            m = bed_x.size
            if land_at_low_x:
                for node in range(m - 1, -1, -1):
                    if bed_x[node] >= x_s:
                        continue
                    if bed_z[node] >= runup:
                        x_s = x_s + (bed_x[node] - x_s) * (runup - z_prev) / (bed_z[node] - z_prev)
                        break
                    x_s, z_prev = bed_x[node], bed_z[node]
            else:
                for node in range(m):
                    if bed_x[node] <= x_s:
                        continue
                    if bed_z[node] >= runup:
                        x_s = x_s + (bed_x[node] - x_s) * (runup - z_prev) / (bed_z[node] - z_prev)
                        break
                    x_s, z_prev = bed_x[node], bed_z[node]
            return x_s, runup
    return float("nan"), float("nan")


@nb.njit(cache=True)
def track_shoreline_1d(x, depth, n, land_at_low_x, d_wet, bed_x, bed_z, slide_buf, use_slides,
                       extremes):
    """Fold the run-up now into extremes = (highest, lowest) so far (shoreline_1d; nothing
    when ``extremes`` is empty, a run without run-up output). Called by the step loops after
    every step: the output times alone miss a run-up tongue shorter than their interval."""
    if extremes.size == 0:
        return
    r = shoreline_1d(x, depth, n, land_at_low_x, d_wet, bed_x, bed_z, slide_buf, use_slides)[1]
    extremes[0], extremes[1] = fold_extremes(extremes[0], extremes[1], r)


@nb.njit(cache=True, inline="always")
def fold_extremes(highest, lowest, r):
    """(highest, lowest) with the run-up r taken in; a NaN r (no wet column) changes nothing,
    a NaN extreme (none yet) takes r."""
    if r != r:
        return highest, lowest
    return (r if not r <= highest else highest), (r if not r >= lowest else lowest)

"""Validation of the 2D cases: each check runs its case and returns table rows.

    rows = checks()            # every 2D case
    rows = checks(["thacker-2d"])

Each row: ``{"case", "measure", "value", "reference", "error", "bound", "passed", "wall_s",
"unit", "note", "n_particles", "n_steps"}``: ``error`` and ``bound`` in ``unit`` ("%" for
relative measures, as tews.validation.checks.Row; "s", "m/s" absolute), ``bound`` None for a
figure reported without a bound (``passed`` None); ``wall_s`` is the whole run, compile excluded.
The measures, and why these:

- ``dam-break-structure`` (Yeh & Petroff data, tews.validation.references.yeh_petroff_force):
  the RMS difference of the force traces over 0-2 s on the data's times (the headline, bound 25 %
  of the measured peak ~33 N), the peak of the force on the column (bound 20 %), its time (bound
  0.05 s), the bore's arrival at the column (the time the force first reaches half the measured
  peak, against Stoker's bore; bound 0.05 s, the issue's time bound), the quasi-steady force
  (mean over 0.45-0.75 s, reported) and the velocity at the probe (RMS, reported). The force is
  the interval mean over the 0.01 s output interval (tews.simulation2d). The time origin, one
  for the force and the velocity (``dam_break_metrics``):

  the model releases the whole column at t = 0; the lab lifts a gate, and a real dam break
  starts with a non-hydrostatic phase the shallow-water equations leave out, so the lab's bore
  is late. By how much is read off the data and the exact solution alone, not off tews: the
  measured force first reaches half its peak at 0.363 s (PySPH's digitisation; ANUGA's 0.365 s)
  and Stoker's bore (0.30 m / 0.01 m, S = 1.889 m/s) reaches the face 0.5 m from the gate at
  0.265 s, so lab time = model time + FORCE_SHIFT, FORCE_SHIFT = 0.1 s (``lab_delay`` gives
  0.098 / 0.100 s; ANUGA's validation script shifts by the same +0.1 s, without saying why).
  The velocity series has its own clock: its first sample, 2.1 m/s at t = 0.009 s, is the bore
  passing the probe (at the gate opening the probe is in 0.01 m of still water), so its t = 0 is
  the lab's arrival at the probe, Stoker's 0.219 s + FORCE_SHIFT on the lab clock; on the model
  clock, velocity time = model time - 0.219 s (``VELOCITY_ORIGIN``; PySPH compares with its own
  3D model at -0.238 s). Read on the force's clock instead (model time + 0.1 s) the velocity
  error is reported too (``velocity_rms_force_clock``): the model's probe is still in the bed's
  film when the data read 2 m/s. The 2D model's depth-averaged velocity is not the 3D point
  velocity 0.026 m above the bed, so the velocity is reported, not bounded.
- ``thacker-2d``: after two periods, RMS over a 100 x 100 grid of the Shepard-interpolated
  surface minus the exact one, where the exact depth exceeds 5 % of h0 (bound 5 % of the
  amplitude 2 eta h0 / a); the volume-weighted centre of the water against the exact centre of
  the wet disc (bound 3 % of the bowl radius a).
- ``radial-dam-break``: at t = 0.1, 0.2, 0.3 s, the mean absolute difference between the
  simulated depth along the x axis and the reference curve (Rodriguez-Paz & Bonet 2005) at the
  reference's points, over the initial depth 1 m (bound 5 %).
- ``conical-island`` (case B, the incident wave of the lab's g1-g4 records, H/d = 0.0878;
  spacing 0.05 m, ~51k particles): maximum run-up at the lab's 24 angles (mirrored into the
  simulated half basin; a 3-sample running median rejects one-output excursions), the mean
  relative error, each angle's, and the NTHMP measure (largest anywhere against the lab's
  largest), bound 20 %; the gauges on the lab's clock (one shift, from the crest at g1-g4):
  first-crest height (g1-g4 bound 5 %, the others reported) and time (reported).
"""
from __future__ import annotations

import time

import numpy as np

from tews.core import integrator2d as ig

THACKER_DEPTH_FRACTION = 0.05
# dam break on the column: lab time = model time + FORCE_SHIFT (the lab's bore is late; see above
# and ``lab_delay``), for the force and, through the velocity series' own origin, the velocity
FORCE_SHIFT = 0.1
RISE_FRACTION = 0.5           # the bore's arrival: the force first reaches this fraction of the measured peak
QUASI_STEADY = (0.45, 0.75)   # lab-clock window of the quasi-steady force after the impact


def _row(case, measure, value, reference, error, bound, wall_s, ds=None, unit="%", note="",
         passed=None):
    """One table row. ``unit`` "%": error and bound are percentages (the convention of
    tews.validation.checks.Row); "s", "m", "m/s": absolute. ``bound`` None: reported only."""
    if passed is None and bound is not None:
        passed = bool(np.isfinite(error) and error <= bound)
    row = {"case": case, "measure": measure, "value": float(value),
           "reference": float(reference), "error": float(error),
           "bound": None if bound is None else float(bound), "passed": passed,
           "wall_s": float(wall_s), "unit": unit, "note": note}
    if ds is not None:
        row["n_particles"] = int(ds.attrs["n_particles"])
        row["n_steps"] = int(ds.attrs["n_steps"])
    return row


def _simulate(scenario: dict):
    """Run as a user's run does (tews.simulation.simulate: numerics.preset and deadline_s
    resolved first), compile time excluded from the wall time."""
    from tews.simulation import simulate
    from tews.simulation2d import _compile_once

    _compile_once()
    t0 = time.perf_counter()
    ds, run = simulate(scenario)
    return ds, run, time.perf_counter() - t0


# ------------------------------------------------------------------------- dam break on a column
def stoker_arrival(x: float) -> float:
    """Model time [s] at which Stoker's bore reaches ``x`` [m]: (x - x_gate) / S, S the bore
    speed of the 0.30 m / 0.01 m dam break (1.889 m/s; Stoker 1957, tews.validation.references.
    stoker_middle_state). Valid until the bore meets the column (Stoker's solution is 1D)."""
    from tews.cases.dam_break_structure import DEPTH, GATE, WET_BED
    from tews.validation.references import stoker_middle_state

    return (float(x) - GATE) / stoker_middle_state(DEPTH, WET_BED)[2]


def _velocity_origin() -> float:
    from tews.cases.dam_break_structure import PROBE

    return stoker_arrival(PROBE[0])


# velocity time = model time - VELOCITY_ORIGIN (the velocity series starts at the bore's arrival
# at the probe; module docstring)
VELOCITY_ORIGIN = _velocity_origin()


def rise_time(t, f, level: float) -> float:
    """First time the series ``f(t)`` reaches ``level``, linear between samples (t sorted;
    digitised data may repeat a time); NaN if it never does."""
    t = np.asarray(t, dtype=float)
    f = np.nan_to_num(np.asarray(f, dtype=float), nan=-np.inf)
    k = int(np.argmax(f >= level))
    if f[k] < level:
        return float("nan")
    if k == 0 or t[k] <= t[k - 1]:
        return float(t[k])
    return float(t[k - 1] + (level - f[k - 1]) / (f[k] - f[k - 1]) * (t[k] - t[k - 1]))


def lab_delay(source: str = "pysph") -> float:
    """The lab's delay behind the model's instantaneous release, from the data and the exact
    solution only: the time the measured force first reaches RISE_FRACTION of its peak minus
    Stoker's arrival at the column's face (0.098 s for PySPH's digitisation, 0.100 s for ANUGA's;
    FORCE_SHIFT is 0.1 s)."""
    from tews.cases.dam_break_structure import COLUMN_X
    from tews.validation.references import yeh_petroff_force

    td, fd = yeh_petroff_force(source)
    return rise_time(td, fd, RISE_FRACTION * float(fd.max())) - stoker_arrival(COLUMN_X[0])


def dam_break_metrics(ds, shift: float = FORCE_SHIFT) -> dict:
    """Force and velocity figures of a dam-break-structure result against the data: the force at
    lab time = model time + ``shift``, the velocity at velocity time = model time + ``shift`` -
    (VELOCITY_ORIGIN + FORCE_SHIFT), i.e. model time - VELOCITY_ORIGIN for the default shift (the
    velocity series' t = 0 is the lab's arrival at the probe, module docstring)."""
    from tews.cases.dam_break_structure import COLUMN_X
    from tews.validation.references import yeh_petroff_force, yeh_petroff_velocity

    t_sim = ds["time"].values
    t = t_sim + shift
    f = ds["force_x"].values[0]
    td, fd = yeh_petroff_force("pysph")
    k = int(np.nanargmax(f))
    kd = int(np.argmax(fd))
    peak = float(fd[kd])
    window = (td >= 0.0) & (td <= min(2.0, t[-1]))
    sim_on_data = np.interp(td[window], t, f, left=0.0)
    rms = float(np.sqrt(np.mean((sim_on_data - fd[window]) ** 2)))
    q0, q1 = QUASI_STEADY
    qs = (t >= q0) & (t <= q1)
    qd = (td >= q0) & (td <= q1)
    out = {"peak_force": float(f[k]), "peak_time": float(t[k]), "data_peak_force": peak,
           "data_peak_time": float(td[kd]), "rms": rms, "rms_over_peak": rms / peak,
           "rise_time": rise_time(t_sim, f, RISE_FRACTION * peak),
           "stoker_arrival": stoker_arrival(COLUMN_X[0]),
           "data_rise_time": rise_time(td, fd, RISE_FRACTION * peak),
           "quasi_steady_force": float(np.nanmean(f[qs])) if qs.any() else float("nan"),
           "data_quasi_steady_force": float(np.mean(fd[qd]))}
    if "u" in ds:
        tv, uv = yeh_petroff_velocity()
        u = np.nan_to_num(ds["u"].values[0], nan=0.0)

        def vel_rms(tm):
            ok = (tv >= tm[0]) & (tv <= tm[-1])
            return float(np.sqrt(np.mean((np.interp(tv[ok], tm, u) - uv[ok]) ** 2)))

        out["velocity_rms"] = vel_rms(t - (VELOCITY_ORIGIN + FORCE_SHIFT))
        out["velocity_rms_force_clock"] = float(np.sqrt(np.mean(
            (np.interp(tv, t, u, left=0.0) - uv) ** 2)))
        out["velocity_data_max"] = float(uv.max())
    return out


LAST_DAM_BREAK: dict = {}  # spacing -> the last checked run's dataset (default numerics)


def check_dam_break_structure(spacing: float = 0.01, **numerics) -> list[dict]:
    """The rows of the dam break on the column (module docstring); ``numerics`` go to the case
    (``volumes="variable"``: the bed resolved like the column of water, tews.cases.
    dam_break_structure)."""
    from tews.cases import get_case

    ds, run, wall = _simulate(get_case("dam-break-structure", spacing=spacing, duration=2.0,
                                       **numerics))
    if not numerics:
        LAST_DAM_BREAK[spacing] = ds  # for `tews validate --plots` (plot_dam_break_spacings)
    m = dam_break_metrics(ds)
    c = "dam-break-structure"
    shift = f"lab time = model time + {FORCE_SHIFT:g} s"
    return [
        _row(c, "force RMS over 0-2 s", m["rms"], m["data_peak_force"],
             100 * m["rms_over_peak"], 25.0, wall, ds, note=f"% of the measured peak; {shift}"),
        _row(c, "peak force (N)", m["peak_force"], m["data_peak_force"],
             100 * abs(m["peak_force"] - m["data_peak_force"]) / m["data_peak_force"], 20.0,
             wall, ds, note="% of the measured peak"),
        _row(c, "peak force time (s)", m["peak_time"], m["data_peak_time"],
             abs(m["peak_time"] - m["data_peak_time"]), 0.05, wall, ds, unit="s", note=shift),
        _row(c, "bore arrival at the column (s)", m["rise_time"], m["stoker_arrival"],
             abs(m["rise_time"] - m["stoker_arrival"]), 0.05, wall, ds, unit="s",
             note=f"model clock: force reaches {RISE_FRACTION:g} x the measured peak; reference "
                  f"Stoker's bore; the data's rise is at {m['data_rise_time']:.3f} s (lab clock)"),
        _row(c, "quasi-steady force (N)", m["quasi_steady_force"], m["data_quasi_steady_force"],
             100 * (m["quasi_steady_force"] - m["data_quasi_steady_force"])
             / m["data_quasi_steady_force"], None, wall, ds,
             note=f"mean over {QUASI_STEADY[0]:g}-{QUASI_STEADY[1]:g} s (lab clock), signed % "
                  "of the measured mean; reported"),
        _row(c, "probe velocity RMS (m/s)", m.get("velocity_rms", np.nan),
             m.get("velocity_data_max", np.nan), m.get("velocity_rms", np.nan), None, wall, ds,
             unit="m/s",
             note=f"velocity time = model time - {VELOCITY_ORIGIN:.3f} s (the data start at the "
                  f"bore's arrival at the probe); {m.get('velocity_rms_force_clock', np.nan):.2f} "
                  "m/s on the force's clock; reference = data max; reported"),
    ]


# ------------------------------------------------------------------------- Thacker 2D
def thacker_metrics(run) -> dict:
    from tews.cases import thacker_2d as T
    from tews.simulation2d import sample, surface

    s, n, t = run.state, run.n, run.t
    x, y, vol = s[ig.X, :n], s[ig.Y, :n], s[ig.VOL, :n]
    g = np.linspace(0.02, 3.98, 100)
    gx, gy = (a.ravel() for a in np.meshgrid(g, g))
    exact = T.surface(gx, gy, t)
    inside = exact - T.bed(gx, gy) > THACKER_DEPTH_FRACTION * T.H0
    eta = sample(run, gx[inside], gy[inside])[0]
    err = eta - exact[inside]
    dry = ~np.isfinite(err)
    err = np.where(dry, exact[inside] - T.bed(gx[inside], gy[inside]), err)  # dry: the whole depth
    cx, cy = (vol * x).sum() / vol.sum(), (vol * y).sum() / vol.sum()
    ex, ey = T.wet_centre(t)
    per_particle = surface(run) - T.surface(x, y, t)
    return {"surface_rms": float(np.sqrt(np.mean(err ** 2))),
            "surface_rms_over_amplitude": float(np.sqrt(np.mean(err ** 2)) / T.amplitude()),
            "dry_fraction": float(dry.mean()),
            "particle_surface_rms_over_amplitude": float(np.sqrt(np.mean(per_particle ** 2))
                                                         / T.amplitude()),
            "centre_error": float(np.hypot(cx - ex, cy - ey)),
            "centre_error_over_radius": float(np.hypot(cx - ex, cy - ey) / T.A)}


def check_thacker_2d(spacing: float = 0.05, **numerics) -> list[dict]:
    """``numerics`` go to the case (the study's settings: kernel, h_factor, cfl, ...)."""
    from tews.cases import get_case
    from tews.cases import thacker_2d as T

    ds, run, wall = _simulate(get_case("thacker-2d", spacing=spacing, **numerics))
    m = thacker_metrics(run)
    c = "thacker-2d"
    return [
        _row(c, "surface RMS after 2 periods (m)", m["surface_rms"], T.amplitude(),
             100 * m["surface_rms_over_amplitude"], 5.0, wall, ds,
             note="% of the amplitude 2 eta h0 / a; Shepard surface where exact depth > 5 % h0"),
        _row(c, "wet centre error (m)", m["centre_error"], T.A,
             100 * m["centre_error_over_radius"], 3.0, wall, ds, note="% of the bowl radius a"),
    ]


# ------------------------------------------------------------------------- radial dam break
def radial_metrics(profiles: dict) -> dict:
    """``profiles[t] = (x, depth)`` simulated along the x axis -> error per reference time."""
    from tews.cases.radial_dam_break import DEPTH
    from tews.validation.references import radial_dam_break_reference

    ref = radial_dam_break_reference("cyl_dam")
    out = {}
    for t, (xr_, dr) in ref.items():
        xs, ds_ = profiles[t]
        sim = np.interp(xr_, xs, np.nan_to_num(ds_, nan=0.0))
        out[t] = float(np.mean(np.abs(sim - dr)) / DEPTH)
    return out


def radial_profiles(ds, run=None, points: int = 601) -> dict:
    """Depth along the x axis at each snapshot, from the snapshot particles (Shepard)."""
    from tews.core.kernels import KERNEL_IDS
    from tews.outputs.sample2d import sample_points_2d

    kind = KERNEL_IDS[ds.attrs["kernel"]]
    xs = np.linspace(-2.4, 2.4, points)
    out = {}
    vol = run.state[ig.VOL]  # volumes are constant; index by particle id
    vol_by_id = np.empty(run.n0)
    vol_by_id[run.ids[0, :run.n]] = vol[:run.n]
    hc = np.empty(run.n0)
    hc[run.ids[0, :run.n]] = run.state[ig.HCONST, :run.n]
    hm = np.empty(run.n0)
    hm[run.ids[0, :run.n]] = run.state[ig.HMAX, :run.n]
    for k, t in enumerate(ds["snapshot_time"].values):
        px = ds["particle_x"].values[k]
        ok = np.isfinite(px)
        py = ds["particle_y"].values[k][ok]
        d = ds["particle_depth"].values[k][ok]
        h = np.minimum(hc[ok] / np.sqrt(d), hm[ok])
        res = np.empty((5, xs.size))
        zeros = np.zeros(d.size)
        sample_points_2d(kind, xs, np.zeros(xs.size), px[ok].copy(), py.copy(),
                         vol_by_id[ok].copy(), d.copy(), h, zeros, zeros, zeros, d.size,
                         1e-6, res)
        out[round(float(t), 6)] = (xs, res[1])
    return out


def check_radial_dam_break(spacing: float = 0.02) -> list[dict]:
    from tews.cases import get_case

    from tews.cases.radial_dam_break import DEPTH

    ds, run, wall = _simulate(get_case("radial-dam-break", spacing=spacing))
    errs = radial_metrics(radial_profiles(ds, run))
    return [_row("radial-dam-break", f"depth profile L1 (m) at t = {t:g} s", e * DEPTH, 0.0, 100 * e, 5.0, wall,
                 ds, note="mean |d - d_ref| over the reference points, % of the initial 1 m")
            for t, e in errs.items()]


# ------------------------------------------------------------------------- conical island
# the incident wave is fitted over [crest - 2 s, crest + 0.8 s] of the mean g1-g4 record (its
# front and crest; the island's reflection reaches the gauges later)
INCIDENT_WINDOW = (2.0, 0.8)
# before any wave reaches any gauge (the wave is at g1-g4 from ~26.5 s in case B): the gauge's zero
PRE_WAVE_S = (20.0, 25.0)


def _peak(t, e):
    """(time, value) of the largest sample, the time refined by a parabola through 3 samples."""
    e = np.asarray(e, dtype=float)
    j = int(np.nanargmax(e))
    if 0 < j < e.size - 1 and np.isfinite(e[j - 1:j + 2]).all():
        a, b, c = e[j - 1], e[j], e[j + 1]
        den = a - 2 * b + c
        if den < 0:
            return float(t[j] + 0.5 * (a - c) / den * (t[1] - t[0])), float(b)
    return float(t[j]), float(e[j])


def conical_island_incident_fit(case: str = "B") -> dict:
    """The lab's incident wave: H sech^2(K (t - t0)) + offset fitted (least squares) to the mean
    of the g1-g4 records over INCIDENT_WINDOW around their crest. H/d, K [1/s], t0 [s],
    offset [m] (the gauges' zero), and K over the Boussinesq solitary wave's K = k c of that H.
    tews.cases.conical_island.INCIDENT_FIT holds these numbers (a test checks them)."""
    import math

    from scipy.optimize import curve_fit

    from tews.cases.conical_island import D, G
    from tews.validation.references import conical_island_gauges

    gauges = conical_island_gauges(case)
    t = gauges["g1"][0]
    e = np.mean([gauges[f"g{k}"][1] for k in (1, 2, 3, 4)], axis=0)
    tc = t[int(np.argmax(e))]
    w = (t > tc - INCIDENT_WINDOW[0]) & (t < tc + INCIDENT_WINDOW[1])

    def f(tt, H, K, t0, b):
        return H / np.cosh(K * (tt - t0)) ** 2 + b

    (H, K, t0, b), _ = curve_fit(f, t[w], e[w], p0=[float(e.max()), 1.5, float(tc), 0.0])
    k_bous = math.sqrt(3 * H / (4 * D ** 3)) * math.sqrt(G * (D + H))
    return {"H_over_d": float(H / D), "K": float(K), "t0": float(t0), "offset": float(b),
            "K_over_boussinesq": float(K / k_bous)}


def conical_island_gauge_metrics(ds, case: str = "B") -> dict:
    """The simulated gauges against the lab's, on the lab's clock.

    One time shift, t_lab = t + shift, puts the simulated crest at g1-g4 (mean of the four) on
    the lab's (the initial condition fixes the wave, not the lab's clock). Each lab record is
    taken relative to its own zero (its mean over PRE_WAVE_S, before any wave: +1.2 mm at g1-g4
    in case B). Per gauge: first-crest height and time (simulated vs lab, the largest value in
    the lab's window of the first wave, crest - 1.5 s to + 1.5 s of the lab's first-wave
    crest), and the RMS difference over that window.
    """
    from tews.validation.references import conical_island_gauges

    lab = conical_island_gauges(case)
    t = ds["time"].values
    names = [str(g) for g in ds["gauge"].values]
    eta = ds["eta"].values

    def zeroed(name):
        tl, el = lab[name]
        pre = (tl >= PRE_WAVE_S[0]) & (tl <= PRE_WAVE_S[1])
        return tl, el - float(np.mean(el[pre]))

    inc = [n for n in ("g1", "g2", "g3", "g4") if n in names]
    ts, _ = _peak(t, np.nanmean(eta[[names.index(n) for n in inc]], axis=0))
    tl, el = lab[inc[0]][0], np.mean([zeroed(n)[1] for n in inc], axis=0)
    tlab, _ = _peak(tl, el)
    shift = tlab - ts
    out = {"shift": float(shift), "gauges": {}}
    for name in names:
        if name not in lab:
            continue
        tl, el = zeroed(name)
        es = eta[names.index(name)]
        # the lab's first crest: the largest value within 3 s after the simulated wave's arrival
        # there (the first time it exceeds 20 % of its own peak)
        ts_peak, es_peak = _peak(t, es)
        first = t[np.nonzero(np.nan_to_num(es) > 0.2 * es_peak)[0][0]] + shift
        wl = (tl >= first - 1.0) & (tl <= first + 3.0)
        tl_peak, el_peak = _peak(tl[wl], el[wl])
        win = (tl >= tl_peak - 1.5) & (tl <= tl_peak + 1.5) & (tl - shift >= t[0]) & (tl - shift <= t[-1])
        ws = (t + shift >= tl_peak - 1.5) & (t + shift <= tl_peak + 1.5)
        if not np.isfinite(es[ws]).any():
            continue  # dry, or outside the run, around the lab's crest (a short run's far gauges)
        tsw, esw = _peak(t[ws], es[ws])
        sim_on_lab = np.interp(tl[win] - shift, t, np.nan_to_num(es))
        out["gauges"][name] = {
            "sim_crest": esw, "lab_crest": el_peak, "crest_error": (esw - el_peak) / el_peak,
            "sim_time": tsw + shift, "lab_time": tl_peak, "time_error": tsw + shift - tl_peak,
            "rms": float(np.sqrt(np.mean((sim_on_lab - el[win]) ** 2))),
        }
    return out


def _median3_max(z) -> float:
    """Largest 3-sample running median of a run-up series (NaN samples: dry)."""
    z = np.asarray(z, dtype=float)
    if z.size < 3:
        return float(np.nanmax(z)) if np.isfinite(z).any() else float("nan")
    w = np.stack([z[:-2], z[1:-1], z[2:]])
    ok = np.isfinite(w).all(axis=0)
    return float(np.max(np.median(w[:, ok], axis=0))) if ok.any() else float("nan")


def conical_island_metrics(ds, case: str = "B", despike: bool = True) -> dict:
    """Simulated maximum run-up at each lab angle (mirrored into the simulated half basin)
    against the lab's (run2b.txt: maximum vertical run-up, the elevation above still water of
    the highest point reached on the transect).

    The simulated value is the elevation z_b + d of the transect's most landward wet column
    (tews.simulation2d.TransectWriter), the maximum over the output times of its 3-sample
    running median (``despike``; over 0.12 s at the case's 0.04 s outputs). The median rejects
    a single-output excursion of one column, measured at 67.5 deg (spacing 0.07 m): a column
    with one neighbour left whose depth solve went 12 -> 26 -> 72 -> 23 mm over four outputs
    gave a 7.9 cm "run-up" against 3.6 cm around it. Elsewhere it changes little (case B at
    0.05 m: at most 3 %, 22.5 deg 6.55 -> 6.36 cm; 270 deg 9.84 -> 9.79 cm). ``despike=False``
    takes the dataset's ``max_runup``, the raw maximum over every step: case B at 0.05 m, the
    lee's run-up (80-100 deg) rises by at most 0.25 cm over the despiked series' (85 deg 6.54 -> 6.79 cm),
    but 75 / 105 deg read 5.63 cm against 4.22 cm (lab 3.43 / 3.51 cm), a one-column spike
    (mean error 22.9 % against 19.3 %).

    Three summaries, all reported: each angle's |relative error| (the issue's 20 % read per
    angle: ``within_20``), their mean (``mean_relative_error``), and the NTHMP benchmark's
    measure, the largest run-up anywhere around the island against the lab's largest
    (``max_relative_error_nthmp``; 8.84 cm at 92.5 deg in case B), which does not ask where.
    """
    from tews.cases.conical_island import half_angle
    from tews.validation.references import conical_island_runup

    names = [str(n) for n in ds["transect"].values]
    if despike:
        sim = np.array([_median3_max(r) for r in ds["runup"].values])
    else:
        sim = ds["max_runup"].values
    angles, lab = conical_island_runup(case)
    rows = []
    for a, r in zip(angles, lab):
        v = float(sim[names.index(f"a{half_angle(float(a)):g}")])
        rows.append((float(a), v, float(r), abs(v - r) / r))
    errs = np.array([e for *_, e in rows])
    vmax = max(v for _, v, _, _ in rows)
    return {"angles": rows, "mean_relative_error": float(np.mean(errs)),
            "max_relative_error": float(np.max(errs)),
            "within_20": int(np.sum(errs <= 0.20)),
            "model_max": float(vmax), "lab_max": float(np.max(lab)),
            "max_relative_error_nthmp": float(abs(vmax - np.max(lab)) / np.max(lab))}


def check_conical_island(spacing: float = 0.05, case: str = "B") -> list[dict]:
    """BP6 (case B by default) at the case's defaults (tews.cases.conical_island): run-up rows
    (bound 20 %) and the gauges (reported; the incident wave at g1-g4 bound 5 %)."""
    from tews.cases import get_case

    ds, run, wall = _simulate(get_case("conical-island", spacing=spacing, case=case))
    m = conical_island_metrics(ds, case)
    c = f"conical-island ({case})"
    rows = [_row(c, "max run-up, mean relative error over 24 angles", m["mean_relative_error"],
                 0.0, 100 * m["mean_relative_error"], 20.0, wall, ds,
                 note=f"{m['within_20']}/24 angles within 20 %"),
            _row(c, "largest run-up around the island (m), NTHMP measure", m["model_max"],
                 m["lab_max"], 100 * m["max_relative_error_nthmp"], 20.0, wall, ds,
                 note="largest anywhere against the lab's largest, wherever each is")]
    for a, v, r, e in m["angles"]:
        rows.append(_row(c, f"max run-up (m) at {a:g} deg", v, r, 100 * e, 20.0, wall, ds))
    g = conical_island_gauge_metrics(ds, case)
    for name, s in g["gauges"].items():
        incident = name in ("g1", "g2", "g3", "g4")
        rows.append(_row(c, f"gauge {name} first crest (m)", s["sim_crest"], s["lab_crest"],
                         100 * abs(s["crest_error"]), 5.0 if incident else None, wall, ds,
                         note=f"t_lab = t + {g['shift']:.3f} s" if name == "g1" else ""))
        if not incident:
            rows.append(_row(c, f"gauge {name} first crest time (s)", s["sim_time"], s["lab_time"],
                             abs(s["time_error"]), None, wall, ds, unit="s"))
    return rows


from tews.validation.enet_grilli import check_enet_grilli  # noqa: E402  (its own module)

# The dam break at half the paper's spacing (10,681 particles, about 15 s here). At the
# paper's 0.01 m the peak comes 0.054 s after the lab's impact peak; at 0.005 m it is within
# 0.05 s. Since the structures' mirror images (session 12): 0.01 m 0.45 s / 32.8 N /
# 16.8 %, 0.005 m 0.44 s / 32.1 N / 16.3 %; since session 13's fitted lattice, full column
# mass and presence weights (figures of session 14): 0.01 m 0.45 s / 34.2 N / 17.4 %,
# 0.005 m 0.43 s / 31.6 N / 18.3 %. Measured in session 10 (dense output, before the
# images), equal volumes, Johnson 1.18, peak time
# on the lab clock (data 0.396 s) / peak (data 33.1 N) / force RMS: 0.01 m 0.45 s / 38.1 N /
# 20.0 %; 0.007 m 0.45 / 36.7 / 20.6; 0.006 m 0.42 / 38.6 / 18.8; 0.005 m 0.43 / 33.5 / 19.8;
# 0.004 m 0.42 / 34.5 / 19.2 (`check_dam_break_structure(spacing=)`; session 9, before dense
# output: 0.47 / 0.46 / 0.41 / 0.43 / 0.43 s, 37.4 / 34.9 / 35.2 / 33.8 / 32.8 N).
FINE_DAM_BREAK_SPACING = 0.005


def check_dam_break_structure_fine() -> list[dict]:
    """The dam break's rows at FINE_DAM_BREAK_SPACING (comment above)."""
    return check_dam_break_structure(spacing=FINE_DAM_BREAK_SPACING)


CHECKS = {"dam-break-structure": check_dam_break_structure,
          "dam-break-structure-fine": check_dam_break_structure_fine,
          "thacker-2d": check_thacker_2d,
          "radial-dam-break": check_radial_dam_break, "conical-island": check_conical_island,
          "enet-grilli": check_enet_grilli}


def checks(cases=None) -> list[dict]:
    """Rows (case, measure, value, reference, error, bound, passed, wall_s) of the 2D cases."""
    rows = []
    for name in cases or list(CHECKS):
        rows.extend(CHECKS[name]())
    return rows


# ------------------------------------------------------------------------- plots
def plot_dam_break_spacings(out_dir, spacings=(0.01, FINE_DAM_BREAK_SPACING),
                            datasets=None) -> str:
    """``dam_break_structure_force_spacing.png`` in out_dir: the force on the column at each
    spacing (model time + FORCE_SHIFT) against both digitisations of the Yeh & Petroff data,
    each trace labelled with its peak and its time; the runs come from ``datasets`` (spacing
    -> dataset) where given, else from the last checks (LAST_DAM_BREAK), else are simulated.
    Returns the path written."""
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tews.cases import get_case
    from tews.validation.references import yeh_petroff_force

    datasets = dict(datasets or {})
    fig, ax = plt.subplots(figsize=(7, 4))
    for src, style in (("pysph", "k."), ("anuga", "c+")):
        td, fd = yeh_petroff_force(src)
        ax.plot(td, fd, style, ms=3, label=f"Yeh & Petroff (digitised, {src})")
    for k, sp in enumerate(spacings):
        ds = datasets.get(sp) or LAST_DAM_BREAK.get(sp)
        if ds is None:
            ds, _, _ = _simulate(get_case("dam-break-structure", spacing=sp, duration=2.0))
        m = dam_break_metrics(ds)
        ax.plot(ds["time"].values + FORCE_SHIFT, ds["force_x"].values[0], f"C{3 + k}-", lw=1.1,
                label=f"tews {sp:g} m ({ds.attrs['n_particles']} particles): peak "
                      f"{m['peak_force']:.1f} N at {m['peak_time']:.2f} s")
    ax.set_xlim(0.0, 2.0)
    ax.set_xlabel(f"time on the lab clock (s): model time + {FORCE_SHIFT:g} s")
    ax.set_ylabel("force on the column F_x (N)")
    ax.set_title("dam break on a tall column: the force at two spacings", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "dam_break_structure_force_spacing.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return str(path)


def plot_dam_break_structure(out_dir, spacing: float = 0.01, ds=None) -> list:
    """The paper's Figures 6 and 5 for the dam break on the column, as PNG files in out_dir:

    - ``dam_break_structure_force_velocity.png``: force on the column (model time + 0.1 s,
      FORCE_SHIFT) against both digitisations of the Yeh & Petroff data, Stoker's arrival and
      the data's rise marked, and the depth-averaged velocity at the probe (model time -
      VELOCITY_ORIGIN, 0.219 s: the data's own clock, module docstring) against the data;
    - ``dam_break_structure_snapshots.png``: particles coloured by depth at t = 0, 0.44, 0.68,
      1.44 s (simulated time), the column drawn in black.
    Returns the paths written.
    """
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    from tews.cases import get_case
    from tews.cases.dam_break_structure import COLUMN_X, COLUMN_Y, LENGTH, WIDTH
    from tews.validation.references import yeh_petroff_force, yeh_petroff_velocity

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if ds is None:
        ds = LAST_DAM_BREAK.get(spacing)
    if ds is None:
        ds, _, _ = _simulate(get_case("dam-break-structure", spacing=spacing, duration=2.0))
    m = dam_break_metrics(ds)
    t = ds["time"].values
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6.5), sharex=True)
    for src, style in (("pysph", "k."), ("anuga", "c+")):
        td, fd = yeh_petroff_force(src)
        a1.plot(td, fd, style, ms=3, label=f"Yeh & Petroff (digitised, {src})")
    a1.plot(t + FORCE_SHIFT, ds["force_x"].values[0], "r-", lw=1.2,
            label=f"tews 2D, t + {FORCE_SHIFT:g} s ({ds.attrs['n_particles']} particles)")
    a1.axvline(m["stoker_arrival"] + FORCE_SHIFT, color="0.5", ls="--", lw=0.8,
               label=f"Stoker's bore at the column + {FORCE_SHIFT:g} s")
    a1.set_ylabel("force on the column F_x (N)")
    a1.set_title(f"peak {m['peak_force']:.1f} N at {m['peak_time']:.2f} s (data {m['data_peak_force']:.1f} N "
                 f"at {m['data_peak_time']:.2f} s); RMS {100 * m['rms_over_peak']:.0f} % of peak",
                 fontsize=9)
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3)
    tv, uv = yeh_petroff_velocity()
    a2.plot(tv, uv, "k.", ms=3, label="probe (digitised, Raad & Bidoae fig. 17)")
    a2.plot(t - VELOCITY_ORIGIN, ds["u"].values[0], "r-", lw=1.2,
            label=f"tews 2D depth-averaged u, t - {VELOCITY_ORIGIN:.3f} s")
    a2.set_xlabel("time (s): force on the lab clock, velocity on the data's own clock")
    a2.set_ylabel("u at x = 0.814 m (m/s)")
    a2.set_title(f"velocity RMS difference {m.get('velocity_rms', np.nan):.2f} m/s", fontsize=9)
    a2.set_xlim(0.0, 2.0)
    a2.legend(fontsize=8)
    a2.grid(alpha=0.3)
    fig.tight_layout()
    p1 = out / "dam_break_structure_force_velocity.png"
    fig.savefig(p1, dpi=120)
    plt.close(fig)
    times = ds["snapshot_time"].values
    fig, axes = plt.subplots(len(times), 1, figsize=(7, 2.0 * len(times)), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, k in zip(axes, range(len(times))):
        x = ds["particle_x"].values[k]
        ok = np.isfinite(x)
        sc = ax.scatter(x[ok], ds["particle_y"].values[k][ok], c=ds["particle_depth"].values[k][ok],
                        s=2, cmap="viridis", vmin=0.0, vmax=0.3)
        ax.add_patch(Rectangle((COLUMN_X[0], COLUMN_Y[0]), COLUMN_X[1] - COLUMN_X[0],
                               COLUMN_Y[1] - COLUMN_Y[0], color="k"))
        ax.set_xlim(0, LENGTH)
        ax.set_ylim(0, WIDTH)
        ax.set_aspect("equal")
        ax.set_ylabel("y (m)")
        ax.set_title(f"t = {times[k]:.2f} s", fontsize=9)
    axes[-1].set_xlabel("x (m)")
    fig.colorbar(sc, ax=list(axes), label="depth (m)", shrink=0.8)
    p2 = out / "dam_break_structure_snapshots.png"
    fig.savefig(p2, dpi=120)
    plt.close(fig)
    return [p1, p2]

"""The hard cases of sph-nswe.md, each with what "stable" means, measured (issue 6).

Every case is a scenario (built here, or a built-in case at a coarse resolution) run to its
end, then measured the same way:

- ``finite``: every particle's position, velocity and depth is finite at the end and in every
  snapshot (a run that produced a NaN would have stopped with a SimulationError instead);
- ``min_depth_m``: the smallest particle depth over every step of the run (must be > 0);
- ``mass_error``: |M_end + M_out - M_0| / M_0 (round-off: the volumes never change);
- ``energy_growth``: the largest rise of the recorded energy E(t) (kinetic plus potential over
  the kernel-smoothed bed, at every output time) above E(0), relative to |E(0)|; zero or
  negative when the run only dissipates. With viscosity on, energy may only fall: the bound
  is the time-integration tolerance (velocity Verlet with CFL steps is not exactly
  conservative step to step). A slide does work on the water: there the growth is reported,
  not bounded;
- ``inside``: every particle within the domain (walls are never crossed; the run would stop);
- ``max_speed_m_s``: the largest particle speed over the run, against a physical bound stated
  per case (e.g. 2 sqrt(g d0) for a dry-bed front): a particle shot out of a film would exceed it.

``table()`` runs every case and returns one row per case with the figures and the bounds; the
README table comes from ``markdown_table(table())``. The tests in
``tests/tews/test_stability.py`` assert the bounds, case by case.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from tews.cases import get_case
from tews.core import integrator as ig

G = 9.81


@dataclass
class Bounds:
    mass_error: float = 1e-12
    energy_growth: float | None = 1e-3
    max_speed_m_s: float | None = None


@dataclass
class HardCase:
    name: str
    what: str
    build: Callable[[], dict]
    bounds: Bounds
    speed_note: str = ""
    energy_note: str = ""
    extra: Callable | None = None  # (ds, run) -> dict of reported figures
    settle_kwargs: dict | None = None  # a longer, lighter settle (tews.simulation.settle)


@dataclass
class Result:
    case: str
    what: str
    n_particles: int
    n_steps: int
    wall_s: float
    finite: bool
    inside: bool
    min_depth_m: float
    mass_error: float
    energy_growth: float
    energy_change: float
    max_speed_m_s: float
    newton_failures: int
    h_held: int
    bounds: Bounds
    extra: dict = field(default_factory=dict)

    def failures(self) -> list[str]:
        """What broke its bounds (empty when the case is stable)."""
        b = self.bounds
        bad = []
        if not self.finite:
            bad.append("non-finite state")
        if not self.inside:
            bad.append("a particle outside the domain")
        if not self.min_depth_m > 0.0:
            bad.append(f"depth {self.min_depth_m:.3g} m not positive")
        if not self.mass_error <= b.mass_error:
            bad.append(f"mass error {self.mass_error:.3g} > {b.mass_error:.3g}")
        if b.energy_growth is not None and not self.energy_growth <= b.energy_growth:
            bad.append(f"energy growth {self.energy_growth:.3g} > {b.energy_growth:.3g}")
        if b.max_speed_m_s is not None and not self.max_speed_m_s <= b.max_speed_m_s:
            bad.append(f"max speed {self.max_speed_m_s:.3g} m/s > {b.max_speed_m_s:.3g} m/s")
        return bad

    def as_dict(self) -> dict:
        d = {k: getattr(self, k) for k in ("case", "what", "n_particles", "n_steps", "wall_s",
                                          "finite", "inside", "min_depth_m", "mass_error",
                                          "energy_growth", "energy_change", "max_speed_m_s",
                                          "newton_failures", "h_held")}
        d["bounds"] = vars(self.bounds).copy()
        d.update(self.extra)
        d["stable"] = not self.failures()
        return d


def measure(case: HardCase, ds, run, wall_s: float) -> Result:
    """The figures of one finished run against the case's bounds (1D or 2D)."""
    s, n = run.state, run.n
    x0, x1 = run.scenario.domain.x
    if run.scenario.dim == 2:
        from tews.core import integrator2d as ig2

        fields = s[[ig2.X, ig2.Y, ig2.U, ig2.V, ig2.DEPTH, ig2.H], :n]
        y0, y1 = run.scenario.domain.y
        inside = bool(n == 0 or (s[ig2.X, :n].min() >= x0 and s[ig2.X, :n].max() <= x1
                                 and s[ig2.Y, :n].min() >= y0 and s[ig2.Y, :n].max() <= y1))
    else:
        fields = s[[ig.X, ig.U, ig.DEPTH, ig.H], :n]
        inside = bool(n == 0 or (s[ig.X, :n].min() >= x0 and s[ig.X, :n].max() <= x1))
    finite = bool(np.isfinite(fields).all())
    for name in ("particle_x", "particle_u", "particle_depth"):
        if name in ds:
            v = ds[name].values
            # NaN pads particles that left through an open end; a live particle is finite
            live = np.isfinite(ds["particle_x"].values)
            finite &= bool(np.isfinite(v[live]).all())
    a = ds.attrs
    extra = case.extra(ds, run) if case.extra else {}
    growth = a.get("energy_max_growth_relative")
    if growth is None:  # (2D results carry the series only)
        e = ds["energy"].values if "energy" in ds else np.array([np.nan])
        e0 = float(a["energy_initial_J"])
        growth = float((np.nanmax(e) - e0) / max(abs(e0), 1e-300)) if np.isfinite(e).any() \
            else float(a["energy_relative_change"])
    return Result(case.name, case.what, int(a["n_particles"]), int(a["n_steps"]), wall_s,
                  finite, inside,
                  float(a["min_depth_m"]), float(a["mass_relative_error"]),
                  float(growth), float(a["energy_relative_change"]),
                  float(a["max_speed_m_s"]), int(a["newton_failures"]),
                  int(a.get("h_held_count", 0)), case.bounds,
                  {"wall_reflections": int(a.get("wall_reflections", 0)),
                   "settle_steps": int(a.get("settle_steps", 0)), **extra})


def run_case(case: HardCase) -> Result:
    from tews.scenario import load_scenario
    from tews.simulation import _ensure_compiled, _run, simulate

    t0 = time.perf_counter()
    if case.settle_kwargs:
        _ensure_compiled()
        ds, run = _run(load_scenario(case.build()), settle_kwargs=case.settle_kwargs)
    else:
        ds, run = simulate(case.build())
    return measure(case, ds, run, time.perf_counter() - t0)


# ----------------------------------------------------------------------------- the scenarios

def _stoker(ratio: int) -> Callable[[], dict]:
    def build():
        sc = get_case("stoker", spacing=0.04, depth_right=1.0 / ratio)
        sc["name"] = f"stoker-1:{ratio}"
        return sc
    return build


def _ritter() -> dict:
    return get_case("ritter", spacing=0.02)


def _lake_steep() -> dict:
    """Still water over a steep, uneven bed for 200 s: slopes up to 1:1, a step-like ridge and a
    trench, depths 0.1-1.0 m, spacing 0.1 m (coarse, so the 200 s stay fast)."""
    xs = [0.0, 2.0, 2.4, 2.8, 3.2, 4.0, 4.3, 4.6, 5.6, 5.9, 6.2, 7.0, 7.5, 8.0, 9.0, 10.0]
    zs = [-1.0, -1.0, -0.6, -0.2, -0.2, -0.7, -1.0, -1.0, -0.3, -0.1, -0.5, -0.9, -0.4, -0.8,
          -0.6, -0.6]
    return {
        "name": "lake-at-rest-steep",
        "domain": {"x": [0.0, 10.0]},
        "bed": {"kind": "points", "x": xs, "z": zs},
        "water": {"level": 0.0},
        "walls": {"x_min": "wall", "x_max": "wall"},
        "numerics": {"spacing": 0.1, "kernel": "quintic", "h_factor": 1.3, "cfl": 0.25},
        "duration": 200.0,
        "outputs": {"gauges": [{"name": "G3", "x": 3.0}, {"name": "G6", "x": 5.9}],
                    "gauge_dt": 1.0},
    }


def _lake_extra(ds, run):
    eta = ds["eta"].values
    return {"surface_change_m": float(np.nanmax(np.abs(eta - eta[:, :1]))),
            "settle_converged": int(ds.attrs["settle_converged"]),
            "settle_final_speed_m_s": float(ds.attrs["settle_final_speed_m_s"])}


def _film() -> dict:
    """A 1 mm film on a 1:10 slope, dry everywhere else, released from rest for 1.5 s."""
    tan = 0.1
    xw = np.linspace(1.0, 2.0, 101)
    zb = -tan * xw
    return {
        "name": "thin-film-on-slope",
        "domain": {"x": [0.0, 5.0]},
        "bed": {"kind": "slope", "x0": 0.0, "z0": 0.0, "slope_deg": math.degrees(math.atan(tan))},
        "water": {"level": -10.0, "initial": {"x": xw.round(6).tolist(),
                                             "eta": (zb + 0.001).round(9).tolist()}},
        "walls": {"x_min": "wall", "x_max": "wall"},
        "numerics": {"spacing": 0.01, "kernel": "quintic", "h_factor": 1.3, "cfl": 0.25},
        "duration": 1.5,
        "outputs": {"snapshots_at": [1.5]},
    }


FILM_SLOPE = 0.1


def _film_speed_bound() -> float:
    # frictionless: the film slides at most like a free particle, g sin(theta) t, plus the
    # spreading speed of a 1 mm dam break, 2 sqrt(g d)
    s = math.sin(math.atan(FILM_SLOPE))
    return G * s * 1.5 + 2.0 * math.sqrt(G * 0.001)


def _slide() -> dict:
    """A fast, thick slide in shallow water: on a 15 degree slope, 0.1 m of water over the
    slide's middle, thickness T = 0.05 m (half the depth), terminal speed ut = sqrt(g d)."""
    d = 0.1
    theta = 15.0
    tan = math.tan(math.radians(theta))
    # d is the submergence of the slide's top at its middle (as in Watts et al.): the bed there
    # lies T / cos(theta) deeper
    x0 = (d + 0.05 / math.cos(math.radians(theta))) / tan
    ut = math.sqrt(G * d)
    return {
        "name": "thick-fast-slide",
        "domain": {"x": [-0.3, 3.0]},
        "bed": {"kind": "slope", "x0": 0.0, "z0": 0.0, "slope_deg": theta, "z_min": -0.6},
        "water": {"level": 0.0},
        "walls": {"x_min": "wall", "x_max": "open"},
        "landslides": [{"length": 0.3, "thickness": 0.05, "x0": round(x0, 6), "slope_deg": theta,
                        "a0": 2.0, "ut": round(ut, 6)}],
        "numerics": {"spacing": 0.005, "kernel": "quintic", "h_factor": 1.3, "cfl": 0.25},
        "duration": 1.0,
        "outputs": {"gauges": [{"name": "G0.5", "x": 0.5}, {"name": "G1.0", "x": 1.0}],
                    "gauge_dt": 0.01, "runup": True},
    }


def _beach(cot: float, h_over_d: float, spacing: float, name: str) -> Callable[[], dict]:
    """A solitary wave running up and down a plane beach 1:cot (d = 1 m), open to the sea."""
    from tews.validation.references import solitary_wave_initial, solitary_wave_parameters

    def build():
        p = solitary_wave_parameters(h_over_d, 1.0, cot)
        x_max = p["X1"] + 2.5 * p["L"]
        xw = np.linspace(p["X0"], x_max, 801)
        eta, u = solitary_wave_initial(h_over_d, 1.0, cot, xw)
        r_law = 2.831 * math.sqrt(cot) * h_over_d ** 1.25
        land = -max(6.0 * r_law, 0.2) * cot  # room for the run-up
        travel = (x_max - p["X1"] + p["X1"]) / math.sqrt(G)
        return {
            "name": name,
            "domain": {"x": [round(land, 6), round(x_max, 6)]},
            "bed": {"kind": "slope", "x0": 0.0, "z0": 0.0,
                    "slope_deg": math.degrees(math.atan(1.0 / cot)), "z_min": -1.0},
            "water": {"level": 0.0, "initial": {"x": xw.round(6).tolist(),
                                               "eta": eta.round(10).tolist(),
                                               "u": u.round(10).tolist()}},
            "walls": {"x_min": "wall", "x_max": "open"},
            "physics": {"viscosity": {"alpha": 0.05, "epsilon": 0.01}},
            "numerics": {"spacing": spacing, "kernel": "quintic", "h_factor": 1.3, "cfl": 0.25},
            "duration": round(travel + 2.0 * cot * 0.1 + 10.0, 3),
            "outputs": {"gauge_dt": 0.1, "runup": True, "gauges": [{"name": "toe", "x": p["X0"]}]},
        }
    return build


def _beach_extra(cot, h_over_d):
    def extra(ds, run):
        law = 2.831 * math.sqrt(cot) * h_over_d ** 1.25
        return {"runup_m": float(ds["max_runup"]), "rundown_m": float(ds["min_runup"]),
                "runup_law_m": law}
    return extra


def _volumes_1000() -> dict:
    """Particles whose volumes differ by 1000x side by side: 1 m of water next to a 1 mm shelf
    (a 1:1 step), with a 5 cm wave running from the deep side onto the shelf; variable volumes
    on one grid, so the shelf columns carry 1/1000 of the deep ones."""
    xs = [0.0, 5.0, 6.0, 12.0]
    zs = [-1.0, -1.0, -0.001, -0.001]
    return {
        "name": "volumes-1000x",
        "domain": {"x": [0.0, 12.0]},
        "bed": {"kind": "points", "x": xs, "z": zs},
        "water": {"level": 0.0, "regions": [{"x": [0.0, 1.0], "level": 0.05}]},
        "walls": {"x_min": "wall", "x_max": "wall"},
        "numerics": {"spacing": 0.04, "kernel": "quintic", "h_factor": 1.3, "cfl": 0.25},
        "duration": 6.0,
        "outputs": {"gauges": [{"name": "G3", "x": 3.0}, {"name": "G8", "x": 8.0}],
                    "gauge_dt": 0.05},
    }


def _volume_ratio(ds, run):
    v = run.state[ig.VOL, :run.n]
    return {"volume_ratio": float(v.max() / v.min())}


def _thacker() -> dict:
    sc = get_case("thacker", spacing=0.02, periods=20.0)
    sc["name"] = "thacker-20-periods"
    sc["outputs"]["gauge_dt"] = 0.1
    return sc


CASES: list[HardCase] = [
    HardCase("ritter", "dry-bed dam break 1.0 m, spacing 0.02 m, 1 s", _ritter,
             Bounds(energy_growth=1e-4, max_speed_m_s=2.0 * math.sqrt(G * 1.0) * 1.05),
             speed_note="2 sqrt(g d0) (+5 %): the exact front speed"),
    *[HardCase(f"stoker-1:{r}", f"wet dam break, depth ratio 1:{r}, spacing 0.04 m, 1 s",
               _stoker(r), Bounds(energy_growth=1e-4, max_speed_m_s=2.0 * math.sqrt(G) * 1.05),
               speed_note="2 sqrt(g d0) (+5 %): the dry-bed limit of the front")
      for r in (10, 100, 1000)],
    HardCase("lake-at-rest-steep", "still water over a steep (1:1) uneven bed, 200 s, spacing 0.1 m",
             _lake_steep, Bounds(energy_growth=1e-9, max_speed_m_s=1e-5),
             speed_note="1e-5 m/s (spurious currents), after a converged settle",
             extra=_lake_extra, settle_kwargs={"damping": 0.01, "max_steps": 20000}),
    HardCase("lake-at-rest-steep-default-settle",
             "the same lake with the default settle (3000 steps, damping 0.05), 200 s",
             _lake_steep, Bounds(energy_growth=1e-9, max_speed_m_s=None),
             speed_note="reported: the default settle stops before equilibrium here",
             extra=_lake_extra),
    HardCase("thin-film", "a 1 mm film released on a 1:10 slope, dry around, 1.5 s", _film,
             Bounds(energy_growth=1e-4, max_speed_m_s=_film_speed_bound()),
             speed_note="g sin(theta) t + 2 sqrt(g d): a frictionless slide plus spreading"),
    HardCase("thick-fast-slide", "slide T = d/2 = 5 cm, ut = sqrt(g d), 15 degrees, 1 s", _slide,
             Bounds(energy_growth=None, max_speed_m_s=3.0 * math.sqrt(G * 0.1) + math.sqrt(G * 0.1)),
             speed_note="ut + 3 sqrt(g d)", energy_note="the slide does work: reported"),
    HardCase("runup-steep-1:2", "solitary wave H/d = 0.05 up and down a 1:2 beach",
             _beach(2.0, 0.05, 0.05, "runup-steep-1:2"),
             Bounds(energy_growth=1e-4, max_speed_m_s=2.0 * math.sqrt(G)),
             speed_note="2 sqrt(g d)", extra=_beach_extra(2.0, 0.05)),
    HardCase("runup-mild-1:50", "solitary wave H/d = 0.01 up and down a 1:50 beach",
             _beach(50.0, 0.01, 0.1, "runup-mild-1:50"),
             Bounds(energy_growth=1e-4, max_speed_m_s=2.0 * math.sqrt(G)),
             speed_note="2 sqrt(g d)", extra=_beach_extra(50.0, 0.01)),
    HardCase("volumes-1000x", "1 m of water beside a 1 mm shelf (volumes 1000x), 5 cm wave, 6 s",
             _volumes_1000, Bounds(energy_growth=1e-4, max_speed_m_s=2.0 * math.sqrt(G)),
             speed_note="2 sqrt(g d)", extra=_volume_ratio),
    HardCase("thacker-20-periods", "Thacker's parabolic bowl, 20 periods (40 s), spacing 0.02 m",
             _thacker, Bounds(energy_growth=1e-4, max_speed_m_s=2.0 * 2.2),
             speed_note="2x the exact largest speed (B + the shoreline's)"),
]


def _bore_on_column() -> dict:
    sc = get_case("dam-break-structure", spacing=0.03, duration=1.5)
    sc["name"] = "bore-on-column-2d"
    return sc


def _column_extra(ds, run):
    return {"boundary_particles": int(ds.attrs.get("n_boundary_particles", 0)),
            "structure_reflections": int(ds.attrs.get("structure_reflections", 0))}


CASES.append(HardCase(
    "bore-on-column-2d", "2D: dam-break bore (0.3 m) hitting the square column, spacing 0.03 m, 1.5 s",
    _bore_on_column, Bounds(energy_growth=None, max_speed_m_s=2.0 * math.sqrt(G * 0.3) * 1.05),
    speed_note="2 sqrt(g d0) (+5 %)", extra=_column_extra,
    energy_note="reported, not bounded: with the case's Johnson kernel at h_factor 1.3, +1.7 % of "
                "|E0| at one output time with 160 wall reflections; at 1.18 (since 2026-12-17) "
                "the energy only falls and no particle is reflected (spacing 0.03 m)"))


def _lake_2d(kernel: str = "quintic", h_factor: float = 1.3, flat: bool = False) -> Callable[[], dict]:
    """2D still water for 20 s in a walled 4 x 1 m basin (spacing 0.05 m): over a bed with a
    0.2 m Gaussian ridge and a ramp with two slope kinks, or over a flat bed."""
    def build():
        xs = [0.0, 0.5] + [0.6 + 0.01 * k for k in range(81)] + [1.8, 2.6, 4.0]
        zs = ([-0.5, -0.5]
              + [round(-0.5 + 0.2 * math.exp(-((0.6 + 0.01 * k - 1.0) / 0.15) ** 2), 12)
                 for k in range(81)] + [-0.5, -0.3, -0.3])
        bed = {"kind": "flat", "z": -0.5} if flat else {"kind": "points", "x": xs, "z": zs}
        return {"name": "lake-at-rest-2d" + ("-flat" if flat else ""), "dim": 2,
                "domain": {"x": [0.0, 4.0], "y": [0.0, 1.0]}, "bed": bed,
                "water": {"level": 0.0},
                "walls": {"x_min": "wall", "x_max": "wall", "y_min": "wall", "y_max": "wall"},
                "numerics": {"spacing": 0.05, "kernel": kernel, "h_factor": h_factor,
                             "cfl": 0.25},
                "duration": 20.0,
                "outputs": {"gauges": [{"name": "G1", "x": 1.0, "y": 0.5},
                                       {"name": "G2", "x": 2.2, "y": 0.5}], "gauge_dt": 1.0}}
    return build


def _lake_2d_extra(ds, run):
    eta = ds["eta"].values
    return {"surface_change_m": float(np.nanmax(np.abs(eta - eta[:, :1]))),
            "settle_converged": int(ds.attrs.get("settle_converged", 1))}


CASES.append(HardCase(
    "lake-at-rest-2d", "2D: still water over a ridge and a kinked ramp (table bed), 20 s, "
    "spacing 0.05 m, quintic 1.3", _lake_2d(), Bounds(energy_growth=1e-6, max_speed_m_s=1e-5),
    speed_note="1e-5 m/s (spurious currents), after the settle", extra=_lake_2d_extra))
CASES.append(HardCase(
    "lattice-unstable-2d", "2D: still water on a flat bed, wendland 1.3 (a square lattice "
    "outside the stable windows), 20 s", _lake_2d("wendland", 1.3, flat=True),
    Bounds(energy_growth=1e-3, max_speed_m_s=None),
    speed_note="reported: round-off grows into currents (README, \"Still water in 2D\")",
    extra=_lake_2d_extra))


# ------------------------------------------------------------------------- more 2D hard cases
# The 1D set's dry bed, fast slide, run-up and long run, in 2D (a channel or basin with walls).

def _channel_dam_break(name: str, width: float, depth: float, bed_level: float,
                       column_length: float, length: float, spacing: float, kernel: str,
                       h_factor: float, duration: float) -> dict:
    """``depth`` of water over x in [0, column_length] released down a walled channel
    ``width`` wide, open at x = ``length``, onto a dry bed (``bed_level`` below the flat bed
    at 0) or a wet one (above). The flow is one-dimensional: any speed across the channel
    is spurious (``_channel_extra``)."""
    return {"name": name, "dim": 2,
            "domain": {"x": [0.0, length], "y": [0.0, width]}, "bed": {"kind": "flat", "z": 0.0},
            "water": {"level": bed_level, "regions": [{"x": [0.0, column_length],
                                                       "y": [0.0, width], "level": depth}]},
            "walls": {"x_min": "wall", "x_max": "open", "y_min": "wall", "y_max": "wall"},
            "physics": {"viscosity": {"alpha": 0.5, "epsilon": 0.01}},
            "numerics": {"spacing": spacing, "kernel": kernel, "h_factor": h_factor,
                         "cfl": 0.25},
            "duration": duration,
            "outputs": {"gauges": [{"name": "G2", "x": 2.0, "y": width / 2}], "gauge_dt": 0.02}}


def _ritter_2d() -> dict:
    """1 m of water in a 0.3 m wide channel released onto a dry bed (spacing 0.04 m, 0.6 s)."""
    return _channel_dam_break("ritter-2d", 0.3, 1.0, -1.0, 1.0, 5.0, 0.04, "quintic", 1.3, 0.6)


def _slide_2d() -> dict:
    """The 1D thick, fast slide (T = d/2 = 5 cm, ut = sqrt(g d), 15 degrees) 0.3 m wide in a
    0.6 m wide basin (spacing 0.02 m, 1 s)."""
    sc = _slide()
    theta = 15.0
    x0 = sc["landslides"][0]["x0"]
    sc.update({"name": "thick-fast-slide-2d", "dim": 2,
               "domain": {"x": sc["domain"]["x"], "y": [0.0, 0.6]},
               "walls": {"x_min": "wall", "x_max": "open", "y_min": "wall", "y_max": "wall"},
               "numerics": {"spacing": 0.02, "kernel": "wendland", "h_factor": 0.96,
                            "cfl": 0.25},
               "outputs": {"gauges": [{"name": "above", "x": round(x0, 6), "y": 0.3}],
                           "gauge_dt": 0.01,
                           "transects": [{"name": "centre", "x": [1.0, -0.3],
                                          "y": [0.3, 0.3]}]}})
    sc["landslides"][0].update({"width": 0.3, "y0": 0.3, "slope_deg": theta})
    return sc


def _beach_2d() -> dict:
    """A 5 cm strip of raised water in 0.1 m of water falls into a bore that runs up a 1:1.7
    (30 degree) beach and back (spacing 0.025 m, 3 s; the run-up tests' scene, longer)."""
    return {"name": "bore-on-beach-2d", "dim": 2,
            "domain": {"x": [0.0, 1.6], "y": [0.0, 0.3]},
            "bed": {"kind": "slope", "x0": 0.6, "z0": 0.0, "slope_deg": 30.0, "z_min": -0.1},
            "water": {"level": 0.0, "regions": [{"x": [1.35, 1.6], "y": [0.0, 0.3],
                                                 "level": 0.05}]},
            "walls": {"x_min": "wall", "x_max": "wall", "y_min": "wall", "y_max": "wall"},
            "numerics": {"spacing": 0.025, "kernel": "quintic", "h_factor": 1.3, "cfl": 0.25},
            "duration": 3.0,
            "outputs": {"gauge_dt": 0.02,
                        "transects": [{"name": "centre", "x": [1.0, 0.0], "y": [0.15, 0.15]}]}}


def _channel_extra(ds, run):
    """The largest speed across the channel: the flow is one-dimensional, so any is spurious."""
    from tews.core import integrator2d as ig2

    return {"largest_lateral_speed_m_s": float(np.abs(run.state[ig2.V, :run.n]).max())}


def _runup_2d_extra(ds, run):
    return {"runup_m": float(ds["max_runup"].values[0]),
            "rundown_m": float(ds["min_runup"].values[0])}


def _dam_break_channel_2d() -> dict:
    """0.5 m of water released onto a 1 cm wet bed down a 0.64 m channel open at its end, the
    dam break on the column's kernel (Johnson 1.18), spacing 0.03 m, 1 s."""
    return _channel_dam_break("dam-break-channel-2d", 0.64, 0.5, 0.01, 0.8, 4.0, 0.03,
                              "johnson", 1.18, 1.0)


def _thacker_2d_long() -> dict:
    sc = get_case("thacker-2d", spacing=0.1, periods=10.0)
    sc["name"] = "thacker-2d-10-periods"
    return sc


CASES.extend([
    HardCase("ritter-2d", "2D: dry-bed dam break 1.0 m in a 0.3 m channel, spacing 0.04 m, 0.6 s",
             _ritter_2d, Bounds(energy_growth=1e-4, max_speed_m_s=2.0 * math.sqrt(G * 1.0) * 1.05),
             speed_note="2 sqrt(g d0) (+5 %): the exact front speed", extra=_channel_extra),
    HardCase("thick-fast-slide-2d", "2D: the thick fast slide, 0.3 m wide, spacing 0.02 m, 1 s",
             _slide_2d,
             Bounds(energy_growth=None, max_speed_m_s=3.0 * math.sqrt(G * 0.1) + math.sqrt(G * 0.1)),
             speed_note="ut + 3 sqrt(g d)", energy_note="the slide does work: reported",
             extra=_runup_2d_extra),
    HardCase("bore-on-beach-2d", "2D: a bore up and down a 30 degree beach, spacing 0.025 m, 3 s",
             _beach_2d, Bounds(energy_growth=1e-4, max_speed_m_s=2.0 * math.sqrt(G * 0.15)),
             speed_note="2 sqrt(g (d + H))", extra=_runup_2d_extra),
    HardCase("dam-break-channel-2d", "2D: 0.5 m onto a 1 cm wet bed down a 0.64 m channel, "
             "Johnson 1.18, spacing 0.03 m, 1 s", _dam_break_channel_2d,
             Bounds(energy_growth=1e-4, max_speed_m_s=2.0 * math.sqrt(G * 0.5) * 1.05),
             speed_note="2 sqrt(g d0) (+5 %)", extra=_channel_extra),
    HardCase("thacker-2d-10-periods", "2D: Thacker's paraboloid, 10 periods (45 s), spacing 0.1 m",
             _thacker_2d_long, Bounds(energy_growth=1e-4, max_speed_m_s=None),
             speed_note="reported"),
])


def case(name: str) -> HardCase:
    for c in CASES:
        if c.name == name:
            return c
    raise KeyError(name)


def table(names=None) -> list[dict]:
    """Run the hard cases (all, or those named) and return one row each (dicts)."""
    out = []
    for c in CASES:
        if names and c.name not in names:
            continue
        out.append(run_case(c).as_dict())
    return out


def markdown_table(rows: list[dict]) -> str:
    """The README table: measured figure and bound for each case."""
    def fmt(v, spec=".2g"):
        return "-" if v is None else format(v, spec)
    lines = ["| case | particles | worst mass error | largest energy growth (bound) | "
             "smallest depth (m) | fastest particle m/s (bound) | stable |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        b = r["bounds"]
        lines.append(
            f"| {r['case']} | {r['n_particles']} | {r['mass_error']:.1e} | "
            f"{r['energy_growth']:+.1e} ({fmt(b['energy_growth'], '.0e')}) | "
            f"{r['min_depth_m']:.2e} | {r['max_speed_m_s']:.3g} ({fmt(b['max_speed_m_s'], '.3g')}) | "
            f"{'yes' if r['stable'] else 'NO'} |")
    return "\n".join(lines)

"""Enet & Grilli (2007), NTHMP landslide benchmark BP3: a 3D rigid slide on a 15 degree slope.

Lab (Enet, F. & Grilli, S.T. 2007, J. Waterway Port Coastal Ocean Eng. 133(6), 442-454; data:
``../shared/data/nthmp_bp03_enet_grilli_2007_3d_rigid_slide_lab``): URI tank 3.6 m wide, plane
slope theta = 15 deg from the still shoreline (x = 0) down to the tank floor; a streamlined
Gaussian "saucer" of length b = 0.395 m, width w = 0.680 m, thickness T = 0.082 m (volume
7.72e-3 m^3), released at t = 0 from seven initial submergences d = 61 ... 189 mm.

Where each number comes from (the benchmark PDF is not in the data folder):
- Gauges, from the GeoClaw set-up of this benchmark, ``rjleveque/geoclaw-group``,
  ``benchmarks/bp03/setrun.py`` at commit 494d08342e467ca24cd3cb5bf9b90bab99471a0c:
  g1 at (x0, 0) directly above the slide's initial middle, g2 at (1.469, 0.350),
  g3 at (1.929, 0), g4 at (1.929, 0.500) m, x from the still shoreline, y from the tank axis.
  (An older version of that file, commit a0019fae5b42b517104c90f7f763ca201d1aaf0d, lists
  gauges at x = 1.83 and (1.2446, 0.635) with run-up points at y = 0.305, 0.61 m: a left-over
  from another set-up, not BP3's four gauges; not used.)
- Slide's initial middle x0 (horizontal, m) per d, from the same repository,
  ``benchmarks/bp03/maketopo.py`` (commit 5c836000b21ecc75732754e331b7b32a0635f7c9):
  x_0 = [0.551, 0.617, 0.696, 0.763, 0.846, 0.877, 1.017] for d = 61, 80, 100, 120, 140, 149,
  189 mm. Corroborated for d = 61 mm by a Thetis set-up of this benchmark (Wei Pan, 2018:
  ``x0 = 0.651 # used by nhwave`` with its shoreline at x = 0.1 m, i.e. 0.551 m).
  GeoClaw's setrun.py/setprob_geo.f instead compute x0 = d / tan(theta) + T' / sin(theta)
  (T' = T + 4 mm rail) = 0.560 m for d = 61 mm, and put both the slide and g1 there. We take
  the table (measured values, two set-ups agree) and keep GeoClaw's rule that g1 sits above
  the slide's middle; the two differ by 9 mm (d = 61) to 21 mm (d = 189), far below a
  wavelength. With the table, the slide's top at its middle is x0 tan(theta) - T / cos(theta)
  = 62.7 mm deep for d = 61 mm (contract geometry).
- Saucer shape zeta = T / (1 - eps) (sech(kb xi) sech(kw eta) - eps), eps = 0.717,
  kb = 2 acosh(1/eps) / b, kw = 2 acosh(1/eps) / w: ``benchmarks/bp03/maketopo.py`` and
  ``dz_module.f90`` (same repository); its volume, integrated here, is 7.726e-3 m^3, the data
  README's 7.72e-3 m^3.
- Tank: 3.6 m wide (data README; GeoClaw's half domain y in [0, 1.8] m with a wall on the axis),
  still water 1.5 m deep at the floor (GeoClaw b4step2_geo.f: bed = max(-x tan(theta), -1.5)),
  slope z = -x tan(theta) through the shoreline (GeoClaw tank.tt1), the floor from x = 5.598 m.
- Motion: s(t) = s0 ln cosh(t / t0) along the slope, (s0, t0) fitted to ``kinematics.txt``
  (residuals under 0.5 mm; the data README): a0 = s0 / t0^2, ut = s0 / t0.
- Gauge series are in mm in the data files (GeoClaw's plotting reads them times 0.001).

The slide (``shape``): by default the lab's saucer itself (``"saucer"``, the scenario
model's shape of that name with the lab's b, w, T and eps; from 2026-12-17). The option
``"semi_ellipse"`` gives the contract's semi-ellipse in x times sqrt(1 - (2 (y - y0) /
width)^2) that stood in for it before, volume matched: the thickness T = 0.082 m kept (the
benchmark's submergence d is that of the slide's top) and the aspect ratio w / b, length and
width shrunk by one factor so the volume (pi^2 / 16) T b' w' equals the saucer's: factor 0.754,
b' = 0.298 m, w' = 0.513 m (centre-line sections along 0.0192 against 0.0204 m^2, across
0.0330 against 0.0351 m^2, RMS extents within 6 %). Why the saucer: it is the lab's shape,
and still water over it stays stiller. The semi-ellipse's square-root edges put the largest
imbalance of the laid still water there, and it grows with resolution (the slide held, no
settling: 1.0 / 1.6 m/s^2 at its downslope edge at spacing 0.04 / 0.02 m; the largest speed
over the slide after 2 s 0.088 / 0.029 m/s), while the saucer meets the slope at a finite angle
(0.50 m/s^2 at 0.04 m; at 0.02 m the largest imbalance is at the shoreline, not over the
slide; 0.053 / 0.013 m/s after 2 s). Measured with /tmp scripts, enet-grilli cut at x = 3 m,
the slide given the motion s = 0. The 4 mm rail under the lab slide is not modelled (GeoClaw
adds it to the thickness).

Simulated: the whole tank width (y in [-1.8, 1.8] m, walls on both sides and at the dry end;
the scenario model asks a 2D slide to lie inside the domain, so the axis cannot be a mirror),
x in [-0.5, 5.5] m: dry slope landward for the run-up, and the tank cut by a wall at 5.5 m,
just before the floor (5.598 m), on the plane slope (1.47 m deep). Why there (figures measured
with the solver of commit eeca964):
- the slope-floor kink makes spurious waves in this solver: water at rest (no slide, 0.0625 m
  spacing, 3.5 s) with the kink in the domain sent a 3-4 mm drop to g3 by 1.3 s and 6-9 mm at
  g1 and g3 by 3 s (top speed 0.21 m/s), against at most 1.7 mm (g1) and 0.8 mm (g3) without
  it (top speed 0.11 m/s, at the shoreline);
- the first wave the slide sends offshore reaches the wall at about 1.9 s and is back at g3
  after about 3.0 s: hence ``duration`` 3.0 s, which holds the lab's first trough and crest at
  every gauge (g4's crest, the last, at 2.37 s);
- our ``open`` side reflects part of a wave too (at 0.04 m, the domain cut at 6.3 m open
  against a wall at 9.5 m: more than 0.2 mm apart from 1.5 s, up to 7 mm by 3.5 s), so it
  would not let the window run longer. GeoClaw's set-up ends at 6.2 m with an outflow boundary.
The slide's middle is at x = 4.13 m by 3 s (d = 61 mm), its front at 4.27 m. The domain,
6.0 x 3.6 m, holds a whole number of the usual spacings (0.02, 0.025, 0.04, 0.0625, 0.08,
0.1 m): tews.setup2d stretches the spacing to fit the domain, and at 0.04 m a 0.3 % stretch of
the lattice (6.7 m in 168 columns) moved the gauge series by up to 4 mm before 1.45 s: the
discretisation error at that spacing, with the slide 7 columns long.
``transfer``: ``tinti`` (the paper's filter, as in watts-c2) by default; ``none`` passes the bed
motion unchanged.
"""
import math

from tews.lattice import CASE_KERNEL_2D

DESCRIPTIONS = {"enet-grilli": "3D rigid slide on a 15 degree slope, lab gauges (Enet & Grilli 2007, NTHMP BP3)"}

SLOPE_DEG = 15.0
EPSILON = 0.717
LENGTH, WIDTH, THICKNESS = 0.395, 0.680, 0.082  # the saucer (lab)
SAUCER_VOLUME = 7.72e-3  # m^3, data README
DEPTH_FLOOR = 1.5  # still water over the tank floor (GeoClaw bp03)
HALF_WIDTH = 1.8  # tank 3.6 m wide
X_MIN, X_MAX = -0.5, 5.5

SUBMERGENCES = (61, 80, 100, 120, 140, 149, 189)  # mm
X0 = dict(zip(SUBMERGENCES, (0.551, 0.617, 0.696, 0.763, 0.846, 0.877, 1.017)))
# (s0 m, t0 s) of s0 ln cosh(t / t0) fitted to kinematics.txt (data README; tests refit them)
MOTION = {61: (2.408, 1.420), 80: (2.223, 1.360), 100: (3.130, 1.620), 120: (3.522, 1.740),
          140: (3.980, 1.870), 149: (3.136, 1.620), 189: (3.207, 1.630)}
GAUGES = {"g2": (1.469, 0.350), "g3": (1.929, 0.0), "g4": (1.929, 0.500)}  # g1 is at (x0, 0)
# gauges recorded per experiment (the g124 files have no g3)
RECORDED = {61: "g1234", 80: "g1234", 100: "g124", 120: "g124", 140: "g1234", 149: "g124",
            189: "g1234"}


def saucer_volume(points: int = 801) -> float:
    """Volume (m^3) of the lab's Gaussian saucer, integrated on a grid (midpoint rule)."""
    c = math.acosh(1.0 / EPSILON)
    kb, kw = 2.0 * c / LENGTH, 2.0 * c / WIDTH
    dx, dy = LENGTH / points, WIDTH / points
    total = 0.0
    for i in range(points):
        sx = 1.0 / math.cosh(kb * (-0.5 * LENGTH + (i + 0.5) * dx))
        for j in range(points):
            z = sx / math.cosh(kw * (-0.5 * WIDTH + (j + 0.5) * dy)) - EPSILON
            if z > 0.0:
                total += z
    return THICKNESS / (1.0 - EPSILON) * total * dx * dy


def matched_footprint(volume: float = SAUCER_VOLUME) -> tuple[float, float]:
    """(length, width) of the contract's slide with thickness T and the saucer's aspect ratio
    whose volume (pi^2 / 16) T b w equals ``volume``."""
    f = math.sqrt(volume / (math.pi ** 2 / 16.0 * THICKNESS * LENGTH * WIDTH))
    return LENGTH * f, WIDTH * f


def kinematics(d: int = 61) -> tuple[float, float]:
    """(a0, ut) of the fitted motion for submergence d (mm)."""
    s0, t0 = MOTION[d]
    return s0 / t0 ** 2, s0 / t0


def gauge_positions(d: int = 61) -> dict:
    """{name: (x, y)} of the gauges recorded for submergence d (mm)."""
    pos = {"g1": (X0[d], 0.0), **GAUGES}
    return {g: pos[g] for g in ("g1", "g2", "g3", "g4") if g[1] in RECORDED[d][1:]}


def scenario(name: str, d: int = 61, spacing: float = 0.02, duration: float = 3.0,
             x_max: float = X_MAX, end: str = "wall", transfer: str = "tinti",
             gauge_dt: float = 0.01, shape: str = "saucer", **numerics) -> dict:
    """The d (mm) experiment; ``x_max`` and ``end`` (``wall`` or ``open``) cut the tank
    elsewhere (tests), ``shape`` ``saucer`` (the lab's) or ``semi_ellipse`` (volume matched),
    the rest as in the module doc."""
    if d not in X0:
        raise ValueError(f"d = {d!r} mm: the experiments are d = {', '.join(map(str, SUBMERGENCES))}")
    a0, ut = kinematics(d)
    if shape == "saucer":
        slide = {"shape": "saucer", "length": LENGTH, "width": WIDTH, "epsilon": EPSILON}
    elif shape == "semi_ellipse":
        length, width = matched_footprint()
        slide = {"shape": "semi_ellipse", "length": round(length, 4), "width": round(width, 4)}
    else:
        raise ValueError(f"shape must be 'saucer' or 'semi_ellipse', not {shape!r}")
    # no settling: the damped still water over the slide finds no equilibrium (measured at
    # spacing 0.04: 0.05 m/s left after 3000 steps with the former centred-difference slide
    # force, 0.017 m/s with the smoothed slide, quintic 1.3 or 1.25; the cause over the slide
    # is not found), and wendland 1.3's square lattice is unstable besides (README, "Still
    # water in 2D"); a run would pay 3000 steps and start from the laid state anyway
    kernel, h_factor = CASE_KERNEL_2D  # a stable square lattice (tews.lattice)
    num = {"spacing": spacing, "kernel": kernel, "h_factor": h_factor, "dt": None, "cfl": 0.25,
           "gradient_correction": False, "settle": False}
    num.update(numerics)
    return {
        "name": name,
        "dim": 2,
        "domain": {"x": [X_MIN, x_max], "y": [-HALF_WIDTH, HALF_WIDTH]},
        "bed": {"kind": "slope", "x0": 0.0, "z0": 0.0, "slope_deg": SLOPE_DEG, "z_min": -DEPTH_FLOOR},
        "water": {"level": 0.0},
        "walls": {"x_min": "wall", "x_max": end, "y_min": "wall", "y_max": "wall"},
        "landslides": [{**slide, "thickness": THICKNESS, "x0": X0[d], "y0": 0.0,
                        "slope_deg": SLOPE_DEG, "a0": round(a0, 4), "ut": round(ut, 4),
                        "transfer": transfer}],
        "physics": {"gravity": 9.81, "manning": 0.0, "viscosity": {"alpha": 0.05, "epsilon": 0.01}},
        "numerics": num,
        "duration": duration,
        "outputs": {"gauges": [{"name": g, "x": x, "y": y} for g, (x, y) in gauge_positions(d).items()],
                    "gauge_dt": gauge_dt,
                    "transects": [{"name": "axis", "x": [0.4, X_MIN], "y": [0.0, 0.0]}]},
    }

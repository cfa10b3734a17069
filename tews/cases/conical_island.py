"""Solitary wave on a conical island (NTHMP BP6; Briggs et al. 1995), lab case B by default.

Island (BP6 description, tews.validation.references.CONICAL_ISLAND): a truncated cone centred at
(12.96, 13.80) m, 7.2 m across at the toe, 2.2 m at the crest, 0.625 m high (1:4 face), in
0.32 m of water; the bed is a ``grid`` (0.05 m nodes, bilinear) over the island, flat beyond.

Set-up, and why:

1. Half the basin, y <= 13.80 m, with a reflecting wall through the island's centre as the
   symmetry plane (the lab basin is 28.2 m wide with the island 13.8 m from one side, 14.4 m
   from the other: nearly symmetric). Run-up at an angle theta of the other half is compared at
   its mirror angle 180 - theta, gauges g1 and g2 (y = 16.05, 14.55) at their mirror points
   (y = 11.55, 13.05, where g4 and g3 are). The half basin ends at ``y_min`` = 7.0 m, 3.2 m
   beyond the toe, with an ``open`` side (the incident wave runs along it; waves scattered by
   the island leave). Measured at spacing 0.1 m against the half basin to the lab's side wall
   (y_min = 0, a wall): every run-up within 0.05 cm, gauges g1-g16 within 0.2 mm, g22 within
   1.1 mm, for half the particles. y_min <= 0 gives the wall at y = 0.
2. The paddle is replaced by a solitary wave in the initial condition, ``incident``:

   - ``"measured"`` (default): the wave recorded at the incident gauges g1-g4 of the case (mean
     of the four records, a least-squares fit H sech^2(K (t - t0)) + offset over t0 - 2 s to
     t0 + 0.8 s, tews.validation.cases2d.conical_island_incident_fit; the constants below,
     checked against the data by a test): case B H/d = 0.0878 over a +1.2 mm gauge offset,
     and 8 % narrower in time than the Boussinesq profile of that height. Its spatial shape is
     eta = H sech^2(kappa (x - x0)), kappa = K / c, c = sqrt(g (d + H)) (the crest speed).
   - ``"documented"``: the BP6 description's heights (A 0.045, B 0.096, C 0.181) with the
     Boussinesq width k = sqrt(3 H / (4 d^3)). For case B this is 9 % above the wave in the
     case's own gauge records (cases A and C agree with theirs to 2 %), and the simulated
     crest at g1-g4 comes out 8.6 % above the lab's (spacing 0.07 m).

   The velocity is the NSWE simple wave moving in +x, u = 2 (sqrt(g (d + eta)) - sqrt(g d))
   (Riemann invariant u - 2 sqrt(g d) constant), so the model's equations carry the whole wave
   forward (``velocity="boussinesq"``, u = c eta / (d + eta), is 2 % lower at the crest and
   sheds a small backward wave in NSWE). The crest starts at x0 = x_toe - arccosh(10) / kappa
   (5.90 m in case B), where the front is 1 % of H at the island's toe (x = 9.36 m): no water
   is raised over the island at t = 0, and the way to the island is short. That matters: the
   nonlinear shallow-water wave steepens on its way (no dispersion to balance it, as the lab's
   solitary wave has) and a steeper wave runs higher up the 1:4 face. Measured (spacing 0.07
   m): starting the crest at x = 3 m instead raised the wave-facing run-up at 337.5 deg from
   7.52 to 8.54 cm and the mean run-up error from 20 % to 30 %.
3. Manning friction n = 0.01 s/m^(1/3) (``manning``): the paper's value, and the one the peer
   NSWE set-ups of this benchmark use (SWALS, its FUNWAVE-TVD reference). Without it, one
   column a few mm deep ran ~17 cm ahead of the water around the island's side and set the
   run-up at 75 deg to 5.5 cm (lab 3.4 cm; spacing 0.07 m); with it, 3.3 cm.
4. Time is not the lab's: t_lab = t + the shift that puts the simulated crest at g1-g4 on the
   lab's (27.85 s in case B; tews.validation.cases2d.conical_island_gauge_metrics).

Domain x in [x_min, 20] m: x_min = 0 (the paddle) unless the wave's tail needs more room, a
wall there, open at x = 20 m. Outputs: the lab's gauges every 0.04 s (the lab's rate) and run-up
along 24 radial transects at the lab's angles (mirrored into the half basin), from the toe
(r = 3.6 m) to the crest (r = 1.1 m): the elevation z_b + d of the transect's most landward wet
column (tews.simulation2d.TransectWriter), the lab's "maximum vertical run-up" (the elevation
above still water of the highest point the water reached on the transect). A ``y_min`` strip
keeps only the gauges and transects inside it.
"""
import math

import numpy as np

from tews.lattice import CASE_KERNEL_2D

DESCRIPTIONS = {"conical-island": "solitary wave on a conical island (NTHMP BP6, Briggs et al. 1995), half basin, run-up"}
XC, YC, D = 12.96, 13.80, 0.32
G = 9.81
R_TOE, R_CREST, HEIGHT = 3.6, 1.1, 0.625
X_TOE = XC - R_TOE  # 9.36 m, the toe on the wave-facing side
H_OVER_D = {"A": 0.045, "B": 0.096, "C": 0.181}  # the BP6 description's "measured" H/d
# fitted to the mean of the case's g1-g4 records (tews.validation.cases2d.conical_island_incident_fit):
# H/d, K [1/s], crest time at the gauges [s] (lab clock), gauge offset [m]
INCIDENT_FIT = {"A": (0.0442, 1.124, 28.848, 0.0010), "B": (0.0878, 1.601, 28.301, 0.0012),
                "C": (0.1794, 2.303, 27.772, 0.0024)}
GAUGE_X14 = {"A": 5.76, "B": 6.82, "C": 7.56}  # x of g1-g4 (BP6 PDF table 1)
Y_MIN = 7.0  # the half basin's side (open): 3.2 m beyond the island's toe, see the docstring
MANNING = 0.01  # s/m^(1/3), the lab's smooth floor (see the docstring)
ANGLES = (0.0, 22.5, 45.0, 67.5, 75.0, 80.0, 85.0, 87.5, 90.0, 92.5, 95.0, 100.0, 105.0, 112.5,
          135.0, 157.5, 180.0, 202.5, 225.0, 247.5, 270.0, 292.5, 315.0, 337.5)  # the lab's


def island_bed(x, y):
    r = np.hypot(np.asarray(x) - XC, np.asarray(y) - YC)
    return -D + np.clip((R_TOE - r) / 4.0, 0.0, HEIGHT)


def half_angle(theta: float) -> float:
    """The angle in the simulated half (y <= 13.8: theta in [270, 360) or [0, 90]) that mirrors
    theta across the symmetry plane."""
    th = theta % 360.0
    if th <= 90.0 or th >= 270.0:
        return th
    return (180.0 - th) % 360.0


def transect(theta: float):
    """(x, y) of the toe and crest points at angle theta (0: -y side, 90: lee, +x)."""
    s, c = math.sin(math.radians(theta)), -math.cos(math.radians(theta))
    return ([round(XC + R_TOE * s, 6), round(XC + R_CREST * s, 6)],
            [round(min(YC + R_TOE * c, YC), 6), round(min(YC + R_CREST * c, YC), 6)])


def incident_wave(case: str = "B", incident: str = "measured") -> dict:
    """Height H [m], spatial rate kappa [1/m] (eta = H sech^2(kappa (x - x0))), crest speed c."""
    case = case.upper()
    if incident == "measured":
        h_over_d, k_t = INCIDENT_FIT[case][:2]
        H = h_over_d * D
        c = math.sqrt(G * (D + H))
        kappa = k_t / c
    elif incident == "documented":
        H = H_OVER_D[case] * D
        c = math.sqrt(G * (D + H))
        kappa = math.sqrt(3 * H / (4 * D ** 3))
    else:
        raise ValueError(f"incident must be 'measured' or 'documented', not {incident!r}")
    return {"H": H, "kappa": kappa, "c": c, "H_over_d": H / D}


def default_x0(kappa: float) -> float:
    """Crest position at which the front is 1 % of H at the island's toe."""
    return X_TOE - math.acosh(10.0) / kappa


def gauges(case: str = "B") -> list[dict]:
    """The lab gauges in the half basin (g1, g2 at their mirror points)."""
    x14 = GAUGE_X14[case.upper()]
    out = [{"name": f"g{k + 1}", "x": x14, "y": round(min(y, 2 * YC - y), 6)}
           for k, y in enumerate((16.05, 14.55, 13.05, 11.55))]
    out += [{"name": "g6", "x": 9.36, "y": 13.80}, {"name": "g9", "x": 10.36, "y": 13.80},
            {"name": "g16", "x": 12.96, "y": 11.22}, {"name": "g22", "x": 15.56, "y": 13.80}]
    return out


def scenario(name: str, spacing: float = 0.05, case: str = "B", duration: float = 10.0,
             incident: str = "measured", x0: float | None = None, y_min: float = Y_MIN,
             x_max: float = 20.0, manning: float = MANNING, velocity: str = "nswe",
             viscosity: float = 0.1, **numerics) -> dict:
    case = case.upper()
    wave = incident_wave(case, incident)
    H, kappa, c = wave["H"], wave["kappa"], wave["c"]
    if x0 is None:
        x0 = default_x0(kappa)
    x_min = min(0.0, math.floor(10 * (x0 - 5.0 / kappa)) / 10)  # tail below 2e-4 H at the wall
    gxn = np.round(np.arange(9.2, 16.8 + 1e-9, 0.05), 6)
    gyn = np.round(np.arange(10.0, YC + 1e-9, 0.05), 6)
    if gyn[-1] < YC:
        gyn = np.append(gyn, YC)
    GX, GY = np.meshgrid(gxn, gyn)
    x_end = min(X_TOE, x0 + 5.0 / kappa)
    wx = np.round(np.linspace(x_min, x_end, int(round((x_end - x_min) / 0.02)) + 1), 6)
    eta = H / np.cosh(kappa * (wx - x0)) ** 2
    if velocity == "nswe":
        u = 2.0 * (np.sqrt(G * (D + eta)) - math.sqrt(G * D))
    elif velocity == "boussinesq":
        u = c * eta / (D + eta)
    else:
        raise ValueError(f"velocity must be 'nswe' or 'boussinesq', not {velocity!r}")
    rows = lambda a: [a.round(9).tolist(), a.round(9).tolist()]  # noqa: E731
    transects = []
    for th in sorted({half_angle(a) for a in ANGLES}):
        tx, ty = transect(th)
        if min(ty) >= y_min:  # a narrow strip (tests) keeps the transects inside it
            transects.append({"name": f"a{th:g}", "x": tx, "y": ty})
    kernel, h_factor = CASE_KERNEL_2D  # a stable square lattice (tews.lattice)
    num = {"spacing": spacing, "kernel": kernel, "h_factor": h_factor, "cfl": 0.25,
           "gradient_correction": False}
    num.update(numerics)
    physics = {"viscosity": {"alpha": viscosity, "epsilon": 0.01}}
    if manning:
        physics["manning"] = manning
    return {
        "name": name,
        "dim": 2,
        "domain": {"x": [x_min, x_max], "y": [y_min, YC]},
        "bed": {"kind": "grid", "x": gxn.tolist(), "y": gyn.tolist(),
                "z": island_bed(GX, GY).round(9).tolist()},
        "water": {"level": 0.0, "initial": {"x": wx.tolist(), "y": [y_min, YC], "eta": rows(eta),
                                            "u": rows(u), "v": rows(np.zeros_like(u))}},
        "walls": {"x_min": "wall", "x_max": "open", "y_min": "wall" if y_min <= 0.0 else "open",
                  "y_max": "wall"},
        "physics": physics,
        "numerics": num,
        "duration": duration,
        "outputs": {"gauges": [g for g in gauges(case) if g["y"] >= y_min], "gauge_dt": 0.04,
                    "transects": transects},
    }

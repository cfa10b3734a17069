"""Thacker (1981) 2D: a planar surface rotating in a paraboloid bowl, wet/dry all around.

SWASHES (Delestre et al. 2013, sec. 4.2.2) parameters: domain [0, 4]^2 m, bowl
z_b = -h0 (1 - r^2 / a^2), r = distance from (2, 2), h0 = 0.1 m, a = 1 m, eta = 0.5,
omega = sqrt(2 g h0) / a, period T = 2 pi / omega = 4.486 s. Exact solution (X, Y from the
centre):

    zeta(X, Y, t) = (eta h0 / a^2) (2 X cos(omega t) + 2 Y sin(omega t) - eta)
    u = -eta omega sin(omega t),  v = eta omega cos(omega t)

wherever zeta > z_b: the wet region is the disc of radius a centred at eta (cos, sin) omega t.
The bowl is a ``grid`` bed (bilinear, 0.04 m nodes: 4e-5 m from the paraboloid) and the initial
tilted surface and velocity come through ``water.initial`` (bilinear, exact for a plane).
See tews.validation.references-style helpers ``thacker_2d_surface`` and ``thacker_2d_centre``.
"""
import math

import numpy as np

from tews.lattice import CASE_KERNEL_2D

DESCRIPTIONS = {"thacker-2d": "planar surface rotating in a paraboloid (Thacker 1981, SWASHES 4.2.2), 2 periods"}
H0, A, ETA, L, G = 0.1, 1.0, 0.5, 4.0, 9.81
XC = YC = 2.0


def omega(g: float = G) -> float:
    return math.sqrt(2.0 * g * H0) / A


def period(g: float = G) -> float:
    return 2.0 * math.pi / omega(g)


def surface(x, y, t, g: float = G):
    """Exact free surface zeta (m) at (x, y, t) (meaningful where it is above the bed)."""
    w = omega(g)
    X, Y = np.asarray(x) - XC, np.asarray(y) - YC
    return ETA * H0 / A**2 * (2 * X * math.cos(w * t) + 2 * Y * math.sin(w * t) - ETA)


def bed(x, y):
    r2 = (np.asarray(x) - XC) ** 2 + (np.asarray(y) - YC) ** 2
    return -H0 * (1.0 - r2 / A**2)


def wet_centre(t, g: float = G):
    w = omega(g)
    return XC + ETA * math.cos(w * t), YC + ETA * math.sin(w * t)


def amplitude() -> float:
    """Surface amplitude used for the error bound: 2 eta h0 / a, the oscillation of zeta at
    distance a (the wet disc's radius) from the centre."""
    return 2.0 * ETA * H0 / A


def scenario(name: str, spacing: float = 0.05, periods: float = 2.0, grid: float = 0.04,
             **numerics) -> dict:
    nodes = np.round(np.linspace(0.0, L, int(round(L / grid)) + 1), 6)
    gx, gy = np.meshgrid(nodes, nodes)
    w = omega()
    kernel, h_factor = CASE_KERNEL_2D  # a stable square lattice (tews.lattice)
    num = {"spacing": spacing, "kernel": kernel, "h_factor": h_factor, "cfl": 0.25,
           "gradient_correction": False}
    num.update(numerics)
    return {
        "name": name,
        "dim": 2,
        "domain": {"x": [0.0, L], "y": [0.0, L]},
        "bed": {"kind": "grid", "x": nodes.tolist(), "y": nodes.tolist(),
                "z": bed(gx, gy).round(9).tolist()},
        "water": {"level": -1.0, "initial": {
            "x": nodes.tolist(), "y": nodes.tolist(),
            "eta": surface(gx, gy, 0.0).round(9).tolist(),
            "u": np.zeros_like(gx).tolist(),
            "v": np.full_like(gx, ETA * w).round(9).tolist()}},
        "walls": {"x_min": "wall", "x_max": "wall", "y_min": "wall", "y_max": "wall"},
        "physics": {"viscosity": {"alpha": 0.05, "epsilon": 0.01}},
        "numerics": num,
        "duration": round(periods * period(), 6),
        "outputs": {"gauges": [{"name": "C", "x": XC, "y": YC}], "gauge_dt": 0.05,
                    "snapshots_at": [round(periods * period(), 6)]},
    }

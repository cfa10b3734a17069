"""Cylindrical (radial) dam break on a dry bed: depth 1 m, radius 0.5 m (Rodriguez-Paz & Bonet
2005; the PySPH SWE-SPH example ``cyl_dam``), compared at t = 0.1, 0.2, 0.3 s with their depth
profile through the centre (``../shared/data/pysph_swe_sph_reference_solutions``).

The circular column comes through ``water.initial`` on a 0.01 m grid (1 m inside r <= 0.5 m, 0
outside, bilinear between nodes), the bed is flat and dry elsewhere; the domain [-2.5, 2.5]^2
keeps the front (2 sqrt(g) t + 0.5 = 2.4 m at 0.3 s) off the walls.
"""
import numpy as np

from tews.lattice import CASE_KERNEL_2D

DESCRIPTIONS = {"radial-dam-break": "cylindrical dam break on a dry bed, 1 m deep, r = 0.5 m (Rodriguez-Paz & Bonet 2005)"}
DEPTH, RADIUS, HALF = 1.0, 0.5, 2.5
TIMES = (0.1, 0.2, 0.3)


def scenario(name: str, spacing: float = 0.02, duration: float = 0.3,
             kernel: str = CASE_KERNEL_2D[0], h_factor: float = CASE_KERNEL_2D[1],
             viscosity: float = 0.5, grid: float = 0.01, **numerics) -> dict:
    m = int(round(2 * 0.6 / grid)) + 1
    nodes = np.round(np.linspace(-0.6, 0.6, m), 6)
    gx, gy = np.meshgrid(nodes, nodes)
    eta = np.where(np.hypot(gx, gy) <= RADIUS + 1e-9, DEPTH, 0.0)
    num = {"spacing": spacing, "kernel": kernel, "h_factor": h_factor, "cfl": 0.25,
           "gradient_correction": False}
    num.update(numerics)
    return {
        "name": name,
        "dim": 2,
        "domain": {"x": [-HALF, HALF], "y": [-HALF, HALF]},
        "bed": {"kind": "flat", "z": 0.0},
        "water": {"level": 0.0, "initial": {"x": nodes.tolist(), "y": nodes.tolist(),
                                            "eta": eta.tolist()}},
        "walls": {"x_min": "wall", "x_max": "wall", "y_min": "wall", "y_max": "wall"},
        "physics": {"viscosity": {"alpha": viscosity, "epsilon": 0.01}},
        "numerics": num,
        "duration": duration,
        "outputs": {"gauges": [{"name": "centre", "x": 0.0, "y": 0.0}], "gauge_dt": 0.01,
                    "snapshots_at": [t for t in TIMES if t <= duration + 1e-12]},
    }

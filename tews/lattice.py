"""Still water on the square lattice (2D): where it stays still, and what the built-in cases use.

Pure Python (no Numba, no NumPy): the case definitions read it without loading the 2D solver.
docs/scenario.md, "Still water on the square lattice", tells the whole story.
"""
from __future__ import annotations

# The h_factor windows (closed, per kernel) in which the square lattice of still water on a flat
# bed is linearly stable: no growing mode. From the linear stability of the solver's discrete
# equations on the infinite lattice (depth summation with h = h_const d^(-1/2), grad-h factor,
# variational pressure force; no viscosity) on a 0.01 grid of h_factor. The solver, on a walled
# 80 x 20 basin seeded with the basin's fastest mode, stays still at every end (28 of 28) and
# grows at 15 of the 28 values 0.01 outside; at the other 13 the basin holds no growing mode or
# only one with r <= 0.012, which the viscosity holds (benchmarks/results/lattice_stability.md).
# The true edge lies within 0.01 outside each end. Between windows the fastest mode grows at
# sigma = r sqrt(g d) / spacing, r from under 0.01 just outside a window to 0.85 (Monaghan
# viscosity at the default alpha 0.05 slows the slowest, by up to half next to a window's
# ends). Produced 2026-12-17 by
# `.venv/bin/python benchmarks/lattice_stability.py --roundoff`.
SQUARE_LATTICE_STABLE = {
    "quintic": ((0.85, 0.94), (1.20, 1.31)),
    "cubic": ((0.82, 0.94), (1.20, 1.22)),
    "wendland": ((0.90, 1.02), (1.38, 1.39), (1.98, 2.01), (2.43, 2.48)),
    "johnson": ((1.12, 1.25), (1.59, 1.65), (1.81, 1.82), (2.24, 2.28), (2.55, 2.59),
                (2.70, 2.73)),
}


# Inside the widest window of each kernel, near its centre (0.05-0.06 from both ends): what the
# built-in 2D cases use, so that their still water stays still. Decided 2026-12-17 from
# benchmarks/results/kernel_choice.md (the cases at their validation spacings with each choice):
# - dam-break-structure keeps the paper's Johnson kernel, at 1.18 (was 1.3, unstable);
# - thacker-2d, radial-dam-break, conical-island and enet-grilli use the quintic, the solver's
#   default and the 1D cases' kernel, at 1.25 (they had wendland 1.3, unstable). Against the
#   exact and reference solutions it is as accurate as wendland 1.3 was (thacker-2d 1.8 % of
#   the amplitude against 1.4 %, the radial dam break 1.8 / 1.3 / 1.0 % against 1.5 / 1.4 /
#   1.0 %), and wendland 0.96, the cheap stable choice, is less so (1.9 %; 3.0 / 2.4 / 1.4 %).
#   On the conical island it gets the run-up on the island's lee (90 deg, where the wrapped
#   wave meets itself, the lab's highest) within 4 %, where both wendland choices are 30-36 %
#   low; all three are 15-28 % high on the side facing the wave (270 deg). It costs 1.7-1.9x
#   wendland 1.3's loop time (2.0-2.2x its CPU time).
# The lab comparisons moved with the choice and were seen before it was made (README,
# "Kernel and lattice"): they are not what it rests on.
CASE_KERNEL_2D = ("quintic", 1.25)
CASE_H_FACTOR = {"quintic": 1.25, "johnson": 1.18, "wendland": 0.96, "cubic": 0.88}


# Still water round a structure's convex corner (2D boxes, tews.boundaries.structures.
# corner_viscosity_factors): the mirror images are not reciprocal there, and for the quintic in
# its upper window the water is slowly unstable (1e-4 m/s of noise round a pier, flat bed 0.2 m
# deep, spacing 0.025 m, bulk alpha 0.05: 0.0073 m/s at 5 s for h_factor 1.3, 0.015 m/s at
# 10 s and 423 structure reflections by 15 s for 1.25). Measured stable without help (the same
# noise decays to 4.3-5.7e-5 m/s at 15 s): Johnson 1.18, Wendland 0.96, cubic 0.88, quintic 0.9
# (session 16). Where unstable, the viscosity's alpha is raised to CORNER_ALPHA round the
# corners by default (physics.viscosity.corner_alpha: 1.0 left a slow regrowth after 13 s).
CORNER_ALPHA = 2.0


def convex_corners_need_viscosity(kernel: str, h_factor: float) -> bool:
    """Whether still water round a convex corner is unstable for (kernel, h_factor) without the
    raised viscosity (CORNER_ALPHA's comment: measured for the quintic from 1.25 up; other
    kernels at their stable windows' centres and the quintic at 0.9 are stable). An h_factor
    not measured counts as needing it when it is the quintic's at 1.2 or more."""
    return kernel == "quintic" and h_factor >= 1.2 - 1e-9


def square_lattice_stable(kernel: str, h_factor: float) -> bool:
    """Whether still water on the square lattice stays still for this kernel and h_factor
    (inside a window of ``SQUARE_LATTICE_STABLE``; a value between two measured h_factors
    counts as unstable)."""
    return any(lo - 1e-9 <= h_factor <= hi + 1e-9 for lo, hi in SQUARE_LATTICE_STABLE[kernel])

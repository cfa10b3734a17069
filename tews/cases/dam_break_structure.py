"""Dam break on a tall square column (Yeh & Petroff; Gomez-Gesteira & Dalrymple 2004): the paper's
case b (sph-nswe.md "Dam break on a tall structure").

Tank 1.60 x 0.61 m, walls on all four sides. Water 0.40 x 0.61 m, 0.30 m deep behind the gate
at x = 0.4 m, a wet bed of 0.01 m beyond it. Column 0.12 x 0.12 m, its upstream face 0.5 m
past the gate (x = 0.90-1.02 m), 0.24 m from the nearer side wall (y = 0.24-0.36 m; 0.25 m
from the other). The Johnson kernel, the paper's; CFL steps (the paper's fixed 0.01 s is above
the stability limit of this resolution). Output: the force on the column and the velocity at the
probe of Raad & Bidoae (x = 0.814 m on the tank centreline y = 0.305 m). The whole column is
released at t = 0 (no gate): the time origin against the lab data is in
tews.validation.cases2d (the lab's bore is 0.1 s behind Stoker's).

Artificial viscosity alpha = 0.5 (Monaghan 1992's usual value for shocks; the paper's 0.05 is
for smooth waves), the choice of the 1D dam breaks (tews.cases.dambreak): the flow that hits the
column is a bore, Stoker's (1957) for 0.30 m / 0.01 m (middle state d_m = 0.0804 m,
u_m = 1.654 m/s, bore speed S = 1.889 m/s; tews.validation.references.stoker_middle_state).
Measured on that bore alone (this tank without the column, 0.2 m wide, equal volumes, t = 0.25 s):
middle depth 0.0879 / 0.0869 m at spacing 0.01 / 0.005 m with alpha 0.05 (9 % and 8 % too
deep: no convergence), 0.0829 / 0.0796 m with alpha 0.5. With alpha 0.05 the force on the
column has no impact peak: its maximum is that of an oscillating plateau, at 0.54, 0.57, 0.51,
0.43, 0.53 s (lab clock) for spacings 0.04, 0.02, 0.01, 0.0075, 0.005 m (32.8, 42.6, 36.7,
31.5, 28.8 N; at eeca964); with 0.5 it is an impact peak at 0.49, 0.44, 0.45, 0.46, 0.44 s
(34.1, 45.6, 42.4, 34.6, 32.5 N). Chosen on Stoker's exact solution, not on the force data.

Two particle layouts (``volumes``), and what each does to the bore (measured, alpha 0.5):

- ``"equal"`` (the default, the paper's "particles of constant volume"): at spacing 0.01 m
  about 2440 particles in the column of water and 242 on the wet bed (the paper's ~2624). The
  bed's particles carry the same volume in 0.01 m of water, so their lattice is sqrt(30) = 5.5
  times coarser (0.055 m at spacing 0.01, h about 0.07 m). Particles of the deep water run
  through the gaps between the rows of that sparse lattice ahead of the bore, at about
  2.6 m/s (Ritter's dry-bed front would run at 3.4 m/s): at t = 0.2 s the leaders are 0.12 m
  ahead of Stoker's bore at spacing 0.01 and 0.13 m at 0.005. This does not shrink with the
  spacing (the two lattices keep their ratio), so the bore reaches the column smeared over
  about 0.1 s: the force starts at 0.17-0.19 s instead of Stoker's 0.265 s and its impact peak
  comes about 0.05 s late and lower (42.4, 34.6, 32.5 N at spacings 0.01, 0.0075, 0.005 m).
- ``"variable"``: one lattice for all the water, the bed's particles with 1/30 of the volume.
  No gaps: the force rises at Stoker's arrival (half the measured peak reached at 0.271-0.282 s
  for spacings 0.04-0.01 m, Stoker 0.265 s) and peaks at the measured time (0.40-0.42 s with
  the lab's 0.1 s delay; data 0.396 s), but at 55, 54, 49, 47 N for spacings 0.04, 0.02, 0.015,
  0.01 m: a converged shallow-water impact is about 40 % above the 3D lab's 33 N (so is its
  quasi-steady force, 27 N against 19 N). It costs about 20 times more (the bed's compressed
  particles have a 4 times smaller h, so 4-5 times more steps, and 3.6 times the particles):
  the default stays the paper's layout.

The kernel's h_factor is 1.18, inside Johnson's stable window of the square lattice
(tews.lattice; docs/scenario.md): until 2026-12-17 it was 1.3, where still water does not stay
still, and the figures above were measured at 1.3. At 1.18, equal volumes
(benchmarks/results/kernel_choice.md): impact peak 39.9, 38.0, 32.1 N at 0.54, 0.46, 0.46 s
(lab clock) for spacings 0.02, 0.01, 0.0075 m, force RMS over 0-2 s 23.5, 19.3, 18.3 % of the
measured peak (at 1.3: 45.6, 42.4, 34.6 N; 23.3, 21.6, 20.3 %).

Since session 12 the column holds the water with mirror images, and since session 13 the bed's
lattice is fitted to the column's faces (tews.setup2d: at spacing 0.01 the bed's cells are
0.0527-0.06 x 0.05-0.06 m instead of 0.0552 x 0.0555 m, so its volumes differ by -12 to +20 %
from the column of water's). Before the fit the column's faces stood 0.51 bed spacings off the
bed's lattice and the bed's still water beside it moved at 0.084 m/s within 0.5 s (the bed on
its own, no reservoir; 0.0094 m/s fitted), 27 % of its wave speed, before the bore came. Also
since session 13 the force counts each column's full mass rho V S (S = 1.058 for this kernel;
tews.simulation2d.column_mass_per_volume), so it is about 6 % above the figures quoted above,
and a dry face of the column takes no share of its images.
The validation's figures since: docs/validation.md and README.md.
"""
from tews.lattice import CASE_H_FACTOR

DESCRIPTIONS = {"dam-break-structure": "dam break on a tall square column (Yeh & Petroff; paper case b), force on the column"}
LENGTH, WIDTH = 1.60, 0.61
GATE, DEPTH, WET_BED = 0.40, 0.30, 0.01
COLUMN_X, COLUMN_Y = (0.90, 1.02), (0.24, 0.36)
PROBE = (0.814, 0.305)


def scenario(name: str, spacing: float = 0.01, duration: float = 2.0, kernel: str = "johnson",
             h_factor: float = CASE_H_FACTOR["johnson"], cfl: float = 0.25, viscosity: float = 0.5,
             gauge_dt: float = 0.01, volumes: str = "equal", **numerics) -> dict:
    return {
        "name": name,
        "dim": 2,
        "domain": {"x": [0.0, LENGTH], "y": [0.0, WIDTH]},
        "bed": {"kind": "flat", "z": 0.0},
        "water": {"level": WET_BED, "regions": [{"x": [0.0, GATE], "y": [0.0, WIDTH], "level": DEPTH}]},
        "walls": {"x_min": "wall", "x_max": "wall", "y_min": "wall", "y_max": "wall"},
        "structures": [{"name": "column", "kind": "box", "x": list(COLUMN_X), "y": list(COLUMN_Y)}],
        "physics": {"gravity": 9.81, "manning": 0.0, "viscosity": {"alpha": viscosity, "epsilon": 0.01}},
        "numerics": {"spacing": spacing, "kernel": kernel, "h_factor": h_factor, "dt": None,
                     "cfl": cfl, "gradient_correction": False, "volumes": volumes, **numerics},
        "duration": duration,
        "outputs": {"gauges": [{"name": "probe", "x": PROBE[0], "y": PROBE[1]}],
                    "gauge_dt": gauge_dt, "snapshots_at": [t for t in (0.0, 0.44, 0.68, 1.44) if t <= duration]},
    }

"""A settled 2D shoreline: is it a stable equilibrium? The linearised edge, by kernel and slope.

    .venv/bin/python benchmarks/shoreline_stability.py [--out DIR] [--seeded]

Found in session 16 (docs/validation.md, "A settled shoreline nudged by noise"): a plane beach
with its shoreline settles exactly (FIRE, 2.5e-10 m/s), then round-off alone grows along-shore
currents at the last wet rows to 0.17 m/s within 20 s (quintic 1.3, spacing 0.025 m, 6
degrees). This script measures why, fast: the equilibrium's stiffness.

The scene: a plane beach (``slope_deg``, bed 0.15 m above the level at x = 0, falling seaward)
in a channel four columns wide, walls all round, still water at level 0, viscosity off,
Newton tolerance 1e-13, settled by tews.simulation2d.settle_2d. The stiffness matrix
K = d a / d x of the particles within ``band`` of the shoreline (positions x and y; the others
held) by central differences of tews.simulation2d.accelerations (step 1e-7 m). Small motions
obey x'' = K x: an eigenvalue lambda > 0 is a mode growing as exp(sqrt(lambda) t) (a saddle:
static, not an oscillation), a complex one grows at Re sqrt(lambda). Reported per variant:
the largest such rate (1/s), its mode's share of x-motion (0: along-shore) and where it sits
(the row of its largest amplitude, counted from the shoreline), and how far K is from
symmetric (max |K - K^T| / max |K|: a conservative force field has K symmetric).

With ``--seeded`` each variant is also run (default viscosity) from the settled state with
every column nudged by 1e-4 m/s a component (seed 1), wide 0.25 m: the largest speed at 5 s
(in deep still water such noise decays, tests/tews/test_2d_dam_break.py).

Measured (session 16, EPYC): benchmarks/results/shoreline_stability.md.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

VARIANTS = [  # (label, kernel, h_factor, slope_deg, spacing)
    ("quintic 1.3 (default)", "quintic", 1.3, 6.0, 0.025),
    ("quintic 1.25 (the cases')", "quintic", 1.25, 6.0, 0.025),
    ("quintic 0.9", "quintic", 0.9, 6.0, 0.025),
    ("johnson 1.18", "johnson", 1.18, 6.0, 0.025),
    ("wendland 0.96", "wendland", 0.96, 6.0, 0.025),
    ("cubic 0.88", "cubic", 0.88, 6.0, 0.025),
    ("quintic 1.3, 12 degrees", "quintic", 1.3, 12.0, 0.025),
    ("quintic 1.3, spacing 0.0125 m", "quintic", 1.3, 6.0, 0.0125),
]


def beach(kernel: str, h_factor: float, slope_deg: float, spacing: float, width: float,
          viscosity: bool) -> dict:
    """The scene of the module doc."""
    shoreline = 0.15 / np.tan(np.radians(slope_deg))
    return {"name": "shoreline", "dim": 2, "domain": {"x": [0.0, shoreline + 1.0],
                                                      "y": [0.0, width]},
            "bed": {"kind": "slope", "x0": 0.0, "z0": 0.15, "slope_deg": slope_deg,
                    "z_min": -0.3},
            "water": {"level": 0.0},
            "physics": {} if viscosity else {"viscosity": None},
            "numerics": {"spacing": spacing, "kernel": kernel, "h_factor": h_factor,
                         "newton_tolerance": 1e-13, "newton_max_iterations": 60},
            "duration": 5.0, "outputs": {}}


def stiffness(label, kernel, h_factor, slope_deg, spacing, band=0.3, step=1e-7) -> dict:
    """The linearised edge of one variant (module doc)."""
    from tews import simulation2d as s2
    from tews.core import integrator2d as ig
    from tews.scenario import load_scenario

    run = s2.build_run_2d(load_scenario(beach(kernel, h_factor, slope_deg, spacing,
                                              4 * spacing, viscosity=False)))
    s2.accelerations(run)
    settle = s2.settle_2d(run, max_steps=6000)
    st, n = run.state, run.n
    x0 = st[:, :n].copy()
    edge = float(x0[ig.X].min())
    sel = np.where(x0[ig.X] < edge + band)[0]
    m = sel.size

    def acc():
        s2.accelerations(run)
        return np.concatenate([st[ig.AX, :n][sel], st[ig.AY, :n][sel]])

    t0 = time.perf_counter()
    K = np.zeros((2 * m, 2 * m))
    for c in range(2 * m):
        row, k = (ig.X if c < m else ig.Y), sel[c % m]
        st[row, k] = x0[row, k] + step
        ap = acc()
        st[row, k] = x0[row, k] - step
        am = acc()
        st[row, k] = x0[row, k]
        K[:, c] = (ap - am) / (2.0 * step)
    s2.accelerations(run)
    lam, vec = np.linalg.eig(K)
    rate = np.sqrt(lam.astype(complex)).real
    j = int(np.argmax(rate))
    v = vec[:, j]
    amp = np.abs(v[:m]) ** 2 + np.abs(v[m:]) ** 2
    rows = np.unique(np.round(x0[ig.X, sel], 4))
    where = int(np.searchsorted(rows, np.round(x0[ig.X, sel[int(np.argmax(amp))]], 4))) + 1
    return {"variant": label, "kernel": kernel, "h_factor": h_factor, "slope_deg": slope_deg,
            "spacing": spacing, "settled": bool(settle["settle_converged"]),
            "settle_steps": int(settle["settle_steps"]), "analysed": int(m),
            "largest_rate_per_s": round(float(rate[j]), 3),
            "eigenvalue": [round(float(lam[j].real), 4), round(float(lam[j].imag), 4)],
            "x_share": round(float(np.sum(np.abs(v[:m]) ** 2)), 2), "row": where,
            "asymmetry": round(float(np.abs(K - K.T).max() / np.abs(K).max()), 3),
            "edge_rows_x": [round(float(r), 4) for r in rows[:4]],
            "jacobian_s": round(time.perf_counter() - t0, 2)}


def seeded(kernel, h_factor, slope_deg, spacing, until=5.0) -> float:
    """Largest speed at ``until`` s from the settled beach (0.25 m wide, default viscosity)
    nudged by 1e-4 m/s a component."""
    from tews import simulation2d as s2
    from tews.core import integrator2d as ig
    from tews.scenario import load_scenario

    run = s2.build_run_2d(load_scenario(beach(kernel, h_factor, slope_deg, spacing, 0.25,
                                              viscosity=True)))
    s2.accelerations(run)
    s2.settle_2d(run)
    s2.nudge(run, 1e-4)
    s2.advance(run, until)
    n = run.n
    return float(np.hypot(run.state[ig.U, :n], run.state[ig.V, :n]).max())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--seeded", action="store_true", help="also the nudged runs (slower)")
    args = ap.parse_args()
    rows = []
    for variant in VARIANTS:
        r = stiffness(*variant)
        if args.seeded:
            r["seeded_speed_5s"] = round(seeded(*variant[1:]), 6)
        rows.append(r)
        print(r, flush=True)
    head = ("| variant | settled (steps) | largest rate (1/s) | eigenvalue | x share | row | "
            "K asymmetry |" + (" nudged, 5 s (m/s) |" if args.seeded else ""))
    lines = [f"# A settled shoreline's linearised edge ({time.strftime('%Y-%m-%d')})", "",
             "`benchmarks/shoreline_stability.py" + (" --seeded" if args.seeded else "")
             + "` (its docstring has the scene and the measures).", "", head,
             "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        lines.append(f"| {r['variant']} | {r['settled']} ({r['settle_steps']}) | "
                     f"{r['largest_rate_per_s']} | {r['eigenvalue'][0]:+.4g}"
                     f"{r['eigenvalue'][1]:+.3g}i | {r['x_share']} | {r['row']} | "
                     f"{r['asymmetry']} |"
                     + (f" {r['seeded_speed_5s']:.3g} |" if args.seeded else ""))
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "shoreline_stability.md").write_text(text)
        (args.out / "shoreline_stability.json").write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()

"""The built-in 2D cases with still water, on a stable and an unstable square lattice.

    .venv/bin/python benchmarks/lattice_cases.py [--out DIR] [--cases conical-island enet-grilli]

The built-in 2D cases use wendland 1.3, outside every stable window of tews.setup2d
(SQUARE_LATTICE_STABLE; benchmarks/lattice_stability.py). For the two with still water ahead of
the wave, coarse runs with the case's kernel and with stable choices (wendland 1.0 and 2.0,
quintic 1.3), each twice:

- the case itself: its accuracy against the lab (conical-island at 0.1 m, 10 s: run-up at the
  24 angles and the gauges' first crest, tews.validation.cases2d; enet-grilli at 0.04 m,
  x_max 3 m, 2 s: the gauges' first trough and RMS against the lab, tews.validation.enet_grilli)
  and its loop wall time and steps;
- its still-water twin (the same bed, lattice and numerics, the wave or the slide taken out),
  over the particles deeper than ``DEEP[case]`` (away from the shoreline): the largest speed,
  and the *jitter*, each particle's velocity less the mean of its 4 x 4-spacing bin, which
  keeps the lattice's own mode (wavelength two spacings) and mostly removes the smooth start-up
  flow that any kernel makes over the sloping bed and from the open sides (a separate effect:
  the largest speeds are that flow).

Then the moving-water cases through their tews.validation checks, at the checks' spacings:
thacker-2d (0.05 m) with the same four choices, dam-break-structure (0.01 m) with its johnson
1.3 and johnson 1.2 (the nearest stable h_factor).

Writes ``lattice_cases.md`` and ``lattice_cases.json``. About 4 min on 2 cores.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

CHOICES = (("wendland", 1.3), ("wendland", 1.0), ("wendland", 2.0), ("quintic", 1.3))
# the moving-water cases, through their tews.validation checks (cheap): the case's own choice
# first, then stable ones
CHECKS = {"thacker-2d": (("wendland", 1.3), ("wendland", 1.0), ("wendland", 2.0),
                         ("quintic", 1.3)),
          "dam-break-structure": (("johnson", 1.3), ("johnson", 1.2))}
DEEP = {"conical-island": 0.3, "enet-grilli": 0.3}  # m: "away from the shoreline"
STILL_TIMES = {"conical-island": (1, 2, 4, 6, 8, 10), "enet-grilli": (0.5, 1.0, 1.5, 2.0)}


def conical(kernel: str, h_factor: float, still: bool) -> dict:
    from tews.cases.conical_island import scenario

    sc = scenario("ci-lattice", spacing=0.1, kernel=kernel, h_factor=h_factor)
    if still:
        sc["water"].pop("initial")
    return sc


def enet(kernel: str, h_factor: float, still: bool) -> dict:
    from tews.cases.enet_grilli import scenario

    sc = scenario("eg-lattice", spacing=0.04, duration=2.0, x_max=3.0, kernel=kernel,
                  h_factor=h_factor)
    if still:
        sc.pop("landslides")
    return sc


def _run(sc: dict):
    import warnings

    from tews.simulation import simulate

    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the lattice warning: known here
        ds, run = simulate(sc)
    return ds, run, time.perf_counter() - t0


def jitter(run, spacing: float, deep_m: float) -> tuple[float, float]:
    """(RMS, max) over the particles deeper than ``deep_m`` of |v_i - the mean v of its bin|,
    bins of 4 x 4 spacings: the lattice's own mode (rows or columns alternating, wavelength two
    spacings) stays whole, a wave or start-up flow longer than the bins mostly cancels."""
    from tews import simulation2d as s2

    n = run.n
    x, y = run.state[s2.ig.X, :n], run.state[s2.ig.Y, :n]
    u, v = run.state[s2.ig.U, :n], run.state[s2.ig.V, :n]
    deep = run.state[s2.ig.DEPTH, :n] > deep_m
    bx = np.floor((x - x.min()) / (4 * spacing)).astype(np.int64)
    by = np.floor((y - y.min()) / (4 * spacing)).astype(np.int64)
    b = bx * (by.max() + 1) + by
    cnt = np.bincount(b)
    mu = np.bincount(b, u) / np.maximum(cnt, 1)
    mv = np.bincount(b, v) / np.maximum(cnt, 1)
    j = np.hypot(u - mu[b], v - mv[b])[deep]
    return float(np.sqrt(np.mean(j * j))), float(j.max())


def still_twin(case: str, sc: dict, times) -> dict:
    """Step the still twin to each of ``times``: the deep particles' jitter and largest speed."""
    from tews import simulation2d as s2
    from tews.scenario import load_scenario

    scn = load_scenario(sc)
    run = s2.build_run_2d(scn)
    s2.accelerations(run)
    spacing = scn.numerics.spacing
    rows = []
    t0 = time.perf_counter()
    for t in times:
        s2.advance(run, float(t))
        n = run.n
        deep = run.state[s2.ig.DEPTH, :n] > DEEP[case]
        speed = np.hypot(run.state[s2.ig.U, :n], run.state[s2.ig.V, :n])
        j_rms, j_max = jitter(run, spacing, DEEP[case])
        rows.append({"t": float(t), "jitter_rms": j_rms, "jitter_max": j_max,
                     "deep_max_speed": float(speed[deep].max())})
    from tews.lattice import square_lattice_stable

    return {"series": rows, "wall_s": time.perf_counter() - t0,
            "lattice_stable": int(square_lattice_stable(scn.numerics.kernel,
                                                        scn.numerics.h_factor))}


def measure(case: str, kernel: str, h_factor: float) -> dict:
    from tews.validation.cases2d import conical_island_gauge_metrics, conical_island_metrics
    from tews.validation.enet_grilli import gauge_metrics

    make = conical if case == "conical-island" else enet
    ds, run, wall = _run(make(kernel, h_factor, still=False))
    out = {"case": case, "kernel": kernel, "h_factor": h_factor, "n_particles": int(run.n0),
           "n_steps": int(ds.attrs["n_steps"]), "wall_time_s": float(ds.attrs["wall_time_s"]),
           "wall_s": wall}
    if case == "conical-island":
        m = conical_island_metrics(ds)
        g = conical_island_gauge_metrics(ds)["gauges"]
        inc = [abs(g[k]["crest_error"]) for k in ("g1", "g2", "g3", "g4") if k in g]
        out.update(runup_mean_error=m["mean_relative_error"], runup_within_20=m["within_20"],
                   runup_nthmp_error=m["max_relative_error_nthmp"],
                   incident_crest_error=float(np.mean(inc)),
                   crest_error={k: v["crest_error"] for k, v in g.items()})
    else:
        m = gauge_metrics(ds, 61, 2.0)
        out.update(trough={k: [v["sim"][0][0], v["lab"][0][0]] for k, v in m.items()},
                   trough_error={k: abs(v["sim"][0][0] - v["lab"][0][0]) / abs(v["lab"][0][0])
                                 for k, v in m.items()},
                   rms_over_max={k: v["rms_over_max"] for k, v in m.items()})
    out["still"] = still_twin(case, make(kernel, h_factor, still=True), STILL_TIMES[case])
    end = out["still"]["series"][-1]
    print(f"  {case} {kernel} {h_factor}: {out['wall_time_s']:.1f} s, {out['n_steps']} steps; "
          f"still twin at {end['t']:g} s: deep jitter {end['jitter_rms']:.2e} m/s rms, "
          f"deep max speed {end['deep_max_speed']:.2e} m/s", file=sys.stderr, flush=True)
    return out


def _still_cells(r) -> str:
    ser = r["still"]["series"]
    js = " / ".join(f"{p['jitter_rms']:.0e}" for p in ser)
    return f"{js} | {ser[-1]['deep_max_speed']:.1e}"


def check_rows(case: str, kernel: str, h_factor: float) -> dict:
    import warnings

    from tews.validation import cases2d as c2

    fn = {"thacker-2d": c2.check_thacker_2d,
          "dam-break-structure": c2.check_dam_break_structure}[case]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        rows = fn(kernel=kernel, h_factor=h_factor)
    print(f"  {case} {kernel} {h_factor}: {rows[0]['wall_s']:.1f} s", file=sys.stderr,
          flush=True)
    return {"case": case, "kernel": kernel, "h_factor": h_factor, "rows": rows}


def report_checks(checks: list[dict]) -> list[str]:
    lines = []
    for case in CHECKS:
        cs = [c for c in checks if c["case"] == case]
        if not cs:
            continue
        lines += ["", f"{case} (tews.validation, the case's spacing; error in the row's unit, "
                  "% unless s; bold: over its bound):", "",
                  "| measure | bound | " + " | ".join(f"{c['kernel']} {c['h_factor']:g}"
                                                      for c in cs) + " |",
                  "|---|---|" + "---|" * len(cs)]
        for k, row in enumerate(cs[0]["rows"]):
            cells = []
            for c in cs:
                r = c["rows"][k]
                e = f"{r['error']:.3g}"
                cells.append(f"**{e}**" if r["passed"] is False else e)
            b = "-" if row["bound"] is None else f"{row['bound']:g}"
            lines.append(f"| {row['measure']} | {b} | " + " | ".join(cells) + " |")
        lines.append("| wall s (loop and layout) | | " + " | ".join(
            f"{c['rows'][0]['wall_s']:.2f}" for c in cs) + " |")
    return lines


def report(rows: list[dict], header: str, checks=()) -> str:
    lines = [header, ""]
    ci = [r for r in rows if r["case"] == "conical-island"]
    still_note = ("Still twin: the same bed and lattice without the wave (enet-grilli: without "
                  "the slide); over particles deeper than 0.3 m, the jitter (velocity less its "
                  "4 x 4-spacing bin's mean: the lattice's own mode) RMS at each time, and the "
                  "largest speed at the end (mostly the start-up flow over the sloping bed, any "
                  "kernel).")
    if ci:
        ts = " / ".join(f"{p['t']:g}" for p in ci[0]["still"]["series"])
        lines += [f"conical-island (case B) at 0.1 m ({ci[0]['n_particles']} particles, 10 s). "
                  "Run-up: mean |error| over the lab's 24 angles, angles within 20 %, the NTHMP "
                  "largest-anywhere error; gauges: first-crest error, g1-g4 mean and g6 / g9 / "
                  "g16 / g22. " + still_note, "",
                  "| kernel | h_factor | lattice | run-up mean error | within 20 % | NTHMP | "
                  f"g1-g4 crest | g6 / g9 / g16 / g22 crest | steps | wall s | still: jitter "
                  f"m/s at {ts} s | still: max speed m/s |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in ci:
            ce = r["crest_error"]
            far = " / ".join(f"{100 * ce[k]:+.1f}" for k in ("g6", "g9", "g16", "g22") if k in ce)
            lines.append(
                f"| {r['kernel']} | {r['h_factor']:g} | "
                f"{'stable' if r['still']['lattice_stable'] else 'unstable'} | "
                f"{100 * r['runup_mean_error']:.1f} % | {r['runup_within_20']} | "
                f"{100 * r['runup_nthmp_error']:.1f} % | {100 * r['incident_crest_error']:.1f} % | "
                f"{far} % | {r['n_steps']} | {r['wall_time_s']:.1f} | {_still_cells(r)} |")
    eg = [r for r in rows if r["case"] == "enet-grilli"]
    if eg:
        gs = list(eg[0]["trough"])
        ts = " / ".join(f"{p['t']:g}" for p in eg[0]["still"]["series"])
        lines += ["", f"enet-grilli (d = 61 mm) at 0.04 m, x_max 3 m, 2 s ({eg[0]['n_particles']} "
                  "particles): each gauge's first trough, model / lab mm (error), and the RMS "
                  "over 0-2 s in % of the lab's largest |eta|. " + still_note, "",
                  "| kernel | h_factor | lattice | " + " | ".join(f"{g} trough" for g in gs)
                  + " | " + " | ".join(f"{g} RMS" for g in gs)
                  + f" | steps | wall s | still: jitter m/s at {ts} s | still: max speed m/s |",
                  "|---|---|---|" + "---|" * (2 * len(gs) + 4)]
        for r in eg:
            tr = " | ".join(f"{1000 * r['trough'][g][0]:.1f} / {1000 * r['trough'][g][1]:.1f} "
                            f"({100 * r['trough_error'][g]:.0f} %)" for g in gs)
            rm = " | ".join(f"{100 * r['rms_over_max'][g]:.0f} %" for g in gs)
            lines.append(f"| {r['kernel']} | {r['h_factor']:g} | "
                         f"{'stable' if r['still']['lattice_stable'] else 'unstable'} | {tr} | "
                         f"{rm} | {r['n_steps']} | {r['wall_time_s']:.1f} | {_still_cells(r)} |")
    lines += report_checks(list(checks))
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"))
    ap.add_argument("--cases", nargs="+", default=["conical-island", "enet-grilli",
                                                   *CHECKS])
    args = ap.parse_args(argv)
    from tews.bench.study import machine, write_results
    from tews.simulation2d import _compile_once

    _compile_once()
    rows = [measure(c, k, h) for c in args.cases if c not in CHECKS for k, h in CHOICES]
    checks = [check_rows(c, k, h) for c in args.cases if c in CHECKS for k, h in CHECKS[c]]
    header = (f"Produced by `benchmarks/lattice_cases.py` on {machine()}, "
              f"{time.strftime('%Y-%m-%d')}. Wall times are the stepping loop's (the machine is "
              "shared: compare ratios).")
    write_results(args.out, "lattice_cases", {"header": header, "runs": rows, "checks": checks},
                  report(rows, header, checks))
    return 0


if __name__ == "__main__":
    sys.exit(main())

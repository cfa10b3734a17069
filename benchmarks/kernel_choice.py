"""Which kernel / h_factor for the built-in 2D cases: each candidate through the case's validation.

    .venv/bin/python benchmarks/kernel_choice.py [--out DIR] [--cases CASE ...] [--repeat N]
                                                 [--quick] [--no-warmup]

Every built-in 2D case sits outside every stable window of the square lattice (tews.setup2d.
SQUARE_LATTICE_STABLE): wendland 1.3 (thacker-2d, radial-dam-break, conical-island, enet-grilli)
and johnson 1.3 (dam-break-structure). The candidates, chosen on stability grounds alone: the
centre of the widest stable window of the case's kernel family (wendland 0.96, johnson 1.18; and
johnson 1.2, the nearest stable value to 1.3), and the solver-wide quintic 1.25. This runs each
case's tews.validation check (the rows `tews validate CASE` prints: same spacing, same metrics,
same bounds) with each choice, and records every row, the loop wall time (``wall_time_s`` of the
result: the stepping loop, layout and settling excluded), the steps, the settling steps, the
process CPU time, and the choice's lattice stability and signed distance to the nearest window
edge (h_factor units; > 0 inside a window). Then a spacing study of dam-break-structure
(johnson 1.3 against johnson 1.18 at 0.04 / 0.02 / 0.01 / 0.0075 / 0.005 m): peak force, its
time, force RMS.

The checks take no kernel for radial-dam-break and conical-island, so the kernel and h_factor go
in by wrapping ``tews.cases.get_case`` for the duration of the check (every check fetches its
scenario through it); ``tews.validation.cases2d._simulate`` is wrapped the same way to keep the
result's attributes. Nothing in tews is changed.

A failed run (SimulationError, any exception) is recorded with its message, not dropped.
``--repeat N``: each check N times, the median wall time (and whether the rows repeat exactly).
``--quick``: coarse spacings (a smoke test of the script, not of the numbers).

Writes ``kernel_choice.md`` and ``kernel_choice.json``. About 11 min per repeat on 2 cores
(conical-island at 0.05 m is most of it).
"""
from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
import time
import traceback
from pathlib import Path

import numpy as np

CASE_KERNEL = (("wendland", 1.3), ("wendland", 0.96), ("quintic", 1.25))
CHOICES = {
    "dam-break-structure": (("johnson", 1.3), ("johnson", 1.18), ("johnson", 1.2),
                            ("wendland", 0.96), ("quintic", 1.25)),
    "thacker-2d": CASE_KERNEL,
    "radial-dam-break": CASE_KERNEL,
    "conical-island": CASE_KERNEL,
    "enet-grilli": CASE_KERNEL,
}
# the cases' choices when this study was run (2026-12-17), before they moved to the stable
# ones of tews.lattice (CASE_KERNEL_2D, CASE_H_FACTOR): the table's "(current)" column
CURRENT = {"dam-break-structure": ("johnson", 1.3)}  # the others: wendland 1.3
# the validation spacings (tews.validation.cases2d / enet_grilli defaults, what `tews validate`
# runs); --quick: coarse ones
SPACING = {"dam-break-structure": 0.01, "thacker-2d": 0.05, "radial-dam-break": 0.02,
           "conical-island": 0.05, "enet-grilli": 0.02}
QUICK_SPACING = {"dam-break-structure": 0.04, "thacker-2d": 0.2, "radial-dam-break": 0.08,
                 "conical-island": 0.25, "enet-grilli": 0.08}
DBS_SPACINGS = (0.04, 0.02, 0.01, 0.0075, 0.005)
QUICK_DBS_SPACINGS = (0.05, 0.04)
DBS_CHOICES = (("johnson", 1.3), ("johnson", 1.18))


def window_edge(kernel: str, h_factor: float) -> tuple[float, tuple[float, float]]:
    """(signed distance to the nearest edge of a stable window, that window): > 0 inside (the
    distance to the nearer of its ends), < 0 outside (to the nearest end of any window)."""
    from tews.lattice import SQUARE_LATTICE_STABLE

    best = None
    for lo, hi in SQUARE_LATTICE_STABLE[kernel]:
        if lo - 1e-9 <= h_factor <= hi + 1e-9:
            return round(min(h_factor - lo, hi - h_factor), 6), (lo, hi)
        d = min(abs(h_factor - lo), abs(h_factor - hi))
        if best is None or d < best[0]:
            best = (d, (lo, hi))
    return -round(best[0], 6), best[1]


@contextlib.contextmanager
def numerics_in(kernel: str, h_factor: float, keep: dict):
    """Inside: every built-in case fetched through tews.cases.get_case gets this kernel and
    h_factor, and each result's attrs go to ``keep``."""
    import tews.cases as tc
    import tews.validation.cases2d as c2

    get0, sim0 = tc.get_case, c2._simulate

    def get_case(name, **overrides):
        overrides.update(kernel=kernel, h_factor=h_factor)
        return get0(name, **overrides)

    def simulate(scenario):
        ds, run, wall = sim0(scenario)
        keep.update({k: ds.attrs[k] for k in (
            "n_particles", "n_steps", "wall_time_s", "kernel", "h_factor", "lattice_stable",
            "settle_steps", "settle_time_s", "settle_converged", "max_speed_m_s",
            "mass_relative_error", "newton_failures", "h_held_count", "solver_threads")})
        keep["run_wall_s"] = wall
        return ds, run, wall

    tc.get_case, c2._simulate = get_case, simulate
    try:
        yield
    finally:
        tc.get_case, c2._simulate = get0, sim0


def _one(case: str, kernel: str, h_factor: float, kw: dict) -> dict:
    import warnings

    from tews.validation.cases2d import CHECKS

    keep: dict = {}
    out = {"load_before": os.getloadavg()[0]}
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        with numerics_in(kernel, h_factor, keep), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # the lattice warning: known here
            out["rows"] = CHECKS[case](**kw)
        out["failed"] = None
    except Exception as exc:  # noqa: BLE001  (recorded, not dropped)
        out["rows"] = []
        out["failed"] = f"{type(exc).__name__}: {exc}"
        traceback.print_exc(file=sys.stderr)
    out["total_s"] = time.perf_counter() - t0
    out["cpu_s"] = time.process_time() - c0  # the process's CPU time, both threads
    out["load_after"] = os.getloadavg()[0]
    out["attrs"] = {k: (v.item() if hasattr(v, "item") else v) for k, v in keep.items()}
    return out


def run_check(case: str, kernel: str, h_factor: float, spacing: float, quick: bool,
              repeat: int = 1) -> dict:
    """The case's check with this kernel and h_factor, ``repeat`` times: the rows of the first
    (``same_rows``: whether every repeat gave the same values), the median loop wall time."""
    from tews.lattice import square_lattice_stable

    kw = {"spacing": spacing}
    if quick and case == "enet-grilli":
        kw["duration"] = 1.0
    dist, win = window_edge(kernel, h_factor)
    out = {"case": case, "kernel": kernel, "h_factor": h_factor, "spacing": spacing,
           "lattice_stable": bool(square_lattice_stable(kernel, h_factor)),
           "edge_distance": dist, "nearest_window": list(win)}
    reps = [_one(case, kernel, h_factor, kw) for _ in range(max(1, repeat))]
    first = reps[0]
    out.update(rows=first["rows"], failed=first["failed"], attrs=dict(first["attrs"]))
    vals = [[(r["measure"], r["value"]) for r in p["rows"]] for p in reps]
    out["same_rows"] = all(v == vals[0] for v in vals)
    out["repeats"] = [{k: p[k] for k in ("total_s", "cpu_s", "load_before", "load_after")}
                      | {k: p["attrs"].get(k) for k in ("wall_time_s", "run_wall_s", "n_steps")}
                      for p in reps]
    for key in ("wall_time_s", "run_wall_s"):
        w = [p["attrs"][key] for p in reps if key in p["attrs"]]
        if w:
            out["attrs"][key] = float(np.median(w))
    out["attrs"]["cpu_s"] = float(np.median([p["cpu_s"] for p in reps]))
    a = out["attrs"]
    walls = " / ".join(f"{p['wall_time_s']:.1f}" for p in out["repeats"]
                       if p["wall_time_s"] is not None)
    status = out["failed"] or f"loop {walls} s, {a.get('n_steps', '?')} steps"
    loads = " / ".join(f"{p['load_before']:.1f}" for p in out["repeats"])
    same = "" if out["same_rows"] else " ROWS DIFFER BETWEEN REPEATS"
    print(f"  {case} {kernel} {h_factor:g} @ {spacing:g} m: {status}{same} (load {loads})",
          file=sys.stderr, flush=True)
    return out


# ------------------------------------------------------------------------- report
def _num(v: float) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "nan"
    return f"{v:.4g}"


def _cell(r: dict) -> str:
    e = r["error"]
    unit = {"%": " %"}.get(r["unit"], "")
    es = "nan" if not math.isfinite(e) else f"{e:.3g}{unit}"
    cell = f"{_num(r['value'])} ({es})"
    return f"**{cell}**" if r["passed"] is False else cell


def _label(c: dict) -> str:
    return f"{c['kernel']} {c['h_factor']:g}"


def _case_table(case: str, runs: list[dict]) -> list[str]:
    cur = CURRENT.get(case, ("wendland", 1.3))
    heads = [_label(c) + (" (before)" if (c["kernel"], c["h_factor"]) == cur else "")
             for c in runs]
    ok = [c for c in runs if c["rows"]]
    sp = runs[0]["spacing"]
    lines = ["", f"### {case} at {sp:g} m", "",
             "Each cell: value (error: % unless the measure says s or m/s; the `tews validate` "
             "error). **Bold**: over its bound.", "",
             "| measure | reference | bound | " + " | ".join(heads) + " |",
             "|---|---|---|" + "---|" * len(runs)]

    def meta(name, fn):
        lines.append(f"| {name} | | | " + " | ".join(fn(c) for c in runs) + " |")

    meta("square lattice stable", lambda c: "yes" if c["lattice_stable"] else "no")
    meta("distance to window edge (h_factor; + inside)",
         lambda c: f"{c['edge_distance']:+.2f} ({c['nearest_window'][0]:g}-"
                   f"{c['nearest_window'][1]:g})")
    meta("run", lambda c: "ok" if c["failed"] is None else f"FAILED: {c['failed']}")
    if ok:
        for k, row in enumerate(ok[0]["rows"]):
            b = "-" if row["bound"] is None else f"{row['bound']:g}"
            cells = []
            for c in runs:
                rr = [r for r in c["rows"] if r["measure"] == row["measure"]]
                cells.append(_cell(rr[0]) if rr else "-")
            lines.append(f"| {row['measure']} | {_num(row['reference'])} | {b} | "
                         + " | ".join(cells) + " |")
        fails = lambda c: (str(sum(r["passed"] is False for r in c["rows"]))  # noqa: E731
                           if c["rows"] else "-")
        meta("rows over their bound", fails)
    att = lambda key, f: (lambda c: f(c["attrs"][key]) if key in c["attrs"] else "-")  # noqa: E731
    meta("particles", att("n_particles", lambda v: f"{v}"))
    meta("steps", att("n_steps", lambda v: f"{v}"))
    meta("settling steps", att("settle_steps", lambda v: f"{v}"))
    meta("loop wall s (median of the repeats)", att("wall_time_s", lambda v: f"{v:.1f}"))
    meta("loop wall s, each repeat (load average before)", lambda c: " / ".join(
        f"{p['wall_time_s']:.1f} ({p['load_before']:.1f})" for p in c.get("repeats", [])
        if p["wall_time_s"] is not None) or "-")
    meta("process CPU s (median; whole check)", att("cpu_s", lambda v: f"{v:.1f}"))
    meta("same rows in every repeat", lambda c: "yes" if c.get("same_rows", True) else "NO")
    meta("run wall s (layout, settling, loop)", att("run_wall_s", lambda v: f"{v:.1f}"))
    base = [c for c in runs if (c["kernel"], c["h_factor"]) == cur and "wall_time_s" in c["attrs"]]
    if base:
        w0 = base[0]["attrs"]["wall_time_s"]
        meta("loop wall / current", att("wall_time_s", lambda v: f"{v / w0:.2f}"))
    meta("largest speed m/s", att("max_speed_m_s", lambda v: f"{v:.3g}"))
    return lines


def _summary_conical(runs: list[dict]) -> list[str]:
    """The headline figures of conical-island, pulled out of its rows."""
    lines = ["", "conical-island summary: run-up mean |error| over the 24 lab angles, angles "
             "within 20 %, the NTHMP largest-anywhere error; gauges' first-crest error (signed "
             "%, model - lab): g1-g4 mean |error|, then g6 / g9 / g16 / g22.", "",
             "| kernel | h_factor | lattice | run-up mean error | within 20 % | NTHMP | "
             "g1-g4 crest | g6 / g9 / g16 / g22 crest | steps | loop wall s |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for c in runs:
        head = f"| {c['kernel']} | {c['h_factor']:g} | " + ("stable" if c["lattice_stable"]
                                                           else "unstable")
        if c["failed"]:
            lines.append(head + f" | FAILED: {c['failed']} | | | | | | |")
            continue
        s = c["summary"]
        inc = np.mean([abs(s["crest_error"][g]) for g in ("g1", "g2", "g3", "g4")
                       if g in s["crest_error"]])
        far = " / ".join(f"{100 * s['crest_error'][g]:+.1f}" for g in ("g6", "g9", "g16", "g22")
                         if g in s["crest_error"])
        lines.append(head + f" | {100 * s['mean']:.1f} % | {s['within_20']} | "
                     f"{100 * s['nthmp']:.1f} % | {100 * inc:.1f} % | {far} % | "
                     f"{c['attrs']['n_steps']} | {c['attrs']['wall_time_s']:.1f} |")
    return lines


def conical_summary(rows: list[dict]) -> dict:
    by = {r["measure"]: r for r in rows}
    mean = by["max run-up, mean relative error over 24 angles"]
    nthmp = by["largest run-up around the island (m), NTHMP measure"]
    crest = {}
    for r in rows:
        m = r["measure"]
        if m.startswith("gauge ") and m.endswith(" first crest (m)"):
            crest[m.split()[1]] = (r["value"] - r["reference"]) / r["reference"]
    return {"mean": mean["error"] / 100, "within_20": int(mean["note"].split("/")[0]),
            "nthmp": nthmp["error"] / 100, "crest_error": crest}


def _summary_enet(runs: list[dict]) -> list[str]:
    ok = [c for c in runs if c["rows"]]
    if not ok:
        return []
    gs = [r["measure"].split()[0] for r in ok[0]["rows"]
          if r["measure"].endswith("first trough (m)")]
    lines = ["", "enet-grilli summary: each gauge's first trough, model / lab mm (error), and the "
             "RMS over the run in % of the lab's largest |eta|.", "",
             "| kernel | h_factor | lattice | " + " | ".join(f"{g} trough" for g in gs) + " | "
             + " | ".join(f"{g} RMS" for g in gs) + " | steps | loop wall s |",
             "|---|---|---|" + "---|" * (2 * len(gs) + 2)]
    for c in runs:
        head = f"| {c['kernel']} | {c['h_factor']:g} | " + ("stable" if c["lattice_stable"]
                                                           else "unstable")
        if c["failed"]:
            lines.append(head + f" | FAILED: {c['failed']} |" + " |" * (2 * len(gs) + 1))
            continue
        by = {r["measure"]: r for r in c["rows"]}
        tr = " | ".join(f"{1000 * by[f'{g} first trough (m)']['value']:.1f} / "
                        f"{1000 * by[f'{g} first trough (m)']['reference']:.1f} "
                        f"({by[f'{g} first trough (m)']['error']:.0f} %)" for g in gs)
        rms = {g: [r for r in c["rows"] if r["measure"].startswith(g + " RMS")][0] for g in gs}
        rm = " | ".join(f"{rms[g]['error']:.0f} %" for g in gs)
        lines.append(head + f" | {tr} | {rm} | {c['attrs']['n_steps']} | "
                     f"{c['attrs']['wall_time_s']:.1f} |")
    return lines


def _spacing_table(study: list[dict]) -> list[str]:
    if not study:
        return []
    lines = ["", "### dam-break-structure: spacing study", "",
             "Peak force (N; the data's peak 33 N), its time on the lab clock (s; error against "
             "the data's), force RMS over 0-2 s (% of the measured peak), steps, loop wall s. "
             "Earlier, johnson 1.3 at 0.04 / 0.02 / 0.01 / 0.0075 / 0.005 m: peak 34.1 / 45.6 / "
             "42.4 / 34.6 / 32.5 N (measured before this study).", "",
             "| spacing m | " + " | ".join(f"{k} {h:g}: peak N (err) | peak time s (err) | "
                                          f"RMS % | steps | wall s" for k, h in DBS_CHOICES)
             + " |",
             "|---|" + "---|" * (5 * len(DBS_CHOICES))]
    for sp in sorted({c["spacing"] for c in study}, reverse=True):
        cells = []
        for k, h in DBS_CHOICES:
            c = [c for c in study if c["spacing"] == sp and c["kernel"] == k and c["h_factor"] == h]
            if not c:
                cells.append(" | | | | ")
                continue
            c = c[0]
            if c["failed"]:
                cells.append(f"FAILED: {c['failed']} | | | | ")
                continue
            by = {r["measure"]: r for r in c["rows"]}
            pk, pt = by["peak force (N)"], by["peak force time (s)"]
            rms = by["force RMS over 0-2 s"]
            cells.append(f"{pk['value']:.1f} ({pk['error']:.0f} %) | {pt['value']:.3f} "
                         f"({pt['error']:.3f}) | {rms['error']:.1f} | {c['attrs']['n_steps']} | "
                         f"{c['attrs']['wall_time_s']:.1f}")
        lines.append(f"| {sp:g} | " + " | ".join(cells) + " |")
    return lines


def report(header: str, runs: list[dict], study: list[dict]) -> str:
    lines = [header, ""]
    lines += ["Windows (tews.lattice.SQUARE_LATTICE_STABLE): quintic 0.85-0.94, 1.20-1.31; "
              "wendland 0.90-1.02 (thin: 1.38-1.39, 1.98-2.01, 2.43-2.48); johnson 1.12-1.25 "
              "(thin ones above); the distance to the nearest window edge is in h_factor, "
              "+ inside a window, - outside."]
    for case in CHOICES:
        cs = [c for c in runs if c["case"] == case]
        if not cs:
            continue
        lines += _case_table(case, cs)
        if case == "conical-island":
            lines += _summary_conical(cs)
        if case == "enet-grilli":
            lines += _summary_enet(cs)
        if case == "dam-break-structure":
            lines += _spacing_table(study)
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"))
    ap.add_argument("--cases", nargs="+", default=list(CHOICES), choices=list(CHOICES))
    ap.add_argument("--quick", action="store_true", help="coarse spacings: a smoke test")
    ap.add_argument("--repeat", type=int, default=1,
                    help="run each check this many times (wall time: the median)")
    ap.add_argument("--no-warmup", action="store_true",
                    help="skip the untimed coarse pass that compiles / loads every case's and "
                         "kernel's Numba code before the measured runs")
    args = ap.parse_args(argv)
    from tews.bench.study import machine, write_results
    from tews.simulation2d import _compile_once

    t_start = time.perf_counter()
    load0 = machine()
    _compile_once()
    spacing = QUICK_SPACING if args.quick else SPACING
    warm = 0.0
    if not (args.quick or args.no_warmup):
        # _compile_once does not compile every path a case takes (thacker-2d's grid bed: ~5 s
        # of compiling in its layout with a cold Numba cache, outside the loop's wall time but
        # inside the run's): one coarse, untimed pass of each case and kernel first
        t0 = time.perf_counter()
        print("warm-up (coarse, untimed):", file=sys.stderr, flush=True)
        for case in args.cases:
            for k, h in CHOICES[case]:
                run_check(case, k, h, QUICK_SPACING[case], True)
        warm = time.perf_counter() - t0
        print("measured runs:", file=sys.stderr, flush=True)
    runs, study = [], []
    for case in args.cases:
        for k, h in CHOICES[case]:
            r = run_check(case, k, h, spacing[case], args.quick, args.repeat)
            if case == "conical-island" and r["rows"]:
                r["summary"] = conical_summary(r["rows"])
            runs.append(r)
        if case == "dam-break-structure":
            for sp in (QUICK_DBS_SPACINGS if args.quick else DBS_SPACINGS):
                for k, h in DBS_CHOICES:
                    same = [r for r in runs if r["case"] == case and r["spacing"] == sp
                            and (r["kernel"], r["h_factor"]) == (k, h)]
                    study.append(same[0] if same
                                 else run_check(case, k, h, sp, args.quick, args.repeat))
    total = time.perf_counter() - t_start
    import numba

    import tews

    header = (f"Produced by `benchmarks/kernel_choice.py{' --quick' if args.quick else ''}` on "
              f"{load0} at the start (load average {os.getloadavg()[0]:.1f} at the end), "
              f"{numba.get_num_threads()} Numba threads (wait policy "
              f"{tews.thread_wait_policy()}), {time.strftime('%Y-%m-%d')}; "
              f"{total / 60:.1f} min in all ({warm / 60:.1f} of it an untimed coarse warm-up "
              "that compiles every case's and kernel's code first). Wall times are the stepping "
              f"loop's (`wall_time_s`), the median of {args.repeat} run(s) (the machine is "
              "shared: compare ratios; the process CPU time is less sensitive to the load).")
    write_results(args.out, "kernel_choice",
                  {"header": header, "total_s": total, "warmup_s": warm, "quick": args.quick,
                   "thread_wait": tews.thread_wait_policy(), "runs": runs,
                   "dam_break_spacing_study": study},
                  report(header, runs, study), default=float)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""`tews bench effects`: what each effect costs when present, and what it costs when absent.

For each effect three runs of one scene, interleaved (one of each in turn, REPEATS rounds,
medians kept):

- ``with``: the scene with the effect (the solver as shipped);
- ``without``: the same scene without it (the solver as shipped);
- ``thinnest``: the scene without it, run by a build where the effect's code is absent
  (tews.bench._thin: a copy of the 1D step compiled with the effect's branch pruned at compile
  time; for outputs, the loop with no writer and one jitted call from 0 to the end).

The issue's target: ``without`` within 3 % of ``thinnest``. The thin run must end in the same
state as the ``without`` run (bitwise): the table says whether it did.

Timings: physics rows time the time-stepping loop (Dataset attr ``wall_time_s``; for the thin
build the same jitted call timed the same way); output rows time the whole run from the parsed
scenario to the Dataset (``tews.simulation._run``), since output work happens between loop calls.
Compilation is excluded (every variant is run once before timing).
"""
from __future__ import annotations

import copy
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

REPEATS = 9
QUICK_REPEATS = 5
TARGET = 0.03


def base_scene(quick: bool = False) -> dict:
    """Wet dam break 1.0 m / 0.5 m in a closed 10 m channel: no optional effect, no output."""
    spacing = 0.0075 if quick else 0.005
    return {"name": "effects-base", "dim": 1, "domain": {"x": [0.0, 10.0]},
            "bed": {"kind": "flat", "z": 0.0},
            "water": {"level": 0.5, "regions": [{"x": [0.0, 5.0], "level": 1.0}]},
            "walls": {"x_min": "wall", "x_max": "wall"},
            "physics": {"gravity": 9.81, "manning": 0.0, "viscosity": None},
            "numerics": {"spacing": spacing, "kernel": "quintic", "h_factor": 1.3, "dt": None,
                         "cfl": 0.4, "gradient_correction": False, "settle": False},
            "duration": 0.6 if quick else 1.0,
            "outputs": {}}


def _with(base: dict, **edits) -> dict:
    s = copy.deepcopy(base)
    for path, value in edits.items():
        d = s
        keys = path.split("__")
        for k in keys[:-1]:
            d = d[k]
        d[keys[-1]] = value
    return s


def watts_scenes() -> tuple[dict, dict]:
    """watts-c2 without its outputs (with the slide), and the same still lake without the slide."""
    from tews.cases import get_case

    w = get_case("watts-c2")
    w["outputs"] = {}
    lake = copy.deepcopy(w)
    lake["landslides"] = []
    return w, lake


def rows(quick: bool = False) -> list[dict]:
    """(effect, with-scene, without-scene, timing kind)."""
    b = base_scene(quick)
    gauges = [{"name": f"G{x}", "x": float(x)} for x in (2, 4, 6, 8)]
    w, lake = watts_scenes()
    sw, slake = structure_scenes(quick)
    return [
        {"effect": "friction (manning 0.02)", "with": _with(b, physics__manning=0.02),
         "without": b, "timing": "loop"},
        {"effect": "viscosity (alpha 0.5)",
         "with": _with(b, physics__viscosity={"alpha": 0.5, "epsilon": 0.01}),
         "without": b, "timing": "loop"},
        {"effect": "gradient correction", "with": _with(b, numerics__gradient_correction=True),
         "without": b, "timing": "loop"},
        {"effect": "open boundary (x_max)", "with": _with(b, walls__x_max="open"),
         "without": b, "timing": "loop"},
        {"effect": "landslide (watts-c2, no outputs)", "with": w, "without": lake,
         "timing": "loop"},
        {"effect": "structure (2D dam break on a column, no outputs)", "with": sw,
         "without": slake, "timing": "loop"},
        {"effect": "gauges (4, every 0.01 s)",
         "with": _with(b, outputs={"gauges": gauges, "gauge_dt": 0.01}), "without": b,
         "timing": "total"},
        {"effect": "snapshots (at 0.25 s and the end)",
         "with": _with(b, outputs={"snapshots_at": [0.25, b["duration"]]}), "without": b,
         "timing": "total"},
        {"effect": "run-up (every 0.01 s)",
         "with": _with(b, outputs={"runup": True, "gauge_dt": 0.01}), "without": b,
         "timing": "total"},
    ]


def structure_scenes(quick: bool = False) -> tuple[dict, dict]:
    """The 2D dam break on a column (coarse, short, no outputs), and the same without the column."""
    from tews.cases import get_case

    w = get_case("dam-break-structure", spacing=0.02 if quick else 0.015,
                 duration=0.3 if quick else 0.5)
    w["outputs"] = {}
    lake = copy.deepcopy(w)
    lake["structures"] = []
    return w, lake


def run_real(scenario: dict) -> tuple[float, float, object]:
    """(loop seconds, total seconds, final run) with the shipped solver, compiled."""
    from tews import simulation as S
    from tews import simulation2d as S2
    from tews.scenario import load_scenario

    sc = load_scenario(scenario)
    t0 = time.perf_counter()
    ds, run = (S2._run(sc) if sc.dim == 2 else S._run(sc))
    total = time.perf_counter() - t0
    return float(ds.attrs["wall_time_s"]), total, run


def run_thin(scenario: dict) -> tuple[float, float, object]:
    """(loop seconds, total seconds, final run): no writer, one call of the thinnest variant."""
    from tews import simulation as S
    from tews.bench._thin import variant_for
    from tews.scenario import load_scenario

    sc = load_scenario(scenario)
    if sc.dim == 2:
        return _run_thin_2d(sc)
    t0 = time.perf_counter()
    lp = S._prepare(sc)
    run = lp.run
    advance = variant_for(run.flags)
    t1 = time.perf_counter()
    t, n, steps, status, bad = advance(run.state, run.ids, run.n, run.config, run.flags,
                                       run.bed_x, run.bed_z, run.moments, run.slides,
                                       run.motion_t, run.motion_s, run.slide_buf, run.t,
                                       float(sc.duration), *run.ext, run.stats,
                                       run.runup_extremes, run.land_at_low_x, run.d_wet)
    loop = time.perf_counter() - t1
    if status != 0:
        S._fail(run, status, bad)
    run.t, run.n = t, n
    run.steps += steps
    lp.loop_seconds = loop
    lp.k = lp.stops.size
    S._result(lp)
    total = time.perf_counter() - t0
    return loop, total, run


def _run_thin_2d(sc) -> tuple[float, float, object]:
    """2D, no structure, no output: the step with the structures' code absent (_thin2d)."""
    from tews import simulation2d as S2
    from tews.bench._thin2d import advance_no_structures

    t0 = time.perf_counter()
    run = S2.build_run_2d(sc)
    S2.accelerations(run)
    t1 = time.perf_counter()
    t, n, steps, status, bad, run.ext_f, run.ext_i, _ = advance_no_structures(
        run.state, run.ids, run.n, *S2._args(run), run.t, float(sc.duration), run.ext_f,
        run.ext_i, run.stats, run.force, run.impulse, run.runup_lines, run.d_wet,
        run.runup_slot, run.runup_extremes)
    loop = time.perf_counter() - t1
    if status != 0:
        S2._fail(run, status, bad)
    run.t, run.n = t, n
    run.steps += steps
    S2.energy(run)
    return loop, time.perf_counter() - t0, run


def _same_state(a, b) -> bool:
    return a.n == b.n and a.steps == b.steps and np.array_equal(a.state[:, :a.n], b.state[:, :b.n])


def measure(quick: bool = False, repeats: int | None = None, log=None) -> list[dict]:
    from tews.simulation import warmup

    log = log or (lambda s: print(s, file=sys.stderr, flush=True))
    repeats = repeats or (QUICK_REPEATS if quick else REPEATS)
    warmup()
    table = rows(quick)
    # compile every variant and check the thin build reproduces the shipped one
    for r in table:
        _, _, real = run_real(r["without"])
        _, _, thin = run_thin(r["without"])
        run_real(r["with"])
        r["same_state"] = _same_state(real, thin)
        r["n_particles"] = int(real.n0)
        r["n_steps"] = int(real.steps)
        r["runs"] = {"with": [], "without": [], "thinnest": []}
    log(f"  compiled; {repeats} interleaved rounds")
    for rep in range(repeats):
        for r in table:
            k = 0 if r["timing"] == "loop" else 1
            # rotate the order within a round so no variant always runs first
            order = [("with", run_real, r["with"]), ("without", run_real, r["without"]),
                     ("thinnest", run_thin, r["without"])]
            order = order[rep % 3:] + order[:rep % 3]
            for name, fn, sc in order:
                r["runs"][name].append(fn(sc)[k])
        log(f"  round {rep + 1}/{repeats}")
    # rows whose "without" scene and timing are the same measure the same pair: pool them
    pools: dict = {}
    for r in table:
        key = (json.dumps(r["without"], sort_keys=True), r["timing"])
        p = pools.setdefault(key, {"without": [], "thinnest": [], "pairs": []})
        p["without"] += r["runs"]["without"]
        p["thinnest"] += r["runs"]["thinnest"]
        p["pairs"] += [a / b for a, b in zip(r["runs"]["without"], r["runs"]["thinnest"])]
    for r in table:
        p = pools[(json.dumps(r["without"], sort_keys=True), r["timing"])]
        r["with_s"] = statistics.median(r["runs"]["with"])
        r["without_s"] = statistics.median(p["without"])
        r["thinnest_s"] = statistics.median(p["thinnest"])
        r["pooled_runs"] = len(p["pairs"])
        r["with_over_without"] = statistics.median(
            [a / b for a, b in zip(r["runs"]["with"], r["runs"]["without"])])
        r["without_over_thin"] = statistics.median(p["pairs"])
        r["without_over_thin_fastest"] = min(p["without"]) / min(p["thinnest"])
        r["ok"] = r["without_over_thin"] <= 1.0 + TARGET
    return table


def sleep_scenes(quick: bool = False) -> list[tuple[str, dict]]:
    """Scenes for numerics.sleep: a long basin where the wave crosses about a tenth of it, the
    Stoker dam break, watts-c2 (the slide)."""
    from tews.cases import get_case

    length = 50.0 if quick else 100.0
    basin = {"name": "sleep-basin", "dim": 1, "domain": {"x": [0.0, length]},
             "bed": {"kind": "flat", "z": 0.0},
             "water": {"level": 1.0, "regions": [{"x": [0.0, 2.0], "level": 1.1}]},
             "walls": {"x_min": "wall", "x_max": "wall"},
             "physics": {"viscosity": {"alpha": 0.05, "epsilon": 0.01}},
             "numerics": {"spacing": 0.02, "kernel": "quintic", "h_factor": 1.3, "dt": None,
                          "cfl": 0.4},
             "duration": 3.0 * length / 100.0,
             "outputs": {"gauges": [{"name": f"G{x}", "x": float(x)} for x in (2, 5, 8)],
                         "gauge_dt": 0.02}}
    return [(f"basin {length:.0f} m, 1.1 m hump on 1 m, wave over ~{0.1 * length:.0f} m",
             basin), ("stoker (dam break)", get_case("stoker")),
            ("watts-c2 (landslide)", get_case("watts-c2"))]


def measure_sleep(quick: bool = False, repeats: int = 5, log=None) -> list[dict]:
    from tews.simulation import simulate

    log = log or (lambda s: print(s, file=sys.stderr, flush=True))
    out = []
    for label, sc in sleep_scenes(quick):
        on = copy.deepcopy(sc)
        on["numerics"]["sleep"] = True
        a, _ = simulate(sc)
        b, _ = simulate(on)  # compiles tews.core.sleep once
        awake, asleep = [], []
        for k in range(repeats):
            for which in ((0, 1) if k % 2 == 0 else (1, 0)):
                if which == 0:
                    a, _ = simulate(sc)
                    awake.append(float(a.attrs["wall_time_s"]))
                else:
                    b, _ = simulate(on)
                    asleep.append(float(b.attrs["wall_time_s"]))
        ea = a["eta"].values
        eb = b["eta"].values
        still = float(sc["water"].get("level", 0.0))
        peak = float(np.nanmax(np.abs(ea - still)))
        diff = float(np.nanmax(np.abs(ea - eb)))
        out.append({"scene": label, "n_particles": int(a.attrs["n_particles"]),
                    "n_steps": int(a.attrs["n_steps"]), "awake_s": statistics.median(awake),
                    "sleep_s": statistics.median(asleep), "awake_runs": awake,
                    "sleep_runs": asleep,
                    "speedup": statistics.median(awake) / statistics.median(asleep),
                    "awake_fraction": float(b.attrs["sleep_awake_fraction"]),
                    "gauge_diff_over_peak": diff / peak})
        log(f"  sleep: {label}: x{out[-1]['speedup']:.2f}")
    return out


def sleep_markdown(rows_: list[dict], repeats: int) -> str:
    lines = ["", f"Quiet water sleeps (`numerics.sleep`, off by default; medians of {repeats} "
             "interleaved runs; loop wall time):", "",
             "| scene | particles, steps | all awake (s) | sleeping (s) | speedup | "
             "particle-steps computed | gauge max difference / peak |",
             "|---|---|---|---|---|---|---|"]
    for r in rows_:
        lines.append(f"| {r['scene']} | {r['n_particles']}, {r['n_steps']} | {r['awake_s']:.4f} | "
                     f"{r['sleep_s']:.4f} | x{r['speedup']:.2f} | {100 * r['awake_fraction']:.1f} % | "
                     f"{r['gauge_diff_over_peak']:.1e} |")
    return "\n".join(lines) + "\n"


def markdown(table: list[dict], repeats: int) -> str:
    from tews.bench.study import machine

    lines = [f"Produced by `tews bench effects` on {machine()}: medians of {repeats} interleaved "
             "runs (a shared machine). Ratios are medians of the ratios of runs made "
             "one after the other; rows with the same *without* scene (the first four, the "
             "last three) pool their *without* and *thinnest* runs. *without / thinnest* is "
             "the cost of an absent effect's code; the target is <= 1.03.", "",
             "| effect | timed | particles, steps (without) | with (s) | without (s) | "
             "thinnest (s) | with / without | without / thinnest | same, fastest runs | "
             "thin = shipped, bitwise |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in table:
        lines.append(f"| {r['effect']} | {r['timing']} | {r['n_particles']}, {r['n_steps']} | "
                     f"{r['with_s']:.4f} | {r['without_s']:.4f} | {r['thinnest_s']:.4f} | "
                     f"{r['with_over_without']:.3f} | {r['without_over_thin']:.3f}"
                     f"{'' if r['ok'] else ' (over 3 %)'} | "
                     f"{r['without_over_thin_fastest']:.3f} | "
                     f"{'yes' if r['same_state'] else 'NO'} |")
    lines += ["", "Thinnest builds: friction, viscosity, gradient correction, landslide and open "
              "boundary rows run tews/bench/_thin.py, a copy of the 1D step with that effect's "
              "branch removed at compile time (for open boundaries: walls at both ends, no "
              "open-end code); the structure row runs tews/bench/_thin2d.py, the 2D step "
              "without the two structure phases (the shipped 2D step gates them by one "
              "whole-phase branch each); output rows run the loop with no writer and one jitted call from "
              "0 to the end. The shipped solver gates each effect by a run-constant branch: "
              "per phase (correction, slides, friction) or, for viscosity, inside the pair "
              "loop (tews/core/momentum.py)."]
    return "\n".join(lines) + "\n"


def main(out: str = "bench-out", quick: bool = False) -> int:
    repeats = QUICK_REPEATS if quick else REPEATS
    table = measure(quick=quick, repeats=repeats)
    sleeping = measure_sleep(quick=quick, repeats=3 if quick else 5)
    md = markdown(table, repeats) + sleep_markdown(sleeping, 3 if quick else 5)
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "effects.md").write_text(md)
    slim = [{k: v for k, v in r.items() if k not in ("with", "without")} for r in table]
    (out_dir / "effects.json").write_text(json.dumps({"effects": slim, "sleep": sleeping},
                                                     indent=1, default=float))
    print(md)
    return 0

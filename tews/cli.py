"""The ``tews`` command line.

    tews run SCENARIO.json -o RESULT.nc [--json]    run one scenario, write CF NetCDF
             [--checkpoint-every S] [--checkpoint-dir DIR]
    tews run --resume CKPT.npz -o RESULT.nc         carry on from a checkpoint
    tews cases                                      list built-in cases
    tews case NAME                                  print a case's scenario JSON
    tews schema                                     print the scenario JSON Schema
    tews validate [CASE...] [--plots DIR]           error table against exact solutions and data
    tews bench [study|speed|speed2d|effects] [--quick] [--out DIR]  accuracy versus cost, speed figures
    tews estimate SCENARIO.json [--json]            predicted wall time and error band
    tews serve | precompute | store                 the service (see service/)

Exit codes: 0 success, 1 a run went unstable (SimulationError), 2 invalid input.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from pydantic import ValidationError

EXIT_UNSTABLE = 1
EXIT_BAD_INPUT = 2


def _err(msg: str) -> None:
    print(f"tews: {msg}", file=sys.stderr)


def _load(path: str):
    from tews.scenario import format_validation_error, load_scenario

    try:
        text = sys.stdin.read() if path == "-" else Path(path).read_text()
    except OSError as exc:
        _err(f"cannot read scenario {path}: {exc.strerror}")
        return None
    try:
        json.loads(text)
    except json.JSONDecodeError as exc:
        _err(f"{path} is not valid JSON: {exc}")
        return None
    try:
        return load_scenario(text)
    except ValidationError as exc:
        _err(f"invalid scenario {path}:\n{format_validation_error(exc)}")
        return None


def cmd_run(args) -> int:
    from tews.checkpoint import CheckpointError
    from tews.errors import SimulationError
    from tews.outputs.netcdf import write_netcdf
    from tews.simulation import resume, simulate

    # checkpoints (and the last good state of a failed run) go next to the result by default
    ckpt_dir = args.checkpoint_dir or str(Path(args.output).resolve().parent)
    if args.checkpoint_every is not None and not args.checkpoint_every > 0:
        _err(f"--checkpoint-every must be > 0 s, got {args.checkpoint_every}")
        return EXIT_BAD_INPUT
    try:
        if args.resume:
            if args.scenario:
                _err("give either a scenario or --resume CHECKPOINT, not both")
                return EXIT_BAD_INPUT
            ds, _ = resume(args.resume, checkpoint_every=args.checkpoint_every,
                           checkpoint_dir=ckpt_dir)
        else:
            if not args.scenario:
                _err("a scenario file (or --resume CHECKPOINT) is required")
                return EXIT_BAD_INPUT
            scenario = _load(args.scenario)
            if scenario is None:
                return EXIT_BAD_INPUT
            ds, _ = simulate(scenario, checkpoint_every=args.checkpoint_every,
                             checkpoint_dir=ckpt_dir)
    except CheckpointError as exc:
        _err(f"cannot resume: {exc}")
        return EXIT_BAD_INPUT
    except ValueError as exc:  # found while laying out the particles, e.g. no water at all
        _err(f"invalid scenario {args.scenario}: {exc}")
        return EXIT_BAD_INPUT
    except OSError as exc:
        _err(f"cannot resume from {args.resume}: {exc.strerror or exc}")
        return EXIT_BAD_INPUT
    except SimulationError as exc:
        _err(str(exc))
        if args.json:
            print(json.dumps({"status": "failed", "error": exc.to_dict()}))
        return EXIT_UNSTABLE
    write_netcdf(ds, args.output)
    summary = summarize(ds, args.output)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(format_summary(summary))
    return 0


def _finite(v):
    v = float(v)
    return v if v == v and abs(v) != float("inf") else None


def summarize(ds, path=None) -> dict:
    """Headline figures of a result, as `tews run` prints them (the service stores its own,
    service.results.summarize)."""
    import numpy as np

    from tews.outputs.dataset import settle_summary

    a = ds.attrs
    out = {
        "status": "done",
        "name": a.get("scenario_name"),
        "scenario_hash": a.get("scenario_hash"),
        "output": str(path) if path else None,
        "n_particles": a.get("n_particles"),
        "n_steps": a.get("n_steps"),
        "wall_time_s": round(float(a.get("wall_time_s", 0.0)), 4),
        "compile_time_s": round(float(a.get("compile_time_s", 0.0)), 3),
        "mass_relative_error": a.get("mass_relative_error"),
        "energy_relative_change": a.get("energy_relative_change"),
        "newton_failures": a.get("newton_failures"),
        "h_held_count": a.get("h_held_count"),
        "wall_reflections": a.get("wall_reflections"),
        "structure_reflections": a.get("structure_reflections"),
        "energy_max_growth_relative": a.get("energy_max_growth_relative"),
        "min_depth_m": a.get("min_depth_m"),
        "effects_ran": a.get("effects_ran", ""),
    }
    settle = settle_summary(a)  # the still water's settle before t = 0 (not in wall_time_s)
    if settle:
        out["settle"] = settle
    if "lattice_stable" in a:  # 2D: tews.lattice.square_lattice_stable
        out["lattice_stable"] = bool(a["lattice_stable"])
    if "max_runup" in ds and ds["max_runup"].ndim == 0:  # 1D: one shoreline
        out["max_runup_m"] = float(ds["max_runup"])
        out["min_runup_m"] = float(ds["min_runup"])
    elif "max_runup" in ds:  # 2D: one value per transect
        out["runup_m"] = {str(name): {"max": _finite(ds["max_runup"].values[k]),
                                      "min": _finite(ds["min_runup"].values[k])}
                          for k, name in enumerate(ds["transect"].values)}
    if "force_x" in ds:  # 2D structures: the largest force of the water on each
        t = ds["time"].values
        forces = {}
        for k, name in enumerate(ds["structure"].values):
            fx, fy = ds["force_x"].values[k], ds["force_y"].values[k]
            size = np.hypot(fx, fy)
            i = int(np.nanargmax(size)) if np.isfinite(size).any() else None
            forces[str(name)] = ({"peak_n": None} if i is None else
                                 {"peak_n": float(size[i]), "t_peak_s": float(t[i]),
                                  "fx_n": float(fx[i]), "fy_n": float(fy[i])})
        out["forces"] = forces
    if "max_eta" in ds:  # 2D maxima grid: its highest surface and where
        grid = ds["max_eta"].values
        if np.isfinite(grid).any():
            j, i = np.unravel_index(int(np.nanargmax(grid)), grid.shape)
            out["max_eta_grid"] = {"value_m": float(grid[j, i]), "x_m": float(ds["x"].values[i]),
                              "y_m": float(ds["y"].values[j])}
        else:
            out["max_eta_grid"] = {"value_m": None}
    if "eta" in ds:
        gauges = []
        t = ds["time"].values
        for k, name in enumerate(ds["gauge"].values):
            eta = ds["eta"].values[k]
            ok = np.isfinite(eta)
            if not ok.any():
                gauges.append({"name": str(name), "peak_m": None, "trough_m": None})
                continue
            i_max = int(np.nanargmax(eta))
            i_min = int(np.nanargmin(eta))
            gauges.append({"name": str(name), "peak_m": float(eta[i_max]), "t_peak_s": float(t[i_max]),
                           "trough_m": float(eta[i_min]), "t_trough_s": float(t[i_min])})
        out["gauges"] = gauges
    return out


def format_summary(s: dict) -> str:
    lines = [f"{s['name']}: {s['n_particles']} particles, {s['n_steps']} steps, "
             f"{s['wall_time_s']:.3f} s wall (+{s['compile_time_s']:.2f} s compile/cache load)",
             f"  mass error {s['mass_relative_error']:.2e}, energy change {s['energy_relative_change']:+.2e}, "
             f"effects: {s['effects_ran'] or 'none'}"]
    st = s.get("settle")
    if st:
        if st["converged"]:
            lines.append(f"  settle: still water settled in {st['steps']} steps "
                         f"({st['time_s']:.2f} s, before t = 0)")
        else:
            start = "the settled state" if st["kept"] else "the laid state"
            why = f": {st['failure']}" if st["failure"] else ""
            lines.append(f"  settle: stopped after {st['steps']} steps ({st['time_s']:.2f} s) "
                         f"without converging{why} (largest speed {st['final_speed_m_s']:.2g} "
                         f"m/s); the run started from {start} (numerics.settle: false skips it)")
    if s.get("newton_failures") is not None:
        lines.append(f"  depth solve: {s['newton_failures']} Newton non-convergences, "
                     f"{s.get('h_held_count') or 0} smoothing lengths held at degenerate roots")
    if s.get("wall_reflections") or s.get("structure_reflections"):
        lines.append(f"  guards: {s.get('wall_reflections') or 0} wall reflections, "
                     f"{s.get('structure_reflections') or 0} structure reflections (particles a "
                     f"step carried past a wall or into a structure, put back and counted)")
    if s.get("lattice_stable") is False:
        lines.append("  warning: this kernel and h_factor leave the square lattice of still water "
                     "unstable in 2D (spurious currents grow in still water; docs/scenario.md, "
                     "\"Still water on the square lattice\")")
    if "max_runup_m" in s:
        lines.append(f"  run-up max {s['max_runup_m']:.4g} m, run-down {s['min_runup_m']:.4g} m")
    for name, r in s.get("runup_m", {}).items():
        fmt = (lambda v: "dry" if v is None else f"{v:.4g} m")
        lines.append(f"  transect {name}: run-up max {fmt(r['max'])}, run-down {fmt(r['min'])}")
    for name, f in s.get("forces", {}).items():
        if f["peak_n"] is None:
            lines.append(f"  structure {name}: no force recorded")
        else:
            lines.append(f"  structure {name}: peak force {f['peak_n']:.4g} N at {f['t_peak_s']:.3g} s "
                         f"(F_x {f['fx_n']:+.4g} N, F_y {f['fy_n']:+.4g} N; interval means)")
    if "max_eta_grid" in s:
        m = s["max_eta_grid"]
        lines.append("  maxima grid: never wet" if m["value_m"] is None else
                     f"  maxima grid: highest surface {m['value_m']:+.4g} m at x = {m['x_m']:.4g}, "
                     f"y = {m['y_m']:.4g} m")
    for g in s.get("gauges", []):
        if g["peak_m"] is None:
            lines.append(f"  gauge {g['name']}: dry")
        else:
            lines.append(f"  gauge {g['name']}: peak {g['peak_m']:+.4g} m at {g['t_peak_s']:.3g} s, "
                         f"trough {g['trough_m']:+.4g} m at {g['t_trough_s']:.3g} s")
    if s.get("output"):
        lines.append(f"  wrote {s['output']}")
    return "\n".join(lines)


def cmd_cases(args) -> int:
    from tews.cases import describe, list_cases

    for name in list_cases():
        print(f"{name:20s} {describe(name)}")
    return 0


def cmd_case(args) -> int:
    from tews.cases import get_case, list_cases

    try:
        print(json.dumps(get_case(args.name), indent=2))
    except KeyError:
        _err(f"unknown case {args.name!r}; known: {', '.join(list_cases())}")
        return EXIT_BAD_INPUT
    return 0


def cmd_schema(args) -> int:
    from tews.scenario import scenario_schema

    print(json.dumps(scenario_schema(), indent=2))
    return 0


def cmd_validate(args) -> int:
    from tews.validation.runner import main as validate_main

    return validate_main(args.cases, plots=args.plots, quick=args.quick, as_json=args.json,
                         stability=args.stability)


def cmd_bench(args) -> int:
    from tews.bench import main as bench_main

    return bench_main(args)


def cmd_estimate(args) -> int:
    from tews.estimate import main as estimate_main

    return estimate_main(args.scenario, as_json=args.json)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tews", description="SPH shallow-water tsunami solver and service")
    p.add_argument("--version", action="version", version=_version())
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="run one scenario and write its NetCDF result")
    r.add_argument("scenario", nargs="?", help="scenario JSON file ('-' for stdin)")
    r.add_argument("-o", "--output", required=True, help="result NetCDF path")
    r.add_argument("--json", action="store_true", help="print a machine-readable summary")
    r.add_argument("--resume", metavar="CKPT", help="carry on a run from a checkpoint file "
                   "(same result, bitwise, as the uninterrupted run)")
    r.add_argument("--checkpoint-every", type=float, metavar="S",
                   help="write a checkpoint every S seconds of simulated time")
    r.add_argument("--checkpoint-dir", metavar="DIR", help="where checkpoints (and the last "
                   "good state of a run that goes unstable) are written; default: the "
                   "output's directory")
    r.set_defaults(func=cmd_run)

    c = sub.add_parser("cases", help="list built-in cases")
    c.set_defaults(func=cmd_cases)
    c1 = sub.add_parser("case", help="print a built-in case's scenario JSON")
    c1.add_argument("name")
    c1.set_defaults(func=cmd_case)

    s = sub.add_parser("schema", help="print the scenario JSON Schema")
    s.set_defaults(func=cmd_schema)

    v = sub.add_parser("validate", help="error table against exact solutions and lab data")
    v.add_argument("cases", nargs="*", help="cases to validate (default: all)")
    v.add_argument("--plots", metavar="DIR", help="write comparison PNGs to DIR")
    v.add_argument("--quick", action="store_true", help="coarser resolutions (as in make test)")
    v.add_argument("--json", action="store_true", help="print the table as JSON")
    v.add_argument("--stability", action="store_true",
                   help="also run the hard cases of tews.validation.stability and print their table")
    v.set_defaults(func=cmd_validate)

    b = sub.add_parser("bench", help="accuracy-versus-cost study and speed figures")
    b.add_argument("what", nargs="?", default="study", choices=["study", "speed", "speed2d", "effects"])
    b.add_argument("--quick", action="store_true")
    b.add_argument("--out", default="bench-out", help="directory for CSV/PNG/Markdown outputs")
    b.set_defaults(func=cmd_bench)

    e = sub.add_parser("estimate", help="predicted wall time and error band of a scenario")
    e.add_argument("scenario", help="scenario JSON file ('-' for stdin)")
    e.add_argument("--json", action="store_true", help="print the estimate as JSON")
    e.set_defaults(func=cmd_estimate)

    try:
        from service.cli import register
    except ImportError:
        pass
    else:
        register(sub)
    return p


def _version() -> str:
    import tews

    return f"tews {tews.__version__}"


def main(argv=None) -> int:
    """The command; ``argv`` None: the process's own arguments (the ``tews`` command)."""
    args = build_parser().parse_args(argv)
    code = int(args.func(args) or 0)
    if argv is None:  # the `tews` command itself: its process ends when it returns
        _spare_final_collections()
    return code


def _spare_final_collections() -> None:
    """Let the process exit without Python's final garbage collections.

    At exit the interpreter runs full collections over every object still alive: after a 1D
    `tews run` some 200k of them, made by numba, pandas and xarray, which live to the end
    anyway. Measured on watts-c2 (case JSON to NetCDF, cache present): 2.42 s with them, 2.05 s
    without. ``gc.freeze()`` moves them out of the collector's sight; the memory goes back with
    the process. Only for the command: a caller of ``main([...])`` keeps its collector as it
    was."""
    import gc

    gc.freeze()


if __name__ == "__main__":
    sys.exit(main())

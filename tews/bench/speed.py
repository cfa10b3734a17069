"""`tews bench speed`: the speed figures of the 1D solver (issue 2, "Speed").

- watts-c2 with the paper's settings (238 particles, dt = 2e-4 s, 15,000 steps): loop wall time
  once compiled, median of 5 runs;
- Stoker at spacing 0.025 m to t = 1 s: median of 5;
- throughput (particle-steps per second of the loop) at 1k, 10k and 100k particles: a flat-bed
  wet dam break (1.0 m / 0.5 m, 10 m channel) with the spacing chosen for the count, a fixed
  step, THROUGHPUT_STEPS steps, no outputs; median of 3;
- compile time: a fresh process with an empty temporary NUMBA_CACHE_DIR runs
  ``tews.simulation.warmup()`` (every 1D kernel compiled); median of COMPILE_REPEATS;
- cold start: a fresh process with the cache present, from before the process is started to the
  end of a watts-c2 run (``tews.simulation.run``, no file written), measured by the parent
  around ``subprocess.run``; median of 3, with the medians of the runs' own cache loading,
  settling and loop times. Also the same for the whole ``tews run`` command (case JSON in,
  NetCDF out).
"""
from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

THROUGHPUT_STEPS = 200
COUNTS = (1_000, 10_000, 100_000)
COMPILE_REPEATS = 2


def _median_wall(scenario, n: int) -> tuple[float, dict]:
    from tews.simulation import simulate

    walls, attrs = [], {}
    for _ in range(n):
        ds, _ = simulate(scenario)
        walls.append(float(ds.attrs["wall_time_s"]))
        attrs = dict(ds.attrs)
    return statistics.median(walls), {"walls": walls, "n_particles": int(attrs["n_particles"]),
                                      "n_steps": int(attrs["n_steps"])}


def throughput_scenario(particles: int, steps: int = THROUGHPUT_STEPS) -> dict:
    spacing = 10.0 / particles
    dt = 0.2 * spacing / (9.81 ** 0.5 + 1.0)
    return {"name": f"throughput-{particles}", "dim": 1, "domain": {"x": [0.0, 10.0]},
            "bed": {"kind": "flat", "z": 0.0},
            "water": {"level": 0.5, "regions": [{"x": [0.0, 5.0], "level": 1.0}]},
            "physics": {"viscosity": {"alpha": 0.5, "epsilon": 0.01}},
            "numerics": {"spacing": spacing, "kernel": "quintic", "h_factor": 1.3, "dt": dt,
                         "settle": False},
            "duration": steps * dt * (1 + 1e-9), "outputs": {}}


def _python() -> str:
    return sys.executable


def compile_time(repeats: int = COMPILE_REPEATS) -> dict:
    code = ("import time; t0 = time.perf_counter(); import tews.simulation as s; "
            "t1 = time.perf_counter(); c = s.warmup(); "
            "import json; print(json.dumps({'import_s': t1 - t0, 'warmup_s': c}))")
    out = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory(prefix="tews-numba-") as tmp:
            env = dict(os.environ, NUMBA_CACHE_DIR=tmp)
            r = subprocess.run([_python(), "-c", code], env=env, capture_output=True, text=True,
                               check=True)
            out.append(json.loads(r.stdout.strip().splitlines()[-1]))
    return {"warmup_s": statistics.median(o["warmup_s"] for o in out),
            "import_s": statistics.median(o["import_s"] for o in out), "runs": out}


def cold_start(repeats: int = 3) -> dict:
    """Process start to the end of a watts-c2 run, the Numba cache present (warmed first).

    Each run also reports, from its result's attributes, its Numba cache loading
    (``compile_time_s``), settling and loop wall: ``cache_load_s``, ``settle_s`` and ``loop_s``
    are their medians; the rest of the wall is the interpreter, imports and the result."""
    code = ("from tews.cases import get_case; from tews.simulation import run; "
            "ds = run(get_case('watts-c2')); "
            "print(ds.attrs['compile_time_s'], ds.attrs['settle_time_s'], ds.attrs['wall_time_s'])")
    subprocess.run([_python(), "-c", code], capture_output=True, check=True)  # cache present
    walls, parts = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = subprocess.run([_python(), "-c", code], capture_output=True, text=True, check=True)
        walls.append(time.perf_counter() - t0)
        parts.append([float(v) for v in r.stdout.split()[-3:]])
    cli = []
    tews_bin = str(Path(sys.executable).with_name("tews"))
    with tempfile.TemporaryDirectory() as tmp:
        case = Path(tmp) / "w.json"
        case.write_text(subprocess.run([tews_bin, "case", "watts-c2"], capture_output=True,
                                       text=True, check=True).stdout)
        for k in range(repeats):
            t0 = time.perf_counter()
            subprocess.run([tews_bin, "run", str(case), "-o", str(Path(tmp) / f"r{k}.nc")],
                           capture_output=True, check=True)
            cli.append(time.perf_counter() - t0)
    return {"run_s": statistics.median(walls), "runs": walls,
            **{key: statistics.median(p[k] for p in parts)
               for k, key in enumerate(("cache_load_s", "settle_s", "loop_s"))},
            "cli_s": statistics.median(cli), "cli_runs": cli}


def measure_speed(quick: bool = False, log=None) -> dict:
    from tews.cases import get_case
    from tews.simulation import warmup

    log = log or (lambda s: print(s, file=sys.stderr, flush=True))
    res: dict = {"compile_in_process_s": warmup()}
    res["watts"] = dict(zip(("wall_s", "info"), _median_wall(get_case("watts-c2"), 5)))
    log(f"  watts-c2: {res['watts']['wall_s']:.3f} s")
    res["stoker"] = dict(zip(("wall_s", "info"), _median_wall(get_case("stoker", spacing=0.025), 5)))
    log(f"  stoker 0.025: {res['stoker']['wall_s']:.3f} s")
    res["throughput"] = []
    for count in COUNTS[:2] if quick else COUNTS:
        wall, info = _median_wall(throughput_scenario(count), 3)
        rate = info["n_particles"] * info["n_steps"] / wall
        res["throughput"].append({"target": count, "wall_s": wall, "rate": rate, **info})
        log(f"  throughput {info['n_particles']} particles: {rate:.3g} particle-steps/s")
    res["compile"] = compile_time(1 if quick else COMPILE_REPEATS)
    log(f"  compile (fresh cache): {res['compile']['warmup_s']:.2f} s")
    res["cold"] = cold_start(2 if quick else 3)
    log(f"  cold start watts-c2: {res['cold']['run_s']:.2f} s")
    from tews.bench.study import machine

    res["machine"] = machine()
    return res


def markdown(res: dict) -> str:
    w, s = res["watts"], res["stoker"]
    lines = [f"Produced by `tews bench speed` on {res['machine']} (a shared machine: medians, "
             "and the fastest run in brackets).", "",
             "| figure | value | target (issue 2) |", "|---|---|---|",
             f"| watts-c2, paper's settings ({w['info']['n_particles']} particles, dt 2e-4 s, "
             f"{w['info']['n_steps']} steps), loop wall once compiled, median of 5 (fastest) | "
             f"{w['wall_s']:.3f} s ({min(w['info']['walls']):.3f} s) | < 0.5 s |",
             f"| Stoker, spacing 0.025 m to t = 1 s ({s['info']['n_particles']} particles, "
             f"{s['info']['n_steps']} steps), median of 5 (fastest) | {s['wall_s']:.3f} s "
             f"({min(s['info']['walls']):.3f} s) | < 0.1 s |"]
    base = None
    for t in res["throughput"]:
        per = t["wall_s"] / (t["n_particles"] * t["n_steps"])
        base = base or per
        lines.append(f"| throughput at {t['n_particles']} particles ({t['n_steps']} steps, median "
                     f"of 3) | {t['rate']:.3g} particle-steps/s (cost per particle-step "
                     f"x{per / base:.2f} of the smallest) | about linear |")
    c = res["compile"]
    lines.append(f"| compile time, fresh process, empty Numba cache (`warmup()`: all 4 kernels) | "
                 f"{c['warmup_s']:.1f} s (+ import {c['import_s']:.2f} s) | reported |")
    cs = res["cold"]
    parts = ""
    if "cache_load_s" in cs:
        parts = (f" (Numba cache loading {cs['cache_load_s']:.2f} s, settling "
                 f"{cs['settle_s']:.2f} s, loop {cs['loop_s']:.2f} s)")
    lines.append(f"| cold start, cache present: process start to end of a watts-c2 run "
                 f"(median of {len(cs['runs'])}) | {cs['run_s']:.2f} s{parts} | < 3 s |")
    lines.append(f"| the same with `tews run` (case JSON to NetCDF) | {cs['cli_s']:.2f} s | - |")
    return "\n".join(lines) + "\n"


def main(out: str = "bench-out", quick: bool = False) -> int:
    res = measure_speed(quick=quick)
    md = markdown(res)
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "speed.md").write_text(md)
    (out_dir / "speed.json").write_text(json.dumps(res, indent=1, default=float))
    print(md)
    return 0

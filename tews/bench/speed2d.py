"""`tews bench speed2d`: the speed figures of the 2D solver (issue 3, "Speed").

- ``dam-break-structure`` at the paper's resolution (spacing 0.01 m: 2,673 particles and 848
  boundary particles) for 1.5 s of flow: loop wall once compiled, median of DAMBREAK_RUNS; and
  the same at CFL LONG_STEP_CFL with what it costs in force RMS;
- throughput (particle-steps per second of the loop) at 10k, 100k and 1M particles, on 1 and
  on 2 threads (the speed-up): a flat-bed wet dam break (1.0 m / 0.5 m deep) in a walled 2:1
  box, the spacing chosen for the count, a fixed step, a few steps, no outputs; median of 3;
- memory per particle: each size runs in its own process; the peak resident set (VmHWM) after
  the run minus the resident set before the run was built, over the particle count;
- compile time: a fresh process with an empty temporary NUMBA_CACHE_DIR compiles the 2D kernels
  (``tews.simulation2d._compile_once``: a tiny run through every path).
Numbers go to ``speed2d.md`` / ``speed2d.json`` (benchmarks/results/ for the README).
"""
from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

COUNTS = (10_000, 100_000, 1_000_000)
STEPS = {10_000: 100, 100_000: 20, 1_000_000: 6}
DAMBREAK_RUNS = 3
# the dam break's longer step: at the paper's spacing its force RMS does not depend on the
# CFL number between 0.125 and 0.4 beyond a scatter of 19.2-22.3 % (measured 2026-12-17:
# 21.1 / 20.2 / 21.6 / 22.3 / 19.2 / 21.3 % at 0.125 / 0.2 / 0.25 / 0.3 / 0.35 / 0.4), while at
# 0.02 m it grows 23.3 -> 28.6 % from 0.25 to 0.4, so the case keeps 0.25 for every spacing
LONG_STEP_CFL = 0.4


def throughput_scenario_2d(particles: int, steps: int) -> dict:
    """A wet dam break in a walled 2 m x 1 m box with about ``particles`` particles."""
    lx, ly = 2.0, 1.0
    spacing = (lx * ly / particles) ** 0.5
    h_factor = 1.3
    dt = 0.2 * h_factor * spacing / (9.81 ** 0.5 + 1.0)
    return {"name": f"throughput-2d-{particles}", "dim": 2,
            "domain": {"x": [0.0, lx], "y": [0.0, ly]},
            "bed": {"kind": "flat", "z": 0.0},
            "water": {"level": 0.5, "regions": [{"x": [0.0, 1.0], "y": [0.0, ly], "level": 1.0}]},
            "walls": {"x_min": "wall", "x_max": "wall", "y_min": "wall", "y_max": "wall"},
            "physics": {"viscosity": {"alpha": 0.05, "epsilon": 0.01}},
            "numerics": {"spacing": spacing, "kernel": "johnson", "h_factor": h_factor, "dt": dt},
            "duration": steps * dt * (1 + 1e-9), "outputs": {}}


# One size in a fresh process: memory is the process's own, threads are set before each run.
_CHILD = r"""
import json, sys, time
def rss(key):
    for line in open('/proc/self/status'):
        if line.startswith(key):
            return int(line.split()[1]) * 1024
import numba
from tews.scenario import load_scenario
from tews import simulation2d as s2
from tews.bench.speed2d import throughput_scenario_2d
s2._compile_once()
count, steps, threads = int(sys.argv[1]), int(sys.argv[2]), [int(t) for t in sys.argv[3].split(',')]
sc = load_scenario(throughput_scenario_2d(count, steps))
before = rss('VmRSS')
import os, tews
from tews.bench.speed2d import wait_label
out = {'rss_before': before, 'thread_wait': wait_label(tews.thread_wait_policy(), os.environ)}
for nt in threads:
    numba.set_num_threads(nt)
    walls = []
    for _ in range(3):
        run = s2.build_run_2d(sc)
        s2.accelerations(run)
        t0 = time.perf_counter()
        s2.advance(run, sc.duration)
        walls.append(time.perf_counter() - t0)
    out[str(nt)] = {'walls': walls, 'n': int(run.n0), 'steps': int(run.steps)}
out['peak'] = rss('VmHWM')
print(json.dumps(out))
"""


def _threads_available() -> list[int]:
    import numba

    return sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)})


def throughput(counts=COUNTS, log=print) -> list[dict]:
    rows = []
    threads = _threads_available()
    for count in counts:
        r = subprocess.run([sys.executable, "-c", _CHILD, str(count), str(STEPS[count]),
                            ",".join(map(str, threads))], capture_output=True, text=True,
                           check=True)
        out = json.loads(r.stdout.strip().splitlines()[-1])
        row = {"target": count}
        for nt in threads:
            o = out[str(nt)]
            wall = statistics.median(o["walls"])
            row.update(n_particles=o["n"], n_steps=o["steps"])
            row[f"wall_{nt}"] = wall
            row[f"rate_{nt}"] = o["n"] * o["steps"] / wall
        row["speedup"] = row[f"rate_{threads[-1]}"] / row["rate_1"]
        row["memory_bytes_per_particle"] = (out["peak"] - out["rss_before"]) / row["n_particles"]
        row["thread_wait"] = out.get("thread_wait", "")
        rows.append(row)
        log(f"  2D throughput {row['n_particles']} particles: "
            + ", ".join(f"{row[f'rate_{nt}']:.3g}/s on {nt}" for nt in threads)
            + f", {row['memory_bytes_per_particle']:.0f} B/particle")
    return rows


def dam_break(runs: int = DAMBREAK_RUNS, cfl: float | None = None) -> dict:
    """The dam break's loop wall for 1.5 s of flow (median of ``runs``), at the case's CFL
    number or at ``cfl``; with ``cfl``, also its force RMS over 0-2 s (tews validate's
    headline measure, one 2 s run) and that of the case's own CFL, so the row says what the
    longer step costs in accuracy."""
    import warnings

    from tews.cases import get_case
    from tews.simulation2d import simulate_2d

    extra = {} if cfl is None else {"cfl": cfl}
    walls, ds = [], None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the case's lattice note
        for _ in range(runs):
            ds, _ = simulate_2d(get_case("dam-break-structure", duration=1.5, **extra))
            walls.append(float(ds.attrs["wall_time_s"]))
        accuracy = {}
        if cfl is not None:
            from tews.validation.cases2d import check_dam_break_structure

            accuracy = {"force_rms_pct": check_dam_break_structure(cfl=cfl)[0]["error"],
                        "force_rms_pct_case": check_dam_break_structure()[0]["error"]}
    return {"wall_s": statistics.median(walls), "walls": walls, "cfl": cfl, **accuracy,
            "n_particles": int(ds.attrs["n_particles"]), "n_steps": int(ds.attrs["n_steps"]),
            "n_boundary_particles": int(ds.attrs["n_boundary_particles"]),
            "newton_mean_iterations": float(ds.attrs["newton_mean_iterations"])}


def compile_time() -> dict:
    code = ("import time; t0 = time.perf_counter(); import tews.simulation2d as s; "
            "t1 = time.perf_counter(); c = s._compile_once(); "
            "import json; print(json.dumps({'import_s': t1 - t0, 'compile_s': c}))")
    with tempfile.TemporaryDirectory(prefix="tews-numba-") as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=tmp)
        r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                           check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


def measure_speed_2d(quick: bool = False, log=None) -> dict:
    log = log or (lambda s: print(s, file=sys.stderr, flush=True))
    res: dict = {"dam_break": dam_break(1 if quick else DAMBREAK_RUNS)}
    d = res["dam_break"]
    log(f"  dam-break-structure: {d['wall_s']:.2f} s ({d['n_particles']} particles, "
        f"{d['n_steps']} steps)")
    res["dam_break_long_step"] = dam_break(1 if quick else DAMBREAK_RUNS, cfl=LONG_STEP_CFL)
    d = res["dam_break_long_step"]
    log(f"  dam-break-structure at CFL {LONG_STEP_CFL}: {d['wall_s']:.2f} s ({d['n_steps']} "
        f"steps), force RMS {d['force_rms_pct']:.1f} % (case's CFL {d['force_rms_pct_case']:.1f} %)")
    res["throughput"] = throughput(COUNTS[:2] if quick else COUNTS, log=log)
    res["compile"] = compile_time()
    log(f"  2D compile (fresh cache): {res['compile']['compile_s']:.1f} s")
    from tews.bench.study import machine

    res["machine"] = machine()
    res["threads"] = _threads_available()
    # spinning or sleeping threads change the small runs' wall by up to 1.5x (tews/__init__.py):
    # chosen at import from the load average, so say which each figure ran with
    import tews

    res["thread_wait"] = wait_label(tews.thread_wait_policy(), os.environ)
    return res


def wait_label(policy: str, env) -> str:
    """tews.thread_wait_policy(), with what a 'user' setting is (a child process inherits the
    GOMP_SPINCOUNT or OMP_WAIT_POLICY its parent's import set)."""
    if policy != "user":
        return policy
    given = [f"{k}={env[k]}" for k in ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT") if k in env]
    return "user (" + ", ".join(given) + ")" if given else "user"


def markdown(res: dict) -> str:
    d = res["dam_break"]
    nt = res["threads"][-1]
    waits = sorted({t.get("thread_wait", "") for t in res["throughput"]} - {""})
    lines = [f"Produced by `tews bench speed2d` on {res['machine']} (a shared machine: medians). "
             f"Threads between parallel regions (tews.thread_wait_policy()): "
             f"{res.get('thread_wait', '?')} for the dam break, {', '.join(waits) or '?'} for "
             f"the throughput runs.",
             "", "| figure | value | target (issue 3) |", "|---|---|---|",
             f"| dam-break-structure, spacing 0.01 m ({d['n_particles']} particles, "
             f"{d['n_boundary_particles']} boundary particles, {d['n_steps']} CFL steps, "
             f"{d['newton_mean_iterations']:.2f} Newton iterations per depth solve), 1.5 s of "
             f"flow, loop wall once compiled, median of {len(d['walls'])} (fastest) | "
             f"{d['wall_s']:.2f} s ({min(d['walls']):.2f} s) | < 1 s |"]
    if "dam_break_long_step" in res:
        e = res["dam_break_long_step"]
        lines.append(
            f"| the same at CFL {e['cfl']:g} ({e['n_steps']} steps): force RMS over 0-2 s "
            f"{e['force_rms_pct']:.1f} % against {e['force_rms_pct_case']:.1f} % at the case's "
            f"CFL | {e['wall_s']:.2f} s ({min(e['walls']):.2f} s) | < 1 s |")
    base = None
    for t in res["throughput"]:
        per = 1.0 / t[f"rate_{nt}"]
        base = base or per
        lines.append(
            f"| throughput at {t['n_particles']} particles ({t['n_steps']} steps, median of 3) | "
            f"{t[f'rate_{nt}']:.3g} particle-steps/s on {nt} threads, {t['rate_1']:.3g} on 1 "
            f"(speed-up x{t['speedup']:.2f}); cost per particle-step x{per / base:.2f} of the "
            f"smallest | >= 2e6 at 100k, x1.8 speed-up, linear |")
        lines.append(f"| memory at {t['n_particles']} particles (peak resident set of the run "
                     f"over the particles) | {t['memory_bytes_per_particle']:.0f} B per particle "
                     f"| < 1 KB at 1M |")
    c = res["compile"]
    lines.append(f"| 2D compile time, fresh process, empty Numba cache | {c['compile_s']:.1f} s "
                 f"(+ import {c['import_s']:.2f} s) | reported |")
    return "\n".join(lines) + "\n"


def main(out: str = "bench-out", quick: bool = False) -> int:
    res = measure_speed_2d(quick=quick)
    md = markdown(res)
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "speed2d.md").write_text(md)
    (out_dir / "speed2d.json").write_text(json.dumps(res, indent=1, default=float))
    print(md)
    return 0

"""One point of the accuracy-versus-cost study: run a validation check, time it, trace memory.

The error is the check's headline row (the first row of ``tews.validation.checks.run_check``,
the same measure `tews validate` prints). The cost:

- ``wall_s``: the time-stepping loop once compiled (Dataset attr ``wall_time_s``); runs shorter
  than ``LONG_RUN_S`` are repeated (``repeats`` times in all, the check's own run included)
  and the median is kept;
- ``peak_mem_mb``: peak of the memory traced by ``tracemalloc`` during the check's run (every
  NumPy array of the solver and its outputs; not the interpreter or Numba's own code);
- ``n_particles``, ``n_steps``.
"""
from __future__ import annotations

import math
import statistics
import time
import tracemalloc
from dataclasses import asdict, dataclass, field

LONG_RUN_S = 1.0
LONG_RUN_S_2D = 30.0  # 2D checks under this are timed again without tracemalloc (measure)


@dataclass
class Point:
    case: str
    option: str
    value: str
    overrides: dict
    measure: str = ""
    measured: float = float("nan")    # the headline measure's value and its reference
    reference: float = float("nan")
    error: float = float("nan")
    unit: str = "%"
    wall_s: float = float("nan")
    wall_runs: list = field(default_factory=list)
    n_particles: int = 0
    n_steps: int = 0
    peak_mem_mb: float = float("nan")
    spacing: float = float("nan")
    ok: bool = True
    note: str = ""

    def as_row(self) -> dict:
        d = asdict(self)
        d["overrides"] = ";".join(f"{k}={v}" for k, v in self.overrides.items())
        d["wall_runs"] = ";".join(f"{w:.5g}" for w in self.wall_runs)
        return d


def _is_2d(case: str) -> bool:
    from tews.validation.checks import CHECKS

    return case not in CHECKS


def _run_check(case: str, overrides: dict):
    """(headline measure, error, unit, wall_s, n_particles, n_steps, ok, note, spacing, value,
    reference)."""
    if _is_2d(case):
        from tews.validation.cases2d import CHECKS as C2

        rows = C2[case](**overrides)
        r = rows[0]
        from tews.cases import get_case

        from tews.estimate import resolve
        from tews.scenario import load_scenario

        sc, _ = resolve(load_scenario(get_case(case, **overrides)))  # as run (a preset scales it)
        # the 2D rows follow the 1D convention (error in ``unit``, "%" by default)
        return (r["measure"], float(r["error"]), r.get("unit", "%"), float(r["wall_s"]),
                int(r.get("n_particles", -1)), int(r.get("n_steps", -1)), True, "",
                float(sc.numerics.spacing), float(r["value"]), float(r["reference"]))
    from tews.validation.checks import run_check

    chk = run_check(case, **overrides)
    r = chk.rows[0]
    ok = r.measure != "run completes" and all(
        x.passed is not False for x in chk.rows if x.measure == "mass relative error")
    spacing = _spacing(chk.attrs["scenario"]) if "scenario" in chk.attrs else float("nan")
    return (r.measure, float(r.error), r.unit, float(chk.wall_s), chk.n_particles, chk.n_steps,
            ok, r.note if not ok else "", spacing, float(r.value), float(r.reference))


def _spacing(scenario_json: str) -> float:
    import json

    return float(json.loads(scenario_json)["numerics"]["spacing"])


def time_runs(case: str, overrides: dict, n: int) -> list[float]:
    """Loop wall times of ``n`` further runs of the case's scenario (no check, no memory trace)."""
    from tews.cases import get_case
    from tews.simulation import simulate

    walls = []
    for _ in range(n):
        ds, _ = simulate(get_case(case, **overrides))
        walls.append(float(ds.attrs["wall_time_s"]))
    return walls


def measure(case: str, option: str, value, overrides: dict, repeats: int = 3) -> Point:
    p = Point(case, option, str(value), dict(overrides))
    try:
        from tews.cases import get_case

        p.spacing = float(get_case(case, **overrides)["numerics"]["spacing"])
    except Exception:
        pass
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        (p.measure, p.error, p.unit, wall, p.n_particles, p.n_steps, p.ok, p.note,
         spacing, p.measured, p.reference) = _run_check(case, overrides)
        if math.isfinite(spacing):
            p.spacing = spacing  # as run (a preset scales it)
    except Exception as exc:  # an invalid setting (e.g. dt above the limit) is a point too
        p.ok, p.note, wall = False, f"{type(exc).__name__}: {str(exc).splitlines()[0][:160]}", float("nan")
    finally:
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    p.peak_mem_mb = peak / 2**20
    if not p.ok:
        p.error = float("inf")
        return p
    p.wall_runs = [wall]
    if _is_2d(case):
        if wall < LONG_RUN_S_2D and repeats > 1:
            # timed again outside tracemalloc, which slows the 2D controller's Python (measured
            # session 10: thacker-2d at 0.1 m 0.61 s traced against 0.36 s plain, the dam break
            # at 0.01 m 1.55 against 1.37 s); the traced wall is not kept, and the first 2D
            # run in a process loads kernels its warm-up did not (a grid bed's)
            p.wall_runs = [_run_check(case, overrides)[3] for _ in range(repeats)]
    elif wall < LONG_RUN_S and repeats > 1:
        p.wall_runs += time_runs(case, overrides, repeats - 1)
    p.wall_s = statistics.median(p.wall_runs)
    p.note = p.note or f"check took {time.perf_counter() - t0:.2f} s in all"
    return p

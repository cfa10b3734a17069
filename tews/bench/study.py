"""`tews bench study`: what accuracy costs in time, case by case and setting by setting.

For each 1D reference case (and the 2D ones when ``tews.validation.cases2d`` is there and the
full study is asked for), three families of points:

- ``spacing``: successive refinements of the particle spacing (watts-c2: of the particle count)
  with every other setting at the case's own; the observed convergence order
  p = ln(e_coarse / e_fine) / ln(dx_coarse / dx_fine) of each refinement goes in the table;
- one line per other setting that trades accuracy for time, at the case's option resolution:
  ``kernel``, ``h_factor``, ``cfl`` (CFL steps), ``dt`` (a fixed step), ``gradient_correction``,
  ``newton_tolerance``; each line also holds the case's own setting (the base point);
- ``preset``: the three presets (``tews.estimate.PRESETS``) at the case's base resolution.

Error: the check's headline row (`tews validate`'s measure, ``tews.validation.checks``); cost:
``tews.bench.measure`` (median wall time of repeated runs once compiled, particles, steps,
peak traced memory). Outputs in DIR: ``study.csv``, ``study.png`` (error against wall time,
log-log, one line per option, the Pareto front of each case marked) and ``study.md``.
"""
from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import platform
import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from tews.bench.measure import Point, measure


@dataclass
class CaseSpec:
    case: str
    res_key: str                 # the case's resolution keyword: "spacing" or "particles"
    full: list                   # refinements, coarse to fine
    quick: list
    base_full: float             # the resolution of the options and presets (full study)
    base_quick: float
    options: bool = True         # vary the other settings too
    quick_options: bool = True
    extra: dict = field(default_factory=dict)   # fixed overrides for every run of the case
    preset_quick: float | None = None  # the presets' base in --quick (default: base_quick)


SPECS = [
    CaseSpec("stoker", "spacing", [0.1, 0.05, 0.025, 0.0125, 0.00625], [0.1, 0.05, 0.025],
             0.025, 0.05),
    CaseSpec("ritter", "spacing", [0.1, 0.05, 0.025, 0.0125, 0.00625], [0.1, 0.05, 0.025],
             0.025, 0.05),
    CaseSpec("thacker", "spacing", [0.04, 0.02, 0.01, 0.005], [0.04, 0.02, 0.01], 0.01, 0.02),
    CaseSpec("synolakis", "spacing", [0.2, 0.1, 0.05, 0.025], [0.2, 0.1], 0.05, 0.2),
    # graded layout (the case's grading_depth): 780 particles at 5 m; options at 5 m (full)
    CaseSpec("carrier-greenspan", "spacing", [40.0, 20.0, 10.0, 5.0, 2.5], [40.0, 20.0, 10.0],
             5.0, 10.0),
    # error: the gauge series' RMS against the converged run (the check's headline); the single
    # trough at x = 1.166 m, its earlier headline, is not monotone below 119 particles (at 60 the
    # deepest point is a noise spike 0.19 s after the smeared trough and lands near the
    # converged trough by chance). The presets at the paper's 238 particles in --quick too.
    CaseSpec("watts-c2", "particles", [60, 119, 238, 476], [119, 238], 238, 119, preset_quick=238),
]
# 2D, full study only; the finest refinements are the validation resolutions (thacker-2d
# 0.05 m, the dam break's 0.01 m, the paper's, and 0.005 m, where its peak comes at the
# measured time: tews validate dam-break-structure-fine); settings and presets at the coarser
# base
SPECS_2D = [
    CaseSpec("thacker-2d", "spacing", [0.1, 0.07, 0.05], [], 0.07, 0.1),
    CaseSpec("dam-break-structure", "spacing", [0.04, 0.02, 0.01, 0.005], [], 0.02, 0.04),
]

KERNELS = ["quintic", "cubic", "wendland", "johnson"]


def spacing_of(spec: CaseSpec, res) -> float:
    if spec.res_key == "particles":
        from tews.cases.watts import X_END

        return X_END / res
    return float(res)


def option_settings(spec: CaseSpec, base_numerics: dict, base_steps: int, duration: float):
    """(option, value, overrides) of every other setting, the base point excluded."""
    out = []
    k0 = base_numerics.get("kernel", "quintic")
    out += [("kernel", k, {"kernel": k}) for k in KERNELS if k != k0]
    h0 = float(base_numerics.get("h_factor", 1.3))
    out += [("h_factor", h, {"h_factor": h}) for h in (1.0, 1.3, 1.6) if abs(h - h0) > 1e-9]
    dt0 = base_numerics.get("dt")
    c0 = float(base_numerics.get("cfl", 0.25))
    if dt0 is None:
        out += [("cfl", c, {"cfl": c}) for c in (round(c0 / 2, 4), round(min(1.5 * c0, 1.0), 4))]
        mean_dt = duration / max(base_steps, 1)
        out += [("dt", f"{f:g} x mean CFL step", {"dt": float(f"{f * mean_dt:.3g}")})
                for f in (0.5, 1.0)]
    else:
        out += [("cfl", c, {"dt": None, "cfl": c}) for c in (0.25, 0.5)]
        out += [("dt", d, {"dt": d}) for d in (dt0 / 2, dt0 * 2)]
    g0 = bool(base_numerics.get("gradient_correction", False))
    out.append(("gradient_correction", str(not g0).lower(), {"gradient_correction": not g0}))
    out += [("newton_tolerance", t, {"newton_tolerance": t}) for t in (1e-4, 1e-2)]
    return out


@contextlib.contextmanager
def converged_cache():
    """watts-c2's check runs its converged reference (4x particles) every time; it does not
    change with the settings studied, so it is run once and reused (the error is unchanged)."""
    from tews.cases.watts import N_WET, X_END
    from tews.validation import checks

    orig = checks._simulate
    cache = {}
    fine_spacing = X_END / (N_WET * 4)

    def memo(sc):
        if sc.get("name") != "watts-c2" or abs(sc["numerics"]["spacing"] - fine_spacing) > 1e-12 \
                or sc["numerics"].get("dt") is not None:
            return orig(sc)
        key = json.dumps(sc, sort_keys=True)
        if key not in cache:
            cache[key] = orig(sc)
        return cache[key]

    checks._simulate = memo
    try:
        yield
    finally:
        checks._simulate = orig


def presets_available() -> list[str]:
    try:
        from tews.estimate import PRESETS
    except ImportError:
        return []
    return list(PRESETS)


def run_study(quick: bool = False, cases=None, log=None, include_2d: bool | None = None) -> dict:
    """Measure every point; returns {"points": [Point], "compile_s", "seconds", "machine"}."""
    from tews.cases import get_case
    import tews.simulation as sim

    log = log or (lambda s: print(s, file=sys.stderr, flush=True))
    t_start = time.perf_counter()
    compile_s = sim.warmup()
    specs = list(SPECS)
    if include_2d is None:
        include_2d = not quick
    if include_2d:
        try:
            from tews.validation.cases2d import CHECKS as C2
            specs += [s for s in SPECS_2D if s.case in C2]
        except ImportError:
            pass
    if cases:
        specs = [s for s in specs if s.case in cases]
    repeats = 3
    points: list[Point] = []
    with converged_cache():
        for spec in specs:
            t_case = time.perf_counter()
            base = spec.base_quick if quick else spec.base_full
            resolutions = spec.quick if quick else spec.full
            if base not in resolutions:
                resolutions = sorted(set(resolutions) | {base},
                                     key=lambda r: -spacing_of(spec, r))
            base_point = None
            for res in resolutions:
                p = measure(spec.case, "spacing", res, {spec.res_key: res, **spec.extra}, repeats)
                points.append(p)
                log(f"  {spec.case} {spec.res_key}={res}: error {p.error:.4g} {p.unit}, "
                    f"wall {p.wall_s:.4g} s, {p.n_particles} particles, {p.n_steps} steps")
                if res == base:
                    base_point = p
            do_options = spec.options and (spec.quick_options or not quick)
            if do_options and base_point is not None and base_point.ok:
                sc = get_case(spec.case, **{spec.res_key: base})
                for option, value, ov in option_settings(spec, sc["numerics"], base_point.n_steps,
                                                         sc["duration"]):
                    p = measure(spec.case, option, value, {spec.res_key: base, **spec.extra, **ov},
                                repeats)
                    points.append(p)
                    log(f"  {spec.case} {option}={value}: error {p.error:.4g} {p.unit}, "
                        f"wall {p.wall_s:.4g} s" + ("" if p.ok else f" ({p.note})"))
            if True:  # presets on every case, 1D and 2D
                pbase = spec.preset_quick if (quick and spec.preset_quick) else base
                for preset in presets_available():
                    p = measure(spec.case, "preset", preset,
                                {spec.res_key: pbase, **spec.extra, "preset": preset}, repeats)
                    points.append(p)
                    log(f"  {spec.case} preset={preset}: error {p.error:.4g} {p.unit}, "
                        f"wall {p.wall_s:.4g} s, {p.n_particles} particles")
            log(f"{spec.case}: {time.perf_counter() - t_case:.1f} s")
    return {"points": points, "compile_s": compile_s, "quick": quick,
            "seconds": time.perf_counter() - t_start, "machine": machine()}


# ------------------------------------------------------------------------------ analysis

def machine() -> str:
    model = platform.processor() or "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = ", load average %.1f" % os.getloadavg()[0] if hasattr(os, "getloadavg") else ""
    return (f"{model}, {os.cpu_count()} logical cores{load}, {platform.system()} "
            f"{platform.release()}, Python {platform.python_version()}")


def write_results(out: str | Path, stem: str, data: dict, md: str, **dumps) -> None:
    """OUT/stem.json (``json.dumps(data, **dumps)``, indent 1 unless told) and OUT/stem.md,
    the md printed too: how the benchmark scripts leave their figures."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{stem}.json").write_text(json.dumps(data, **({"indent": 1} | dumps)))
    (out / f"{stem}.md").write_text(md)
    print(md)


def pareto(points: list[Point]) -> set[int]:
    """ids of the points no other point beats in both error and wall time."""
    ok = sorted((p for p in points if p.ok and math.isfinite(p.error) and math.isfinite(p.wall_s)),
                key=lambda p: (p.wall_s, p.error))
    front, best = set(), math.inf
    for p in ok:
        if p.error < best:
            front.add(id(p))
            best = p.error
    return front


def orders(refinements: list[Point]) -> list[float | None]:
    """Observed order of each refinement against the previous (coarser) one."""
    out: list[float | None] = [None]
    for a, b in zip(refinements, refinements[1:]):
        if a.ok and b.ok and a.error > 0 and b.error > 0 and a.spacing != b.spacing:
            out.append(math.log(a.error / b.error) / math.log(a.spacing / b.spacing))
        else:
            out.append(None)
    return out


def by_case(points):
    cases = {}
    for p in points:
        cases.setdefault(p.case, []).append(p)
    return cases


def _err(p: Point) -> str:
    if not p.ok:
        return "rejected (invalid setting)" if p.note.startswith("ValidationError") else "failed"
    return _e(p.error, p.unit)


def _n(v: int) -> str:
    return str(v) if v >= 0 else "-"


def _e(v, unit="%"):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, float) and math.isinf(v):
        return "failed"
    return f"{v:.3g}" + (" %" if unit == "%" else f" {unit}" if unit else "")


def markdown(result: dict) -> str:
    pts = result["points"]
    cmd = "tews bench study" + (" --quick" if result["quick"] else "")
    header = result.get("header") or (
        f"Produced by `{cmd}` in {result['seconds']:.0f} s on {result['machine']}; "
        f"compile/cache load {result['compile_s']:.2f} s (once per process, not in the wall "
        "times). Wall: the time-stepping loop once compiled, median of 3 runs for runs "
        "under 1 s (2D: of 3 runs outside tracemalloc for checks under 30 s). Error: the headline measure of `tews validate` for the case. "
        "Peak memory: tracemalloc peak during the check.")
    lines = [header, ""]
    lines += ["**Refinement** (every other setting at the case's own; order p from successive "
              "refinements):", "",
              "| case | error measure | spacing [m] | particles | steps | wall [s] | value (reference) | error | order p | peak mem [MB] |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for case, cps in by_case(pts).items():
        ref = [p for p in cps if p.option == "spacing"]
        for k, (p, o) in enumerate(zip(ref, orders(ref))):
            lines.append(f"| {case if k == 0 else ''} | {p.measure if k == 0 else ''} | "
                         f"{p.spacing:.4g} | {_n(p.n_particles)} | {_n(p.n_steps)} | {_e(p.wall_s, 's')[:-2]} | "
                         f"{p.measured:.4g} ({p.reference:.4g}) | {_err(p)} | {'' if o is None else f'{o:.2f}'} | {p.peak_mem_mb:.1f} |")
    lines += ["", "**Settings** at the case's option resolution (ratios to the case's own "
              "setting at that resolution; * = on the case's Pareto front of all its points):", "",
              "| case | spacing [m] | setting | value | error | wall [s] | error ratio | wall ratio |",
              "|---|---|---|---|---|---|---|---|"]
    for case, cps in by_case(pts).items():
        front = pareto(cps)
        opts = [p for p in cps if p.option not in ("spacing", "preset")]
        if not opts:
            continue
        sp = opts[0].spacing if math.isfinite(opts[0].spacing) else None
        base = next((p for p in cps if p.option == "spacing" and sp is not None
                     and abs(p.spacing - sp) < 1e-12), None)
        rows = ([base] if base else []) + opts
        for k, p in enumerate(rows):
            label = ("(case's own)", "") if p is base else (p.option, p.value)
            er = p.error / base.error if base and base.error > 0 and p.ok else None
            wr = p.wall_s / base.wall_s if base and p.ok else None
            star = "*" if id(p) in front else ""
            sp_txt = f"{p.spacing:.4g}" if math.isfinite(p.spacing) else f"{sp:.4g}"
            lines.append(f"| {case if k == 0 else ''} | {sp_txt} | {label[0]} | {label[1]} | "
                         f"{_err(p)}{star} | {_e(p.wall_s, 's')[:-2]} | "
                         f"{'' if er is None else f'{er:.2f}'} | {'' if wr is None else f'{wr:.2f}'} |")
    pre = [p for p in pts if p.option == "preset"]
    if pre:
        lines += ["", "**Presets** (`numerics.preset`, see `tews.estimate.PRESETS`) at the case's "
                  "base resolution:", "",
                  "| case | preset | spacing [m] | particles | steps | wall [s] | error |",
                  "|---|---|---|---|---|---|---|"]
        for case, cps in by_case(pre).items():
            for k, p in enumerate(cps):
                lines.append(f"| {case if k == 0 else ''} | {p.value} | {p.spacing:.4g} | "
                             f"{p.n_particles} | {p.n_steps} | {_e(p.wall_s, 's')[:-2]} | "
                             f"{_err(p)} |")
    return "\n".join(lines) + "\n"


def write_csv(points: list[Point], path: Path) -> None:
    rows = [p.as_row() for p in points]
    fronts = set()
    for cps in by_case(points).values():
        fronts |= pareto(cps)
    for p, r in zip(points, rows):
        r["pareto"] = id(p) in fronts
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def plot(points: list[Point], path: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = by_case(points)
    n = len(cases)
    cols = min(3, n)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 4.2 * rows), squeeze=False)
    for ax, (case, cps) in zip(axes.flat, cases.items()):
        good = [p for p in cps if p.ok and math.isfinite(p.error) and p.error > 0
                and math.isfinite(p.wall_s) and p.wall_s > 0]
        sp = next((p.spacing for p in cps if p.option not in ("spacing", "preset")), None)
        base = next((p for p in good if p.option == "spacing" and sp is not None
                     and abs(p.spacing - sp) < 1e-12), None)
        lines = {}
        for p in good:
            lines.setdefault(p.option, []).append(p)
        for option, ps in lines.items():
            if option not in ("spacing", "preset") and base is not None:
                ps = ps + [base]
            ps = sorted(ps, key=lambda p: p.wall_s)
            style = dict(marker="o", ms=4, lw=1.2)
            if option == "spacing":
                style.update(lw=2.2, color="k", marker="s")
            if option == "preset":
                style.update(ls="none", marker="D", ms=7, mfc="none")
            ax.plot([p.wall_s for p in ps], [p.error for p in ps], label=option, **style)
            if option == "preset":
                for p in ps:
                    ax.annotate(p.value, (p.wall_s, p.error), fontsize=7, xytext=(4, 4),
                                textcoords="offset points")
        front = sorted((p for p in good if id(p) in pareto(cps)), key=lambda p: p.wall_s)
        if front:
            ax.step([p.wall_s for p in front], [p.error for p in front], where="post", color="r",
                    lw=3, alpha=0.35, label="Pareto front")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(f"{case}: {good[0].measure if good else ''}", fontsize=8)
        ax.set_xlabel("wall time once compiled [s]")
        ax.set_ylabel(f"error [{good[0].unit if good else '%'}]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]


def read_csv(path: Path) -> list[Point]:
    """The points of a study.csv written by ``write_csv`` (overrides kept as text)."""
    pts = []
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            p = Point(r["case"], r["option"], r["value"],
                      dict(kv.split("=", 1) for kv in r["overrides"].split(";") if "=" in kv))
            p.measure, p.unit, p.note = r["measure"], r["unit"], r["note"]
            for k in ("measured", "reference", "error", "wall_s", "peak_mem_mb", "spacing"):
                setattr(p, k, float(r[k]))
            p.n_particles, p.n_steps = int(r["n_particles"]), int(r["n_steps"])
            p.wall_runs = [float(w) for w in r["wall_runs"].split(";") if w]
            p.ok = r["ok"] == "True"
            pts.append(p)
    return pts


def merge(old: list[Point], new: list[Point], cases) -> list[Point]:
    """``old`` with the points of ``cases`` replaced by ``new``'s, in the old order of cases."""
    order = list(dict.fromkeys([p.case for p in old] + [p.case for p in new]))
    keep = [p for p in old if p.case not in set(cases)]
    pts = keep + new
    return sorted(pts, key=lambda p: order.index(p.case))  # stable: each case's own order


def main(quick: bool = False, out: str = "bench-out", cases=None, merge_into: bool = False) -> int:
    """``merge_into``: rerun only ``cases`` and replace their rows in DIR's study.csv (the other
    cases' rows, and the header naming the run that made them, are kept)."""
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    result = run_study(quick=quick, cases=cases)
    if merge_into:
        if not cases:
            raise ValueError("--merge needs --cases")
        old_md = (out_dir / "study.md").read_text().split("\n\n", 1)[0].strip()
        # a note of an earlier rerun of the same cases is replaced, others are kept
        old_md = re.sub(rf" Rows of {re.escape(', '.join(cases))} since rerun by [^\n]*?"
                        r"Python [0-9.]+\.", "", old_md)
        result["points"] = merge(read_csv(out_dir / "study.csv"), result["points"], cases)
        cmd = (f"python -m tews.bench.study{' --quick' if quick else ''} --cases "
               f"{' '.join(cases)} --merge --out DIR")
        result["header"] = (f"{old_md} Rows of {', '.join(cases)} since rerun by `{cmd}` in "
                            f"{result['seconds']:.0f} s on {result['machine']}.")
    write_csv(result["points"], out_dir / "study.csv")
    plot(result["points"], out_dir / "study.png")
    md = markdown(result)
    (out_dir / "study.md").write_text(md)
    print(md)
    print(f"wrote {out_dir / 'study.csv'}, {out_dir / 'study.png'}, {out_dir / 'study.md'} "
          f"({result['seconds']:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description="tews bench study, with a rerun of some cases only")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default="bench-out")
    ap.add_argument("--cases", nargs="+", help="only these cases (e.g. watts-c2)")
    ap.add_argument("--merge", action="store_true",
                    help="replace only these cases' rows in OUT/study.csv, keep the others")
    a = ap.parse_args()
    sys.exit(main(quick=a.quick, out=a.out, cases=a.cases, merge_into=a.merge))

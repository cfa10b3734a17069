"""The cost of structures as their number grows: a 5 m x 5 m basin of still water (0.3 m deep,
spacing 0.025 m: about 40,000 columns, Johnson 1.3, fixed dt 4 ms) with 0, 1, 16 and 100 boxes
of 0.1 m on a 0.45 m grid (a harbour's buildings), one solver thread. Prints (and writes)
the loop's wall time per step, the median of ``--repeat`` runs, with the images the boxes add
and the ratio to the basin without boxes.

    .venv/bin/python benchmarks/many_structures.py --out benchmarks/results

Measured on the development machine (2 shared cores, AMD EPYC, load < 1), before and after
the box grid of tews.boundaries.structures (every particle tested against every box, and
every box's boundary particles, before): 100 boxes 81 -> 38-39 ms a step against 28-31 ms
without boxes; 16 boxes 35 -> 31 ms.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path


def scenario(n_boxes: int, spacing: float) -> dict:
    side = int(round(n_boxes ** 0.5))
    boxes = [{"name": f"b{i}_{j}", "x": [round(0.3 + 0.45 * i, 4), round(0.4 + 0.45 * i, 4)],
              "y": [round(0.3 + 0.45 * j, 4), round(0.4 + 0.45 * j, 4)]}
             for i in range(side) for j in range(side)]
    return {"name": f"basin-{n_boxes}-boxes", "dim": 2, "domain": {"x": [0, 5], "y": [0, 5]},
            "bed": {"kind": "flat"}, "water": {"level": 0.3}, "structures": boxes,
            "numerics": {"spacing": spacing, "kernel": "johnson", "settle": False,
                         "dt": 0.004},
            "duration": 0.04, "outputs": {}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spacing", type=float, default=0.025)
    ap.add_argument("--boxes", type=int, nargs="+", default=[0, 1, 16, 100])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)

    import numba

    numba.set_num_threads(1)
    import warnings

    from tews import simulation2d as s2
    from tews.scenario import load_scenario
    from tews.simulation import simulate

    s2._compile_once()
    rows = []
    for nb in args.boxes:
        sc = load_scenario(scenario(nb, args.spacing))
        per_step = []
        for _ in range(args.repeat):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                ds, run = s2.simulate_2d(sc)
            per_step.append(ds.attrs["wall_time_s"] / ds.attrs["n_steps"])
        images = float(run.stats[s2.ig.S_STRUCT_IMAGES]) / max(
            float(run.stats[s2.ig.S_DEPTH_SOLVES]), 1.0) * run.n
        rows.append({"boxes": nb, "particles": int(ds.attrs["n_particles"]),
                     "structure_images": round(images), "ms_per_step":
                     round(1e3 * statistics.median(per_step), 2),
                     "runs_ms": [round(1e3 * x, 2) for x in per_step]})
        print(rows[-1], flush=True)
    base = rows[0]["ms_per_step"] if rows and rows[0]["boxes"] == 0 else None
    load = os.getloadavg()[0]
    head = (f"# Many structures ({time.strftime('%Y-%m-%d')}, {platform.node()}, "
            f"{os.cpu_count()} cores, load {load:.2f}, one thread, median of {args.repeat})")
    lines = [head, "", "| boxes | particles | structure images | ms / step | vs no boxes |",
             "|---:|---:|---:|---:|---:|"]
    for r in rows:
        ratio = f"{r['ms_per_step'] / base:.2f}x" if base else "-"
        lines.append(f"| {r['boxes']} | {r['particles']} | {r['structure_images']} | "
                     f"{r['ms_per_step']} | {ratio} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "many_structures.md").write_text(text)
        (args.out / "many_structures.json").write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The cost of structures as their number grows: a 5 m x 5 m basin of still water (0.3 m deep,
spacing 0.025 m: about 40,000 columns, Johnson 1.3, fixed dt 4 ms) with 0, 1, 16 and 100 boxes
of 0.1 m on a 0.45 m grid (a harbour's buildings), one solver thread (``--threads``: more).
Prints (and writes)
the loop's wall time per step, the median of ``--repeat`` runs, with the images the boxes add
and the ratio to the basin without boxes.

With ``--harbour`` also a flowing scene: a dam break (0.35 m onto 0.15 m, spacing 0.04 m,
the defaults: quintic, CFL steps) runs 2 s up a 3 degree beach into 30 random buildings of
0.08-0.3 m (2-7.5 spacings, off the lattice, so the run warns), against the same without
them: loop wall, steps, time per step and structure reflections.

    .venv/bin/python benchmarks/many_structures.py --harbour --out benchmarks/results

Measured on the development machine (2 shared cores, AMD EPYC, load < 1), before and after
the box grid of tews.boundaries.structures (every particle tested against every box, and
every box's boundary particles, before): 100 boxes 81 -> 36-40 ms a step against 28-31 ms
without boxes (1.26-1.38x); 16 boxes 35 -> 31 ms. Harbour: 12.3 s, 523 steps without the
buildings, 32.8 s, 783 steps, 4,194 structure reflections with them. On two threads
(session 15, after the boxes' images in parallel and the guard in chunks): 100 boxes 20.4
against 15.6 ms a step (1.31x; 23.6 ms, about 1.5x, before); harbour 6.8 s without the
buildings, 19.1 s with them (21.2 s before). With the bed mirrored into the buildings (the
beach is a slope; tews.boundaries.structure_bed): 19.3 s, 779 steps, 4,163 reflections on two
threads, 35.6 s (14.2 s without them) on one.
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


def harbour(with_boxes: bool, seed: int = 3) -> dict:
    """The flowing scene of ``--harbour`` (module doc), with or without its buildings."""
    import numpy as np

    rng = np.random.default_rng(seed)
    boxes: list = []
    while len(boxes) < 30:
        x0, y0 = rng.uniform(2.5, 4.6), rng.uniform(0.2, 4.6)
        w, h = rng.uniform(0.08, 0.3), rng.uniform(0.08, 0.3)
        b = [round(x0, 3), round(x0 + w, 3), round(y0, 3), round(y0 + h, 3)]
        if not any(b[0] < o[1] + 0.05 and o[0] < b[1] + 0.05 and b[2] < o[3] + 0.05
                   and o[2] < b[3] + 0.05 for o in boxes):
            boxes.append(b)
    return {"name": "harbour", "dim": 2, "domain": {"x": [0, 5], "y": [0, 5]},
            "bed": {"kind": "slope", "x0": 2.0, "z0": 0.0, "slope_deg": 3.0},
            "water": {"level": 0.15,
                      "regions": [{"x": [0, 1.0], "y": [0, 5], "level": 0.35}]},
            "structures": [{"name": f"b{i}", "x": b[:2], "y": b[2:]}
                           for i, b in enumerate(boxes)] if with_boxes else [],
            "numerics": {"spacing": 0.04}, "duration": 2.0, "outputs": {}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spacing", type=float, default=0.025)
    ap.add_argument("--boxes", type=int, nargs="+", default=[0, 1, 16, 100])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--harbour", action="store_true", help="also the flowing harbour scene")
    ap.add_argument("--threads", type=int, default=1, help="solver threads (default 1)")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)

    import numba

    numba.set_num_threads(args.threads)
    import warnings

    from tews import simulation2d as s2
    from tews.scenario import load_scenario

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
    threads = "one thread" if args.threads == 1 else f"{args.threads} threads"
    head = (f"# Many structures ({time.strftime('%Y-%m-%d')}, {platform.node()}, "
            f"{os.cpu_count()} cores, load {load:.2f}, {threads}, median of {args.repeat})")
    lines = [head, "", "| boxes | particles | structure images | ms / step | vs no boxes |",
             "|---:|---:|---:|---:|---:|"]
    for r in rows:
        ratio = f"{r['ms_per_step'] / base:.2f}x" if base else "-"
        lines.append(f"| {r['boxes']} | {r['particles']} | {r['structure_images']} | "
                     f"{r['ms_per_step']} | {ratio} |")
    if args.harbour:
        lines += ["", "Harbour (a dam break up a 3 degree beach into 30 random buildings, "
                  "spacing 0.04 m, 2 s, one run each):", "",
                  "| buildings | particles | steps | loop wall (s) | ms / step | "
                  "structure reflections |", "|---:|---:|---:|---:|---:|---:|"]
        for with_boxes in (False, True):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                ds, _ = s2.simulate_2d(load_scenario(harbour(with_boxes)))
            r = {"harbour_buildings": 30 if with_boxes else 0,
                 "particles": int(ds.attrs["n_particles"]), "steps": int(ds.attrs["n_steps"]),
                 "wall_s": round(float(ds.attrs["wall_time_s"]), 2),
                 "structure_reflections": int(ds.attrs["structure_reflections"])}
            r["ms_per_step"] = round(1e3 * r["wall_s"] / r["steps"], 1)
            rows.append(r)
            print(r, flush=True)
            lines.append(f"| {r['harbour_buildings']} | {r['particles']} | {r['steps']} | "
                         f"{r['wall_s']} | {r['ms_per_step']} | {r['structure_reflections']} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        stem = "many_structures" + ("" if args.threads == 1 else f"-{args.threads}-threads")
        (args.out / f"{stem}.md").write_text(text)
        (args.out / f"{stem}.json").write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

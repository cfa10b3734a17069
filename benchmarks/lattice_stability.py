"""Still water on a flat bed, 2D square lattice: which (kernel, h_factor) keep it still.

    .venv/bin/python benchmarks/lattice_stability.py [--out DIR] [--quick] [--roundoff]

The still lake: a flat basin 4 x 1 m, walls all round, level 0, bed at -0.5 m, spacing 0.05 m
(1600 particles on tews.setup2d's square lattice), run from rest for a dimensionless time
T = t sqrt(g d) / spacing = 443 (10 s here). Where the square lattice is linearly unstable a
perturbation grows exponentially (rows or columns sliding alternately: the lattice shearing
toward a hexagonal one) until the lattice rearranges (0.06-0.2 m/s, 5-10 mm of surface noise).
Rates are given as sigma spacing / sqrt(g d): dimensionless, the same at any depth and spacing
(exactly so in the linear theory below, where the dynamical matrix scales as g d / spacing^2;
checked by runs at d = 0.1 m, spacing 0.025 m).

Three measures per (kernel, h_factor):

- **theory**: the linear stability of the infinite square lattice under the solver's discrete
  equations (depth by summation with h = h_const / d^(1/2), grad-h factor alpha, the
  variational pressure force of tews.core.momentum2d; no viscosity, no correction), from the
  kernels of tews.core.kernels. A plane wave xi e^(i k.x) of the positions obeys
  xi'' = -D(k) xi with the 2 x 2 matrix D below; the rate is sqrt(-min eigenvalue) over the
  Brillouin zone (65 x 65 points of 0 <= k_x, k_y <= pi / spacing). The walls are mirrors
  (tews.boundaries.walls: images carry their parent's depth, h and alpha), so the basin's modes
  are the lattice's mirror-symmetric standing waves, k = pi (m / n_x, n / n_y) / spacing.
  On a 0.01 grid of h_factor: this gives the stable windows.
- **seeded**: the solver itself, started with the theory's fastest basin mode (the least stable
  one where none grows) at 1e-9 m/s, default physics (Monaghan viscosity alpha 0.05): the
  rate fitted on 3e-9 < vmax < 1e-4, vmax = largest particle speed every 0.1 s; "stable" when
  vmax never exceeds 3x the seed. On the 0.1 grid and at
  each theory window edge (the last stable and first unstable h_factor). A few are rerun
  without viscosity: they must give the theory's rate (they do, to 0.2 %).
- **round-off** (``--roundoff``): the same run from rest with no seed, round-off (3e-14 m/s)
  the only perturbation, fitted on 3e-13 < vmax < 1e-4; "stable" when vmax stays below
  1e-11. This is what a user's still water does, but a rate below about 0.03 does not lift the
  round-off above 1e-11 within T = 443: slow instabilities read as stable here.

Johnson's kernel has a second derivative that jumps at its support edge (f'' = 3/8 inside, 0
outside). Where a lattice distance r sits exactly on the edge (h_factor = r / 2: 1.0, 1.5, 2.0,
2.5, 3.0 on the 0.1 grid) a perturbation moves half of those neighbours in and half stay
out: the dynamics is not linear, the theory (which leaves them out) does not apply, and the
solver's rate is lower than the theory's (0.09-0.22 against 0.12-0.38; 0.65 against 0.67 at
1.0). The other kernels are C2 there.

Writes ``lattice_stability.json`` (every run's series and fit, the theory's rates) and
``lattice_stability.md``. About 6 min on 2 cores once compiled (``--roundoff``: 3-4 min more;
``--quick``: the 0.1 grid only, no edges).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

KERNELS = ("quintic", "cubic", "wendland", "johnson")
H_GRID = tuple(round(0.8 + 0.1 * k, 2) for k in range(23))  # 0.8 ... 3.0
H_FINE = tuple(round(0.8 + 0.01 * k, 2) for k in range(221))  # the theory's grid
G = 9.81
SEED = 1e-9  # m/s, the seeded mode's velocity amplitude
THEORY_STABLE = 1e-3  # a theory rate below this counts as stable (e^0.4 over T = 443)
T_DIMLESS = 10.0 * math.sqrt(G * 0.5) / 0.05  # 443: 10 s at d = 0.5 m, spacing 0.05 m
N_SAMPLES = 100
# (depth, spacing, basin x, basin y): the scan, and the transfer check (the same 80 x 20 lattice)
BASE = (0.5, 0.05, 4.0, 1.0)
OTHER = (0.1, 0.025, 2.0, 0.5)
INVISCID_CHECKS = (("wendland", 1.3), ("johnson", 1.3), ("quintic", 2.0), ("cubic", 1.5),
                   ("wendland", 2.7), ("quintic", 1.0))
TRANSFER_CHECKS = (("quintic", 1.0), ("cubic", 1.5), ("wendland", 1.3), ("johnson", 2.0),
                   ("quintic", 1.3))


# ------------------------------------------------------------------------------- theory
def _radial(kernel: str, q: np.ndarray):
    """sigma_2, f, f', f'' at q (f, f' from tews.core.kernels; f'' by central differences)."""
    from tews.core.kernels import KERNEL_IDS, shape, sigma

    kid = KERNEL_IDS[kernel]
    f = np.array([shape(kid, 2, float(v))[0] for v in q])
    f1 = np.array([shape(kid, 2, float(v))[1] for v in q])
    e = 1e-6
    f2 = np.array([(shape(kid, 2, float(v) + e)[1] - shape(kid, 2, float(v) - e)[1]) / (2 * e)
                   for v in q])
    return sigma(kid, 2), f, f1, f2


_LATTICE_CACHE: dict = {}


def _lattice_terms(kernel: str, h_factor: float):
    """Per lattice vector y (spacing 1, depth 1, h = h_factor) the kernel derivatives."""
    key = (kernel, h_factor)
    if key in _LATTICE_CACHE:
        return _LATTICE_CACHE[key]
    from tews.core.kernels import SUPPORT

    h = h_factor
    reach = int(SUPPORT[kernel] * h) + 2
    j = np.arange(-reach, reach + 1, dtype=float)
    X, Y = (a.ravel() for a in np.meshgrid(j, j))
    r = np.hypot(X, Y)
    keep = r < SUPPORT[kernel] * h
    X, Y, r = X[keep], Y[keep], r[keep]
    q = r / h
    s2, f, f1, f2 = _radial(kernel, q)
    w = s2 / h**2 * f
    vol = 1.0 / w.sum()  # the lattice-sum volume of tews.setup2d: d = 1 exactly
    wr = s2 / h**3 * f1
    wrr = s2 / h**4 * f2
    wh = -s2 / h**3 * (2 * f + q * f1)  # dW/dh = -(2 W + r W_r) / h
    whh = s2 / h**4 * (6 * f + 6 * q * f1 + q * q * f2)
    wrh = -s2 / h**4 * (3 * f1 + q * f2)
    nz = r > 0
    rr = np.where(nz, r, 1.0)
    ex, ey = np.where(nz, X / rr, 0.0), np.where(nz, Y / rr, 0.0)
    wr_r = np.where(nz, wr / rr, 0.0)
    hxx = np.where(nz, wrr * ex * ex + wr_r * (1 - ex * ex), 0.0)
    hyy = np.where(nz, wrr * ey * ey + wr_r * (1 - ey * ey), 0.0)
    hxy = np.where(nz, (wrr - wr_r) * ex * ey, 0.0)
    out = dict(X=X, Y=Y, vol=vol, h=h, s1=vol * wh.sum(), s2=vol * whh.sum(),
               gx=vol * wr * ex, gy=vol * wr * ey, ghx=vol * wrh * ex, ghy=vol * wrh * ey,
               hxx=vol * hxx, hyy=vol * hyy, hxy=vol * hxy)
    _LATTICE_CACHE[key] = out
    return out


def dynamical_matrix(kernel: str, h_factor: float, kx, ky) -> np.ndarray:
    """D(k) (in units of g d / spacing^2; k in 1 / spacing) for arrays kx, ky: (..., 2, 2).

    Linearising, on the uniform lattice (depth d, h, alpha = 1 + h S1 / (2 d) the same
    everywhere), the depth sum, h = h_const d^(-1/2) and the force
    a_i = -(g/2) sum_j V [grad W_ij(h_i) / alpha_i + grad W_ij(h_j) / alpha_j] for positions
    x_i + xi e^(i k.x_i):
        delta d = (i / alpha) G.xi,  delta h = -(h / 2d) delta d,
        delta alpha = i A.xi,
        A = -(3 h S1 / (4 d^2 alpha) + (h / 2d)^2 S2 / alpha) G + (h / 2d) G_h,
        D = (g/2) [ (2 / alpha) K - (h / (2 d alpha^2)) G_h G^T - (1 / alpha^2) G A^T ]
    with G = V sum_y grad W(y) sin(k.y), G_h the same of d(grad W)/dh, K = V sum_y H(y)
    (1 - cos(k.y)) (H the Hessian of W), S1 = V sum_y dW/dh, S2 = V sum_y d2W/dh2 (the sums
    with y = 0 where the term is not zero). D is symmetric (the force is the gradient of the
    energy (g/2) sum_i m_i d_i) and D(k) ~ g d k k^T / |k|^2 |k|^2 as k -> 0 (sound speed
    sqrt(g d)); a negative eigenvalue is a growing mode, rate sqrt(-eigenvalue).
    """
    t = _lattice_terms(kernel, h_factor)
    h, d = t["h"], 1.0
    s1, s2 = t["s1"], t["s2"]
    alpha = 1 + h / (2 * d) * s1
    kx = np.asarray(kx, dtype=float)[..., None]
    ky = np.asarray(ky, dtype=float)[..., None]
    ph = kx * t["X"] + ky * t["Y"]
    sn, cm = np.sin(ph), 1 - np.cos(ph)
    G = np.stack([(t["gx"] * sn).sum(-1), (t["gy"] * sn).sum(-1)], -1)
    Gh = np.stack([(t["ghx"] * sn).sum(-1), (t["ghy"] * sn).sum(-1)], -1)
    kxx, kyy, kxy = ((t[n] * cm).sum(-1) for n in ("hxx", "hyy", "hxy"))
    K = np.stack([np.stack([kxx, kxy], -1), np.stack([kxy, kyy], -1)], -2)
    c1 = -(3 * h * s1 / (4 * d * d * alpha)) - (h / (2 * d)) ** 2 * s2 / alpha
    A = c1 * G + h / (2 * d) * Gh
    outer = lambda a, b: a[..., :, None] * b[..., None, :]  # noqa: E731
    return 0.5 * ((2 / alpha) * K - (h / (2 * d * alpha**2)) * outer(Gh, G)
                  - (1 / alpha**2) * outer(G, A))


def theory_rate(kernel: str, h_factor: float, n: int = 64) -> dict:
    """Fastest growth over the Brillouin zone of the infinite lattice (n + 1 points a side)."""
    k = np.linspace(0.0, math.pi, n + 1)
    kx, ky = (a.ravel() for a in np.meshgrid(k, k))
    D = dynamical_matrix(kernel, h_factor, kx, ky)
    lam, vec = np.linalg.eigh(D)
    i = int(np.argmin(lam[:, 0]))
    return {"rate": math.sqrt(max(-lam[i, 0], 0.0)), "k": [float(kx[i]), float(ky[i])],
            "polarisation": vec[i, :, 0].tolist()}


def basin_mode(kernel: str, h_factor: float, nx: int, ny: int):
    """The fastest (or least stable) mirror-symmetric mode of an nx x ny walled basin:
    (rate, kx, ky, ex, ey), the mode xi_x = ex sin(kx x) cos(ky y), xi_y = ey cos(kx x)
    sin(ky y) with x, y from the walls in spacings. On an edge of the zone (kx or ky 0 or pi)
    only one polarisation fits the walls (D is diagonal there)."""
    kx, ky = (a.ravel() for a in np.meshgrid(math.pi * np.arange(nx + 1) / nx,
                                              math.pi * np.arange(ny + 1) / ny))
    D = dynamical_matrix(kernel, h_factor, kx, ky)
    ok_x = (kx > 0) & (ky < math.pi - 1e-12)  # xi_x does not vanish on the lattice
    ok_y = (kx < math.pi - 1e-12) & (ky > 0)
    both = ok_x & ok_y
    lam, vec = np.linalg.eigh(D)
    lmin = np.where(both, lam[:, 0], np.inf)
    lmin = np.minimum(lmin, np.where(ok_x & ~ok_y, D[:, 0, 0], np.inf))
    lmin = np.minimum(lmin, np.where(ok_y & ~ok_x, D[:, 1, 1], np.inf))
    i = int(np.argmin(lmin))
    e = vec[i, :, 0] if both[i] else (np.array([1.0, 0.0]) if ok_x[i] else np.array([0.0, 1.0]))
    return (math.sqrt(max(-lmin[i], 0.0)), float(kx[i]), float(ky[i]), float(e[0]),
            float(e[1]))


def theory_windows(kernel: str, rates: dict) -> list[tuple[float, float]]:
    return _runs([(h, rates[(kernel, h)] < THEORY_STABLE) for h in H_FINE])


def _runs(points) -> list[tuple[float, float]]:
    """Maximal runs of True over sorted (h, ok) points: [(first, last)]."""
    out, start, last = [], None, None
    for h, ok in sorted(points):
        if ok and start is None:
            start = h
        if not ok and start is not None:
            out.append((start, last))
            start = None
        last = h
    if start is not None:
        out.append((start, last))
    return out


# ------------------------------------------------------------------------------ the runs
def flat_case(kernel: str, h_factor: float, depth: float = 0.5, spacing: float = 0.05,
              lx: float = 4.0, ly: float = 1.0, duration: float = 10.0,
              viscosity: bool = True) -> dict:
    case = {"name": "flat-still-lake", "dim": 2, "domain": {"x": [0, lx], "y": [0, ly]},
            "bed": {"kind": "flat", "z": -depth}, "water": {"level": 0.0},
            "walls": {"x_min": "wall", "x_max": "wall", "y_min": "wall", "y_max": "wall"},
            "numerics": {"spacing": spacing, "h_factor": h_factor, "cfl": 0.25,
                         "kernel": kernel},
            "duration": duration,
            "outputs": {"gauges": [{"name": "G", "x": lx / 2, "y": ly / 2}], "gauge_dt": 0.1}}
    if not viscosity:
        case["physics"] = {"viscosity": None}
    return case


def measure(kernel: str, h_factor: float, geometry=BASE, seed: bool = True,
            viscosity: bool = True) -> dict:
    """vmax(t) of the still lake (seeded with the theory's basin mode, or from rest)."""
    from tews import simulation2d as s2
    from tews.scenario import Scenario

    depth, spacing, lx, ly = geometry
    unit = math.sqrt(G * depth) / spacing  # 1/s
    duration = T_DIMLESS / unit
    sc = Scenario.model_validate(flat_case(kernel, h_factor, depth, spacing, lx, ly, duration,
                                           viscosity))
    run = s2.build_run_2d(sc)
    n = run.n
    mode = None
    if seed:
        nx, ny = int(round(lx / spacing)), int(round(ly / spacing))
        mode = basin_mode(kernel, h_factor, nx, ny)
        _, kx, ky, ex, ey = mode
        x, y = run.state[s2.ig.X, :n] / spacing, run.state[s2.ig.Y, :n] / spacing
        run.state[s2.ig.U, :n] = SEED * ex * np.sin(kx * x) * np.cos(ky * y)
        run.state[s2.ig.V, :n] = SEED * ey * np.cos(kx * x) * np.sin(ky * y)
    s2.accelerations(run)
    times, vmax, failed = [], [], None
    t0 = time.perf_counter()
    for k in range(1, N_SAMPLES + 1):
        t = duration * k / N_SAMPLES
        try:
            s2.advance(run, t)
        except Exception as exc:  # noqa: BLE001 - a blown-up run is a result too
            failed = f"{type(exc).__name__}: {exc}"
            break
        n = run.n
        times.append(t)
        vmax.append(float(np.hypot(run.state[s2.ig.U, :n], run.state[s2.ig.V, :n]).max()))
    wall = time.perf_counter() - t0
    times, vmax = np.array(times), np.array(vmax)
    lo, hi = (3 * SEED, 1e-4) if seed else (3e-13, 1e-4)
    sel = (vmax > lo) & (vmax < hi)
    rate = None
    if sel.sum() >= 3:
        rate = float(np.polyfit(times[sel], np.log(vmax[sel]), 1)[0])
    if seed:  # a stable mode never exceeds its starting velocity (energy conservation)
        stable = failed is None and bool(vmax.max() < 3 * SEED)
    else:
        stable = failed is None and bool(vmax.max() < 1e-11)
    out = {"kernel": kernel, "h_factor": h_factor, "depth": depth, "spacing": spacing,
           "seeded": seed, "viscosity": viscosity, "n_particles": int(run.n0),
           "duration_s": duration, "steps": int(run.steps), "wall_s": wall,
           "t": [round(v, 4) for v in times.tolist()],
           "vmax": [float(f"{v:.4g}") for v in vmax.tolist()],
           "vmax_final": float(vmax[-1]) if vmax.size else None,
           "vmax_max": float(vmax.max()) if vmax.size else None,
           "rate_per_s": rate, "rate": None if rate is None else rate / unit,
           "fit_points": int(sel.sum()), "stable": stable, "failed": failed}
    if mode is not None:
        out["mode"] = {"theory_rate": mode[0], "k": [mode[1], mode[2]], "polarisation":
                       [mode[3], mode[4]]}
    return out


def scan(quick: bool, roundoff: bool) -> dict:
    t0 = time.perf_counter()
    rates = {(k, h): theory_rate(k, h)["rate"] for k in KERNELS for h in H_FINE}
    theory_s = time.perf_counter() - t0
    print(f"  theory: {len(rates)} (kernel, h_factor) in {theory_s:.1f} s", file=sys.stderr)
    runs = []

    def one(kernel, h, **kw):
        r = measure(kernel, h, **kw)
        runs.append(r)
        rate = "-" if r["rate"] is None else f"{r['rate']:.4f}"
        th = r.get("mode", {}).get("theory_rate")
        print(f"  {kernel:8s} {h:4.2f} d={r['depth']} seed={int(r['seeded'])} "
              f"visc={int(r['viscosity'])}: {'stable  ' if r['stable'] else 'UNSTABLE'} rate "
              f"{rate} (theory {'-' if th is None else f'{th:.4f}'}) vmax {r['vmax_max']:.2e}"
              f"  {r['wall_s']:.2f} s", file=sys.stderr, flush=True)

    grid = set()
    for kernel in KERNELS:
        hs = set(H_GRID)
        if not quick:  # each edge of a theory window: its last stable and first unstable h
            for a, b in theory_windows(kernel, rates):
                for h in (a, round(a - 0.01, 2), b, round(b + 0.01, 2)):
                    if H_FINE[0] <= h <= H_FINE[-1]:
                        hs.add(h)
        for h in sorted(hs):
            grid.add((kernel, h))
            one(kernel, h)
    for kernel, h in INVISCID_CHECKS:
        one(kernel, h, viscosity=False)
    for kernel, h in TRANSFER_CHECKS:
        one(kernel, h, geometry=OTHER)
    if roundoff:
        for kernel in KERNELS:
            for h in H_GRID:
                one(kernel, h, seed=False)
    return {"theory": rates, "theory_s": theory_s, "runs": runs}


# -------------------------------------------------------------------------------- report
def _pick(runs, kernel, h, geometry=BASE, seeded=True, viscosity=True):
    for r in runs:
        if (r["kernel"], r["h_factor"], r["depth"], r["seeded"], r["viscosity"]) == (
                kernel, h, geometry[0], seeded, viscosity):
            return r
    return None


def measured_windows(runs, kernel: str) -> list[tuple[float, float]]:
    return _runs([(r["h_factor"], r["stable"]) for r in runs if r["kernel"] == kernel
                  and r["depth"] == BASE[0] and r["seeded"] and r["viscosity"]])


def report(res: dict, header: str) -> str:
    rates, runs = res["theory"], res["runs"]
    roundoff = any(not r["seeded"] for r in runs)

    def fmt_run(r):
        if r is None:
            return ""
        if r["stable"]:
            return "stable"
        return "**unstable**" if r["rate"] is None else f"**{r['rate']:.3f}**"

    def fmt_th(x):
        return "stable" if x < THEORY_STABLE else f"**{x:.3f}**"

    n_part = runs[0]["n_particles"]
    lines = [header, "",
             "Growth rate of the still lake's fastest mode on the square lattice, in units of "
             "sqrt(g d) / spacing (multiply by 44.3 for 1/s at d = 0.5 m, spacing 0.05 m; "
             "bold: unstable). *theory*: the linear stability of the infinite lattice, no "
             "viscosity (module docstring). *seeded*: the solver (default viscosity) started "
             "with the theory's fastest basin mode at 1e-9 m/s, fitted on 3e-9 < vmax < 1e-4, "
             f"for T = t sqrt(g d) / spacing = {T_DIMLESS:.0f} (10 s, {n_part} particles); "
             "stable: vmax never above 3x the seed. Johnson at h_factor 1.0, 1.5, 2.0, 2.5, 3.0: "
             "a neighbour on the support edge, where its second derivative jumps; the linear "
             "theory does not apply there (module docstring)."
             + (" *round-off*: from rest, no seed, stable: vmax below 1e-11 m/s throughout "
                "(blind to rates below about 0.03)." if roundoff else ""), ""]
    cols = ["theory", "seeded"] + (["round-off"] if roundoff else [])
    lines += ["| h_factor | " + " | ".join(f"{k} {c}" for k in KERNELS for c in cols) + " |",
              "|---|" + "---|" * (len(KERNELS) * len(cols))]
    hs = sorted({r["h_factor"] for r in runs if r["depth"] == BASE[0]})
    for h in hs:
        cells = []
        for k in KERNELS:
            cells.append(fmt_th(rates[(k, h)]) if (k, h) in rates else "")
            cells.append(fmt_run(_pick(runs, k, h)))
            if roundoff:
                cells.append(fmt_run(_pick(runs, k, h, seeded=False)))
        lines.append(f"| {h:.2f} | " + " | ".join(cells) + " |")
    lines += ["", "Stable windows of h_factor (ends included): theory on a 0.01 grid; seeded runs "
              "on the 0.1 grid plus each theory edge and its unstable neighbour.", "",
              "| kernel | theory | seeded runs |", "|---|---|---|"]
    for k in KERNELS:
        tw = ", ".join(f"{a:.2f}-{b:.2f}" if a != b else f"{a:.2f}"
                       for a, b in theory_windows(k, rates)) or "none"
        mw = ", ".join(f"{a:.2f}-{b:.2f}" if a != b else f"{a:.2f}"
                       for a, b in measured_windows(runs, k)) or "none"
        lines.append(f"| {k} | {tw} | {mw} |")
    inv = [r for r in runs if not r["viscosity"]]
    if inv:
        lines += ["", "The theory against the solver without viscosity (seeded, basin mode):", "",
                  "| kernel | h_factor | theory (basin mode) | solver, no viscosity | "
                  "solver, default viscosity |", "|---|---|---|---|---|"]
        for r in inv:
            v = _pick(runs, r["kernel"], r["h_factor"])
            lines.append(f"| {r['kernel']} | {r['h_factor']:.2f} | "
                         f"{r['mode']['theory_rate']:.4f} | "
                         f"{'-' if r['rate'] is None else format(r['rate'], '.4f')} | "
                         f"{'-' if v is None or v['rate'] is None else format(v['rate'], '.4f')} |")
    other = [r for r in runs if r["depth"] == OTHER[0]]
    if other:
        lines += ["", f"Transfer: the same seeded runs at d = {OTHER[0]} m, spacing {OTHER[1]} m "
                  f"(the same {other[0]['n_particles']} particles, "
                  f"{other[0]['duration_s']:.1f} s):",
                  "", "| kernel | h_factor | d 0.5 m, spacing 0.05 m | d 0.1 m, spacing 0.025 m | "
                  "1/s at d 0.5 | 1/s at d 0.1 |", "|---|---|---|---|---|---|"]
        for r in other:
            b = _pick(runs, r["kernel"], r["h_factor"])

            def rr(x):
                return "stable" if x["stable"] else (
                    "-" if x["rate"] is None else f"{x['rate']:.4f}")

            def ps(x):
                return "-" if x["rate_per_s"] is None or x["stable"] else f"{x['rate_per_s']:.2f}"
            lines.append(f"| {r['kernel']} | {r['h_factor']:.2f} | {rr(b)} | {rr(r)} | {ps(b)} |"
                         f" {ps(r)} |")
    wall = sum(r["wall_s"] for r in runs)
    lines += ["", f"{len(runs)} runs, {wall:.0f} s of stepping; the theory "
              f"({len(rates)} points) {res['theory_s']:.0f} s."]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"))
    ap.add_argument("--quick", action="store_true", help="the 0.1 grid only, no window edges")
    ap.add_argument("--roundoff", action="store_true",
                    help="also run the 0.1 grid from rest, round-off the only perturbation")
    args = ap.parse_args(argv)
    from tews.bench.study import machine, write_results
    from tews.simulation2d import _compile_once

    _compile_once()
    res = scan(args.quick, args.roundoff)
    flags = "".join(f" --{f}" for f in ("quick", "roundoff") if getattr(args, f))
    header = (f"Produced by `benchmarks/lattice_stability.py{flags}` on {machine()}, "
              f"{time.strftime('%Y-%m-%d')}.")
    rates = res["theory"]
    write_results(args.out, "lattice_stability",
                  {"header": header, "t_dimless": T_DIMLESS, "seed_m_s": SEED,
                   "theory_stable_below": THEORY_STABLE,
                   "windows_theory": {k: theory_windows(k, rates) for k in KERNELS},
                   "windows_seeded": {k: measured_windows(res["runs"], k) for k in KERNELS},
                   "theory": {k: {f"{h:.2f}": rates[(k, h)] for h in H_FINE} for k in KERNELS},
                   "runs": res["runs"]},
                  report(res, header), indent=None, separators=(",", ":"))
    return 0


if __name__ == "__main__":
    sys.exit(main())

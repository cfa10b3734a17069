"""PNG comparisons for `tews validate --plots DIR` (matplotlib, Agg backend)."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _profile(chk, path, ylabel, model_key, exact_key, title, bed=None):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.2))
    p = chk.plot
    ax.plot(p["x"], p[exact_key], "k-", lw=1.2, label="exact")
    ax.plot(p["x"], p[model_key], "C3--", lw=1.2, label=f"tews ({chk.n_particles} particles)")
    if bed is not None:
        ax.fill_between(p["x"], p[bed], np.nanmin(p[bed]), color="0.85", lw=0)
    ax.set_xlabel("x [m]")
    ax.set_ylabel(ylabel)
    err = chk.rows[0]
    ax.set_title(f"{title}: {err.measure} error {err.error:.3g} {err.unit}", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _gauges(chk, path):
    """Zhou-Teng: model gauges against the lab (the paper's Figure 3 layout)."""
    plt = _plt()
    p = chk.plot
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for ax, g in zip(axes, ("g1", "g2")):
        ax.plot(p["lab_t"], 1000 * p["lab"][g], "k-", lw=1, label="lab (Zhou & Teng 2010)")
        ax.plot(p["t"], 1000 * p["model"][g], "C3--", lw=1.2, label="tews (NSWE)")
        ax.set_ylabel(f"eta at {g} [mm]")
        ax.set_xlim(0, p["t"][-1])
        ax.legend(fontsize=8)
    axes[-1].set_xlabel("t [s] after release")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _watts(chk, path):
    plt = _plt()
    p = chk.plot
    names = list(p["model"])
    fig, axes = plt.subplots(len(names), 1, figsize=(7, 1.8 * len(names)), sharex=True)
    for ax, g in zip(np.atleast_1d(axes), names):
        ax.plot(p["t"], 1000 * p["converged"][g], "k-", lw=1,
                label=f"converged ({chk.attrs.get('converged_particles', '4x')} particles)")
        ax.plot(p["t"], 1000 * p["model"][g], "C3--", lw=1.2, label="paper's settings (238 particles)")
        ax.set_ylabel(f"eta [mm]\n{g}", fontsize=8)
    np.atleast_1d(axes)[0].legend(fontsize=7, loc="lower right")
    np.atleast_1d(axes)[-1].set_xlabel("t [s]")
    fig.suptitle("watts-c2 (Watts et al. 2001, case c2): gauges", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _synolakis(chk, path):
    plt = _plt()
    p = chk.plot
    times = sorted(set(p["model"]) & {int(t) for t in p["lab"]})
    fig, axes = plt.subplots(len(times), 1, figsize=(7, 1.7 * len(times)), sharex=True)
    for ax, t in zip(np.atleast_1d(axes), times):
        xl, el = p["lab"][float(t)]
        xm, em = p["model"][t]
        ax.plot(xl, el, "k.", ms=3, label="lab (Synolakis 1987)")
        ax.plot(xm, em, "C3-", lw=1, label="tews")
        ax.set_xlim(-2, 20)
        ax.set_ylabel(f"eta/d\nt/T={t}", fontsize=8)
    np.atleast_1d(axes)[0].legend(fontsize=7)
    np.atleast_1d(axes)[-1].set_xlabel("x/d")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _runup(chk, path):
    plt = _plt()
    p = chk.plot
    fig, ax = plt.subplots(figsize=(7, 3))
    ax.plot(p["t_ref"], p["runup_ref"], "k-", lw=1, label="analytical (Carrier, Wu & Yeh 2003)")
    ax.plot(p["t"], p["runup"], "C3--", lw=1.2, label=f"tews ({chk.n_particles} particles)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("shoreline elevation [m]")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def draw(checks, out_dir: Path) -> list[Path]:
    """Write one PNG per case that has plot data; returns the paths written."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for chk in checks:
        if chk.case == "dam-break-structure":
            # the paper's Figures 5 and 6 (force, velocity, snapshots): tews.validation.cases2d
            from tews.validation.cases2d import plot_dam_break_structure

            written += [Path(p) for p in plot_dam_break_structure(out_dir)]
            continue
        if chk.case == "dam-break-structure-fine":
            # the force at the paper's spacing and at the fine one (runs of the checks if made)
            from tews.validation.cases2d import plot_dam_break_spacings

            written.append(Path(plot_dam_break_spacings(out_dir)))
            continue
        if chk.case == "enet-grilli":
            from tews.validation import enet_grilli as eg

            if "ds" in eg.LAST:
                written.append(Path(eg.plot_enet_grilli(out_dir, ds=eg.LAST["ds"],
                                                        d=eg.LAST["d"])))
            continue
        if not chk.plot:
            continue
        path = out_dir / f"{chk.case}.png"
        if chk.case in ("stoker", "ritter"):
            _profile(chk, path, "depth [m]", "depth", "exact", chk.case.capitalize() + " dam break, t = 1 s")
        elif chk.case == "lake-at-rest":
            continue
        elif chk.case == "thacker":
            _profile(chk, path, "surface [m]", "eta", "exact", "Thacker bowl after 2 periods", bed="bed")
        elif chk.case == "zhou-teng":
            _gauges(chk, path)
        elif chk.case == "watts-c2":
            _watts(chk, path)
        elif chk.case == "synolakis":
            _synolakis(chk, path)
        elif chk.case == "carrier-greenspan":
            _runup(chk, path)
        elif callable(chk.plot.get("draw")):
            chk.plot["draw"](path)
        else:
            continue
        written.append(path)
    return written

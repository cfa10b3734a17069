"""Validation of ``enet-grilli`` (NTHMP BP3; Enet & Grilli 2007) against the lab gauge records.

    rows = check_enet_grilli()            # d = 61 mm, spacing 0.02 m, 3.0 s, Tinti transfer
    rows = check_enet_grilli(d=140, transfer="none")

Rows in the convention of tews.validation.cases2d (``error``/``bound`` in ``unit``). Measures,
per gauge recorded for that experiment (positions and their sources: tews.cases.enet_grilli):

- the first trough: the deepest point of the first stretch of the series below half its minimum
  over [0, t_end] (so a shallow early dip does not count, and a later, slightly deeper trough
  of the wave train does not either); its height (error in % of the lab's) and time (s);
- the crest that follows: the maximum in [t_trough, t_trough + 1 s]; height (%) and time (s);
- the RMS difference of the series over [0, t_end] on the lab's times, in % of the lab's
  largest |eta| there.
The same rule is applied to the simulated and to the measured series; the lab series is the
average of the two repeat runs (``gNave``) where the file has it, else the mean of the runs it
has (``d149g124.txt`` holds g2 and g4 from one run only). No time shift: the records and the
slide motion (kinematics.txt) share t = 0 at the release.

No bounds: every figure is reported. The model is depth-averaged and hydrostatic (NSWE, no
frequency dispersion), the slide is 3D and deep for its length (d / b' = 0.2 at release, the
depth at g3 is 2 b; the slide is the lab's saucer, or with ``shape="semi_ellipse"`` the
contract's semi-ellipse of the same volume); the paper's own landslide comparison (watts-c2,
1D) is against a converged
run, not against a lab. A bound on these figures would have to be chosen after seeing them.
"""
from __future__ import annotations

import numpy as np

from tews.validation.references import ReferenceDataMissing, data_dir

FOLDER = "nthmp_bp03_enet_grilli_2007_3d_rigid_slide_lab"
CREST_WINDOW = 1.0  # s after the trough in which the following crest is looked for
THRESHOLD = 0.5  # fraction of the minimum that starts the first trough


def lab_gauges(d: int = 61) -> tuple[np.ndarray, dict]:
    """(t [s], {gauge: eta [m]}) of the lab records for submergence d (mm), rows with a missing
    value in a kept column dropped (the files end with rows of t only); mm converted to m."""
    from tews.cases.enet_grilli import RECORDED

    path = data_dir() / FOLDER / f"d{d}{RECORDED[d]}.txt"
    if not path.is_file():
        raise ReferenceDataMissing(f"reference data file {path} is missing")
    with path.open() as f:
        header = f.readline().split()
    raw = np.genfromtxt(path, delimiter="\t", skip_header=1, invalid_raise=False)
    col = {name: k for k, name in enumerate(header)}
    picks = {}
    for g in ("g1", "g2", "g3", "g4"):
        if f"{g}ave" in col:
            picks[g] = [col[f"{g}ave"]]
        else:
            runs = [k for name, k in col.items() if name.startswith(f"{g}r")]
            if runs:
                picks[g] = runs
    keep = np.isfinite(raw[:, [0] + [k for ks in picks.values() for k in ks]]).all(axis=1)
    raw = raw[keep]
    return raw[:, 0], {g: 1e-3 * raw[:, ks].mean(axis=1) for g, ks in picks.items()}


def trough_and_crest(t, eta, t_end: float):
    """((trough, t_trough), (crest, t_crest)) by the rule of the module docstring."""
    t = np.asarray(t, dtype=float)
    eta = np.nan_to_num(np.asarray(eta, dtype=float), nan=0.0)  # dry: no surface signal
    inside = t <= t_end
    t, eta = t[inside], eta[inside]
    low = eta <= THRESHOLD * eta.min()
    start = int(np.argmax(low))
    stop = start + int(np.argmin(low[start:])) if not low[start:].all() else eta.size
    k = start + int(np.argmin(eta[start:stop]))
    after = (t >= t[k]) & (t <= t[k] + CREST_WINDOW)
    j = int(np.flatnonzero(after)[np.argmax(eta[after])])
    return (float(eta[k]), float(t[k])), (float(eta[j]), float(t[j]))


def gauge_metrics(ds, d: int = 61, t_end: float | None = None) -> dict:
    """Per gauge: simulated and lab trough/crest (height m, time s) and the RMS difference."""
    t_lab, lab = lab_gauges(d)
    t_sim = ds["time"].values
    t_end = float(t_sim[-1]) if t_end is None else float(t_end)
    out = {}
    for g, lab_eta in lab.items():
        eta = ds["eta"].sel(gauge=g).values
        window = t_lab <= t_end
        sim_on_lab = np.interp(t_lab[window], t_sim, np.nan_to_num(eta, nan=0.0))
        scale = float(np.max(np.abs(lab_eta[window])))
        rms = float(np.sqrt(np.mean((sim_on_lab - lab_eta[window]) ** 2)))
        out[g] = {"sim": trough_and_crest(t_sim, eta, t_end),
                  "lab": trough_and_crest(t_lab, lab_eta, t_end),
                  "rms": rms, "lab_max": scale, "rms_over_max": rms / scale}
    return out


def _pct(value, reference):
    return 100.0 * abs(value - reference) / abs(reference)


LAST: dict = {}  # the last check's result dataset and d


def check_enet_grilli(spacing: float = 0.02, d: int = 61, transfer: str = "tinti",
                      duration: float = 3.0) -> list[dict]:
    from tews.cases import get_case
    from tews.validation.cases2d import _row, _simulate

    ds, run, wall = _simulate(get_case("enet-grilli", d=d, spacing=spacing, duration=duration,
                                       transfer=transfer))
    LAST.update(ds=ds, d=d)  # for `tews validate --plots` (plots.draw), not a second run
    m = gauge_metrics(ds, d, duration)
    c = f"enet-grilli (d = {d} mm)"
    rows = []
    for g, v in m.items():
        (s_lo, st_lo), (s_hi, st_hi) = v["sim"]
        (l_lo, lt_lo), (l_hi, lt_hi) = v["lab"]
        rows += [
            _row(c, f"{g} first trough (m)", s_lo, l_lo, _pct(s_lo, l_lo), None, wall, ds,
                 note="% of the lab trough"),
            _row(c, f"{g} first trough time (s)", st_lo, lt_lo, abs(st_lo - lt_lo), None, wall, ds,
                 unit="s"),
            _row(c, f"{g} following crest (m)", s_hi, l_hi, _pct(s_hi, l_hi), None, wall, ds,
                 note="% of the lab crest; max within 1 s after the trough"),
            _row(c, f"{g} following crest time (s)", st_hi, lt_hi, abs(st_hi - lt_hi), None, wall,
                 ds, unit="s"),
            _row(c, f"{g} RMS over 0-{duration:g} s (m)", v["rms"], v["lab_max"],
                 100 * v["rms_over_max"], None, wall, ds, note="% of the lab's max |eta|"),
        ]
    rows.append(_row(c, "mass relative error", float(ds.attrs["mass_relative_error"]), 0.0,
                     100 * abs(float(ds.attrs["mass_relative_error"])), None, wall, ds,
                     note=f"transfer {transfer}; spacing {spacing:g} m"))
    return rows


def plot_enet_grilli(out_dir, ds=None, d: int = 61, spacing: float = 0.02,
                     transfer: str = "tinti", duration: float = 3.0):
    """``enet_grilli_d{d}.png`` in out_dir: each gauge's simulated series against the lab's."""
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tews.cases import get_case
    from tews.cases.enet_grilli import gauge_positions

    if ds is None:
        from tews.validation.cases2d import _simulate

        ds, _, _ = _simulate(get_case("enet-grilli", d=d, spacing=spacing, duration=duration,
                                      transfer=transfer))
    t_lab, lab = lab_gauges(d)
    pos = gauge_positions(d)
    fig, axes = plt.subplots(len(lab), 1, figsize=(7, 2.2 * len(lab)), sharex=True)
    for ax, (g, eta) in zip(np.atleast_1d(axes), lab.items()):
        keep = t_lab <= ds["time"].values[-1]
        ax.plot(t_lab[keep], 1e3 * eta[keep], "k-", lw=1, label="lab (Enet & Grilli 2007)")
        ax.plot(ds["time"].values, 1e3 * ds["eta"].sel(gauge=g).values, "r-", lw=1.2,
                label=f"tews 2D ({ds.attrs['n_particles']} particles)")
        ax.set_ylabel(f"{g} eta (mm)")
        ax.set_title(f"{g} at x = {pos[g][0]:g} m, y = {pos[g][1]:g} m", fontsize=9)
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].legend(fontsize=8)
    np.atleast_1d(axes)[-1].set_xlabel("time (s)")
    fig.tight_layout()
    path = Path(out_dir) / f"enet_grilli_d{d}.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path

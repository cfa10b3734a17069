"""`tews run` on a 2D scenario with run-up transects, a structure and a maxima grid: the
summary names every transect (a 2D result has one run-up per transect, where 1D has one
shoreline), each structure's peak force and the grid's highest surface, as the result file
has them. A real subprocess and file."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import xarray as xr

SCENARIO = {
    "name": "transects-2d", "dim": 2,
    "domain": {"x": [0.0, 1.0], "y": [0.0, 0.5]},
    "bed": {"kind": "slope", "x0": 0.6, "z0": 0.0, "slope_deg": 10.0, "z_min": -0.1},
    "water": {"level": 0.0, "regions": [{"x": [0.0, 0.3], "y": [0.0, 0.5], "level": 0.05}]},
    "numerics": {"spacing": 0.05},
    "duration": 0.05,
    "outputs": {"gauge_dt": 0.01,
                "transects": [{"name": "T1", "x": [0.9, 0.2], "y": [0.25, 0.25]},
                              {"name": "T2", "x": [0.9, 0.2], "y": [0.1, 0.1]}],
                "maxima": {"x": [0.0, 1.0], "y": [0.0, 0.5], "spacing": 0.05}},
    "structures": [{"name": "block", "kind": "box", "x": [0.8, 0.9], "y": [0.2, 0.3]}],
}


def test_run_2d_with_transects_summarises_each(tmp_path):
    path = tmp_path / "s.json"
    path.write_text(json.dumps(SCENARIO))
    out = tmp_path / "r.nc"
    r = subprocess.run([sys.executable, "-m", "tews.cli", "run", str(path), "-o", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "transect T1: run-up max" in r.stdout and "transect T2: run-up max" in r.stdout
    with xr.open_dataset(out) as ds:
        assert ds["max_runup"].dims == ("transect",) and ds.sizes["transect"] == 2
        fx, fy = ds["force_x"].values[0], ds["force_y"].values[0]
        k = int(np.argmax(np.hypot(fx, fy)))
        peak, t_peak = float(np.hypot(fx, fy)[k]), float(ds["time"].values[k])
        grid = ds["max_eta"].values
        highest = float(np.nanmax(grid))
    assert peak > 0.0 and fx[k] < 0.0  # the deeper seaward face pushes the block up the slope
    assert f"structure block: peak force {peak:.4g} N at {t_peak:.3g} s" in r.stdout, r.stdout
    assert f"maxima grid: highest surface {highest:+.4g} m" in r.stdout, r.stdout


def test_run_says_what_the_settle_did(tmp_path):
    """The settle before t = 0 is not in the loop's wall time: the summary says its steps and
    time, and where the run started when it did not converge."""
    from tews.cli import format_summary

    lake = {"name": "lake-2d", "dim": 2, "domain": {"x": [0.0, 1.0], "y": [0.0, 0.5]},
            "bed": {"kind": "slope", "x0": 0.0, "z0": -0.05, "slope_deg": 5.0, "z_min": -0.2},
            "water": {"level": 0.0}, "numerics": {"spacing": 0.05}, "duration": 0.05,
            "outputs": {}}
    path = tmp_path / "lake.json"
    path.write_text(json.dumps(lake))
    r = subprocess.run([sys.executable, "-m", "tews.cli", "run", str(path), "-o",
                        str(tmp_path / "lake.nc"), "--json"], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    settle = summary["settle"]
    assert settle["steps"] > 0 and settle["converged"] and settle["kept"]
    assert "settle: still water settled in" in format_summary(summary)
    stalled = dict(summary, settle=dict(settle, converged=False, kept=False,
                                        final_speed_m_s=0.5))
    line = [s for s in format_summary(stalled).splitlines() if "settle" in s][0]
    assert "without converging" in line and "from the laid state" in line

"""From a result Dataset (contract.md, "Result") to what the service keeps and serves.

- ``summarize(ds)``: the headline results stored in the index (max run-up, each gauge's peak,
  trough and arrival time, structure force maxima, timings); computed by the worker right after
  a run and by ``store reindex`` from the files.
- ``gauges_json``, ``runup_json``, ``forces_json``, ``maxima_json``: dashboard JSON in the shape
  chart libraries take directly: for each series an array of times, arrays of values, and units.
  Non-finite values (dry gauges) become ``null``.

Variables that a result does not have (no run-up asked, 1D without structures) are simply absent
from the summary; 2D results (``v``, ``force_x``, ``max_eta``) are handled when present.
"""
from __future__ import annotations

import functools
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from tews.outputs.dataset import settle_summary

UNITS = {"time": "s", "eta": "m", "depth": "m", "u": "m/s", "v": "m/s", "shoreline_x": "m",
         "runup": "m", "force_x": "N", "force_y": "N", "x": "m", "y": "m", "max_eta": "m"}
GAUGE_VARIABLES = ("eta", "depth", "u", "v")


def _f(value) -> float | None:
    """A JSON-safe float: None for NaN, inf or missing."""
    if value is None:
        return None
    v = float(value)
    return v if math.isfinite(v) else None


def _series(a: np.ndarray, stride: int = 1) -> list:
    a = np.asarray(a, dtype=float)[::stride]
    out = a.tolist()
    if not np.isfinite(a).all():
        bad = np.flatnonzero(~np.isfinite(a))
        for i in bad:
            out[i] = None
    return out


def _labels(values) -> list[str]:
    return [v.decode() if isinstance(v, bytes) else str(v) for v in np.asarray(values).tolist()]


def arrival_time(time: np.ndarray, eta: np.ndarray, fraction: float = 0.05,
                 threshold_m: float = 0.0) -> float | None:
    """First time the surface at a gauge departs from its initial level by a visible amount.

    The amount is ``max(threshold_m, fraction * max|eta - eta(0)|)``. A gauge dry at the start
    (NaN) is reached when it first gets wet. None when nothing arrives.
    """
    eta = np.asarray(eta, dtype=float)
    time = np.asarray(time, dtype=float)
    if eta.size == 0:
        return None
    finite = np.isfinite(eta)
    if not finite[0]:
        wet = np.flatnonzero(finite)
        return float(time[wet[0]]) if wet.size else None
    dev = np.abs(np.where(finite, eta - eta[0], 0.0))
    peak = float(dev.max())
    if peak <= 1e-9:
        return None
    level = max(threshold_m, fraction * peak)
    hit = np.flatnonzero(dev >= level)
    return float(time[hit[0]]) if hit.size else None


def _runup_extremes(ds) -> tuple[float | None, float | None]:
    """(max_runup, min_runup): the 1D scalars, or in 2D the extremes over the transects (None
    where nothing was recorded or no transect was ever wet)."""
    out = []
    for key, pick in (("max_runup", np.nanmax), ("min_runup", np.nanmin)):
        values = ds[key].values if key in ds else None
        if values is None or not np.isfinite(values).any():
            out.append(None)
        else:
            out.append(_f(pick(values)))
    return out[0], out[1]


def summarize(ds, arrival_fraction: float = 0.05, arrival_threshold_m: float = 0.0) -> dict:
    """Headline results of a run, JSON-safe."""
    out: dict[str, Any] = {}
    attrs = ds.attrs
    for key in ("n_particles", "n_steps"):
        if key in attrs:
            out[key] = int(attrs[key])
    for key in ("wall_time_s", "compile_time_s"):
        if key in attrs:
            out[key] = _f(attrs[key])
    if "tews_version" in attrs:
        out["tews_version"] = str(attrs["tews_version"])
    if "lattice_stable" in attrs:  # 2D: tews.lattice.square_lattice_stable
        out["lattice_stable"] = bool(attrs["lattice_stable"])
    # the guards' counts (a health figure: particles a step carried past a wall or into a
    # structure, put back), and the still water's settle before t = 0, which wall_time_s
    # (the loop) does not count
    guards = {k: int(attrs[k]) for k in ("wall_reflections", "structure_reflections")
              if k in attrs}
    if guards:
        out["guards"] = guards
    settle = settle_summary(attrs)
    if settle:
        out["settle"] = settle
    # 1D's shoreline, or in 2D the extremes over the transects (each is in "transects")
    out["max_runup"], out["min_runup"] = _runup_extremes(ds)
    if "transect" in ds.coords and "max_runup" in ds:
        out["transects"] = [{"name": name, "max_runup": _f(ds["max_runup"].values[i]),
                             "min_runup": _f(ds["min_runup"].values[i])}
                            for i, name in enumerate(_labels(ds["transect"].values))]
    gauges = []
    if "eta" in ds and "gauge" in ds.coords:
        time = ds["time"].values
        eta_all = ds["eta"].transpose("gauge", "time").values
        names = _labels(ds["gauge"].values)
        gx = ds["gauge_x"].values if "gauge_x" in ds else [None] * len(names)
        gy = ds["gauge_y"].values if "gauge_y" in ds else [None] * len(names)
        for i, name in enumerate(names):
            eta = eta_all[i]
            finite = np.isfinite(eta)
            gauges.append({
                "name": name,
                "x": _f(gx[i]),
                "y": _f(gy[i]),
                "peak": _f(np.max(eta[finite])) if finite.any() else None,
                "trough": _f(np.min(eta[finite])) if finite.any() else None,
                "arrival_time": arrival_time(time, eta, arrival_fraction, arrival_threshold_m),
            })
    out["gauges"] = gauges
    peaks = [g["peak"] for g in gauges if g["peak"] is not None]
    out["max_eta"] = max(peaks) if peaks else None
    if "force_x" in ds and "structure" in ds.coords:
        structures = []
        for i, name in enumerate(_labels(ds["structure"].values)):
            item = {"name": name}
            for var in ("force_x", "force_y"):
                if var in ds:
                    a = ds[var].transpose("structure", "time").values[i]
                    item[f"max_abs_{var}"] = _f(np.nanmax(np.abs(a))) if np.isfinite(a).any() else None
            structures.append(item)
        out["structures"] = structures
    if "max_eta" in ds and ds["max_eta"].ndim == 2:
        out["max_eta_grid_peak"] = _f(np.nanmax(ds["max_eta"].values))
    return out


# ---------------------------------------------------------------- dashboard JSON (from files)
@functools.lru_cache(maxsize=64)
def _load(path: str, mtime_ns: int):
    import xarray as xr

    with xr.open_dataset(path) as ds:
        return ds.load()


def load_result(path: Path):
    """The result Dataset of a stored file (cached: files never change once written)."""
    st = os.stat(path)
    return _load(str(path), st.st_mtime_ns)


def _stride(n: int, max_points: int | None) -> int:
    if not max_points or n <= max_points:
        return 1
    return int(math.ceil(n / max_points))


def gauges_json(ds, names: list[str] | None = None, max_points: int | None = None,
                arrival_fraction: float = 0.05, arrival_threshold_m: float = 0.0) -> dict:
    """{"units", "gauges": [{"name", "x", "y", "time": [...], "eta": [...], ...}]}."""
    out = {"units": {k: UNITS[k] for k in ("time", "x", "y", *GAUGE_VARIABLES)}, "gauges": []}
    if "gauge" not in ds.coords:
        return out
    time = ds["time"].values
    stride = _stride(time.size, max_points)
    times = _series(time, stride)
    labels = _labels(ds["gauge"].values)
    summary = {g["name"]: g for g in summarize(ds, arrival_fraction, arrival_threshold_m)["gauges"]}
    for i, name in enumerate(labels):
        if names and name not in names:
            continue
        item = {"name": name, "x": summary[name]["x"], "y": summary[name]["y"], "time": times}
        for var in GAUGE_VARIABLES:
            if var in ds:
                item[var] = _series(ds[var].transpose("gauge", "time").values[i], stride)
        for key in ("peak", "trough", "arrival_time"):
            item[key] = summary[name][key]
        out["gauges"].append(item)
    return out


def runup_json(ds, max_points: int | None = None) -> dict | None:
    """{"units", "time", "shoreline_x", "runup", "max_runup", "min_runup"}; None if not recorded.

    2D (run-up along transects): {"units", "time", "transects": [{"name", "shoreline_x",
    "shoreline_y", "runup", "max_runup", "min_runup"}], "max_runup", "min_runup"}, the last two
    the extremes over every transect (null where a transect was never wet)."""
    if "runup" not in ds and "shoreline_x" not in ds:
        return None
    time = ds["time"].values
    stride = _stride(time.size, max_points)
    if "transect" in ds.coords:
        out = {"units": {k: UNITS[k] for k in ("time", "shoreline_x", "runup")},
               "time": _series(time, stride), "transects": []}
        out["units"]["shoreline_y"] = "m"
        for i, name in enumerate(_labels(ds["transect"].values)):
            item = {"name": name}
            for var in ("shoreline_x", "shoreline_y", "runup"):
                if var in ds:
                    item[var] = _series(ds[var].transpose("transect", "time").values[i], stride)
            for var in ("max_runup", "min_runup"):
                item[var] = _f(ds[var].values[i]) if var in ds else None
            out["transects"].append(item)
        out["max_runup"], out["min_runup"] = _runup_extremes(ds)
        return out
    out = {"units": {k: UNITS[k] for k in ("time", "shoreline_x", "runup")},
           "time": _series(time, stride)}
    for var in ("shoreline_x", "runup"):
        if var in ds and ds[var].dims == ("time",):
            out[var] = _series(ds[var].values, stride)
    out["max_runup"] = _f(ds["max_runup"].values) if "max_runup" in ds else None
    out["min_runup"] = _f(ds["min_runup"].values) if "min_runup" in ds else None
    return out


def forces_json(ds, max_points: int | None = None) -> dict:
    """{"units", "structures": [{"name", "time", "force_x", "force_y"}]} (empty without any)."""
    out = {"units": {k: UNITS[k] for k in ("time", "force_x", "force_y")}, "structures": []}
    if "force_x" not in ds or "structure" not in ds.coords:
        return out
    time = ds["time"].values
    stride = _stride(time.size, max_points)
    times = _series(time, stride)
    for i, name in enumerate(_labels(ds["structure"].values)):
        item = {"name": name, "time": times}
        for var in ("force_x", "force_y"):
            if var in ds:
                item[var] = _series(ds[var].transpose("structure", "time").values[i], stride)
        out["structures"].append(item)
    return out


def maxima_json(ds, arrival_fraction: float = 0.05, arrival_threshold_m: float = 0.0) -> dict:
    """Maxima of a scenario: run-up, gauge peaks/troughs/arrivals, forces, the max_eta grid."""
    out = summarize(ds, arrival_fraction, arrival_threshold_m)
    out["units"] = {"max_runup": "m", "min_runup": "m", "peak": "m", "trough": "m",
                    "arrival_time": "s", "max_abs_force_x": "N", "max_abs_force_y": "N"}
    if "max_eta" in ds and ds["max_eta"].ndim == 2:
        grid = ds["max_eta"]
        ydim, xdim = grid.dims
        out["max_eta_grid"] = {
            "x": _series(ds[xdim].values), "y": _series(ds[ydim].values),
            "values": [_series(row) for row in grid.values], "units": "m",
        }
    return out

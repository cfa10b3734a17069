"""The result Dataset of a run, built from numpy arrays.

``xr.Dataset(data_vars={name: (dims, array, attrs)})`` does two things a run's result does not
need, each costly the first time in a process when dask is installed (a dependency of the
service):

- it turns each tuple into a Variable the general way, which asks whether the array is a dask
  array: that imports ``dask.array``, and scipy.fft and scipy.special with it (0.2-0.3 s);
- it makes the pandas index of each dimension coordinate (time, gauge, ...) from the array the
  general way, which asks whether it is a dask collection: that imports ``dask.base`` and its
  configuration (about 0.07 s).

On a ~2 s cold start (tews bench speed, "cold start") that is a sixth. A run's arrays are
in-memory numpy arrays of numbers or strings, so here each Variable is made directly from its
array (``fastpath``: kept as it is), and each index from a ``pandas.Index`` of the coordinate
with its own dtype (what xarray makes of such an array). The Dataset is the same: same values,
dtypes, variable types, indexes and attributes (tests/tews/test_1d_coldstart.py). Anything else
(datetimes, say) goes the general way. Writing NetCDF still imports dask and distributed:
xarray's writer asks for dask's scheduler.
"""
from __future__ import annotations

import numpy as np


def make_dataset(data_vars: dict, coords: dict, attrs: dict):
    """xr.Dataset of ``{name: (dims, array or number, attrs)}`` data variables and coordinates."""
    import xarray as xr

    arrays = {k: (dims, np.asarray(data), a) for k, (dims, data, a) in {**coords, **data_vars}.items()}
    if not all(_plain(data) for _, data, _ in arrays.values()):
        return xr.Dataset(data_vars=data_vars, coords=coords, attrs=attrs)
    import pandas as pd
    from xarray.indexes import PandasIndex

    variables = {k: xr.Variable(dims, data, a, fastpath=True) for k, (dims, data, a) in arrays.items()}
    coord_vars, indexes = {}, {}
    for name in coords:
        var = variables[name]
        if var.dims == (name,):  # a dimension coordinate: indexed, as xarray does by default
            indexes[name] = PandasIndex(pd.Index(var.values, dtype=var.dtype), name)
            var = indexes[name].create_variables({name: var})[name]
        coord_vars[name] = var
    return xr.Dataset(data_vars={k: variables[k] for k in data_vars},
                      coords=xr.Coordinates(coord_vars, indexes=indexes), attrs=attrs)


def _plain(data: np.ndarray) -> bool:
    """Numbers or strings: what xarray's general conversion keeps as they are (it converts
    datetimes, timedeltas and other objects)."""
    if data.dtype.kind in "biuf":
        return data.dtype != np.float16  # xarray indexes float16 as float64
    return data.dtype.kind == "O" and all(isinstance(v, str) for v in data.flat)


def settle_summary(attrs) -> dict | None:
    """What a result's attributes say of the still water's settle before t = 0 (tews run's
    summary and the service's results both report it; ``wall_time_s`` counts the loop only),
    or None when no settle ran: steps, time_s, converged, kept (False: the run started from
    the laid state), final_speed_m_s, failure."""
    steps = int(attrs.get("settle_steps", 0) or 0)
    if steps <= 0:
        return None
    speed = float(attrs.get("settle_final_speed_m_s", 0.0))
    return {"steps": steps, "time_s": round(float(attrs.get("settle_time_s", 0.0)), 3),
            "converged": bool(attrs.get("settle_converged", 1)),
            "kept": bool(attrs.get("settle_kept", 1)),
            "final_speed_m_s": speed if np.isfinite(speed) else None,
            "failure": str(attrs.get("settle_failure", ""))}

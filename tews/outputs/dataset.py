"""The result Dataset of a run, built from numpy arrays.

``xr.Dataset(data_vars={name: (dims, array, attrs)})`` turns each tuple into a Variable the
general way, which asks whether the array is a dask array; with dask installed (a dependency of
the service) that imports ``dask.array``, and scipy.fft and scipy.special with it, the first
time in a process: 0.2-0.3 s of a ~2.5 s cold start (tews bench speed, "cold start"). A run's
arrays are always in-memory numpy arrays, so each Variable is made directly from its array
(``fastpath``: the array is kept as it is, no conversion); the Dataset is the same (same values,
dtypes, indexes and attributes: tests/tews/test_1d_coldstart.py). Writing NetCDF still imports
dask and distributed: xarray's writer asks for dask's scheduler.
"""
from __future__ import annotations

import numpy as np


def make_dataset(data_vars: dict, coords: dict, attrs: dict):
    """xr.Dataset of ``{name: (dims, array or number, attrs)}`` data variables and coordinates."""
    import xarray as xr

    def variable(dims, data, var_attrs):
        data = np.asarray(data)
        return xr.Variable(dims, data, var_attrs, fastpath=_plain(data))

    return xr.Dataset(data_vars={k: variable(*v) for k, v in data_vars.items()},
                      coords={k: variable(*v) for k, v in coords.items()}, attrs=attrs)


def _plain(data: np.ndarray) -> bool:
    """Numbers, booleans or strings: what xarray's general conversion would keep as they are
    (it converts datetimes, timedeltas and objects that are neither)."""
    if data.dtype.kind in "biufcU":
        return True
    return data.dtype.kind == "O" and all(isinstance(v, str) for v in data.flat)

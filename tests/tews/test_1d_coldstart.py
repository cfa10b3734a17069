"""The cold start of a 1D run (issue 2: under 3 s with the Numba cache present) imports only what
the run uses, when it uses it: no xarray before a result is built, no 2D solver, no dask (xarray
imports dask.array and dask.base the first time it builds a Variable and an index the general
way, 0.3 s; see tews/outputs/dataset.py), no NetCDF library before a file is written, no service
code. Each check is a fresh interpreter's ``sys.modules``, so it guards the figure without
timing anything (`tews bench speed` measures it)."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import xarray as xr

from tews.cases import get_case

# the 2D solver's modules: a 1D run must not load them (nor their Numba caches)
TWO_D = ("tews.simulation2d", "tews.setup2d", "tews.core.integrator2d", "tews.core.depth2d",
         "tews.core.momentum2d", "tews.core.bed2d", "tews.core.cells", "tews.boundaries",
         "tews.sources.landslide2d", "tews.outputs.sample2d")
SERVICE = ("service.app", "service.pool", "service.store", "fastapi", "sqlalchemy", "uvicorn")


def _modules_after(code: str) -> set[str]:
    """The modules a fresh interpreter has imported after running ``code``."""
    probe = code + "\nimport sys, json\nprint(json.dumps(sorted(sys.modules)))\n"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    return set(json.loads(out.stdout.strip().splitlines()[-1]))


def _loaded(mods: set[str], names) -> list[str]:
    return sorted(m for m in mods if any(m == n or m.startswith(n + ".") for n in names))


def test_importing_tews_loads_neither_numba_nor_xarray():
    mods = _modules_after("import tews, tews.cases")
    assert _loaded(mods, ("numba", "xarray", "pandas", "scipy", "netCDF4", "dask")) == []
    assert _loaded(mods, TWO_D + SERVICE) == []


def test_importing_the_1d_solver_loads_no_xarray_and_no_2d_code():
    mods = _modules_after("import tews.simulation")
    assert "numba" in mods  # the check can fail: the solver itself is there
    assert _loaded(mods, ("xarray", "pandas", "netCDF4", "dask", "scipy.linalg")) == []
    assert _loaded(mods, TWO_D + SERVICE) == []


def test_a_1d_run_loads_no_2d_code_no_dask_no_netcdf():
    mods = _modules_after("from tews.cases import get_case\nfrom tews.simulation import run\n"
                          "ds = run(get_case('warmup'))\nassert ds['eta'].size > 0")
    assert "xarray" in mods and "tews.core.integrator" in mods
    assert _loaded(mods, ("dask", "distributed", "netCDF4")) == []
    assert _loaded(mods, TWO_D + SERVICE) == []


def test_the_cli_1d_run_loads_no_2d_code_and_no_service(tmp_path):
    case = tmp_path / "w.json"
    case.write_text(json.dumps(get_case("warmup")))
    nc = tmp_path / "r.nc"
    mods = _modules_after(f"from tews.cli import main\n"
                          f"assert main(['run', {str(case)!r}, '-o', {str(nc)!r}]) == 0")
    assert nc.exists() and "netCDF4" in mods
    assert _loaded(mods, TWO_D + SERVICE) == []


def test_result_dataset_is_what_xarray_builds_from_the_tuples():
    """tews.outputs.dataset.make_dataset (each Variable made from its numpy array) against
    xr.Dataset of the same (dims, data, attrs) tuples: identical values, dtypes and indexes."""
    import tews.simulation as sim
    from tews.outputs import dataset as dsm

    built = []

    def both(data_vars, coords, attrs):
        built.append((dsm.make_dataset(data_vars, coords, attrs),
                      xr.Dataset(data_vars=data_vars, coords=coords, attrs=dict(attrs))))
        return built[-1][0]

    case = get_case("warmup")  # gauges, run-up, snapshots: every kind of 1D output
    original = sim.make_dataset
    sim.make_dataset = both
    try:
        sim.run(case)
    finally:
        sim.make_dataset = original
    (fast, general), = built
    fast_attrs = {k: v for k, v in fast.attrs.items() if not k.startswith("preset")}
    assert fast_attrs == general.attrs
    fast.attrs = general.attrs
    assert fast.identical(general)
    assert list(fast.variables) == list(general.variables)  # the order NetCDF writes them in
    assert set(general.variables) >= {"eta", "gauge", "time", "max_runup", "particle_x"}
    for name, var in general.variables.items():
        assert fast[name].dtype == var.dtype, name
        assert type(fast[name].variable) is type(var), name
        assert type(fast[name].variable._data) is type(var._data), name
    assert list(fast.xindexes) == list(general.xindexes)
    for name, index in general.indexes.items():
        assert fast.indexes[name].equals(index) and fast.indexes[name].dtype == index.dtype
    assert np.array_equal(fast["eta"].values, general["eta"].values, equal_nan=True)


def test_the_command_spares_its_process_the_final_collections():
    """`tews ...` freezes what is alive when it returns (its process ends next: Python's final
    collections would only walk numba's, pandas' and xarray's objects); main([...]), called from
    a program that lives on, leaves the collector alone."""
    code = ("import gc, sys\nfrom tews.cli import main\n"
            "assert main(['cases']) == 0 and gc.get_freeze_count() == 0\n"
            "sys.argv = ['tews', 'cases']\nassert main() == 0\n"
            "print(gc.get_freeze_count())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout.strip().splitlines()[-1]) > 1000

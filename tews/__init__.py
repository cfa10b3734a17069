"""tews: a Numba SPH solver of the nonlinear shallow-water equations (SPH-NSWE) for landslide
tsunami scenarios, with CF NetCDF outputs and a command line. See README.md.

Public API::

    from tews import load_scenario, run, write_netcdf, SimulationError
    ds = run(load_scenario(open("s.json").read()))   # an xarray.Dataset
    write_netcdf(ds, "r.nc")                          # atomic: tmp file, then rename
"""
__version__ = "0.1.0"

import os as _os

# How Numba's OpenMP threads (the parallel 2D loops) wait between parallel regions. libgomp reads
# this when Numba first launches its threads, so it is set at import, before anything runs, and
# a user's own OMP_WAIT_POLICY or GOMP_SPINCOUNT wins. Measured on the 2-core test box:
# - passive (sleep at once; a futex wake-up costs ~65-170 us per region, two or three regions
#   per step): dam break on the column 1.87-2.07 s on 2 threads, quiet machine;
# - a short spin (GOMP_SPINCOUNT=100000, a fraction of a millisecond to a few ms before
#   sleeping, so a step's regions find the threads awake): 1.46-1.48 s on the same quiet machine
#   (one thread: 2.35-2.42 s);
# - but spinning threads take the cores from other busy processes: under a load average of 7-8,
#   2 spinning threads were 2-6x slower than passive ones (thacker-2d 13.5 s against 2.1 s with
#   libgomp's default 300,000 spins; 849 steps 6.0-11.7 s against 2.8-3.3 s with 10,000).
# So: spin when the machine is quiet as tews is imported (1-minute load average below half the
# cores), sleep otherwise. ``thread_wait_policy()`` says which was chosen.
_THREAD_WAIT = "user"
if "OMP_WAIT_POLICY" not in _os.environ and "GOMP_SPINCOUNT" not in _os.environ:
    try:
        _load = _os.getloadavg()[0]
    except OSError:  # no load average on this platform: the safe choice
        _load = float("inf")
    if _load < 0.5 * (_os.cpu_count() or 1):
        _os.environ["GOMP_SPINCOUNT"] = "100000"
        _THREAD_WAIT = "spin"
    else:
        _os.environ["OMP_WAIT_POLICY"] = "PASSIVE"
        _THREAD_WAIT = "passive"


# Numba's cache, keyed by the jitted sources (tews/_cache.py: a cached kernel must not outlive
# a module it inlined). Before the solver modules are imported, so their kernels see it.
from tews import _cache  # noqa: E402

NUMBA_CACHE = _cache.configure(__version__)


def thread_wait_policy() -> str:
    """How the solver's threads wait between parallel regions: 'spin', 'passive' or 'user'."""
    return _THREAD_WAIT

from tews.errors import ScenarioError, SimulationError  # noqa: E402
from tews.scenario import Scenario, load_scenario  # noqa: E402


def run(scenario, progress=None, **kwargs):
    """Run a scenario and return its result as an xarray.Dataset (see tews.simulation.run)."""
    from tews.simulation import run as _run

    return _run(scenario, progress=progress, **kwargs)


def write_netcdf(dataset, path):
    """Write a result atomically as CF-1.8 NetCDF4 (see tews.outputs.netcdf.write_netcdf)."""
    from tews.outputs.netcdf import write_netcdf as _write

    return _write(dataset, path)


__all__ = ["Scenario", "load_scenario", "run", "write_netcdf", "SimulationError", "ScenarioError"]

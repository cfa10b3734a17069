"""Dense output: a run's output stops recorded without changing its steps (1D and 2D).

The steps of a run are those of the same run without outputs. A stop (an output or snapshot
time) that falls inside a step is recorded from the states at the step's two ends: the
controller steps to the last state before the stop (the integrators' SHORT), lets every
observer that the stops inside the next step need take its record of that state, takes the
step in full (PASS), records again, and each stop blends the two records (each observer's
``blend``: linear in time for gauges, shorelines, snapshots and energy, the trapezoid cut at
the stop for a structure's impulse, the larger of the two for a maxima grid). Only the last
stop, the run's duration, is landed on (LAND), so that the run ends there as a run without
outputs does. The outputs therefore change neither the run nor its number of steps: the final
state is bitwise the same with gauges every 0.01 s or none, and with checkpoints or without
(tests/tews/test_2d_dense_output.py, tests/tews/test_1d_dense_output.py). A record between two
steps is their linear interpolation, second order in the step.

An observer has ``sample(run)`` (its record of the state in hand), ``blend(a, b, w)`` (the
record at t_a + w (t_b - t_a) from the records a, b of two states) and ``put(k, record)``
(stored as its output k).
"""
from __future__ import annotations

import numpy as np

from tews.core.integrator import LAND, PASS, SHORT  # the step loops' modes
from tews.errors import SimulationError


def lerp_outputs(a, b, w):
    """(1 - w) a + w b where both are finite, else the value of the nearer of the two (a for
    w < 1/2): a gauge that is dry on one side of the step reads what the nearer state says."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    both = np.isfinite(a) & np.isfinite(b)
    with np.errstate(invalid="ignore"):
        mixed = (1.0 - w) * a + w * b
    return np.where(both, mixed, a if w < 0.5 else b)


class ParticleRecords:
    """blend / put of a snapshot writer (1D and 2D): its ``fields`` (name -> array over
    (snapshot, original particle index)) in the order of its ``FIELDS``; ``by_particle`` lays
    a state's columns out for ``sample``."""

    FIELDS: tuple = ()
    blend = staticmethod(lerp_outputs)

    @staticmethod
    def by_particle(pid, n0: int, columns) -> np.ndarray:
        """rows of ``columns`` (each over the particles in hand, original indices ``pid``) by
        original particle index, NaN for a particle that left the domain."""
        out = np.full((len(columns), n0), np.nan)
        for row, val in enumerate(columns):
            out[row, pid] = val
        return out

    def put(self, k: int, value: np.ndarray) -> None:
        for row, name in enumerate(self.FIELDS):
            self.fields[name][k] = value[row]


class EnergySeries:
    """The energy series (kinetic + potential at each output time) as an observer, 1D and 2D:
    ``total(run)`` is the dimension's energy of the state in hand, ``series`` the output array."""

    blend = staticmethod(lerp_outputs)

    def __init__(self, series: np.ndarray, total):
        self.series, self.total = series, total

    def sample(self, run) -> float:
        return float(self.total(run))

    def put(self, k: int, value: float) -> None:
        self.series[k] = value


SNAPSHOTS = "snapshots"  # the observer recorded at snapshot times (the others at output times)


def run_stops(lp, observers: dict, record_index: dict, snap_index: dict, stepper,
              progress=None, checkpoint_every: float | None = None) -> None:
    """Advance the loop ``lp`` (its ``run``, ``stops`` and ``k``, the index of the next stop)
    from stop lp.k to the end, recording the stops and taking checkpoints.

    ``observers``: name -> observer (module docstring); ``SNAPSHOTS`` is recorded at the
    snapshot times (``snap_index``: time -> index), the others at the output times
    (``record_index``). ``stepper`` drives the dimension's run:

    - ``advance(t_end, mode)``: step toward t_end (LAND, SHORT or PASS), raising
      SimulationError on an invalid state;
    - ``next_step()``: the length of the step it takes next from the state in hand;
    - ``observe(observers)``: each observer's record of the state in hand;
    - ``good()`` / ``restore(good)``: keep and put back the state of the last stop reached;
    - ``checkpoint(tag)``: write the loop as a checkpoint, returning its path.

    A checkpoint is taken only where no stop is left inside the step in hand (a checkpoint
    keeps no record of the step's start). On a SimulationError the last good state is written
    as a checkpoint and its path put in the error before it is raised again.
    """
    from tews import checkpoint as ck

    run = lp.run

    def wanted(t_stop):
        """The observers a stop records (name -> its index there)."""
        want = {}
        k = record_index.get(t_stop)
        if k is not None:
            want.update({name: k for name in observers if name != SNAPSHOTS})
        ks = snap_index.get(t_stop)
        if ks is not None and SNAPSHOTS in observers:
            want[SNAPSHOTS] = ks
        return want

    next_ckpt = ck.next_time(run.t, checkpoint_every) if checkpoint_every else None
    good = stepper.good()
    t_final = float(lp.stops[-1])
    eps_final = 1e-12 * max(1.0, abs(t_final))
    bracket = None  # ((t_a, records), (t_b, records)): the step over the stops in hand
    while lp.k < lp.stops.size:
        t_stop = float(lp.stops[lp.k])
        eps = 1e-12 * max(1.0, abs(t_stop))
        want = wanted(t_stop)
        if run.t < t_stop - eps:
            try:
                stepper.advance(t_stop, SHORT)
                if run.t < t_stop - eps:
                    t_a = run.t
                    t_b = t_a + stepper.next_step()
                    # the step that would reach the run's end lands on it, as in a run without
                    # outputs, and the stops before it are recorded inside it like any other
                    last = t_b >= t_final - eps_final
                    if last:
                        t_b = t_final
                    need = {}
                    for t_next in lp.stops[lp.k:]:
                        if t_next > t_b + eps:
                            break
                        need.update(wanted(float(t_next)))
                    picked = {name: observers[name] for name in need}
                    before = stepper.observe(picked)
                    stepper.advance(t_final if last else t_stop, LAND if last else PASS)
                    bracket = ((t_a, before), (run.t, stepper.observe(picked)))
                else:
                    bracket = None
            except SimulationError as exc:
                stepper.restore(good)
                path = stepper.checkpoint("failed")
                raise SimulationError(exc.what, exc.time, exc.step, exc.particle, exc.position,
                                      checkpoint=str(path), last_good_time=run.t) from None
        if want:
            inside = bracket is not None and bracket[0][0] < t_stop <= bracket[1][0] + eps
            if inside and abs(t_stop - bracket[1][0]) <= eps:  # the step ended on the stop
                values = {name: bracket[1][1][name] for name in want}
            elif inside:
                (t_a, a), (t_b, b) = bracket
                w = min((t_stop - t_a) / (t_b - t_a), 1.0)
                values = {name: observers[name].blend(a[name], b[name], w) for name in want}
            else:  # the state is at the stop (t = 0, a stop the run was already at)
                values = stepper.observe({name: observers[name] for name in want})
            for name, idx in want.items():
                observers[name].put(idx, values[name])
        lp.k += 1
        good = stepper.good()
        # not while the step in hand still holds stops: a checkpoint keeps no bracket
        free = lp.k >= lp.stops.size or float(lp.stops[lp.k]) > run.t + eps
        if (next_ckpt is not None and run.t >= next_ckpt - 1e-9 and lp.k < lp.stops.size
                and free):
            stepper.checkpoint("")
            next_ckpt = ck.next_time(run.t, checkpoint_every)
        if progress is not None:
            progress(min(run.t / lp.scenario.duration, 1.0))

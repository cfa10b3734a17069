"""Cost estimates in the service (issue 5, item 4): the prediction returned on submission.

The model is tews.estimate's (``quick_estimate``): wall = steps x per-step CPU cost x the load
factor, the unit costs measured on the machines that run the jobs, the steps (and Newton
iterations) counted by a coarse twin of the scenario run inside a strict time budget. Who
measures what:

- **Workers** (``service.worker``) measure their calibration (``tews.estimate.calibrate``:
  fixed-step dam breaks per dimension and kernel at two sizes and a few variants, CPU time,
  2-4 s) the first time they have been idle for a second, one worker of a host at a time
  (``calibrate_locked``), and publish it in the ``workers`` table (``calibration``,
  ``calibrated_at``); they measure it again when idle every ``calibration_interval_s``
  (TEWS_CALIBRATION_INTERVAL_S, default 300 s). A worker gives its calibration up (and tries
  again when next idle) as soon as a job is queued, also while it waits for the lock: a
  queued job never waits for a calibration. An idle worker also measures the load factor
  (wall / CPU time of a 30 ms single-threaded loop) every 5 s, unless another worker of its host
  is running a job, and publishes its running mean (``load_factor``). Dask workers measure
  their calibration in the warm-up plugin (in the background); the dispatcher publishes the
  median (``service.dask_executor``); they publish no load factor (the one measured with the
  calibration is used).
- **The API process** (``Estimator``) loads the solver in the background at start (the twin
  needs it) and on each submission: lays the particles out, counts steps and Newton iterations
  with the twin (budget ``estimate_budget_s``, TEWS_ESTIMATE_BUDGET_S, default 0.04 s; one
  thread; one twin at a time: a submission that cannot have the twin at once gets the initial
  CFL count and says so), applies the median of the live workers' calibrations
  (``tews.estimate.merge_calibrations``) at the median of their fresh load factors, and
  multiplies by the feedback correction: the median measured / model-predicted wall time of the
  last FEEDBACK_JOBS done jobs of the same dimension (``basis.feedback``, with the model's own
  figure). With no worker calibration (``--executor none``, a Dask cluster whose workers
  cannot be asked) it measures its own, once, after 30 s, and says so in the basis.
- The estimate is stored with the job (``scenarios.estimate``, ``predicted_wall_time_s``); an
  identical scenario submitted again returns the stored one. When the job is done, the job's
  ``estimate`` also shows ``measured_wall_time_s``, ``measured_over_predicted`` and
  ``steps_measured_over_predicted`` (``service.index.estimate_view``), and ``/healthz`` the
  median ratio of the last 50 jobs (``estimates.recent_measured_over_predicted``).

Precompute batches (``POST /v1/precompute``) are not estimated per scenario (a twin each for
10,000 scenarios would take minutes).

An estimate never fails a submission: without a calibration it says ``available: false`` and
why, with the particles and steps it could count.
"""
from __future__ import annotations

import fcntl
import hashlib
import logging
import os
import statistics
import tempfile
import threading
import time
from collections.abc import Callable

log = logging.getLogger("tews.service.estimates")

CALIBRATION_CACHE_S = 2.0  # the API reads the workers' calibrations at most this often
FEEDBACK_JOBS = 10         # the correction: median measured / model over this many recent jobs
FEEDBACK_MIN_JOBS = 3      # ... of the scenario's dimension (else of any), at least this many
FEEDBACK_WITHIN_S = 600.0  # ... finished this recently
FEEDBACK_CLAMP = (1 / 3, 3.0)
LOAD_FRESH_S = 60.0        # load factors older than this are not used


def solver_threads(settings) -> int:
    """Numba threads of one local worker: TEWS_SOLVER_THREADS, else the cores divided among
    the workers (at least one): N workers of 2 threads on N cores would each wait for the
    other's threads at every parallel region of a 2D step."""
    if settings.solver_threads:
        return int(settings.solver_threads)
    return max(1, (os.cpu_count() or 1) // max(int(settings.workers or 1), 1))


def calibration_lock_path() -> str:
    """The file whose lock one calibration (or 2D compile) of an installation holds."""
    import tews

    key = hashlib.sha1(os.path.dirname(os.path.abspath(tews.__file__)).encode()).hexdigest()[:12]
    return os.path.join(tempfile.gettempdir(), f"tews-calibrate-{os.getuid()}-{key}.lock")


LOCK_POLL_S = 0.05  # a calibration waiting for the lock asks should_stop this often


def calibrate_locked(should_stop: Callable[[], bool] | None = None) -> dict:
    """``tews.estimate.calibrate()``, one process of a host at a time (a lock file): the
    probes of one worker must not share the cores with another's. The first caller also
    compiles (or loads) the 2D kernels for the others.

    ``should_stop()`` is asked while waiting for the lock (another process may hold it for
    seconds: its own calibration, or the API's 2D compile) and before every probe run; when it
    returns true this raises ``tews.estimate.CalibrationAborted`` and the lock is free again.
    A worker passes "a job is queued or I am stopping": a calibration never keeps a job
    waiting."""
    from tews.estimate import CalibrationAborted, calibrate

    with open(calibration_lock_path(), "a") as f:
        if should_stop is None:
            fcntl.flock(f, fcntl.LOCK_EX)
        else:
            waiting = False
            while True:
                try:
                    fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    break
                except BlockingIOError:
                    if should_stop():
                        raise CalibrationAborted() from None
                    if not waiting:
                        waiting = True
                        log.info("calibration waits for the lock", extra={"lock": f.name})
                    time.sleep(LOCK_POLL_S)
        log.info("calibration started")
        try:
            return calibrate(should_stop=should_stop)
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def warm_2d_locked() -> None:
    """Compile or load the 2D kernels (under the calibration lock: one compiler at a time)."""
    from tews import simulation2d

    with open(calibration_lock_path(), "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            simulation2d._compile_once()
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


class Estimator:
    """The API's estimates (see the module doc). Thread-safe: one twin runs at a time."""

    def __init__(self, settings, index, own_calibration_after_s: float = 30.0):
        self.settings = settings
        self.index = index
        self.ready = threading.Event()   # the solver is loaded in this process
        self.error: str | None = None
        self.own: dict | None = None     # this process's calibration, if no worker has one
        self.own_after_s = own_calibration_after_s
        self._twin = threading.Lock()
        self._cal_lock = threading.Lock()
        self._cal: tuple[float, dict | None] = (0.0, None)
        self._own_load_at = -1e12
        self._fb: tuple[float, dict] = (-1e12, {})
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()

    # ------------------------------------------------------------------ start-up
    def start(self) -> None:
        self._thread = threading.Thread(target=self._warm, name="estimator-warmup", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()

    def _warm(self) -> None:
        t0 = time.perf_counter()
        try:
            from service.jobs import warm_solver

            warm_solver()
            warm_2d_locked()
            self.ready.set()
            log.info("estimator ready", extra={"warmup_s": round(time.perf_counter() - t0, 3)})
        except Exception as exc:  # estimates go on without the twin (initial CFL counts)
            self.error = f"the solver could not be loaded in the API process: {exc}"
            log.exception("estimator warm-up failed")
            return
        local = self.settings.executor == "local" and self.settings.workers > 0
        deadline = time.monotonic() + (self.own_after_s if local else 0.0)
        while not self._stop.is_set() and time.monotonic() < deadline:
            if self._workers_calibration() is not None:
                return
            self._stop.wait(1.0)
        if self._stop.is_set() or self._workers_calibration() is not None:
            return
        from tews.estimate import CalibrationAborted

        try:  # nobody measures for us: measure here, once
            self.own = dict(calibrate_locked(self._stop.is_set), owner="api")
            log.info("estimator calibrated in the API process",
                     extra={"seconds": round(self.own.get("seconds", 0.0), 3)})
        except CalibrationAborted:  # the service is stopping
            return
        except Exception as exc:
            self.error = f"calibration in the API process failed: {exc}"
            log.exception("estimator calibration failed")

    # ------------------------------------------------------------------ calibration
    def _workers_calibration(self) -> dict | None:
        """The median of the live workers' calibrations, with ``load_now`` the median of their
        load factors measured in the last LOAD_FRESH_S."""
        from tews.estimate import merge_calibrations

        within = max(3 * self.settings.heartbeat_s, 10.0)
        cals = self.index.calibrations(within)
        merged = merge_calibrations(cals)
        if merged is None:
            return None
        merged.pop("load_now", None)
        merged.pop("load_now_at", None)
        now = time.time()
        loads = [c["load_now"] for c in cals
                 if c.get("load_now") and now - (c.get("load_now_at") or 0) < LOAD_FRESH_S]
        if loads:
            merged["load_now"] = statistics.median(loads)
        return merged

    def calibration(self) -> dict | None:
        """The median of the live workers' calibrations (read at most every
        CALIBRATION_CACHE_S), else this process's own, else None."""
        with self._cal_lock:
            at, cal = self._cal
            if time.monotonic() - at > CALIBRATION_CACHE_S:
                try:
                    cal = self._workers_calibration()
                except Exception:  # the index is briefly busy: keep the last one
                    log.exception("reading the calibrations failed")
                self._cal = (time.monotonic(), cal)
        if cal is None and self.own is not None:
            if time.monotonic() - self._own_load_at > 5.0:  # our own load, 20 ms, every 5 s
                from tews.estimate import load_factor

                self.own = dict(self.own, load_now=load_factor(0.02))
                self._own_load_at = time.monotonic()
            return self.own
        return cal

    # ------------------------------------------------------------------ feedback
    def feedback(self) -> dict:
        """{dim or "any": (correction, jobs)} from the recent done jobs: the median of
        measured / model-predicted loop wall time (the model's prediction before any
        correction), read at most every CALIBRATION_CACHE_S."""
        with self._cal_lock:
            at, fb = self._fb
            if time.monotonic() - at <= CALIBRATION_CACHE_S:
                return fb
        import json as _json

        ratios: dict = {}
        try:
            rows = self.index.estimate_feedback(4 * FEEDBACK_JOBS, FEEDBACK_WITHIN_S)
        except Exception:
            log.exception("reading the estimate feedback failed")
            rows = []
        for dim, measured, raw in rows:
            try:
                est = _json.loads(raw)
                model = (est.get("basis", {}).get("feedback", {}).get("model_wall_time_s")
                         or est.get("predicted_wall_time_s"))
            except (TypeError, ValueError, AttributeError):
                continue
            if model and measured:
                ratios.setdefault(dim, []).append(measured / model)
                ratios.setdefault("any", []).append(measured / model)
        fb = {}
        for key, rs in ratios.items():
            rs = rs[:FEEDBACK_JOBS]
            if len(rs) >= FEEDBACK_MIN_JOBS:
                lo, hi = FEEDBACK_CLAMP
                fb[key] = (min(max(statistics.median(rs), lo), hi), len(rs))
        with self._cal_lock:
            self._fb = (time.monotonic(), fb)
        return fb

    def _apply_feedback(self, est: dict) -> None:
        raw = est.get("predicted_wall_time_s")
        if raw is None:
            return
        fb = self.feedback()
        corr, jobs, scope = 1.0, 0, None
        if est.get("dim") in fb:
            (corr, jobs), scope = fb[est["dim"]], f"{est['dim']}D jobs"
        elif "any" in fb:
            (corr, jobs), scope = fb["any"], "jobs of any dimension"
        est["predicted_wall_time_s"] = raw * corr
        est.setdefault("basis", {})["feedback"] = {
            "model_wall_time_s": raw, "correction": corr, "jobs": jobs, "scope": scope,
            "note": f"median measured / model-predicted loop wall time of the last "
                    f"{FEEDBACK_JOBS} done jobs (at least {FEEDBACK_MIN_JOBS}, finished within "
                    f"{FEEDBACK_WITHIN_S:g} s; clamped to [1/3, 3]); 1 without them"}

    # ------------------------------------------------------------------ estimates
    def estimate(self, scenario) -> dict:
        """The estimate of a submitted scenario (see the module doc); never raises."""
        from tews.estimate import features, quick_estimate

        t0 = time.perf_counter()
        notes = []
        try:
            cal = self.calibration()
            if cal is None:
                feats = features(scenario)
                return {"available": False, "reason": "no calibration yet: the workers measure "
                        "theirs when they start", "n_particles": feats["n_particles"],
                        "dim": scenario.dim, "predicted_wall_time_s": None,
                        "elapsed_ms": round(1e3 * (time.perf_counter() - t0), 2)}
            budget = float(self.settings.estimate_budget_s)
            got = False
            if budget > 0 and self.ready.is_set():
                got = self._twin.acquire(timeout=budget)
                if not got:
                    notes.append("another estimate held the twin: steps from the initial CFL "
                                  "step")
            elif budget > 0:
                notes.append("the solver is still loading in the API process: steps from the "
                             "initial CFL step")
            try:
                est = quick_estimate(scenario, cal, budget_s=budget if got else 0.0, threads=1)
            finally:
                if got:
                    self._twin.release()
            self._apply_feedback(est)
            est["available"] = est.get("predicted_wall_time_s") is not None
            if cal is self.own:
                notes.append("calibrated in the API process: no worker has published a "
                             "calibration")
            if notes:
                est["notes"] = notes
            est["elapsed_ms"] = round(1e3 * (time.perf_counter() - t0), 2)
            return est
        except Exception as exc:  # an estimate must not fail a submission
            log.exception("estimate failed")
            return {"available": False, "reason": f"{type(exc).__name__}: {exc}",
                    "predicted_wall_time_s": None,
                    "elapsed_ms": round(1e3 * (time.perf_counter() - t0), 2)}

    # ------------------------------------------------------------------ health
    def info(self) -> dict:
        cal = self.calibration()
        out = {"ready": self.ready.is_set(), "error": self.error,
               "budget_s": self.settings.estimate_budget_s,
               "calibration": None if cal is None else {
                   "source": "api" if cal is self.own else "workers",
                   "workers": len(cal.get("sources", [])),
                   "age_s": round(time.time() - cal.get("measured_at_newest",
                                                        cal.get("measured_at", time.time())), 1),
                   "load_factor_at_calibration": cal.get("load_factor"),
                   "load_factor_now": cal.get("load_now")}}
        try:
            rows = self.index.estimate_accuracy(50)
        except Exception:
            rows = []
        if rows:
            ratios = [m / p for m, p, _ in rows]
            out["recent_jobs"] = len(ratios)
            out["recent_measured_over_predicted"] = statistics.median(ratios)
        out["feedback"] = {str(k): {"correction": c, "jobs": n}
                           for k, (c, n) in self.feedback().items()}
        return out

"""A local worker process: ``python -m service.worker`` (settings from TEWS_* variables).

It imports the solver once and compiles or loads the Numba cache (``tews.simulation.warmup``)
before it claims anything, so no job waits for a compile. The first time it finds the queue
empty it measures its cost calibration (``service.estimates.calibrate_locked``: the unit costs
behind the estimates returned on submission, 2-4 s) and publishes it; it measures it again
when idle every ``calibration_interval_s``, and the load of the machine every
LOAD_PROBE_INTERVAL_S. A calibration under way is given up when a job is queued (and measured
again when next idle): a worker that became ready a second before the others would otherwise
keep a burst of submissions waiting for seconds. Then it claims jobs from the index one at a
time, runs them with a heartbeat, and records the outcome. Its solver runs on
``solver_threads`` Numba threads (default: the cores divided among the pool's workers).
SIGTERM stops it cleanly (a calibration under way is given up too): the running job is given
back to the queue. When started by a pool (TEWS_WORKER_PARENT set) it dies
with its parent (Linux parent-death signal), so killing the service leaves no stray workers.
"""
from __future__ import annotations

import ctypes
import logging
import os
import signal
import sys
import threading
import time

from service import logs
from service.estimates import calibrate_locked, solver_threads
from service.index import Index
from service.jobs import Cancelled, Interrupted, LeaseLost, execute, record, warm_solver
from service.queue import Queue, owner_name
from service.settings import Settings
from service.store import Store

log = logging.getLogger("tews.service.worker")

LOAD_PROBE_INTERVAL_S = 5.0  # an idle worker measures the load factor this often
LOAD_WEIGHT = 0.3            # ... and publishes this running mean of the measurements
IDLE_BEFORE_PROBES_S = 1.0   # calibration and load probes wait for this long without a job


def _die_with_parent(parent: int) -> None:
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG
    except OSError:  # not Linux: the heartbeat thread checks the parent instead
        pass
    if os.getppid() != parent:
        os._exit(3)


class Worker:
    def __init__(self, settings: Settings, parent: int | None = None):
        self.settings = settings
        self.parent = parent
        self.owner = owner_name("local")
        self.index = Index(settings.index_url)
        self.queue = Queue(self.index.engine, settings.lease_s, settings.max_attempts)
        self.store = Store(settings.data_dir)
        self.stop = threading.Event()
        self.job_id: str | None = None
        self.flag: type[Exception] | None = None  # set by the heartbeat thread
        self._last_progress = 0.0
        self._calibrated = self._load_probed = time.monotonic()
        self._load: float | None = None
        self._threads = 1
        self._has_calibration = False
        self._queue_checked = 0.0

    # --------------------------------------------------------------- heartbeat thread
    def _heartbeat(self) -> None:
        s = self.settings
        while not self.stop.wait(s.heartbeat_s):
            if self.parent and os.getppid() != self.parent:
                log.error("parent pool is gone; exiting")
                os._exit(3)
            try:
                job = self.job_id
                self.queue.worker_beat(self.owner, "busy" if job else "idle", job)
                if job:
                    state = self.queue.heartbeat(job, self.owner)
                    if state == "cancel":
                        self.flag = Cancelled
                    elif state == "lost":
                        self.flag = LeaseLost
            except Exception:  # the database may be briefly unavailable: keep going
                log.exception("heartbeat failed")

    def _progress(self, fraction: float) -> None:
        if self.stop.is_set():
            raise Interrupted()
        if self.flag is not None:
            raise self.flag()
        now = time.monotonic()
        if now - self._last_progress < self.settings.progress_interval_s:
            return
        self._last_progress = now
        state = self.queue.heartbeat(self.job_id, self.owner, progress=fraction)
        if state == "cancel":
            raise Cancelled()
        if state == "lost":
            raise LeaseLost()

    def _check_lease(self) -> None:
        """Before the result file is written: is the job still ours, and not cancelled?"""
        state = self.queue.heartbeat(self.job_id, self.owner, progress=1.0)
        if state == "cancel":
            raise Cancelled()
        if state == "lost":
            raise LeaseLost()

    # --------------------------------------------------------------- calibration
    def _should_stop_measuring(self) -> bool:
        """True when an idle-time measurement must give way: the worker is stopping, or a job
        is queued (asked of the index at most every poll_s, as the idle loop would)."""
        if self.stop.is_set():
            return True
        now = time.monotonic()
        if now - self._queue_checked < self.settings.poll_s:
            return False
        self._queue_checked = now
        return self.queue.has_queued()

    def calibrate(self) -> None:
        """Measure this worker's cost calibration and publish it (a failure is logged: the
        estimates then use the other workers' or say they have none).

        The calibration takes seconds (more while another process holds the calibration
        lock); it is given up as soon as a job is queued or the worker is asked to stop, and
        measured again the next time the worker is idle: a job never waits for it."""
        from tews.estimate import CalibrationAborted, set_calibration

        self._queue_checked = time.monotonic()
        try:
            cal = dict(calibrate_locked(self._should_stop_measuring), owner=self.owner)
        except CalibrationAborted:
            log.info("calibration given up", extra={
                "owner": self.owner, "reason": "stopping" if self.stop.is_set() else "job queued"})
            return
        except Exception:
            log.exception("calibration failed")
            self._calibrated = time.monotonic()  # try again after calibration_interval_s
            self._has_calibration = True
            return
        set_calibration(cal)  # this worker's deadlines (numerics.deadline_s) use it too
        self._load = cal.get("load_factor")
        self.queue.publish_calibration(self.owner, cal)
        self._calibrated = self._load_probed = time.monotonic()
        self._has_calibration = True
        log.info("worker calibrated", extra={"owner": self.owner,
                                             "seconds": round(cal.get("seconds", 0.0), 3)})

    def probe_load(self) -> None:
        """Measure the load factor (wall / CPU time of a 30 ms single-threaded probe) and
        publish its running mean (weight LOAD_WEIGHT for the newest): the load of the machine
        from outside the service, which the API's estimates multiply the CPU-time model by.
        Jobs of the pool running at the same time on fewer cores than workers slow each other
        further; that is not in the figure."""
        from tews.estimate import load_factor

        from service.queue import HOST

        self._load_probed = time.monotonic()
        try:
            # while another worker of this host runs a job, the probe would count it as load
            # that a job started later does not meet (unless it runs beside it): skip
            if self.queue.busy_on_host(HOST, self.owner):
                return
            x = load_factor(0.03)
            self._load = x if self._load is None else \
                LOAD_WEIGHT * x + (1.0 - LOAD_WEIGHT) * self._load
            self.queue.publish_load(self.owner, self._load)
        except Exception:
            log.exception("load probe failed")

    # --------------------------------------------------------------- main loop
    def run(self) -> int:
        s = self.settings
        self.queue.register_worker(self.owner, "local", state="starting")
        threads = self._threads = solver_threads(s)
        try:
            import numba

            # NUMBA_NUM_THREADS caps what can be set; the log says what the solver runs on
            threads = self._threads = min(threads, numba.config.NUMBA_NUM_THREADS)
            numba.set_num_threads(threads)
        except Exception:
            log.exception("could not set the solver's thread count")
        seconds = warm_solver()
        log.info("worker ready", extra={"owner": self.owner, "warmup_s": round(seconds, 3),
                                        "threads": threads})
        self.queue.register_worker(self.owner, "local", warmup_s=seconds, state="idle")
        threading.Thread(target=self._heartbeat, name="heartbeat", daemon=True).start()
        last_sweep = 0.0
        idle_since = time.monotonic()
        while not self.stop.is_set():
            job = self.queue.claim(self.owner)
            if job is None:
                now = time.monotonic()
                if now - last_sweep > s.lease_s / 3:
                    last_sweep = now
                    self.queue.requeue_expired()
                # measurements only after IDLE_BEFORE_PROBES_S without work (a burst of
                # submissions is being queued otherwise)
                if now - idle_since >= IDLE_BEFORE_PROBES_S:
                    if not self._has_calibration or (
                            s.calibration_interval_s
                            and now - self._calibrated > s.calibration_interval_s):
                        self.calibrate()
                    elif now - self._load_probed > LOAD_PROBE_INTERVAL_S:
                        self.probe_load()
                self.stop.wait(s.poll_s)
                continue
            self.job_id, self.flag = job.id, None
            self._last_progress = 0.0
            self.queue.worker_beat(self.owner, "busy", job.id)
            log.info("job started", extra={"job": job.id, "attempt": job.attempt})
            path = self.store.prepare_result_path(job.id)
            result = execute(job.scenario, str(path), self._progress,
                             s.arrival_fraction, s.arrival_threshold_m, check=self._check_lease)
            outcome = record(self.queue, job.id, self.owner, result)
            self.job_id = None
            self.queue.worker_beat(self.owner, "idle", None, done=outcome == "done")
            log.info("job ended", extra={"job": job.id, "outcome": outcome,
                                         "run_time_s": round(result["run_time_s"], 3)})
            idle_since = time.monotonic()
        self.queue.worker_beat(self.owner, "stopped", None)
        log.info("worker stopped", extra={"owner": self.owner})
        return 0


def main() -> int:
    settings = Settings()
    logs.configure(settings.log_format, settings.log_level)
    parent = int(os.environ.get("TEWS_WORKER_PARENT") or 0) or None
    if parent:
        _die_with_parent(parent)
    worker = Worker(settings, parent)

    def _stop(signum, _frame):
        log.info("stopping", extra={"signal": signum})
        worker.stop.set()

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    return worker.run()


if __name__ == "__main__":
    sys.exit(main())

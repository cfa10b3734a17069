"""The Dask executor: the same job function (``service.jobs.execute``) on a Dask cluster.

A dispatcher thread (in the API process, or in ``precompute --scheduler``) claims jobs from the
durable queue, as many as the cluster has worker threads, and submits them to the scheduler.
The queue stays in the index, not in Dask's memory: if the dispatcher dies, its leases run out
and the jobs are claimed again. On the Dask workers a plugin runs ``tews.simulation.warmup()``
when each worker starts, so no task waits for a compile. Each task writes its NetCDF file into
the store (shared storage: the same path on every machine) and, when the index database is
reachable from the workers, its progress (fraction of simulated time) into the index.

The dispatcher renews the leases of the tasks in flight, passes cancellations on
(``future.cancel()`` and the task's progress callback), and queues again a task whose Dask worker
died for good (``KilledWorker``) so that it runs elsewhere.
"""
from __future__ import annotations

import logging
import threading
import time
import uuid

from service.jobs import execute, make_progress, record
from service.queue import Job, Queue, owner_name
from service.settings import Settings
from service.store import Store

log = logging.getLogger("tews.service.dask")

try:  # the plugin must be importable on the workers; distributed is a dependency
    from distributed.diagnostics.plugin import WorkerPlugin
except ImportError:  # pragma: no cover
    WorkerPlugin = object


_CALIBRATION: dict = {}


class WarmupPlugin(WorkerPlugin):
    """Compile or load the Numba cache on every Dask worker as it starts, then measure its
    cost calibration (service.estimates; fetched by the dispatcher with ``client.run``)."""

    name = "tews-warmup"

    def setup(self, worker):
        from service.estimates import calibrate_locked
        from service.jobs import warm_solver

        self.seconds = warm_solver()
        logging.getLogger("tews.service.dask").info(
            "dask worker warm", extra={"worker": worker.address, "warmup_s": self.seconds})

        def measure():  # in the background: the worker takes tasks meanwhile
            try:
                _CALIBRATION["value"] = dict(calibrate_locked(), owner=f"dask/{worker.address}")
            except Exception:  # estimates then go without this worker's figures
                logging.getLogger("tews.service.dask").exception("dask worker calibration failed")

        import threading

        threading.Thread(target=measure, name="tews-calibration", daemon=True).start()


def worker_calibration() -> dict | None:
    """Runs on a Dask worker (``client.run``): the calibration its plugin measured."""
    return _CALIBRATION.get("value")


_QUEUES: dict[tuple[str, float], Queue] = {}


def _worker_queue(db_url: str | None, lease_s: float) -> Queue | None:
    if not db_url:
        return None
    key = (db_url, lease_s)
    if key not in _QUEUES:
        from service.index import Index

        _QUEUES[key] = Queue(Index(db_url).engine, lease_s)
    return _QUEUES[key]


def task_solver_threads() -> int:
    """Numba threads of a task on a Dask worker: TEWS_SOLVER_THREADS, else 1.

    A Dask worker process does not know how many others share its machine (``--nworkers N``,
    or several services), and Numba's default is every core: N workers of N threads each would
    wait for one another's threads at every parallel region of a 2D step, many times slower
    than one thread each when the threads spin (tews.thread_wait_policy; measured: the dam
    break on the column at 0.04 m, 3.5 s against 0.07 s, with a second process busy on a
    2-core machine). Set TEWS_SOLVER_THREADS on workers that have cores to themselves."""
    import os

    try:
        return max(1, int(os.environ.get("TEWS_SOLVER_THREADS") or 1))
    except ValueError:
        return 1


def dask_task(job_id: str, scenario_json: str, result_path: str, db_url: str | None,
              owner: str, lease_s: float, progress_interval_s: float,
              arrival_fraction: float, arrival_threshold_m: float) -> dict:
    """Runs on a Dask worker. Progress goes to the index when it is reachable from here."""
    from pathlib import Path

    import numba

    # per thread in Numba: set in the worker thread that runs the task
    numba.set_num_threads(min(task_solver_threads(), numba.config.NUMBA_NUM_THREADS))

    Path(result_path).parent.mkdir(parents=True, exist_ok=True)
    progress = None
    try:
        queue = _worker_queue(db_url, lease_s)
        if queue is not None:
            progress = make_progress(queue, job_id, owner, progress_interval_s)
    except Exception:  # no database from the worker: run without progress reports
        logging.getLogger("tews.service.dask").warning("index unreachable from dask worker")
    result = execute(scenario_json, result_path, progress, arrival_fraction, arrival_threshold_m,
                     check=getattr(progress, "check", None))
    try:  # which Dask worker ran it (shown as the job's worker: "dask@HOST:PID/tcp://...")
        from distributed import get_worker

        result["ran_on"] = get_worker().address
    except (ImportError, ValueError):
        pass
    return result


class DaskExecutor:
    kind = "dask"

    def __init__(self, settings: Settings, queue: Queue, store: Store,
                 scheduler: str | None = None, client=None):
        self.settings = settings
        self.queue = queue
        self.store = store
        self.scheduler = scheduler or settings.scheduler
        self.client = client
        self._own_client = client is None
        self.owner = owner_name("dask")
        self.inflight: dict = {}  # future -> Job
        self.cancelling: set[str] = set()  # job ids whose futures we cancelled on request
        self.capacity = 0
        self.error: str | None = None
        self.ready = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._calibrated = -1e12

    def start(self) -> None:
        n = self.queue.recover_dead_local()
        if n:
            log.info("re-queued jobs of dead processes", extra={"jobs": n})
        self._thread = threading.Thread(target=self._run, name="dask-dispatcher", daemon=True)
        self._thread.start()

    # --------------------------------------------------------------- dispatcher
    def _connect(self) -> None:
        from distributed import Client

        if self.client is None:
            self.client = Client(self.scheduler, timeout=60, set_as_default=False)
        self.client.register_plugin(WarmupPlugin())
        self.capacity = max(1, sum(self.client.nthreads().values()))
        self.queue.register_worker(self.owner, "dask", slots=self.capacity)
        self._publish_calibration()
        log.info("dask executor connected", extra={"scheduler": self.scheduler,
                                                   "slots": self.capacity})
        self.ready.set()

    def _publish_calibration(self) -> None:
        """The median of the Dask workers' calibrations, as this dispatcher's (the API's
        estimates read it from the workers table)."""
        from tews.estimate import merge_calibrations

        try:
            cals = [c for c in self.client.run(worker_calibration).values() if c]
            merged = merge_calibrations(cals)
            if merged is not None:
                self.queue.publish_calibration(self.owner, merged)
                self._calibrated = time.monotonic()
        except Exception:
            log.exception("could not collect the dask workers' calibrations")

    def _submit(self, job: Job) -> None:
        s = self.settings
        path = str(self.store.result_path(job.id))
        fut = self.client.submit(
            dask_task, job.id, job.scenario, path, s.index_url, self.owner, s.lease_s,
            s.progress_interval_s, s.arrival_fraction, s.arrival_threshold_m,
            key=f"tews-{job.id[:16]}-{job.attempt}-{uuid.uuid4().hex[:8]}", pure=False)
        self.inflight[fut] = job

    def _collect(self, fut, job: Job) -> None:
        status = fut.status
        if status == "finished":
            result = fut.result()
            ran_by = f"{self.owner}/{result['ran_on']}" if result.get("ran_on") else None
            outcome = record(self.queue, job.id, self.owner, result, ran_by=ran_by)
            log.info("job ended", extra={"job": job.id, "outcome": outcome, "executor": "dask"})
            self.queue.worker_beat(self.owner, done=outcome == "done")
        elif status == "cancelled":
            if job.id in self.cancelling:  # the user asked
                self.cancelling.discard(job.id)
                self.queue.mark_cancelled(job.id, self.owner)
            else:  # lost with the scheduler (restart, connection): run it again
                log.warning("dask task lost; re-queueing", extra={"job": job.id})
                self.queue.requeue_job(job.id, self.owner)
        else:
            exc = fut.exception()
            name = type(exc).__name__
            if name in ("KilledWorker", "CommClosedError", "CancelledError"):
                log.warning("dask worker lost; re-queueing", extra={"job": job.id, "error": name})
                self.queue.requeue_job(job.id, self.owner)
            else:
                self.queue.fail(job.id, self.owner, {"what": name, "message": str(exc)})

    def _run(self) -> None:
        s = self.settings
        while not self._stop.is_set():
            try:
                self._connect()
                break
            except Exception as exc:
                self.error = f"cannot reach the Dask scheduler {self.scheduler}: {exc}"
                log.error(self.error)
                if self._stop.wait(5.0):
                    return
        self.error = None
        last_beat = last_sweep = 0.0
        while not self._stop.is_set():
            try:
                now = time.monotonic()
                if now - last_sweep > max(1.0, s.lease_s / 3):
                    last_sweep = now
                    self.queue.requeue_expired()
                    self.capacity = max(1, sum(self.client.nthreads().values()) or 1)
                    if now - self._calibrated > max(s.calibration_interval_s or 300.0, 30.0):
                        self._publish_calibration()
                while len(self.inflight) < self.capacity and not self._stop.is_set():
                    job = self.queue.claim(self.owner)
                    if job is None:
                        break
                    self._submit(job)
                for fut in [f for f in self.inflight if f.done()]:
                    self._collect(fut, self.inflight.pop(fut))
                if now - last_beat > s.heartbeat_s:
                    last_beat = now
                    ids = [j.id for j in self.inflight.values()]
                    self.queue.heartbeat_many(ids, self.owner)
                    self.queue.worker_beat(self.owner, "busy" if ids else "idle", None,
                                           slots=self.capacity)
                    for cid in self.queue.cancel_requested(ids):
                        for fut, job in list(self.inflight.items()):
                            if job.id == cid and not fut.done():
                                self.cancelling.add(cid)
                                fut.cancel()
            except Exception:
                log.exception("dask dispatcher error")
                self._stop.wait(s.poll_s)
                continue
            self._wait(s.poll_s)

    def _wait(self, timeout: float) -> None:
        """Until a task in flight ends (or the timeout): no polling delay between jobs."""
        if not self.inflight:
            self._stop.wait(timeout)
            return
        from distributed import wait

        try:
            wait(list(self.inflight), timeout=timeout, return_when="FIRST_COMPLETED")
        except Exception:  # TimeoutError: nothing ended yet
            pass

    # --------------------------------------------------------------- control
    def info(self) -> dict:
        return {"executor": "dask", "scheduler": self.scheduler, "slots": self.capacity,
                "in_flight": len(self.inflight), "connected": self.ready.is_set(),
                "error": self.error}

    def pids(self) -> list[int]:
        return []

    def stop(self, timeout: float = 15.0) -> None:
        self._stop.set()
        if self._thread:
            self._thread.join(timeout=timeout)
        for fut, job in list(self.inflight.items()):
            try:
                fut.cancel()
            except Exception:
                pass
            self.queue.release(job.id, self.owner)
        self.inflight.clear()
        try:
            self.queue.worker_beat(self.owner, "stopped", None)
        except Exception:
            pass
        if self._own_client and self.client is not None:
            try:
                self.client.close(timeout=5)
            except Exception:
                pass
        log.info("dask executor stopped")

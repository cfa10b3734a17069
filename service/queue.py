"""The durable job queue: a job is a row of the index (``scenarios``).

A worker *claims* the oldest queued job of the highest priority by a conditional UPDATE (the
same statement is atomic on SQLite and PostgreSQL: only one claimer sees rowcount 1), which gives
it a *lease* until ``lease_expires``. It renews the lease with each *heartbeat* (which also carries
the progress and brings back a cancellation request). Only the lease holder may record the end
of a job; a job whose lease ran out, or whose worker is known to be dead, is queued again, up to
``max_attempts`` claims, after which it fails (a job that kills every worker does not loop).

Owners are named ``KIND@HOST:PID`` (``local@node1:4242``, ``dask@node1:4100``).
"""
from __future__ import annotations

import json
import os
import socket
import time
from dataclasses import dataclass

from sqlalchemy import Engine, case, select, update

from service.db import bump_batches_of, retrying, scenarios, workers
from service.index import insert_new, summary_columns

HOST = socket.gethostname()


def owner_name(kind: str, pid: int | None = None) -> str:
    return f"{kind}@{HOST}:{pid or os.getpid()}"


def parse_owner(owner: str) -> tuple[str, str, int] | None:
    try:
        kind, rest = owner.split("@", 1)
        host, pid = rest.rsplit(":", 1)
        return kind, host, int(pid)
    except (ValueError, AttributeError):
        return None


def pid_alive(pid: int) -> bool:
    """True if the process exists and looks like ours (guards against a reused pid)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            cmd = f.read()
        with open(f"/proc/{pid}/stat", "rb") as f:
            if f.read().split(b")")[-1].split()[0] == b"Z":  # a zombie has finished
                return False
        return b"service" in cmd or b"tews" in cmd or b"distributed" in cmd or b"dask" in cmd
    except OSError:
        return True


@dataclass
class Job:
    id: str
    scenario: str  # canonical JSON
    attempt: int


class Queue:
    def __init__(self, engine: Engine, lease_s: float = 30.0, max_attempts: int = 3):
        self.engine = engine
        self.lease_s = lease_s
        self.max_attempts = max_attempts

    # ------------------------------------------------------------ claiming
    @retrying
    def claim(self, owner: str) -> Job | None:
        s = scenarios.c
        for _ in range(8):
            with self.engine.connect() as conn:
                row = conn.execute(
                    select(s.id, s.scenario, s.attempts).where(s.status == "queued")
                    .order_by(s.priority.desc(), s.submitted_at, s.id).limit(1)
                ).first()
            if row is None:
                return None
            now = time.time()
            with self.engine.begin() as conn:
                res = conn.execute(
                    update(scenarios).where(s.id == row.id, s.status == "queued")
                    .values(status="running", lease_owner=owner, lease_expires=now + self.lease_s,
                            started_at=now, finished_at=None, progress=0.0,
                            attempts=s.attempts + 1, cancel_requested=False)
                )
            if res.rowcount == 1:
                return Job(row.id, row.scenario, row.attempts + 1)
        return None

    @retrying
    def has_queued(self) -> bool:
        """Is any job waiting to be claimed? (An idle worker's measurements give way to it.)"""
        s = scenarios.c
        with self.engine.connect() as conn:
            return conn.execute(select(s.id).where(s.status == "queued").limit(1)).first() \
                is not None

    @retrying
    def heartbeat(self, job_id: str, owner: str, progress: float | None = None) -> str:
        """Renew the lease; returns "ok", "cancel" (stop: cancellation asked) or "lost"."""
        s = scenarios.c
        values = {"lease_expires": time.time() + self.lease_s}
        if progress is not None:
            values["progress"] = min(max(float(progress), 0.0), 1.0)
        with self.engine.begin() as conn:
            row = conn.execute(
                update(scenarios).where(s.id == job_id, s.lease_owner == owner,
                                        s.status == "running")
                .values(**values).returning(s.cancel_requested)
            ).first()
        if row is None:
            return "lost"
        return "cancel" if row[0] else "ok"

    @retrying
    def heartbeat_many(self, job_ids: list[str], owner: str) -> None:
        if not job_ids:
            return
        s = scenarios.c
        with self.engine.begin() as conn:
            conn.execute(update(scenarios).where(s.id.in_(job_ids), s.lease_owner == owner,
                                                 s.status == "running")
                         .values(lease_expires=time.time() + self.lease_s))

    @retrying
    def cancel_requested(self, job_ids: list[str]) -> list[str]:
        if not job_ids:
            return []
        s = scenarios.c
        with self.engine.connect() as conn:
            return [r[0] for r in conn.execute(select(s.id).where(s.id.in_(job_ids),
                                                                  s.cancel_requested))]

    # ------------------------------------------------------------ ending a job
    def _finish(self, job_id: str, owner: str, **values) -> bool:
        s = scenarios.c
        values.setdefault("finished_at", time.time())
        with self.engine.begin() as conn:
            res = conn.execute(update(scenarios).where(s.id == job_id, s.lease_owner == owner,
                                                       s.status == "running")
                               .values(lease_owner=None, lease_expires=None, **values))
            if res.rowcount == 1 and values.get("status") == "done":
                bump_batches_of(conn, job_id)
        return res.rowcount == 1

    @retrying
    def complete(self, job_id: str, owner: str, summary: dict, run_time_s: float,
                 file_size: int | None, ran_by: str | None = None) -> bool:
        """Record a finished run; False if this owner no longer holds the job (nothing written)."""
        return self._finish(job_id, owner, status="done", progress=1.0, error=None,
                            ran_by=ran_by or owner,
                            run_time_s=run_time_s, file_size=file_size,
                            completions=scenarios.c.completions + 1, **summary_columns(summary))

    @retrying
    def fail(self, job_id: str, owner: str, error: dict, run_time_s: float | None = None) -> bool:
        return self._finish(job_id, owner, status="failed", run_time_s=run_time_s,
                            error=json.dumps(error, default=str))

    @retrying
    def mark_cancelled(self, job_id: str, owner: str) -> bool:
        return self._finish(job_id, owner, status="cancelled")

    @retrying
    def release(self, job_id: str, owner: str) -> bool:
        """Give a job back untouched (a worker stopping); it does not count as an attempt."""
        return self._finish(job_id, owner, status="queued", finished_at=None, started_at=None,
                            progress=0.0, attempts=scenarios.c.attempts - 1)

    # ------------------------------------------------------------ recovery
    def _requeue(self, conn, where) -> int:
        s = scenarios.c
        now = time.time()
        n = conn.execute(
            update(scenarios).where(where, s.status == "running")
            .values(
                status=case((s.attempts >= self.max_attempts, "failed"), else_="queued"),
                error=case((s.attempts >= self.max_attempts, json.dumps(
                    {"what": f"the worker running this job died {self.max_attempts} times",
                     "message": "worker lost; giving up (resubmit to try again)"})),
                    else_=None),
                finished_at=case((s.attempts >= self.max_attempts, now), else_=None),
                lease_owner=None, lease_expires=None, progress=0.0,
            )
        ).rowcount
        return n

    @retrying
    def requeue_owner(self, owner: str) -> int:
        """Queue again the jobs of a worker known to be dead."""
        with self.engine.begin() as conn:
            n = self._requeue(conn, scenarios.c.lease_owner == owner)
            conn.execute(update(workers).where(workers.c.id == owner)
                         .values(state="stopped", job_id=None))
        return n

    @retrying
    def requeue_job(self, job_id: str, owner: str) -> int:
        """Queue again one job whose run was lost (its Dask worker died)."""
        s = scenarios.c
        with self.engine.begin() as conn:
            return self._requeue(conn, (s.id == job_id) & (s.lease_owner == owner))

    @retrying
    def requeue_expired(self) -> int:
        """Queue again the jobs whose lease ran out (their worker stopped renewing it)."""
        with self.engine.begin() as conn:
            return self._requeue(conn, scenarios.c.lease_expires < time.time())

    def recover_dead_local(self) -> int:
        """Queue again the jobs held by processes of this host that no longer exist."""
        with self.engine.connect() as conn:
            owners = [r[0] for r in conn.execute(
                select(scenarios.c.lease_owner).where(scenarios.c.status == "running")
                .distinct())]
            owners += [r[0] for r in conn.execute(
                select(workers.c.id).where(workers.c.state != "stopped"))]
        n = 0
        for owner in set(o for o in owners if o):
            parsed = parse_owner(owner)
            if parsed and parsed[1] == HOST and not pid_alive(parsed[2]):
                n += self.requeue_owner(owner)
        return n

    # ------------------------------------------------------------ worker registry
    @retrying
    def register_worker(self, owner: str, kind: str, slots: int = 1,
                        warmup_s: float | None = None, state: str = "idle") -> None:
        parsed = parse_owner(owner)
        now = time.time()
        row = {"id": owner, "kind": kind, "host": parsed[1] if parsed else HOST,
               "pid": parsed[2] if parsed else os.getpid(), "slots": slots, "started_at": now,
               "heartbeat_at": now, "state": state, "warmup_s": warmup_s, "jobs_done": 0}
        with self.engine.begin() as conn:
            if not insert_new(conn, self.engine, workers, row):
                conn.execute(update(workers).where(workers.c.id == owner).values(
                    **{k: v for k, v in row.items() if k != "id"}))

    @retrying
    def publish_calibration(self, owner: str, calibration: dict) -> None:
        """Record a worker's cost calibration (tews.estimate.calibrate), read by the API's
        estimates (service.estimates)."""
        values = {"calibration": json.dumps(calibration, allow_nan=False),
                  "calibrated_at": calibration.get("measured_at", time.time())}
        if calibration.get("load_factor"):
            values.update(load_factor=calibration["load_factor"], load_factor_at=time.time())
        with self.engine.begin() as conn:
            conn.execute(update(workers).where(workers.c.id == owner).values(**values))

    @retrying
    def busy_on_host(self, host: str, exclude: str) -> int:
        """Workers of a host (other than ``exclude``) running a job now."""
        from sqlalchemy import func

        w = workers.c
        with self.engine.connect() as conn:
            return int(conn.execute(select(func.count()).select_from(workers).where(
                w.host == host, w.state == "busy", w.id != exclude,
                w.heartbeat_at >= time.time() - 3 * self.lease_s)).scalar_one())

    @retrying
    def publish_load(self, owner: str, load_factor: float) -> None:
        """Record a worker's latest load factor (wall / CPU time of a short probe)."""
        with self.engine.begin() as conn:
            conn.execute(update(workers).where(workers.c.id == owner).values(
                load_factor=float(load_factor), load_factor_at=time.time()))

    @retrying
    def worker_beat(self, owner: str, state: str | None = None, job_id: str | None = None,
                    done: bool = False, slots: int | None = None) -> None:
        values = {"heartbeat_at": time.time()}
        if state is not None:
            values["state"] = state
            values["job_id"] = job_id
        if done:
            values["jobs_done"] = workers.c.jobs_done + 1
        if slots is not None:
            values["slots"] = slots
        with self.engine.begin() as conn:
            conn.execute(update(workers).where(workers.c.id == owner).values(**values))

"""Crashes: kill -9 a worker in the middle of a job; kill -9 the whole service with jobs queued
and running, then start it again. Real processes, real signals."""
from __future__ import annotations

import os
import signal
import sqlite3
import time

from svc_helpers import Server, long_run


def _pid_of(worker: str) -> int:
    return int(worker.rsplit(":", 1)[1])


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def test_kill_worker_mid_job_is_retried_and_finishes(tmp_path):
    srv = Server(tmp_path / "store", workers=2).start()
    try:
        sub = srv.submit(long_run("victim", spacing=0.004, duration=1.2))
        st = srv.wait(sub["id"], ("running",), pred=lambda s: s["progress"] > 0.05)
        victim = _pid_of(st["worker"])
        assert victim in srv.client.get("/healthz").json()["executor"]["pids"]
        os.kill(victim, signal.SIGKILL)
        st = srv.wait(sub["id"], timeout=90)
        assert st["status"] == "done", st
        assert st["attempts"] == 2 and st["completions"] == 1
        assert _pid_of(st["worker"]) != victim
        # the dead worker was replaced: two live workers again, one restart counted
        h = srv.wait_ready(2)
        assert victim not in h["executor"]["pids"] and h["executor"]["restarts"] == 1
        assert "tews_worker_restarts_total 1" in srv.client.get("/metrics").text
    finally:
        srv.stop()


def _states(data) -> dict[str, tuple[str, int]]:
    """{id: (status, attempts)} read from the index file itself (the service is dead)."""
    conn = sqlite3.connect(f"file:{data / 'index.sqlite'}?mode=ro", uri=True)
    try:
        return {i: (st, n) for i, st, n in conn.execute(
            "SELECT id, status, attempts FROM scenarios")}
    finally:
        conn.close()


def test_kill_service_and_restart_every_job_finishes_once(tmp_path):
    """kill -9 the service while two jobs run and the others are queued; started again on the
    same store, it runs every job to completion exactly once: the interrupted ones a second
    time (attempts 2), the queued ones and those done before the kill once."""
    data = tmp_path / "store"
    srv = Server(data, workers=2).start()
    try:
        ids = [srv.submit(long_run(f"resume-{i}", spacing=0.004,
                                   duration=0.8 + 0.1 * i))["id"] for i in range(5)]
        # wait until two jobs are running (with progress) and the rest queued: both workers
        # take a job at once (a calibration under way gives way to them, see
        # test_service_estimate.py::test_a_queued_job_does_not_wait_for_a_calibration)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            items = srv.client.get("/v1/scenarios", params={"name": "resume-"}).json()["items"]
            running = [x for x in items if x["status"] == "running" and x["progress"] > 0]
            if len(running) == 2:
                break
            time.sleep(0.05)
        assert len(running) == 2, (items, srv.log_text())
        assert sum(x["status"] == "queued" for x in items) >= 2, (items, srv.log_text())
        workers = srv.client.get("/healthz").json()["executor"]["pids"]
    except BaseException:
        srv.kill()
        raise
    srv.kill()  # kill -9 the API process
    deadline = time.monotonic() + 10
    while any(_alive(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(_alive(p) for p in workers), "workers outlived the service"
    # what the kill interrupted, from the index itself: a job may have ended between the poll
    # above and the kill
    at_kill = _states(data)
    interrupted = {i for i, (st, _) in at_kill.items() if st == "running"}
    assert interrupted and sum(st == "queued" for st, _ in at_kill.values()) >= 1, at_kill

    srv2 = Server(data, workers=2, port=srv.port).start()
    try:
        for sid in ids:
            st = srv2.wait(sid, timeout=120)
            assert st["status"] == "done", st
            assert st["completions"] == 1, st  # none ran twice to completion
            assert st["attempts"] == (2 if sid in interrupted else 1), (st, at_kill)
    finally:
        srv2.stop()


def _freeze_outside_a_write(pid: int, index: "os.PathLike") -> int:
    """SIGSTOP ``pid`` at a moment it holds no write lock on the SQLite index; returns how many
    tries that took. A process frozen inside one of its (sub-millisecond) write transactions
    keeps SQLite's single write lock, and every other writer of the index waits on it (the
    RUNBOOK says so under "A frozen worker"): that is SQLite's nature, not the lease's, so the
    test freezes the worker between two writes and checks it did."""
    for tries in range(1, 51):
        os.kill(pid, signal.SIGSTOP)
        probe = sqlite3.connect(index, timeout=0.2)
        try:
            probe.execute("BEGIN IMMEDIATE")
            probe.rollback()
            return tries
        except sqlite3.OperationalError as exc:
            assert "locked" in str(exc) or "busy" in str(exc), exc
        finally:
            probe.close()
        os.kill(pid, signal.SIGCONT)
        time.sleep(0.02)
    raise AssertionError("the worker held the index's write lock at every try")


def test_frozen_worker_loses_its_lease_and_the_job_moves(tmp_path):
    """SIGSTOP a worker mid-job: it stops renewing its lease, the lease runs out and another
    worker takes the job over; woken up, the old worker finds its lease lost and records
    nothing (one completion)."""
    srv = Server(tmp_path / "store", workers=2,
                 env={"TEWS_LEASE_S": "2", "TEWS_HEARTBEAT_S": "0.3"}).start()
    victim = None
    try:
        sub = srv.submit(long_run("frozen", spacing=0.004, duration=1.0))
        st = srv.wait(sub["id"], ("running",), pred=lambda s: s["progress"] > 0.05)
        victim = _pid_of(st["worker"])
        _freeze_outside_a_write(victim, tmp_path / "store" / "index.sqlite")
        st = srv.wait(sub["id"], timeout=60)
        assert st["status"] == "done" and st["attempts"] == 2 and st["completions"] == 1, st
        assert _pid_of(st["worker"]) != victim
        os.kill(victim, signal.SIGCONT)
        victim = None
        time.sleep(1.5)  # the old worker notices, gives up the run and goes back to idle
        st = srv.client.get(f"/v1/scenarios/{sub['id']}").json()
        assert st["completions"] == 1 and st["status"] == "done"
        h = srv.wait_ready(2, timeout=20)
        assert h["executor"]["restarts"] == 0  # nobody died: the same two processes
        log = srv.log_text(10**7)
        assert '"outcome": "lost"' in log
    finally:
        if victim is not None:
            os.kill(victim, signal.SIGCONT)
        srv.stop()


def test_watchdog_kills_a_stopped_worker_that_holds_the_index_lock(tmp_path):
    """A process of the pool stopped inside a write transaction of the SQLite index (here one
    that takes the write lock and SIGSTOPs itself, so that it is caught there every time)
    blocks every writer. After a lease the watchdog kills it, the lock is released, and the
    supervisor counts the death. (One stopped between two writes is left alone:
    test_frozen_worker_loses_its_lease_and_the_job_moves, restarts 0.)"""
    import subprocess
    import sys

    from service.index import Index
    from service.pool import LocalPool, index_write_blocked, process_state
    from service.queue import Queue
    from service.settings import Settings

    settings = Settings(data_dir=str(tmp_path / "store"), lease_s=1.0, workers=1)
    index = Index(settings.index_url)
    db = index.engine.url.database
    holder = subprocess.Popen(
        [sys.executable, "-c",
         "import os, signal, sqlite3, sys\n"
         "c = sqlite3.connect(sys.argv[1]); c.execute('BEGIN IMMEDIATE')\n"
         "print('locked', flush=True); os.kill(os.getpid(), signal.SIGSTOP)", db],
        stdout=subprocess.PIPE)
    pool = LocalPool(settings, Queue(index.engine, settings.lease_s), n=0)
    try:
        assert holder.stdout.readline() == b"locked\n"
        deadline = time.monotonic() + 10
        while process_state(holder.pid) != "T" and time.monotonic() < deadline:
            time.sleep(0.01)
        assert process_state(holder.pid) == "T"
        assert index_write_blocked(index.engine, 0.2)
        pool.start()
        with pool._lock:
            pool.procs.append(holder)  # one of the pool's workers, as far as it can tell
            pool.started[holder.pid] = time.monotonic()
        t0 = time.monotonic()
        holder.wait(timeout=15)
        waited = time.monotonic() - t0
        assert holder.returncode == -signal.SIGKILL
        assert waited > settings.lease_s - 0.3  # not before its lease ran out
        assert not index_write_blocked(index.engine, 0.2)
        deadline = time.monotonic() + 10
        while pool.restarts < 1 and time.monotonic() < deadline:
            time.sleep(0.05)  # the supervisor saw the death and replaced the process
        assert pool.restarts == 1
    finally:
        if holder.poll() is None:
            holder.kill()
        pool.stop()
        index.engine.dispose()

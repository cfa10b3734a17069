"""The local executor: a supervised pool of worker processes (``python -m service.worker``).

All workers start at once; their warm-ups are coordinated by a lock (``service.worker``) so
that a stale Numba cache is compiled by one of them while the others wait and then load it.
A supervisor thread watches the children. When one dies (a crash, an out-of-memory kill,
``kill -9``) the jobs it held are queued again at once (no need to wait for the lease to run out)
and a new worker takes its place; a worker that keeps dying right after start is restarted with
a growing delay. At start the pool also re-queues jobs left running by processes of this host
that no longer exist (the service was killed), so they resume.

A worker stopped by a signal (SIGSTOP, a debugger) stops renewing its lease and loses its job
like a hung one. With the SQLite index one more thing can happen: stopped inside one of its
(sub-millisecond) writes, it keeps SQLite's only write lock, and every other writer of the index
(the workers' claims, submissions, the lease sweep) waits behind it. So a watchdog thread
looks at the workers' process state: a worker stopped for longer than a lease while the index
refuses a write is killed (kill -9 releases the lock) and replaced, and its job queued again
(``stalled_workers``; deploy/RUNBOOK.md, Caveats). One stopped between two writes is left
alone: it loses its job when the lease runs out and, woken up, goes back to work.
"""
from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from service.queue import Queue, owner_name
from service.settings import Settings

log = logging.getLogger("tews.service.pool")

WATCH_S = 0.25  # how often the watchdog looks at the workers' process state


def process_state(pid: int) -> str | None:
    """The state letter of /proc/PID/stat (R, S, D, T stopped, t traced, Z, ...), None when
    the process is gone or /proc is not there."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return None


def index_write_blocked(engine, timeout_s: float = 0.5) -> bool:
    """True when a SQLite index refuses a write for ``timeout_s`` (someone holds its write
    lock); False when it takes one, and always for other databases (they lock rows)."""
    import sqlite3

    if engine.url.get_backend_name() != "sqlite" or not engine.url.database:
        return False
    probe = sqlite3.connect(engine.url.database, timeout=timeout_s)
    try:
        probe.execute("BEGIN IMMEDIATE")
        probe.rollback()
        return False
    except sqlite3.OperationalError as exc:
        text = str(exc).lower()
        if "locked" in text or "busy" in text:
            return True
        raise
    finally:
        probe.close()


def stalled_workers(stopped_since: dict[int, float], now: float, lease_s: float,
                    engine) -> list[int]:
    """The stopped workers to kill: stopped for longer than a lease (``stopped_since``: pid ->
    when it was first seen stopped) while the index refuses a write."""
    overdue = [pid for pid, t in stopped_since.items() if now - t > lease_s]
    if overdue and index_write_blocked(engine):
        return overdue
    return []

_ROOT = str(Path(__file__).resolve().parent.parent)


class LocalPool:
    kind = "local"

    def __init__(self, settings: Settings, queue: Queue, n: int | None = None):
        self.settings = settings
        self.queue = queue
        self.n = settings.workers if n is None else n
        self.procs: list[subprocess.Popen] = []
        self.started: dict[int, float] = {}
        self.restarts = 0
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._watchdog: threading.Thread | None = None
        self._backoff = 0.0

    def _env(self) -> dict[str, str]:
        env = dict(os.environ)
        env.update(self.settings.to_env())
        env["TEWS_WORKER_PARENT"] = str(os.getpid())
        env["PYTHONPATH"] = os.pathsep.join(p for p in (_ROOT, env.get("PYTHONPATH")) if p)
        return env

    def _spawn(self) -> subprocess.Popen:
        proc = subprocess.Popen([sys.executable, "-m", "service.worker"], env=self._env(),
                                stdin=subprocess.DEVNULL, cwd=_ROOT)
        self.started[proc.pid] = time.monotonic()
        log.info("worker started", extra={"worker_pid": proc.pid})
        return proc

    def start(self) -> None:
        n = self.queue.recover_dead_local()
        if n:
            log.info("re-queued jobs of dead processes", extra={"jobs": n})
        with self._lock:
            self.procs = [self._spawn() for _ in range(self.n)]
        self._thread = threading.Thread(target=self._supervise, name="pool-supervisor",
                                        daemon=True)
        self._thread.start()
        # its own thread: the supervisor's lease sweep is one of the writers a stopped worker
        # can block
        self._watchdog = threading.Thread(target=self._watch_stopped, name="pool-watchdog",
                                          daemon=True)
        self._watchdog.start()

    def _watch_stopped(self) -> None:
        """Kill a worker stopped for longer than a lease that holds the index's write lock
        (module docstring); the supervisor then queues its job again and replaces it."""
        stopped_since: dict[int, float] = {}
        while not self._stop.wait(WATCH_S):
            now = time.monotonic()
            with self._lock:
                procs = {p.pid: p for p in self.procs if p.poll() is None}
            for pid in list(stopped_since):
                if pid not in procs or process_state(pid) not in ("T", "t"):
                    del stopped_since[pid]
            for pid in procs:
                if pid not in stopped_since and process_state(pid) in ("T", "t"):
                    stopped_since[pid] = now
            try:
                kill = stalled_workers(stopped_since, now, self.settings.lease_s,
                                       self.queue.engine)
            except Exception:
                log.exception("watchdog: could not probe the index")
                continue
            for pid in kill:
                log.warning("worker stopped (SIGSTOP or a debugger) for longer than its lease "
                            "while holding the index's write lock: killing it", extra={
                                "worker_pid": pid,
                                "stopped_s": round(now - stopped_since.pop(pid), 1)})
                try:
                    procs[pid].kill()  # SIGKILL is delivered to a stopped process too
                except OSError:
                    pass

    def _supervise(self) -> None:
        last_sweep = 0.0
        respawn_at: dict[int, float] = {}  # slot -> when to start its replacement
        while not self._stop.wait(0.25):
            with self._lock:
                for i, proc in enumerate(self.procs):
                    if self._stop.is_set():
                        break
                    if i in respawn_at:
                        if time.monotonic() >= respawn_at[i]:
                            del respawn_at[i]
                            self.procs[i] = self._spawn()
                            self.restarts += 1
                        continue
                    code = proc.poll()
                    if code is None:
                        continue
                    lived = time.monotonic() - self.started.pop(proc.pid, time.monotonic())
                    n = self.queue.requeue_owner(owner_name("local", proc.pid))
                    # a worker that dies at once (broken install, no memory): back off
                    self._backoff = min(30.0, max(1.0, 2 * self._backoff)) if lived < 10 else 0.0
                    log.warning("worker died; replacing it", extra={
                        "worker_pid": proc.pid, "exit_code": code, "requeued": n,
                        "lived_s": round(lived, 1), "delay_s": self._backoff})
                    respawn_at[i] = time.monotonic() + self._backoff
            if time.monotonic() - last_sweep > max(1.0, self.settings.lease_s / 3):
                last_sweep = time.monotonic()
                try:
                    self.queue.requeue_expired()
                except Exception:
                    log.exception("lease sweep failed")

    def pids(self) -> list[int]:
        with self._lock:
            return [p.pid for p in self.procs if p.poll() is None]

    def info(self) -> dict:
        return {"executor": "local", "processes": self.n, "alive": len(self.pids()),
                "pids": self.pids(), "restarts": self.restarts}

    def stop(self, timeout: float = 15.0) -> None:
        """SIGTERM every worker (each gives its running job back), then SIGKILL stragglers."""
        self._stop.set()
        if self._thread:
            self._thread.join(timeout=5)
        if self._watchdog:
            self._watchdog.join(timeout=5)
        with self._lock:
            procs = list(self.procs)
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + timeout
        for p in procs:
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
            self.queue.requeue_owner(owner_name("local", p.pid))
        log.info("pool stopped")

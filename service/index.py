"""The index: what is stored or queued, searchable. Submission (deduplicated by content hash),
look-ups, search, batches, cancellation and the aggregates behind /metrics.

The job-claiming side of the same rows (leases, heartbeats, completion) is ``service.queue``.
"""
from __future__ import annotations

import json
import time
from collections.abc import Iterable
from dataclasses import dataclass

from sqlalchemy import Engine, and_, case, func, insert, or_, select, update

from service.db import (
    STATUSES,
    batch_members,
    batches,
    create_schema,
    make_engine,
    retrying,
    scenario_params,
    scenarios,
    workers,
)
from service.params import flatten_numeric


def insert_ignore(engine: Engine, table, index_elements: list[str]):
    """INSERT ... ON CONFLICT DO NOTHING for SQLite and PostgreSQL (plain INSERT elsewhere)."""
    name = engine.dialect.name
    if name == "sqlite":
        from sqlalchemy.dialects.sqlite import insert as dialect_insert
    elif name == "postgresql":
        from sqlalchemy.dialects.postgresql import insert as dialect_insert
    else:  # pragma: no cover - other backends: the caller handles IntegrityError
        return insert(table)
    return dialect_insert(table).on_conflict_do_nothing(index_elements=index_elements)


def insert_new(conn, engine: Engine, table, row: dict, key: str = "id") -> bool:
    """Insert one row unless its key exists; True if it was inserted.

    Decided by RETURNING, not ``rowcount``: psycopg reports -1 for INSERT ... ON CONFLICT."""
    stmt = insert_ignore(engine, table, [key]).returning(table.c[key])
    return conn.execute(stmt, row).first() is not None


@dataclass
class Submitted:
    id: str
    status: str
    new: bool


PUBLIC_COLUMNS = [c for c in scenarios.c if c.name not in ("scenario",)]


def public(row, include_scenario: bool = False) -> dict:
    """A scenario row as the API shows it."""
    m = row._mapping
    started, finished, submitted = m["started_at"], m["finished_at"], m["submitted_at"]
    now = time.time()
    queued_s = ((started or now) - submitted) if submitted else None
    running_s = None
    if started is not None:
        running_s = (finished or now) - started if m["status"] != "queued" else None
    summary = json.loads(m["summary"]) if m.get("summary") else None
    out = {
        "id": m["id"],
        "name": m["name"],
        "status": m["status"],
        "progress": 1.0 if m["status"] == "done" else float(m["progress"] or 0.0),
        "submitted_at": submitted,
        "started_at": started,
        "finished_at": finished,
        "timings": {
            "queued_s": queued_s,
            "running_s": running_s,
            "run_time_s": m["run_time_s"],
            "wall_time_s": m["wall_time_s"],
            "compile_time_s": m["compile_time_s"],
        },
        "attempts": m["attempts"],
        "completions": m["completions"],
        "worker": m["lease_owner"] if m["status"] == "running" else m["ran_by"],
        "cancel_requested": bool(m["cancel_requested"]),
        "error": json.loads(m["error"]) if m["error"] else None,
        "n_particles": m["n_particles"] or m["n_particles_est"],
        "duration": m["duration"],
        "results": None,
    }
    if m["status"] == "done" and summary is not None:
        out["results"] = {
            "max_runup": m["max_runup"],
            "min_runup": m["min_runup"],
            "max_eta": m["max_eta"],
            "n_steps": m["n_steps"],
            "gauges": summary.get("gauges", []),
            "structures": summary.get("structures"),
            "transects": summary.get("transects"),  # 2D: run-up along each
            "max_eta_grid_peak": summary.get("max_eta_grid_peak"),  # 2D maxima grid
            "guards": summary.get("guards"),  # reflections: particles put back, counted
            "settle": summary.get("settle"),  # still water's settle before t = 0, if any
            "file_size": m["file_size"],
        }
    out["estimate"] = estimate_view(m)
    if include_scenario and "scenario" in m:
        out["scenario"] = json.loads(m["scenario"])
    return out


def estimate_view(m) -> dict | None:
    """The estimate made on submission, and once the job is done what was measured:
    ``measured_wall_time_s`` (the loop, as ``timings.wall_time_s``), ``measured_n_steps`` and
    ``measured_over_predicted`` (wall time), ``steps_measured_over_predicted``."""
    raw = m.get("estimate") if hasattr(m, "get") else None
    if not raw:
        return None
    est = json.loads(raw)
    if m["status"] == "done" and m["wall_time_s"] is not None:
        est["measured_wall_time_s"] = m["wall_time_s"]
        est["measured_n_steps"] = m["n_steps"]
        est["measured_n_particles"] = m["n_particles"]
        pred = est.get("predicted_wall_time_s")
        if pred:
            est["measured_over_predicted"] = m["wall_time_s"] / pred
        if est.get("n_steps") and m["n_steps"]:
            est["steps_measured_over_predicted"] = m["n_steps"] / est["n_steps"]
    return est


def summary_columns(summary: dict) -> dict:
    """Index columns filled from a run's summary (service.results.summarize)."""
    return {
        "max_runup": summary.get("max_runup"),
        "min_runup": summary.get("min_runup"),
        "max_eta": summary.get("max_eta"),
        "n_particles": summary.get("n_particles"),
        "n_steps": summary.get("n_steps"),
        "wall_time_s": summary.get("wall_time_s"),
        "compile_time_s": summary.get("compile_time_s"),
        "tews_version": summary.get("tews_version"),
        "summary": json.dumps(summary, allow_nan=False),
    }


class Index:
    def __init__(self, url: str):
        self.url = url
        self.engine = make_engine(url)
        create_schema(self.engine)

    def dispose(self) -> None:
        self.engine.dispose()

    # ------------------------------------------------------------ submission
    def _rows(self, scenario, n_particles: int | None, priority: int, now: float,
              estimate: dict | None = None):
        canonical = scenario.canonical_json()
        sid = scenario.content_hash()
        row = {
            "id": sid, "name": scenario.name, "status": "queued", "scenario": canonical,
            "dim": scenario.dim, "duration": scenario.duration, "priority": priority,
            "n_particles_est": n_particles, "submitted_at": now, "progress": 0.0,
            "attempts": 0, "completions": 0, "cancel_requested": False,
            "estimate": json.dumps(finite(estimate), allow_nan=False, default=str)
            if estimate else None,
            "predicted_wall_time_s": finite((estimate or {}).get("predicted_wall_time_s")),
        }
        params = [{"scenario_id": sid, "path": p, "value": v}
                  for p, v in flatten_numeric(json.loads(canonical)).items()]
        return row, params

    @retrying
    def submit_many(self, items: Iterable[tuple], priority: int = 0,
                    batch: tuple[str, dict] | None = None,
                    requeue_failed: bool = True) -> list[Submitted]:
        """Enqueue scenarios (with their particle counts, and optionally their estimates:
        items are (scenario, n) or (scenario, n, estimate)); the same content runs once.

        A scenario already queued, running or done is returned as it is; one that failed or was
        cancelled is queued again (with the new estimate, if given). ``batch`` = (batch id,
        {"name", "base", "sweep", "members": [params per item]}) records a precompute batch in
        the same transaction.
        """
        now = time.time()
        rows, params = [], []
        for item in items:
            scenario, n = item[0], item[1]
            r, p = self._rows(scenario, n, priority, now, item[2] if len(item) > 2 else None)
            rows.append(r)
            params.extend(p)
        ids = [r["id"] for r in rows]
        out: list[Submitted] = []
        with self.engine.begin() as conn:
            new_ids: set[str] = set()
            for r in rows:
                if insert_new(conn, self.engine, scenarios, r):
                    new_ids.add(r["id"])
            new_params = [p for p in params if p["scenario_id"] in new_ids]
            if new_params:
                conn.execute(insert_ignore(self.engine, scenario_params, ["scenario_id", "path"]),
                             new_params)
            requeued = set()
            old = [i for i in ids if i not in new_ids]
            for chunk in _chunks(old if requeue_failed else [], 500):
                res = conn.execute(
                    update(scenarios)
                    .where(scenarios.c.id.in_(chunk), scenarios.c.status.in_(("failed", "cancelled")))
                    .values(status="queued", progress=0.0, error=None, attempts=0,
                            cancel_requested=False, submitted_at=now, started_at=None,
                            finished_at=None, lease_owner=None, lease_expires=None)
                    .returning(scenarios.c.id)
                )
                requeued.update(x for (x,) in res)
            for r in rows:  # a requeued scenario gets the estimate made now
                if r["id"] in requeued and r["estimate"] is not None:
                    conn.execute(update(scenarios).where(scenarios.c.id == r["id"]).values(
                        estimate=r["estimate"], predicted_wall_time_s=r["predicted_wall_time_s"]))
            status: dict[str, str] = {}
            for chunk in _chunks(old, 500):
                for sid, st in conn.execute(
                    select(scenarios.c.id, scenarios.c.status).where(scenarios.c.id.in_(chunk))
                ):
                    status[sid] = st
            if batch is not None:
                batch_id, doc = batch
                res = conn.execute(insert_ignore(self.engine, batches, ["id"]), {
                    "id": batch_id, "name": doc.get("name"), "created_at": now,
                    "base": json.dumps(doc["base"], sort_keys=True),
                    "sweep": json.dumps(doc["sweep"]), "count": len(rows),
                })
                conn.execute(insert_ignore(self.engine, batch_members, ["batch_id", "scenario_id"]), [
                    {"batch_id": batch_id, "scenario_id": sid, "idx": i,
                     "params": json.dumps(p)}
                    for i, (sid, p) in enumerate(zip(ids, doc["members"]))
                ])
            for sid in ids:
                if sid in new_ids or sid in requeued:
                    out.append(Submitted(sid, "queued", True))
                else:
                    out.append(Submitted(sid, status.get(sid, "queued"), False))
        return out

    def submit(self, scenario, n_particles: int | None = None, priority: int = 0,
               estimate: dict | None = None) -> Submitted:
        return self.submit_many([(scenario, n_particles, estimate)], priority=priority)[0]

    @retrying
    def estimate_of(self, scenario_id: str) -> tuple[str, dict | None] | None:
        """(status, stored estimate) of a scenario, or None if it is not in the index."""
        with self.engine.connect() as conn:
            row = conn.execute(select(scenarios.c.status, scenarios.c.estimate)
                               .where(scenarios.c.id == scenario_id)).first()
        if row is None:
            return None
        return row[0], json.loads(row[1]) if row[1] else None

    @retrying
    def calibrations(self, within_s: float) -> list[dict]:
        """The cost calibrations published by workers seen within ``within_s`` (each with its
        ``owner``, and its latest load factor as ``load_now``/``load_now_at``)."""
        cutoff = time.time() - within_s
        w = workers.c
        with self.engine.connect() as conn:
            rows = conn.execute(select(w.id, w.calibration, w.load_factor, w.load_factor_at)
                                .where(w.heartbeat_at >= cutoff, w.state != "stopped",
                                       w.calibration.is_not(None))).all()
        out = []
        for owner, raw, load, load_at in rows:
            try:
                out.append(dict(json.loads(raw), owner=owner, load_now=load, load_now_at=load_at))
            except (TypeError, ValueError):
                continue
        return out

    @retrying
    def estimate_feedback(self, limit: int = 20, within_s: float = 600.0) -> list[tuple]:
        """(dim, measured loop wall time, estimate JSON) of the most recent done jobs with an
        estimate, finished within ``within_s``."""
        s = scenarios.c
        with self.engine.connect() as conn:
            return [tuple(r) for r in conn.execute(
                select(s.dim, s.wall_time_s, s.estimate)
                .where(s.status == "done", s.predicted_wall_time_s > 0,
                       s.wall_time_s.is_not(None), s.finished_at >= time.time() - within_s)
                .order_by(s.finished_at.desc()).limit(limit))]

    @retrying
    def estimate_accuracy(self, limit: int = 50) -> list[tuple[float, float, int | None]]:
        """(measured, predicted wall time, dim) of the most recent done jobs with an estimate."""
        s = scenarios.c
        with self.engine.connect() as conn:
            return [tuple(r) for r in conn.execute(
                select(s.wall_time_s, s.predicted_wall_time_s, s.dim)
                .where(s.status == "done", s.predicted_wall_time_s > 0,
                       s.wall_time_s.is_not(None))
                .order_by(s.finished_at.desc()).limit(limit))]

    # ------------------------------------------------------------ look-ups
    @retrying
    def get(self, scenario_id: str, with_scenario: bool = False):
        cols = list(scenarios.c) if with_scenario else PUBLIC_COLUMNS
        with self.engine.connect() as conn:
            return conn.execute(select(*cols).where(scenarios.c.id == scenario_id)).first()

    @retrying
    def search(self, *, name: str | None = None, status: str | None = None,
               batch: str | None = None, max_runup_ge: float | None = None,
               max_runup_le: float | None = None, params: list[tuple[str, float, float]] = (),
               sort: str = "-submitted_at", limit: int = 50, offset: int = 0):
        conds = []
        if name:
            esc = name.replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_")
            conds.append(scenarios.c.name.like(f"%{esc}%", escape="\\"))
        if status:
            conds.append(scenarios.c.status == status)
        if max_runup_ge is not None:
            conds.append(scenarios.c.max_runup >= max_runup_ge)
        if max_runup_le is not None:
            conds.append(scenarios.c.max_runup <= max_runup_le)
        if batch:
            conds.append(scenarios.c.id.in_(
                select(batch_members.c.scenario_id).where(batch_members.c.batch_id == batch)))
        for path, lo, hi in params:
            conds.append(scenarios.c.id.in_(
                select(scenario_params.c.scenario_id).where(
                    scenario_params.c.path == path, scenario_params.c.value >= lo,
                    scenario_params.c.value <= hi)))
        where = and_(*conds) if conds else None
        key = sort.lstrip("-")
        col = {"submitted_at": scenarios.c.submitted_at, "finished_at": scenarios.c.finished_at,
               "max_runup": scenarios.c.max_runup, "name": scenarios.c.name,
               "max_eta": scenarios.c.max_eta}[key]
        order = col.desc() if sort.startswith("-") else col.asc()
        q = select(*PUBLIC_COLUMNS).order_by(order, scenarios.c.id).limit(limit).offset(offset)
        qc = select(func.count()).select_from(scenarios)
        if where is not None:
            q, qc = q.where(where), qc.where(where)
        with self.engine.connect() as conn:
            total = conn.execute(qc).scalar_one()
            rows = conn.execute(q).all()
        return rows, total

    @retrying
    def cancel(self, scenario_id: str) -> str | None:
        """Cancel a queued job at once; ask a running one to stop. Returns the new status."""
        now = time.time()
        with self.engine.begin() as conn:
            res = conn.execute(
                update(scenarios).where(scenarios.c.id == scenario_id,
                                        scenarios.c.status == "queued")
                .values(status="cancelled", finished_at=now, cancel_requested=True))
            if res.rowcount:
                return "cancelled"
            conn.execute(update(scenarios).where(scenarios.c.id == scenario_id,
                                                 scenarios.c.status == "running")
                         .values(cancel_requested=True))
            return conn.execute(select(scenarios.c.status)
                                .where(scenarios.c.id == scenario_id)).scalar()

    # ------------------------------------------------------------ batches
    @retrying
    def get_batch(self, batch_id: str):
        with self.engine.connect() as conn:
            return conn.execute(select(batches).where(batches.c.id == batch_id)).first()

    @retrying
    def batch_counts(self, batch_id: str) -> dict:
        """Counts by status, the remaining work in job-equivalents and the mean job time."""
        m, s = batch_members, scenarios
        with self.engine.connect() as conn:
            counts = {st: 0 for st in STATUSES}
            remaining = 0.0
            for st, n, prog in conn.execute(
                select(s.c.status, func.count(), func.sum(s.c.progress))
                .select_from(m.join(s, m.c.scenario_id == s.c.id))
                .where(m.c.batch_id == batch_id).group_by(s.c.status)
            ):
                counts[st] = n
                if st == "queued":
                    remaining += n
                elif st == "running":
                    remaining += n - float(prog or 0.0)
            mean = conn.execute(
                select(func.avg(s.c.finished_at - s.c.started_at))
                .select_from(m.join(s, m.c.scenario_id == s.c.id))
                .where(m.c.batch_id == batch_id, s.c.status == "done",
                       s.c.started_at.is_not(None))
            ).scalar()
            if mean is None:  # nothing of this batch done yet: recent jobs of any kind
                recent = (select((s.c.finished_at - s.c.started_at).label("d"))
                          .where(s.c.status == "done", s.c.started_at.is_not(None))
                          .order_by(s.c.finished_at.desc()).limit(50).subquery())
                mean = conn.execute(select(func.avg(recent.c.d))).scalar()
        return {"counts": counts, "remaining": remaining, "mean_job_s": mean}

    @retrying
    def batch_results(self, batch_id: str) -> list:
        """(scenario id, params JSON, max_runup, summary JSON) of each done member."""
        m, s = batch_members, scenarios
        with self.engine.connect() as conn:
            return conn.execute(
                select(m.c.scenario_id, m.c.params, s.c.max_runup, s.c.summary)
                .select_from(m.join(s, m.c.scenario_id == s.c.id))
                .where(m.c.batch_id == batch_id, s.c.status == "done")
                .order_by(m.c.idx)
            ).all()

    @retrying
    def cancel_batch(self, batch_id: str) -> int:
        ids = select(batch_members.c.scenario_id).where(batch_members.c.batch_id == batch_id)
        now = time.time()
        with self.engine.begin() as conn:
            n = conn.execute(update(scenarios).where(scenarios.c.id.in_(ids),
                                                     scenarios.c.status == "queued")
                             .values(status="cancelled", finished_at=now,
                                     cancel_requested=True)).rowcount
            n += conn.execute(update(scenarios).where(scenarios.c.id.in_(ids),
                                                      scenarios.c.status == "running")
                              .values(cancel_requested=True)).rowcount
        return n

    # ------------------------------------------------------------ workers and metrics
    @retrying
    def live_workers(self, within_s: float) -> list:
        cutoff = time.time() - within_s
        with self.engine.connect() as conn:
            return conn.execute(select(workers).where(workers.c.heartbeat_at >= cutoff,
                                                      workers.c.state != "stopped")
                                .order_by(workers.c.started_at)).all()

    @retrying
    def status_counts(self) -> dict[str, int]:
        with self.engine.connect() as conn:
            counts = {st: 0 for st in STATUSES}
            for st, n in conn.execute(select(scenarios.c.status, func.count())
                                      .group_by(scenarios.c.status)):
                counts[st] = n
            return counts

    @retrying
    def run_time_histogram(self, buckets: list[float]) -> tuple[list[int], int, float]:
        """Cumulative counts of done jobs with run_time_s <= each bucket, the count and sum."""
        rt = scenarios.c.run_time_s
        cols = [func.sum(case((rt <= b, 1), else_=0)) for b in buckets]
        with self.engine.connect() as conn:
            row = conn.execute(select(func.count(rt), func.sum(rt), *cols)
                               .where(scenarios.c.status == "done", rt.is_not(None))).one()
        n, total = int(row[0] or 0), float(row[1] or 0.0)
        return [int(v or 0) for v in row[2:]], n, total

    @retrying
    def ping(self) -> bool:
        with self.engine.connect() as conn:
            conn.execute(select(1))
        return True


def finite(obj):
    """JSON-safe: non-finite floats become null."""
    import math

    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    return obj


def _chunks(seq: list, n: int):
    for i in range(0, len(seq), n):
        yield seq[i:i + n]


__all__ = ["Index", "Submitted", "public", "summary_columns", "insert_ignore", "insert_new", "or_"]

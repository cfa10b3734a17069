"""Scale-out, forecasts and reindex on one precomputed store.

A real ``distributed.LocalCluster`` (two worker processes, one thread each) runs a sweep of 20
small landslide scenarios queued by ``tews precompute SWEEP.json --scheduler ...``; the NetCDF
files land in the store. A service started with ``--executor dask`` on the same store answers
forecasts from them (checked against fresh solver runs at off-grid points), and
``tews store reindex`` rebuilds the same index from the files alone.
"""
from __future__ import annotations

import json
import os
import signal
import sqlite3
import statistics
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr

from svc_helpers import ROOT, Server, child_env, long_run, tiny

THICKNESS = [0.03, 0.045, 0.06, 0.075, 0.09]
X0 = [1.0, 1.15, 1.3, 1.45]
T, X = "landslides.0.thickness", "landslides.0.x0"
BIG, SMALL = (0.09, 1.0), (0.03, 1.45)  # the thickest slide nearest the shore, and the opposite


def lab_alert_levels(data) -> list[dict]:
    """NEAM's watch level and an "advisory" level at lab scale, set between the largest wave
    height of the SMALL and the BIG scenario (so that the test follows the solver's numbers)."""
    db = sqlite3.connect(data / "index.sqlite")
    heights, runups = {}, []
    for params, max_eta, max_runup in db.execute(
            "select m.params, s.max_eta, s.max_runup from batch_members m "
            "join scenarios s on s.id = m.scenario_id"):
        p = json.loads(params)
        heights[(p[T], p[X])] = max_eta
        runups.append(max_runup)
    db.close()
    assert heights[SMALL] < heights[BIG]
    return [{"name": "watch", "height": 0.5, "runup": 1.0},
            {"name": "advisory", "height": (heights[SMALL] * heights[BIG]) ** 0.5,
             "runup": 2 * max(runups) + 1e-6}]


def base_scenario() -> dict:
    """watts-c2 at 238 particles over 2 s (CFL steps): about 0.2 s a run."""
    from tews.cases import get_case

    doc = get_case("watts-c2", particles=238, duration=2.0, dt=None)
    doc["name"] = "sweep"
    return doc


def at(point: dict) -> dict:
    doc = base_scenario()
    doc["landslides"][0]["thickness"] = point[T]
    doc["landslides"][0]["x0"] = point[X]
    return doc


def fresh(point: dict) -> dict:
    """A run at this point, here in the test process: max run-up and gauge peaks."""
    import tews

    ds = tews.run(tews.load_scenario(at(point)))
    return {"max_runup": float(ds["max_runup"]),
            "peaks": {str(g): float(np.nanmax(ds["eta"].sel(gauge=g).values))
                      for g in ds["gauge"].values}}


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    c = LocalCluster(processes=True, n_workers=2, threads_per_worker=1,
                     dashboard_address=":0", silence_logs=40)
    yield c
    c.close()


@pytest.fixture(scope="module")
def precomputed(cluster, tmp_path_factory):
    data = tmp_path_factory.mktemp("dask-store")
    sweep = data.parent / "sweep.json"
    sweep.write_text(json.dumps({"base": base_scenario(), "sweep": {T: THICKNESS, X: X0}}))
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "tews.cli", "precompute", str(sweep),
                          "--scheduler", cluster.scheduler_address, "--data", str(data)],
                         cwd=ROOT, env=child_env({"TEWS_LOG_LEVEL": "WARNING"}),
                         capture_output=True, text=True, timeout=240)
    elapsed = time.perf_counter() - t0
    print(f"precompute of 20 scenarios on the LocalCluster: {elapsed:.1f} s")
    assert out.returncode == 0, out.stdout + out.stderr
    created = json.loads(out.stdout.strip().splitlines()[0])
    return {"data": data, "batch": created["id"], "created": created, "stderr": out.stderr,
            "cluster": cluster}


@pytest.fixture(scope="module")
def server(precomputed):
    """The service on the precomputed store, running new jobs on the same Dask cluster."""
    levels = lab_alert_levels(precomputed["data"])
    srv = Server(precomputed["data"], workers=0,
                 env={"TEWS_ALERT_LEVELS": json.dumps(levels)},
                 args=["--executor", "dask",
                       "--scheduler", precomputed["cluster"].scheduler_address])
    srv.start(wait_workers=1)
    srv.alert_levels = levels
    yield srv
    srv.stop()


def test_precompute_sweep_on_dask_cluster(precomputed):
    data, cluster = precomputed["data"], precomputed["cluster"]
    assert precomputed["created"]["count"] == 20 and precomputed["created"]["new"] == 20
    # the progress bar: one line per few seconds when stderr is not a terminal, and the last
    lines = [ln for ln in precomputed["stderr"].splitlines() if ln.startswith("[")]
    assert lines and "20/20" in lines[-1] and "done 20" in lines[-1] and "failed 0" in lines[-1]
    files = sorted((data / "results").glob("*/*.nc"))
    assert len(files) == 20
    for f in files:
        with xr.open_dataset(f) as ds:
            assert ds.attrs["scenario_hash"] == f.stem
            assert ds.sizes["gauge"] == 4 and "max_runup" in ds
    db = sqlite3.connect(data / "index.sqlite")
    rows = db.execute("select status, ran_by, attempts, completions from scenarios").fetchall()
    assert len(rows) == 20 and all(r[0] == "done" and r[2] == 1 and r[3] == 1 for r in rows)
    # run on the cluster's worker processes (ran_by = "dask@HOST:PID/<dask worker address>")
    addresses = {r[1].split("/", 1)[1] for r in rows}
    assert addresses <= set(cluster.scheduler_info["workers"]) and len(addresses) == 2


def test_batch_status_and_a_job_through_serve_with_dask(server, precomputed):
    st = server.client.get(f"/v1/batches/{precomputed['batch']}").json()
    assert st["count"] == 20 and st["eta_s"] == 0.0 and st["done"]
    assert {k: st["counts"][k] for k in ("queued", "running", "done", "failed")} == \
        {"queued": 0, "running": 0, "done": 20, "failed": 0}
    h = server.client.get("/healthz").json()
    assert h["executor"]["executor"] == "dask" and h["executor"]["slots"] == 2
    sub = server.submit(tiny("via-dask"))
    done = server.wait(sub["id"], timeout=60)
    assert done["status"] == "done" and "/tcp://" in done["worker"]
    assert (precomputed["data"] / "results" / sub["id"][:2] / f"{sub['id']}.nc").is_file()


def test_dask_progress_cancel_and_a_killed_dask_worker(server, precomputed):
    cluster = precomputed["cluster"]
    # progress is visible while a job runs on a Dask worker, and cancellation reaches it
    sub = server.submit(long_run("dask-cancel"))
    st = server.wait(sub["id"], ("running",), pred=lambda s: 0.0 < s["progress"] < 1.0)
    assert server.client.post(f"/v1/scenarios/{sub['id']}/cancel").status_code == 200
    assert server.wait(sub["id"], timeout=30)["status"] == "cancelled"
    # kill -9 the Dask worker process running a job: Dask runs it again on another worker
    sub = server.submit(long_run("dask-kill", spacing=0.004, duration=1.2))
    server.wait(sub["id"], ("running",), pred=lambda s: s["progress"] > 0.05)
    busy = [ts.processing_on for ts in list(cluster.scheduler.tasks.values())
            if str(ts.key).startswith("tews-") and ts.processing_on is not None]
    assert len(busy) == 1
    victim = busy[0].address
    os.kill(busy[0].pid, signal.SIGKILL)
    st = server.wait(sub["id"], timeout=90)
    assert st["status"] == "done" and st["completions"] == 1, st
    assert not st["worker"].endswith(victim)
    cluster.wait_for_workers(2, timeout=60)  # the nanny restarted the killed one


def _forecast(server, batch, point):
    r = server.client.post("/v1/forecast", json={"batch": batch, "parameters": point})
    assert r.status_code == 200, r.text
    return r.json()


def test_forecast_inside_range_matches_a_fresh_run(server, precomputed):
    batch = precomputed["batch"]
    # on a grid node: that stored scenario exactly
    node = _forecast(server, batch, {T: 0.06, X: 1.15})
    assert node["in_range"] and node["method"] == "multilinear" and len(node["scenarios"]) == 1
    stored = server.client.get(f"/v1/scenarios/{node['scenarios'][0]}").json()["results"]
    assert node["max_runup"] == stored["max_runup"] and node["uncertainty"] == 0.0
    # in the middle of a cell: four neighbours, an uncertainty, and a fresh run inside it
    point = {T: 0.0525, X: 1.225}
    fc = _forecast(server, batch, point)
    assert fc["in_range"] and fc["notes"] == [] and len(fc["scenarios"]) == 4
    assert fc["uncertainty"] > 0
    truth = fresh(point)
    print(f"forecast max_runup {fc['max_runup']:.6g} +- {fc['uncertainty']:.3g}, "
          f"fresh run {truth['max_runup']:.6g}")
    assert abs(fc["max_runup"] - truth["max_runup"]) <= fc["uncertainty"]
    assert [g["name"] for g in fc["gauges"]] == list(truth["peaks"])
    for g in fc["gauges"]:
        assert g["arrival_time"] is not None and g["arrival_time"] > 0
        assert abs(g["peak"] - truth["peaks"][g["name"]]) <= g["uncertainty"]["peak"] + 1e-12

    # the benchmark of the brief: median of 100 calls on loopback under 50 ms
    times = []
    for _ in range(100):
        t0 = time.perf_counter()
        _forecast(server, batch, point)
        times.append(time.perf_counter() - t0)
    median_ms = statistics.median(times) * 1e3
    print(f"forecast latency over HTTP: median {median_ms:.2f} ms, "
          f"p99 {sorted(times)[98] * 1e3:.2f} ms (100 calls, 20 stored scenarios)")
    assert median_ms < 50


def test_forecast_beats_nearest_scenario_lookup(server, precomputed):
    """At off-grid points, interpolation is closer to a fresh run than the nearest stored
    scenario (the lookup practice): summed over max run-up and the four gauge peaks."""
    batch = precomputed["batch"]
    span_t, span_x = THICKNESS[-1] - THICKNESS[0], X0[-1] - X0[0]
    points = [{T: 0.037, X: 1.07}, {T: 0.068, X: 1.36}, {T: 0.082, X: 1.10}]
    err_fc, err_nn = [], []
    for point in points:
        fc = _forecast(server, batch, point)
        truth = fresh(point)
        nearest = min(((t, x) for t in THICKNESS for x in X0),
                      key=lambda p: ((p[0] - point[T]) / span_t) ** 2
                      + ((p[1] - point[X]) / span_x) ** 2)
        nn = _forecast(server, batch, {T: nearest[0], X: nearest[1]})
        for key_fc, key_nn, ref in [(fc["max_runup"], nn["max_runup"], truth["max_runup"])] + [
                (g["peak"], h["peak"], truth["peaks"][g["name"]])
                for g, h in zip(fc["gauges"], nn["gauges"])]:
            err_fc.append(abs(key_fc - ref))
            err_nn.append(abs(key_nn - ref))
    print(f"mean abs error: interpolation {np.mean(err_fc):.3g} m, "
          f"nearest scenario {np.mean(err_nn):.3g} m")
    assert np.mean(err_fc) < np.mean(err_nn)


def test_forecast_outside_range_and_alert_levels(server, precomputed):
    batch = precomputed["batch"]
    out = _forecast(server, batch, {T: 0.2, X: 1.2})
    assert out["in_range"] is False
    assert any("outside the precomputed range" in n and T in n for n in out["notes"])
    clamped = _forecast(server, batch, {T: 0.09, X: 1.2})
    assert out["max_runup"] == clamped["max_runup"]  # made at the edge, not extrapolated
    # configured lab-scale levels: a thick slide near the shore reaches "advisory"
    big = _forecast(server, batch, {T: BIG[0], X: BIG[1]})
    small = _forecast(server, batch, {T: SMALL[0], X: SMALL[1]})
    assert big["alert"] == "advisory" and small["alert"] == "information"
    assert big["alert_basis"]["height"] >= server.alert_levels[1]["height"]
    bad = server.client.post("/v1/forecast", json={"batch": batch, "parameters": {T: 0.05}})
    assert bad.status_code == 422 and X in bad.text
    bad = server.client.post("/v1/forecast",
                             json={"batch": batch, "parameters": {T: 0.05, X: 1.2, "zz": 1}})
    assert bad.status_code == 422 and "zz" in bad.text


def _without_timings(summary: str) -> dict:
    doc = json.loads(summary)
    return {k: v for k, v in doc.items() if k not in ("wall_time_s", "compile_time_s")}


def _snapshot(path) -> dict:
    """The index rows that the files determine (done scenarios, their parameters, batches).

    Run timings are left out: Dask may run a task twice (when it believes a worker lost), and
    the index may then hold the timings of the run whose file was replaced."""
    db = sqlite3.connect(path)
    cols = ("id, name, status, scenario, dim, duration, max_runup, min_runup, max_eta, summary, "
            "n_particles, n_steps, file_size, tews_version")
    rows = db.execute(f"select {cols} from scenarios where status = 'done' order by id")
    out = {
        "scenarios": [(*r[:9], _without_timings(r[9]), *r[10:]) for r in rows.fetchall()],
        "params": db.execute("select p.* from scenario_params p join scenarios s on "
                             "s.id = p.scenario_id where s.status = 'done' "
                             "order by p.scenario_id, p.path").fetchall(),
        "batches": db.execute("select id, name, base, sweep, count from batches").fetchall(),
        "members": db.execute("select * from batch_members order by batch_id, idx").fetchall(),
    }
    db.close()
    return out


def test_reindex_rebuilds_the_same_index(server, precomputed):
    data = precomputed["data"]
    before_fc = _forecast(server, precomputed["batch"], {T: 0.0525, X: 1.225})
    server.stop()
    before = _snapshot(data / "index.sqlite")
    assert len(before["scenarios"]) == 22 and len(before["members"]) == 20
    for suffix in ("", "-wal", "-shm"):
        (data / f"index.sqlite{suffix}").unlink(missing_ok=True)
    out = subprocess.run([sys.executable, "-m", "tews.cli", "store", "reindex",
                          "--data", str(data)], cwd=ROOT, env=child_env(),
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    stats = json.loads(out.stdout)
    # 20 of the batch, the tiny job and the job of the killed worker (the cancelled one has none)
    assert stats == {"files": 22, "added": 22, "updated": 0, "bad_files": 0, "batches": 1,
                     "queued_missing": 0}
    after = _snapshot(data / "index.sqlite")
    for key in before:
        assert after[key] == before[key], key
    # and the rebuilt index answers the same forecast
    srv = Server(data, workers=0).start(wait_workers=0)
    try:
        again = _forecast(srv, precomputed["batch"], {T: 0.0525, X: 1.225})
        for key in ("max_runup", "uncertainty", "scenarios", "weights", "gauges"):
            assert again[key] == before_fc[key], key
    finally:
        srv.stop()


def test_a_dask_task_runs_the_solver_on_the_threads_it_is_given(tmp_path, monkeypatch):
    """A Dask worker does not know how many worker processes share its machine, so a task runs
    Numba on TEWS_SOLVER_THREADS threads, one by default (not Numba's every core: N workers of
    N threads wait for one another at each parallel region). The task's own thread is set: in
    Numba the count is per thread. Run here in a thread of this process, as a Dask worker runs
    it in one of its own, to the same NetCDF file on disk."""
    import threading

    import numba

    from service.dask_executor import dask_task, task_solver_threads

    monkeypatch.delenv("TEWS_SOLVER_THREADS", raising=False)
    assert task_solver_threads() == 1
    monkeypatch.setenv("TEWS_SOLVER_THREADS", "2")
    assert task_solver_threads() == 2
    monkeypatch.setenv("TEWS_SOLVER_THREADS", "one")
    assert task_solver_threads() == 1
    monkeypatch.delenv("TEWS_SOLVER_THREADS")
    seen = {}

    def task():
        out = tmp_path / "r.nc"
        seen["result"] = dask_task("j1", json.dumps(tiny()), str(out), None, "test", 60.0, 1.0,
                                   0.05, 0.0)
        seen["threads"] = numba.get_num_threads()
        seen["file"] = out.exists()

    worker = threading.Thread(target=task)
    worker.start()
    worker.join(300)
    assert seen["result"]["outcome"] == "done", seen["result"]
    assert seen["threads"] == 1 and seen["file"]

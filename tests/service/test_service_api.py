"""Submit, poll, fetch, dedupe, search, cancel, progress, dashboards, metrics: one live service
with two worker processes (module scope)."""
from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np
import xarray as xr

from svc_helpers import ROOT, child_env, landslide, long_run, tiny


def test_submit_poll_fetch_matches_tews_run(server, tmp_path):
    scenario = landslide(duration=0.6)
    sub = server.submit(scenario)
    assert sub["status"] == "queued" and sub["new"] is True and len(sub["id"]) == 64
    st = server.wait(sub["id"])
    assert st["status"] == "done", st
    assert st["progress"] == 1.0 and st["attempts"] == 1 and st["completions"] == 1
    assert st["timings"]["run_time_s"] > 0 and st["timings"]["wall_time_s"] > 0
    assert st["timings"]["compile_time_s"] < 0.5  # workers warmed up before claiming
    assert st["worker"].startswith("local@")
    assert st["results"]["max_runup"] is not None
    assert [g["name"] for g in st["results"]["gauges"]] == [g["name"] for g in
                                                           scenario["outputs"]["gauges"]]

    # the NetCDF file opens with xarray and matches what `tews run` writes for the same scenario
    r = server.client.get(f"/v1/scenarios/{sub['id']}/result.nc")
    assert r.status_code == 200 and r.headers["content-type"] == "application/x-netcdf"
    served = tmp_path / "served.nc"
    served.write_bytes(r.content)
    (tmp_path / "s.json").write_text(json.dumps(scenario))
    ref = tmp_path / "ref.nc"
    out = subprocess.run([sys.executable, "-m", "tews.cli", "run", str(tmp_path / "s.json"),
                          "-o", str(ref)], cwd=ROOT, env=child_env(), capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    with xr.open_dataset(served) as a, xr.open_dataset(ref) as b:
        assert a.attrs["scenario_hash"] == b.attrs["scenario_hash"] == sub["id"]
        assert a.attrs["scenario"] == b.attrs["scenario"]
        assert set(a.data_vars) == set(b.data_vars)
        for var in ("eta", "depth", "u", "shoreline_x", "runup", "max_runup"):
            np.testing.assert_allclose(a[var].values, b[var].values, rtol=1e-12, atol=0,
                                       equal_nan=True, err_msg=var)
        np.testing.assert_array_equal(a["time"].values, b["time"].values)
        assert list(a["gauge"].values) == list(b["gauge"].values)
        assert a.attrs["n_steps"] == b.attrs["n_steps"]

    # dashboard JSON: arrays of time and value with units, straight from the file
    g = server.client.get(f"/v1/scenarios/{sub['id']}/gauges").json()
    assert g["units"]["eta"] == "m" and g["units"]["time"] == "s"
    with xr.open_dataset(served) as a:
        for i, gauge in enumerate(g["gauges"]):
            assert gauge["name"] == str(a["gauge"].values[i])
            assert len(gauge["time"]) == len(gauge["eta"]) == a.sizes["time"]
            eta = np.array([np.nan if v is None else v for v in gauge["eta"]])
            np.testing.assert_allclose(eta, a["eta"].values[i], equal_nan=True)
        runup = server.client.get(f"/v1/scenarios/{sub['id']}/runup").json()
        assert runup["units"]["runup"] == "m"
        np.testing.assert_allclose(
            np.array([np.nan if v is None else v for v in runup["runup"]]),
            a["runup"].values, equal_nan=True)
        assert runup["max_runup"] == float(a["max_runup"])
        assert st["results"]["max_runup"] == float(a["max_runup"])
    small = server.client.get(f"/v1/scenarios/{sub['id']}/gauges",
                              params={"max_points": 10, "gauge": g["gauges"][0]["name"]}).json()
    assert len(small["gauges"]) == 1 and len(small["gauges"][0]["time"]) <= 10
    forces = server.client.get(f"/v1/scenarios/{sub['id']}/forces").json()
    assert forces["structures"] == [] and forces["units"]["force_x"] == "N"
    maxima = server.client.get(f"/v1/scenarios/{sub['id']}/maxima").json()
    assert maxima["max_runup"] == st["results"]["max_runup"]
    canonical = server.client.get(f"/v1/scenarios/{sub['id']}/scenario").json()
    assert canonical["name"] == scenario["name"] and canonical["numerics"]["kernel"]


BEACH_2D = {  # a surge from the deep end (x = 1.2) up a 10 degree beach (the bed rises to -x)
    "name": "beach-2d", "dim": 2,
    "domain": {"x": [0.0, 1.2], "y": [0.0, 0.4]},
    "bed": {"kind": "slope", "x0": 0.5, "z0": 0.0, "slope_deg": 10.0, "z_min": -0.1},
    "water": {"level": 0.0, "regions": [{"x": [1.0, 1.2], "y": [0.0, 0.4], "level": 0.05}]},
    "numerics": {"spacing": 0.04},
    "structures": [{"name": "block", "kind": "box", "x": [0.75, 0.83], "y": [0.16, 0.24]}],
    "duration": 0.6,
    "outputs": {"gauge_dt": 0.02, "gauges": [{"name": "G1", "x": 0.9, "y": 0.1}],
                "transects": [{"name": "T1", "x": [1.1, 0.1], "y": [0.1, 0.1]},
                              {"name": "T2", "x": [1.1, 0.1], "y": [0.3, 0.3]}],
                "maxima": {"x": [0.0, 1.2], "y": [0.0, 0.4], "spacing": 0.1}},
}


def _values(series):
    return np.array([np.nan if v is None else v for v in series], dtype=float)


def test_2d_result_through_the_service(server, tmp_path):
    """A 2D scene with a structure, two run-up transects, a gauge and a maxima grid: the job
    finishes, and every dashboard JSON (gauges with v, run-up per transect, forces, maxima)
    is the result file's, null where the file has NaN. (The service's summary used to take a
    2D result's per-transect run-up for a scalar and failed the job.)"""
    sub = server.submit(BEACH_2D)
    st = server.wait(sub["id"], timeout=300)
    assert st["status"] == "done", st
    r = server.client.get(f"/v1/scenarios/{sub['id']}/result.nc")
    assert r.status_code == 200
    path = tmp_path / "served.nc"
    path.write_bytes(r.content)
    base = f"/v1/scenarios/{sub['id']}"
    with xr.open_dataset(path) as ds:
        gauges = server.client.get(f"{base}/gauges").json()
        (g1,) = gauges["gauges"]
        assert gauges["units"]["v"] == "m/s" and g1["y"] == 0.1
        for var in ("eta", "depth", "u", "v"):
            np.testing.assert_allclose(_values(g1[var]), ds[var].values[0], equal_nan=True)
        runup = server.client.get(f"{base}/runup").json()
        assert [t["name"] for t in runup["transects"]] == ["T1", "T2"]
        for i, t in enumerate(runup["transects"]):
            for var in ("runup", "shoreline_x", "shoreline_y"):
                np.testing.assert_allclose(_values(t[var]), ds[var].values[i], equal_nan=True)
            assert t["max_runup"] == float(ds["max_runup"].values[i])
        highest = float(np.nanmax(ds["max_runup"].values))
        assert runup["max_runup"] == highest == st["results"]["max_runup"]
        assert [t["max_runup"] for t in st["results"]["transects"]] == list(ds["max_runup"].values), st
        forces = server.client.get(f"{base}/forces").json()
        (block,) = forces["structures"]
        assert block["name"] == "block" and forces["units"]["force_x"] == "N"
        np.testing.assert_allclose(block["force_x"], ds["force_x"].values[0])
        assert np.abs(block["force_x"]).max() > 0.0  # the surge reaches the block
        maxima = server.client.get(f"{base}/maxima").json()
        grid = maxima["max_eta_grid"]
        assert len(grid["values"]) == ds.sizes["y"] and len(grid["values"][0]) == ds.sizes["x"]
        np.testing.assert_allclose(np.array([_values(row) for row in grid["values"]]),
                                   ds["max_eta"].values, equal_nan=True)
        assert maxima["structures"][0]["max_abs_force_x"] == float(np.abs(ds["force_x"]).max())
        guards = st["results"]["guards"]
        assert guards["structure_reflections"] == int(ds.attrs["structure_reflections"])
        assert guards["wall_reflections"] == int(ds.attrs["wall_reflections"])
        assert (st["results"]["settle"] is not None) == (int(ds.attrs.get("settle_steps", 0)) > 0)


def test_same_scenario_twice_one_id_one_run(server):
    a = server.submit(tiny("dedupe"))
    b = server.submit(tiny("dedupe"))
    assert a["id"] == b["id"] and a["new"] and not b["new"]
    # the same content with keys in another order and defaults spelled out: the same id
    reordered = dict(reversed(list(tiny("dedupe").items())))
    reordered["walls"] = {"x_min": "wall", "x_max": "wall"}
    assert server.submit(reordered)["id"] == a["id"]
    st = server.wait(a["id"])
    assert st["status"] == "done" and st["attempts"] == 1 and st["completions"] == 1
    again = server.submit(tiny("dedupe"))
    assert {k: again[k] for k in ("id", "status", "new")} == {"id": a["id"], "status": "done",
                                                              "new": False}
    assert again["estimate"] == a["estimate"]  # the stored estimate, not a new one
    assert server.client.get(f"/v1/scenarios/{a['id']}").json()["completions"] == 1
    listed = server.client.get("/v1/scenarios", params={"name": "dedupe"}).json()
    assert listed["total"] == 1


def test_progress_visible_and_running_job_cancelled(server):
    sub = server.submit(long_run("cancel-me"))
    st = server.wait(sub["id"], ("running",), pred=lambda s: 0.0 < s["progress"] < 1.0)
    assert st["worker"].startswith("local@") and st["started_at"] is not None
    r = server.client.post(f"/v1/scenarios/{sub['id']}/cancel")
    assert r.status_code == 200 and r.json()["cancel_requested"]
    st = server.wait(sub["id"], timeout=30)
    assert st["status"] == "cancelled"
    assert server.client.get(f"/v1/scenarios/{sub['id']}/gauges").status_code == 409
    # a cancelled scenario submitted again is queued again and runs
    assert server.submit(long_run("cancel-me", duration=0.3))["new"]


def test_failed_run_reports_the_solver_diagnosis(server):
    # all the water flows out through two open ends: the solver raises SimulationError
    leaves = {"name": "leaves", "dim": 1, "domain": {"x": [0, 1]},
              "water": {"level": 0.1, "velocity": [5.0]},
              "walls": {"x_min": "open", "x_max": "open"}, "numerics": {"spacing": 0.02},
              "duration": 1.0, "outputs": {"gauges": [{"name": "G1", "x": 0.5}],
                                           "gauge_dt": 0.01}}
    sub = server.submit(leaves)
    st = server.wait(sub["id"], timeout=60)
    assert st["status"] == "failed", st
    err = st["error"]  # SimulationError.to_dict(): what, when (time, step), where
    assert set(err) >= {"what", "time", "step", "particle", "position", "message"}
    assert "left the domain" in err["what"] and 0 < err["time"] < 1.0 and err["step"] > 0
    assert "t =" in err["message"] and st["results"] is None
    assert server.client.get(f"/v1/scenarios/{sub['id']}/result.nc").status_code == 409
    failed = server.client.get("/v1/scenarios", params={"status": "failed"}).json()
    assert sub["id"] in [x["id"] for x in failed["items"]]


def test_precompute_batch_counts_eta_and_cli_progress(server, tmp_path):
    base = tiny("grid")
    sweep = {"duration": [0.3, 0.35, 0.4], "water.regions.0.level": [0.2, 0.25]}
    r = server.client.post("/v1/precompute", json={"base": base, "sweep": sweep})
    assert r.status_code == 202, r.text
    created = r.json()
    assert created["count"] == 6 and created["new"] == 6 and len(created["id"]) == 64
    seen_eta = []
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        st = server.client.get(f"/v1/batches/{created['id']}").json()
        assert set(st["counts"]) >= {"queued", "running", "done", "failed"}
        assert sum(st["counts"].values()) == 6
        if st["counts"]["done"] and not st["done"]:
            seen_eta.append(st["eta_s"])
        if st["done"]:
            break
        time.sleep(0.02)
    assert st["done"] and st["counts"]["done"] == 6 and st["eta_s"] == 0.0
    assert all(e is not None and e >= 0 for e in seen_eta)
    members = server.client.get("/v1/scenarios", params={"batch": created["id"]}).json()
    assert members["total"] == 6 and {x["status"] for x in members["items"]} == {"done"}
    # the same sweep again is the same batch and runs nothing
    again = server.client.post("/v1/precompute", json={"base": base, "sweep": sweep}).json()
    assert again == {"id": created["id"], "count": 6, "new": 0}
    # `tews precompute SWEEP.json --server URL`: the same batch, with its progress bar
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps({"base": base, "sweep": sweep}))
    out = subprocess.run([sys.executable, "-m", "tews.cli", "precompute", str(path),
                          "--server", server.url], cwd=ROOT, env=child_env(),
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout.splitlines()[0])["id"] == created["id"]
    assert "6/6" in out.stderr.splitlines()[-1] and "done 6" in out.stderr


def test_list_filters_and_pages(server):
    ids = [server.submit(tiny(f"page-{i}", duration=0.1 + 0.01 * i))["id"] for i in range(5)]
    for i in ids:
        server.wait(i)
    listed = server.client.get("/v1/scenarios", params={"name": "page-", "limit": 2,
                                                         "sort": "name"}).json()
    assert listed["total"] == 5 and [x["name"] for x in listed["items"]] == ["page-0", "page-1"]
    rest = server.client.get("/v1/scenarios", params={"name": "page-", "limit": 2, "offset": 4,
                                                       "sort": "name"}).json()
    assert [x["name"] for x in rest["items"]] == ["page-4"]
    by_param = server.client.get("/v1/scenarios", params={
        "name": "page-", "param": ["duration:0.115:0.135"]}).json()
    assert sorted(x["name"] for x in by_param["items"]) == ["page-2", "page-3"]
    exact = server.client.get("/v1/scenarios", params={"param": "duration:0.14"}).json()
    assert [x["name"] for x in exact["items"]] == ["page-4"]
    done = server.client.get("/v1/scenarios", params={"name": "page-", "status": "done"}).json()
    assert done["total"] == 5
    queued = server.client.get("/v1/scenarios", params={"name": "page-",
                                                         "status": "queued"}).json()
    assert queued["total"] == 0
    # run-up filter: only the landslide result has a run-up
    with_runup = server.client.get("/v1/scenarios", params={"max_runup_ge": 0.0}).json()
    assert all(x["results"]["max_runup"] >= 0 for x in with_runup["items"])
    bad = server.client.get("/v1/scenarios", params={"param": "nonsense"})
    assert bad.status_code == 422


def test_health_metrics_docs(server):
    h = server.client.get("/healthz").json()
    assert h["status"] == "ok" and h["workers"]["ready"] == 2
    assert len(h["executor"]["pids"]) == 2
    m = server.client.get("/metrics")
    assert m.status_code == 200 and m.headers["content-type"].startswith("text/plain")
    text = m.text
    for needle in ("tews_queue_depth ", 'tews_jobs{status="done"}', "tews_job_run_seconds_count",
                   'tews_job_run_seconds_bucket{le="+Inf"}', "tews_worker_slots 2",
                   'tews_http_requests_total{method="POST",route="/v1/scenarios",status="202"}'):
        assert needle in text, needle
    assert server.client.get("/docs").status_code == 200
    paths = server.client.get("/openapi.json").json()["paths"]
    for p in ("/v1/scenarios", "/v1/scenarios/{scenario_id}", "/v1/precompute",
              "/v1/batches/{batch_id}", "/v1/forecast", "/healthz", "/metrics"):
        assert p in paths
    workers = server.client.get("/v1/workers").json()["items"]
    assert len(workers) == 2 and all(w["warmup_s"] is not None for w in workers)
    # structured logs: one JSON object a line, extra fields as keys
    records = [json.loads(ln) for ln in server.log_text(10**7).splitlines() if ln.startswith("{")]
    ready = [r for r in records if r["msg"] == "worker ready"]
    assert len(ready) >= 2 and all(r["warmup_s"] >= 0 and r["level"] == "info" for r in ready)
    assert any(r["msg"] == "job ended" and r["outcome"] == "done" for r in records)

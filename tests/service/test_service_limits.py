"""Bad input, limits, unknown ids, the API token, and 50 submissions at once: a service without
workers (every job stays queued, so the index shows exactly what landed) and with a token."""
from __future__ import annotations

import asyncio
import secrets

import httpx
import pytest

from svc_helpers import Server, landslide, tiny

TOKEN = "s3cret-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


@pytest.fixture(scope="module")
def guarded(tmp_path_factory):
    srv = Server(tmp_path_factory.mktemp("guarded"), workers=0,
                 env={"TEWS_API_TOKEN": TOKEN, "TEWS_MAX_PARTICLES": "500",
                      "TEWS_MAX_BODY_BYTES": "20000", "TEWS_MAX_BATCH_SIZE": "50"}).start()
    yield srv
    srv.stop()


def _detail(r) -> str:
    return " ".join(".".join(map(str, d["loc"])) + " " + d["msg"] for d in r.json()["detail"])


def test_bad_input_gets_422_naming_the_field(guarded):
    c = guarded.client
    bad = landslide(thickness=-0.05)
    r = c.post("/v1/scenarios", json=bad, headers=AUTH)
    assert r.status_code == 422 and "landslides.0.thickness" in r.json()["message"]
    r = c.post("/v1/scenarios", json=tiny(colour="blue"), headers=AUTH)
    assert r.status_code == 422 and "colour" in _detail(r)
    outside = tiny()
    outside["outputs"]["gauges"][0]["x"] = 9.0
    r = c.post("/v1/scenarios", json=outside, headers=AUTH)
    assert r.status_code == 422 and "outputs.gauges.0.x" in _detail(r)
    dry = tiny("dry")  # no water anywhere: the layout fails, and that is bad input (was 500)
    dry["water"] = {"level": -1.0, "regions": []}
    r = c.post("/v1/scenarios", json=dry, headers=AUTH)
    assert r.status_code == 422 and "no water" in _detail(r)
    # a 2D transect drawn from the land to the sea (its run-up would be the sea's surface)
    backwards = {"name": "backwards", "dim": 2, "domain": {"x": [0.0, 3.0], "y": [0.0, 0.5]},
                 "bed": {"kind": "slope", "z0": 0.1, "slope_deg": 2.862, "x0": 0.0,
                         "z_min": -0.1},
                 "water": {"level": 0.0}, "numerics": {"spacing": 0.1}, "duration": 0.1,
                 "outputs": {"gauge_dt": 0.05, "transects": [
                     {"name": "ok", "x": [2.8, 0.5], "y": [0.25, 0.25]},
                     {"name": "back", "x": [0.5, 2.8], "y": [0.25, 0.25]}]}}
    r = c.post("/v1/scenarios", json=backwards, headers=AUTH)
    assert r.status_code == 422 and "outputs.transects.1" in _detail(r)
    assert "swap its points" in _detail(r)
    r = c.post("/v1/scenarios", content=b"{not json", headers={**AUTH,
                                                                "content-type": "application/json"})
    assert r.status_code == 422
    assert c.get("/v1/scenarios").json()["total"] == 0


def test_oversized_scenario_422_before_any_work(guarded):
    c = guarded.client
    big = tiny("big", numerics={"spacing": 0.002})  # 1000 particles > the limit of 500
    r = c.post("/v1/scenarios", json=big, headers=AUTH)
    assert r.status_code == 422
    assert "numerics.spacing" in _detail(r) and "500" in _detail(r)
    long = tiny("long", duration=1e5)
    r = c.post("/v1/scenarios", json=long, headers=AUTH)
    assert r.status_code == 422 and "duration" in _detail(r)
    assert c.get("/v1/scenarios", params={"name": "big"}).json()["total"] == 0
    assert c.get("/v1/scenarios", params={"name": "long"}).json()["total"] == 0
    # a request body above the cap never reaches the app
    huge = tiny("huge")
    huge["padding"] = "x" * 30000
    assert c.post("/v1/scenarios", json=huge, headers=AUTH).status_code == 413
    # a sweep beyond the batch limit, or one path that is not in the scenario
    sweep = {"landslides.0.thickness": [0.01 * i + 0.01 for i in range(10)],
             "landslides.0.x0": [1.0 + 0.01 * i for i in range(10)]}
    r = c.post("/v1/precompute", json={"base": landslide(), "sweep": sweep}, headers=AUTH)
    assert r.status_code == 422 and "100" in _detail(r)
    r = c.post("/v1/precompute", json={"base": landslide(),
                                       "sweep": {"landslides.0.thikness": [0.03]}}, headers=AUTH)
    assert r.status_code == 422 and "landslides.0.thikness" in _detail(r)
    r = c.post("/v1/precompute", json={"base": landslide(),
                                       "sweep": {"landslides.0.thickness": [0.03, -1.0]}},
               headers=AUTH)
    assert r.status_code == 422 and "thickness" in _detail(r)


def test_unknown_ids_get_404(guarded):
    c = guarded.client
    unknown = secrets.token_hex(32)
    for path in ("", "/gauges", "/runup", "/forces", "/maxima", "/result.nc", "/scenario"):
        assert c.get(f"/v1/scenarios/{unknown}{path}").status_code == 404, path
    for bad in ("..%2F..%2Fetc%2Fpasswd", "ABC", "0" * 63, unknown.upper()):
        assert c.get(f"/v1/scenarios/{bad}/result.nc").status_code == 404, bad
    assert c.get(f"/v1/batches/{unknown}").status_code == 404
    r = c.post("/v1/forecast", json={"batch": unknown, "parameters": {"a": 1.0}})
    assert r.status_code == 404
    assert c.post(f"/v1/scenarios/{unknown}/cancel", headers=AUTH).status_code == 404


def test_writes_need_the_token_reads_do_not(guarded):
    c = guarded.client
    scenario = tiny("auth")
    assert c.post("/v1/scenarios", json=scenario).status_code == 401
    r = c.post("/v1/scenarios", json=scenario, headers={"Authorization": "Bearer wrong"})
    assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer"
    assert c.post("/v1/precompute", json={"base": landslide(),
                                          "sweep": {"landslides.0.x0": [1.1]}}).status_code == 401
    assert c.get("/v1/scenarios", params={"name": "auth"}).json()["total"] == 0
    r = c.post("/v1/scenarios", json=scenario, headers=AUTH)
    assert r.status_code == 202
    sid = r.json()["id"]
    assert c.post(f"/v1/scenarios/{sid}", json={}).status_code == 405
    assert c.post(f"/v1/scenarios/{sid}/cancel").status_code == 401
    # reads stay open
    assert c.get(f"/v1/scenarios/{sid}").json()["status"] == "queued"
    assert c.get("/healthz").status_code == 200 and c.get("/metrics").status_code == 200
    # cancel a queued job (with the token), then submitting it again queues it again
    assert c.post(f"/v1/scenarios/{sid}/cancel", headers=AUTH).json()["status"] == "cancelled"
    again = c.post("/v1/scenarios", json=scenario, headers={"X-API-Token": TOKEN}).json()
    assert {k: again[k] for k in ("id", "status", "new")} == {"id": sid, "status": "queued",
                                                              "new": True}


def test_fifty_submissions_at_once(guarded):
    """50 distinct scenarios (and 10 repeats among them) sent concurrently on loopback: every
    one lands in the index once, none lost, none duplicated."""
    scenarios = [tiny(f"burst-{i:02d}", duration=0.1 + 0.001 * i) for i in range(50)]
    repeats = scenarios[:10]

    async def send_all():
        limits = httpx.Limits(max_connections=60)
        async with httpx.AsyncClient(base_url=guarded.url, timeout=60, limits=limits) as ac:
            return await asyncio.gather(*(ac.post("/v1/scenarios", json=s, headers=AUTH)
                                          for s in scenarios + repeats))

    responses = asyncio.run(send_all())
    assert [r.status_code for r in responses] == [202] * 60, [r.text for r in responses
                                                              if r.status_code != 202][:3]
    ids = [r.json()["id"] for r in responses]
    assert len(set(ids[:50])) == 50
    assert ids[50:] == ids[:10]
    assert sum(r.json()["new"] for r in responses) == 50
    listed = guarded.client.get("/v1/scenarios", params={"name": "burst-", "limit": 1000}).json()
    assert listed["total"] == 50
    assert sorted(x["id"] for x in listed["items"]) == sorted(set(ids))
    assert all(x["status"] == "queued" for x in listed["items"])
    metrics = guarded.client.get("/metrics").text
    assert 'tews_jobs{status="queued"}' in metrics


def test_precompute_ranges_expand_to_the_same_batch_as_lists(guarded):
    c = guarded.client
    ranged = {"landslides.0.thickness": {"min": 0.03, "max": 0.05, "num": 3},
              "landslides.0.x0": [1.0, 1.2]}
    r = c.post("/v1/precompute", json={"base": landslide(), "sweep": ranged}, headers=AUTH)
    assert r.status_code == 202, r.text
    created = r.json()
    assert created["count"] == 6 and created["new"] == 6
    st = c.get(f"/v1/batches/{created['id']}").json()
    assert st["sweep"]["landslides.0.thickness"] == [0.03, 0.04, 0.05]
    assert st["counts"]["queued"] == 6 and st["eta_s"] is None  # no worker, nothing done yet
    listed = {"landslides.0.thickness": [0.03, 0.04, 0.05], "landslides.0.x0": [1.0, 1.2]}
    again = c.post("/v1/precompute", json={"base": landslide(), "sweep": listed}, headers=AUTH)
    assert again.json() == {"id": created["id"], "count": 6, "new": 0}
    bad = c.post("/v1/precompute", json={"base": landslide(), "sweep": {
        "landslides.0.thickness": {"min": 0.05, "max": 0.03, "num": 3}}}, headers=AUTH)
    assert bad.status_code == 422 and "landslides.0.thickness" in _detail(bad)
    # cancelling the batch cancels its queued jobs
    st = c.post(f"/v1/batches/{created['id']}/cancel", headers=AUTH).json()
    assert st["counts"]["cancelled"] == 6 and st["done"]

"""`tews estimate` (tews.estimate): the predicted loop wall time is within a factor 1.5 of the
measured one on five 1D and two 2D scenarios (a ratio, not an absolute timing: both sides are
medians of three, an estimate and a run in turn, so that both see the same load on a shared
machine), and the parts of the model that are not timings: particle and step counts, the
exact count of a fixed step, the outlier rule of the twins, merging calibrations, the
fallbacks, the deadline choice in 1D and 2D, the CLI."""
import json
import statistics

import pytest

from tews import estimate as E
from tews.cases import get_case
from tews.estimate import estimate
from tews.scenario import load_scenario
from tews.simulation import simulate, warmup

SCENARIOS = [("stoker", {}), ("ritter", {"spacing": 0.00625}), ("thacker", {"spacing": 0.02}),
             ("synolakis", {"spacing": 0.1}), ("watts-c2", {"particles": 120, "duration": 1.0}),
             ("dam-break-structure", {"spacing": 0.02, "duration": 0.3}),
             ("radial-dam-break", {"spacing": 0.04})]
REPEATS = 3


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    """One solver thread, as a service worker on a machine with no more cores than workers:
    on 2 shared cores, 2D runs on 2 threads wait for each other's descheduled thread at every
    parallel region, and their wall time swings 2-10x from run to run (measured)."""
    import numba

    old = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(old)


@pytest.fixture(scope="module")
def cal(one_thread):
    """Calibrated here, as a worker calibrates at its start: not the on-disk calibration of an
    earlier process, which may have been measured under other contention (on a fresh clone whose
    ~/.cache held a quiet-machine calibration, stoker and ritter came out at 0.61 while the other
    core was busy)."""
    warmup()
    return E.local_calibration(refresh=True)


def _ratio(sc, cal):
    predicted, measured, steps = [], [], []
    for _ in range(REPEATS):
        e = estimate(sc, cal)
        predicted.append(e["predicted_wall_time_s"])
        ds, _ = simulate(sc)
        measured.append(float(ds.attrs["wall_time_s"]))
        steps.append(ds.attrs["n_steps"] / e["n_steps"])
        assert e["n_particles"] == ds.attrs["n_particles"]
    return statistics.median(predicted) / statistics.median(measured), predicted, measured, \
        statistics.median(steps), e


RECALIBRATIONS = 2  # against a shared machine's swings (below); the bound stays 1.5


@pytest.mark.parametrize("case,ov", SCENARIOS, ids=[c for c, _ in SCENARIOS])
def test_prediction_within_factor_1_5(case, ov, cal):
    sc = load_scenario(get_case(case, **ov))
    ratio, predicted, measured, steps, e = _ratio(sc, cal)
    for attempt in range(RECALIBRATIONS):
        if 1 / 1.5 <= ratio <= 1.5:
            break
        # the machine is shared: what the other core does changes this core's speed (its
        # hyperthread sibling) between the calibration and the runs. A worker recalibrates when
        # idle; so does the test, and measures again: a wrong model fails every time. Seen on
        # 2026-12-17 (CI of a clean checkout): stoker at 0.50, then 1.75 after one
        # recalibration, as the shared host's speed swung; it passed in the three runs before.
        print(f"{case}: {ratio:.2f} with calibration {attempt}; recalibrating")
        ratio, predicted, measured, steps, e = _ratio(sc, E.local_calibration(refresh=True))
    print(f"{case}: predicted/measured = {ratio:.2f} (steps measured/predicted "
          f"{steps:.2f}, {e['basis']['steps']['method']})")
    assert 1 / 1.5 <= ratio <= 1.5, (predicted, measured)


# steps (deterministic counts, no timing): the twin's count within 25 % of the run's
STEPS = [("stoker", {}), ("ritter", {"spacing": 0.00625}), ("synolakis", {"spacing": 0.1}),
         ("carrier-greenspan", {"spacing": 10.0}), ("zhou-teng", {"spacing": 0.01}),
         ("dam-break-structure", {"spacing": 0.02, "duration": 0.3}),
         ("radial-dam-break", {"spacing": 0.04})]


@pytest.mark.parametrize("case,ov", STEPS, ids=[c for c, _ in STEPS])
def test_twin_counts_the_steps(case, ov, cal):
    sc = load_scenario(get_case(case, **ov))
    # a generous budget: the count, not the clock (the budget's effect is a test below)
    steps, how = E.count_steps(sc, cal, budget_s=1.0)
    ds, _ = simulate(sc)
    assert how["method"] == "coarse twin" and how["twin_particles"] >= 100 * 0.75
    assert 0.8 <= steps / ds.attrs["n_steps"] <= 1.25, (steps, ds.attrs["n_steps"], how)


def test_fixed_step_count_is_exact_and_newton_is_counted(cal):
    sc = load_scenario(get_case("watts-c2", particles=120, duration=0.5))
    steps, how = E.count_steps(sc, cal)
    ds, _ = simulate(sc)
    assert steps == ds.attrs["n_steps"] and how["method"] == "fixed dt"
    assert how["newton_iterations"] == pytest.approx(ds.attrs["newton_mean_iterations"], abs=0.1)


def test_no_budget_no_twin(cal):
    sc = load_scenario(get_case("stoker", spacing=0.05))
    steps, how = E.count_steps(sc, cal, budget_s=0.0)
    assert how["method"].startswith("initial CFL") and "twin_steps" not in how
    assert steps >= E.TWIN_STEP_GROWTH * how["initial_cfl_steps"] - 1


def test_a_tight_budget_stops_the_twin_and_says_so(cal):
    sc = load_scenario(get_case("thacker-2d", spacing=0.1))
    steps, how = E.count_steps(sc, cal, budget_s=0.005)
    assert how["twin_fraction"] < 1.0 and steps > 0


def test_outlier_twin_rule():
    # two twins over the same time: agreeing ones give the finer one's count, an outlier the
    # lower one (see TWIN_OUTLIER)
    r = {"trace": [(1.0, 100)], "steps": 100, "pieces": 1}
    assert E._steps_at(r, 0.5) == pytest.approx(50.0)
    assert E._natural_steps({"steps": 10, "pieces": 3}) == pytest.approx(9.0)


def test_unit_costs_scale_and_fall_back(cal):
    q = E.unit_costs(cal, 1, "quintic", 1.3)
    more = E.unit_costs(cal, 1, "quintic", 2.0)
    assert more["B"] >= q["B"] and q["A"] >= 0
    partial = json.loads(json.dumps(cal))
    del partial["dims"]["2"]["kernels"]["johnson"]
    u = E.unit_costs(partial, 2, "johnson", 1.3)
    assert "no johnson probe" in u["note"] and u["B"] > 0
    with pytest.raises(KeyError):
        E.unit_costs({"dims": {}}, 1, "quintic", 1.3)


def test_merge_calibrations_takes_medians(cal):
    a = json.loads(json.dumps(cal))
    b = json.loads(json.dumps(cal))
    c = json.loads(json.dumps(cal))
    for x, f in ((a, 1.0), (b, 2.0), (c, 10.0)):
        x["dims"]["1"]["kernels"]["quintic"]["B"] = f * 1e-7
        x["owner"] = f"w{f:g}"
    merged = E.merge_calibrations([a, b, c])
    assert merged["dims"]["1"]["kernels"]["quintic"]["B"] == pytest.approx(2e-7)
    assert [s["owner"] for s in merged["sources"]] == ["w1", "w2", "w10"]
    assert E.merge_calibrations([]) is None
    assert E.merge_calibrations([{"version": -1}]) is None


def test_wall_over_cpu_follows_the_load(cal):
    one = dict(cal, threads=1, load_factor=2.0)
    assert E.wall_over_cpu(one, 1)[0] == pytest.approx(2.0)
    assert E.wall_over_cpu(dict(one, load_now=3.0), 1)[0] == pytest.approx(3.0)
    many = dict(cal, threads=2, load_factor=2.0, load_now=4.0)
    base = cal["dims"]["2"]["wall_over_cpu"]
    assert E.wall_over_cpu(many, 2)[0] == pytest.approx(2.0 * base)


def test_2d_estimate_and_error_band(cal):
    e = estimate(get_case("radial-dam-break", spacing=0.08), cal)
    assert e["dim"] == 2 and e["error_band_pct"] == list(E.ERROR_BAND_PCT_2D["standard"])
    assert e["basis"]["unit_costs"]["note"].startswith("2D quintic")  # tews.lattice's choice
    # the column stands in the wet bed's few columns until the bore comes (0.25 s): the twin
    # counts the images the flow brings, the initial layout only those at rest
    e = estimate(get_case("dam-break-structure", spacing=0.04, duration=1.0), cal)
    feats = e["basis"]["features"]
    assert feats["n_structure_images"] > 2 * max(feats["n_structure_images_initial"], 1)
    assert e["basis"]["unit_costs"]["s_per_structure_image_step"] > 0
    assert cal["dims"]["2"]["structure_probe"]["images"] > 0


def test_estimate_cli(tmp_path, capsys):
    from tews.cli import main

    path = tmp_path / "s.json"
    path.write_text(json.dumps(get_case("stoker", spacing=0.05)))
    assert main(["estimate", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["preset"] == "standard" and out["n_particles"] == 200
    assert out["predicted_wall_time_s"] > 0 and len(out["error_band_pct"]) == 2
    assert out["basis"]["steps"]["method"] == "coarse twin"
    path2 = tmp_path / "s2.json"
    path2.write_text(json.dumps(get_case("radial-dam-break", spacing=0.08)))
    assert main(["estimate", str(path2)]) == 0
    text = capsys.readouterr().out
    assert "2D, preset standard" in text and "predicted wall time" in text
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    assert main(["estimate", str(bad)]) == 2
    dry = get_case("stoker", spacing=0.05)  # every column above the water: nothing to lay out
    dry["water"] = {"level": -1.0, "regions": []}
    bad.write_text(json.dumps(dry))
    capsys.readouterr()
    assert main(["estimate", str(bad)]) == 2  # bad input, as for tews run (was a traceback)
    assert "no water" in capsys.readouterr().err


def test_estimate_reports_the_deadline_choice(cal):
    sc = get_case("stoker", spacing=0.05)
    sc["numerics"]["deadline_s"] = 1e-6
    e = estimate(sc, cal)
    assert e["preset"] == "screening" and e["n_particles"] == 100


def test_2d_deadline_picks_a_preset(cal):
    sc = get_case("radial-dam-break", spacing=0.04)
    sc["numerics"]["deadline_s"] = 1e-6
    run_sc, choice = E.resolve(load_scenario(sc), cal)
    assert choice.preset == "screening" and "no preset is predicted to fit" in choice.reason
    assert run_sc.numerics.spacing == pytest.approx(0.08)
    sc["numerics"]["deadline_s"] = 1e4
    run_sc, choice = E.resolve(load_scenario(sc), cal)
    assert choice.preset == "high" and choice.predicted_wall_s > 0


def test_first_model_still_runs():
    p = E.predict(get_case("stoker", spacing=0.1))
    assert p["n_particles"] == 100 and p["predicted_wall_time_s"] > 0

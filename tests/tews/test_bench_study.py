"""`tews bench study` machinery on one cheap case: CSV, PNG and Markdown written, refinement
orders and the Pareto front computed, a rerun of one case merged into an earlier study (no timing
asserted); watts-c2's headline error falls as the spacing shrinks."""
import csv
import math

from tews.bench import measure as measure_mod
from tews.bench import study
from tews.bench.measure import Point


def _pt(err, wall, spacing=0.1, option="spacing"):
    p = Point("c", option, "v", {})
    p.error, p.wall_s, p.spacing = err, wall, spacing
    return p


def test_pareto_and_orders():
    a, b, c, d = _pt(4.0, 1.0, 0.2), _pt(1.0, 2.0, 0.1), _pt(2.0, 3.0, option="kernel"), _pt(0.5, 9.0, 0.05)
    front = study.pareto([a, b, c, d])
    assert front == {id(a), id(b), id(d)}
    o = study.orders([a, b, d])
    assert o[0] is None and math.isclose(o[1], 2.0) and math.isclose(o[2], 1.0)


def test_study_outputs_on_one_case(tmp_path, monkeypatch):
    spec = study.CaseSpec("ritter", "spacing", [0.1, 0.05], [0.1, 0.05], 0.05, 0.05)
    monkeypatch.setattr(study, "SPECS", [spec])
    monkeypatch.setattr(measure_mod, "LONG_RUN_S", 0.0)  # one run a point: the test times nothing
    monkeypatch.setattr(study, "option_settings",
                        lambda *a, **k: [("kernel", "cubic", {"kernel": "cubic"}),
                                         ("cfl", 0.2, {"cfl": 0.2})])
    assert study.main(quick=True, out=str(tmp_path)) == 0
    rows = list(csv.DictReader(open(tmp_path / "study.csv")))
    options = [r["option"] for r in rows]
    assert options.count("spacing") == 2 and "kernel" in options and options.count("preset") == 3
    assert all(float(r["error"]) > 0 for r in rows)
    assert any(r["pareto"] == "True" for r in rows)
    md = (tmp_path / "study.md").read_text()
    assert "| ritter |" in md and "order p" in md and "**Presets**" in md
    assert (tmp_path / "study.png").stat().st_size > 10_000


def test_merge_reruns_one_case_and_keeps_the_others(tmp_path, monkeypatch):
    specs = [study.CaseSpec("stoker", "spacing", [0.1], [0.1], 0.1, 0.1, options=False),
             study.CaseSpec("ritter", "spacing", [0.1], [0.1], 0.1, 0.1, options=False)]
    monkeypatch.setattr(study, "SPECS", specs)
    monkeypatch.setattr(measure_mod, "LONG_RUN_S", 0.0)
    monkeypatch.setattr(study, "presets_available", lambda: [])
    assert study.main(quick=True, out=str(tmp_path)) == 0
    before = list(csv.DictReader(open(tmp_path / "study.csv")))
    specs[1].full = specs[1].quick = [0.1, 0.05]
    for _ in range(2):  # a second rerun replaces the first one's note
        assert study.main(quick=True, out=str(tmp_path), cases=["ritter"], merge_into=True) == 0
    after = list(csv.DictReader(open(tmp_path / "study.csv")))
    assert [r for r in after if r["case"] == "stoker"] == [r for r in before if r["case"] == "stoker"]
    assert [r["value"] for r in after if r["case"] == "ritter"] == ["0.1", "0.05"]
    assert [r["case"] for r in after] == ["stoker", "ritter", "ritter"]
    header = (tmp_path / "study.md").read_text().split("\n\n", 1)[0]
    assert header.startswith("Produced by `tews bench study --quick`")
    assert header.count("Rows of ritter since rerun by") == 1


def test_watts_c2_error_falls_with_spacing():
    """The headline (RMS of the gauge series against the converged run, worst gauge) falls at
    every refinement from 60 to 238 particles; the x = 1.166 m trough it replaced did not."""
    from tews.validation.checks import run_check

    with study.converged_cache():
        errors = [run_check("watts-c2", particles=n).rows[0].error for n in (60, 119, 238)]
    assert errors[0] > errors[1] > errors[2], errors


def test_speed2d_says_how_its_threads_waited():
    """`tews bench speed2d` labels its figures with the thread wait policy (spinning or
    sleeping threads change a small run's wall by up to 1.5x); a child process that inherits
    its parent's setting says which."""
    from tews.bench.speed2d import markdown, wait_label

    assert wait_label("spin", {"GOMP_SPINCOUNT": "100000"}) == "spin"
    assert wait_label("user", {"GOMP_SPINCOUNT": "100000"}) == "user (GOMP_SPINCOUNT=100000)"
    assert wait_label("user", {}) == "user"
    d = {"wall_s": 1.0, "walls": [1.0], "n_particles": 10, "n_boundary_particles": 1,
         "n_steps": 5, "newton_mean_iterations": 1.1}
    t = {"n_particles": 10, "n_steps": 5, "rate_1": 1.0, "rate_2": 2.0, "speedup": 2.0,
         "memory_bytes_per_particle": 100.0, "thread_wait": "user (GOMP_SPINCOUNT=100000)"}
    text = markdown({"dam_break": d, "throughput": [t], "threads": [1, 2], "machine": "m",
                     "compile": {"compile_s": 1.0, "import_s": 0.1}, "thread_wait": "spin"})
    assert "spin for the dam break, user (GOMP_SPINCOUNT=100000) for the throughput runs" in text

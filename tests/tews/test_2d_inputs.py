"""2D scenario inputs that are refused, each naming its field (found by a user's-eye test,
session 12: these were accepted and ran, silently doing something else)."""
from __future__ import annotations

import copy

import pytest

from tews.scenario import load_scenario

BASE = {
    "name": "box-in-basin", "dim": 2, "domain": {"x": [0.0, 1.0], "y": [0.0, 1.0]},
    "bed": {"kind": "flat", "z": -0.1}, "water": {"level": 0.0},
    "structures": [{"name": "b", "kind": "box", "x": [0.4, 0.6], "y": [0.4, 0.6]}],
    "numerics": {"spacing": 0.05}, "duration": 0.1,
    "outputs": {"gauges": [{"name": "g", "x": 0.3, "y": 0.5}], "gauge_dt": 0.05},
}


def _with(change):
    doc = copy.deepcopy(BASE)
    change(doc)
    return doc


def _maxima_reversed(d):
    d["outputs"]["maxima"] = {"x": [1.0, 0.0], "y": [0.0, 1.0], "spacing": 0.1}


def _transects_twice(d):
    d["outputs"]["transects"] = [{"name": "t", "x": [0.1, 0.2], "y": [0.1, 0.1]},
                                 {"name": "t", "x": [0.1, 0.2], "y": [0.2, 0.2]}]


def _boxes_overlapping(d):
    d["structures"].append({"name": "c", "kind": "box", "x": [0.5, 0.7], "y": [0.5, 0.7]})


def _gauge_in_a_box(d):
    d["outputs"]["gauges"].append({"name": "in", "x": 0.5, "y": 0.5})


def _runup_in_2d(d):
    d["outputs"]["runup"] = True


def _velocity_of_three(d):
    d["water"]["velocity"] = [0.1, 0.0, 0.0]


def _velocity_of_one(d):
    d["water"]["velocity"] = [0.1]


@pytest.mark.parametrize("change, field", [
    (_maxima_reversed, "outputs.maxima.x"),  # gave a 2-point axis [1, 0]
    (_transects_twice, "outputs.transects"),  # two rows named t in the file
    (_boxes_overlapping, "structures.1"),  # the overlap felt 21.8 N in still water
    (_gauge_in_a_box, "outputs.gauges.1"),  # ran and reported the gauge dry
    (_runup_in_2d, "outputs.runup"),  # set effects.runup, computed nothing
    (_velocity_of_three, "water.velocity"),  # components dropped
    (_velocity_of_one, "water.velocity"),  # components padded
])
def test_refused_with_the_field_named(change, field):
    load_scenario(BASE)  # the base itself is valid
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        load_scenario(_with(change))


def test_a_1d_velocity_is_one_component():
    doc = {"name": "one-d", "dim": 1, "domain": {"x": [0.0, 2.0]},
           "water": {"level": 0.1, "velocity": [0.1, 0.2]}, "numerics": {"spacing": 0.02},
           "duration": 0.1}
    with pytest.raises(ValueError, match=r"water\.velocity must be \[u\]"):
        load_scenario(doc)
    doc["water"]["velocity"] = [0.1]
    load_scenario(doc)


def test_effects_name_the_2d_outputs():
    doc = _with(lambda d: d["outputs"].update(
        transects=[{"name": "t", "x": [0.9, 0.7], "y": [0.1, 0.1]}],
        maxima={"x": [0.0, 1.0], "y": [0.0, 1.0], "spacing": 0.1}))
    eff = load_scenario(doc).effects
    assert eff["runup"] and eff["maxima"]
    assert not load_scenario(BASE).effects["maxima"]


BEACH = {
    "name": "beach", "dim": 2, "domain": {"x": [0.0, 3.0], "y": [0.0, 0.5]},
    "bed": {"kind": "slope", "z0": 0.1, "slope_deg": 2.862, "x0": 0.0, "z_min": -0.1},
    "water": {"level": 0.0}, "numerics": {"spacing": 0.1}, "duration": 0.1,
    "outputs": {"gauge_dt": 0.05},
}  # the still shoreline at x = 2 m, land toward x = 0


def _beach(*transects):
    doc = copy.deepcopy(BEACH)
    doc["outputs"]["transects"] = [{"name": f"t{k}", "x": list(x), "y": [0.25, 0.25]}
                                   for k, x in enumerate(transects)]
    return load_scenario(doc)


def test_a_transect_drawn_from_land_to_sea_is_refused():
    """Found by a user's-eye test (session 12): a transect drawn land to sea reported the
    surface at its sea end as the run-up, a plausible-looking number. Its first point dry and
    its second under water: refused, naming it; the run (tews.simulation.simulate, and so
    `tews run` and the service's workers) refuses it too."""
    from tews.setup2d import TransectDirectionError, check_transects
    from tews.simulation import simulate

    assert check_transects(_beach((2.8, 0.5))) == []  # sea to land
    bad = _beach((2.8, 0.5), (0.5, 2.8))
    with pytest.raises(TransectDirectionError, match=r"outputs\.transects\.1 \(t1\).*swap its "
                                                     r"points") as err:
        check_transects(bad)
    assert err.value.index == 1
    with pytest.raises(TransectDirectionError):
        simulate(bad)


def test_a_transect_under_water_or_on_land_is_warned_about():
    """Both ends under water: the shoreline is beyond the landward end, and the run-up there
    is the surface. Both dry: the run-up is NaN until water comes. Each is a warning (a line
    across a harbour, a road the water may reach), and the run goes ahead."""
    import warnings

    from tews.setup2d import check_transects
    from tews.simulation import simulate

    notes = check_transects(_beach((2.9, 2.3), (1.5, 0.5)))
    assert len(notes) == 2
    assert "t0: both ends are under water" in notes[0] and "extend it inland" in notes[0]
    assert "t1: both ends are dry" in notes[1]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ds, _ = simulate(_beach((2.9, 2.3)))
    assert any("t0: both ends are under water" in str(w.message) for w in caught)
    assert ds["max_runup"].values[0] > -0.1  # the surface at the landward end, about 0

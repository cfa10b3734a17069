"""Shared by the dense-output property tests (1D: test_1d_dense_output.py, 2D:
test_2d_properties.py): run scenarios that differ only in their outputs and check that they
end the same way, bitwise."""
from __future__ import annotations

import numpy as np
from hypothesis import assume, event

from tews.errors import SimulationError
from tews.scenario import load_scenario


def assert_same_end(scenarios: list[dict], simulate) -> None:
    """Each scenario (dicts; one that validation refuses discards the example) run by
    ``simulate``: all end after the same steps in the bitwise same state, or stop with the same
    error at the same step."""
    try:
        loaded = [load_scenario(s) for s in scenarios]
    except ValueError:
        assume(False)
    ends = []
    for scenario in loaded:
        try:
            _, run = simulate(scenario)
        except SimulationError as exc:
            ends.append(("stopped", exc.step, exc.what))
            continue
        except ValueError as exc:  # no water at all in the layout
            assume("water" not in str(exc).lower())
            raise
        ends.append(("ran", run.steps, run.t, run.state[:, :run.n].copy(),
                     run.ids[0, :run.n].copy()))
    event(ends[0][0])
    for end in ends[1:]:
        assert end[:3] == ends[0][:3]
        if end[0] == "ran":
            np.testing.assert_array_equal(end[3], ends[0][3])
            np.testing.assert_array_equal(end[4], ends[0][4])

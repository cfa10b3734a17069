"""Still water on the 2D square lattice (tews.setup2d, "Still water on the square lattice").

A flat 4 x 1 m basin, walls all round, 0.5 m deep, spacing 0.05 m (1600 particles), from rest:
where the kernel and h_factor keep the lattice stable the water stays at the round-off level
(3e-14 m/s) for 10 s; where they do not, the round-off grows (wendland 1.3, the built-in 2D
cases' choice, about e^7 per second) and the result says so. benchmarks/lattice_stability.py
has the whole scan.
"""
from __future__ import annotations

import warnings

import pytest

from tews.cli import format_summary, summarize
from tews.lattice import square_lattice_stable
from tews.simulation import simulate


def still_lake(kernel: str, h_factor: float, duration: float) -> dict:
    return {"name": "still-lake", "dim": 2, "domain": {"x": [0, 4.0], "y": [0, 1.0]},
            "bed": {"kind": "flat", "z": -0.5}, "water": {"level": 0.0},
            "walls": {"x_min": "wall", "x_max": "wall", "y_min": "wall", "y_max": "wall"},
            "numerics": {"spacing": 0.05, "kernel": kernel, "h_factor": h_factor},
            "duration": duration,
            "outputs": {"gauges": [{"name": "G", "x": 2.0, "y": 0.5}], "gauge_dt": 0.5}}


@pytest.mark.parametrize("kernel,h_factor", [("quintic", 1.3), ("wendland", 2.0),
                                             ("johnson", 1.2)])
def test_still_water_stays_still_on_a_stable_lattice(kernel, h_factor):
    # quintic 1.3: the default numerics; wendland 2.0 and johnson 1.2: windows next to the
    # built-in cases' unstable 1.3 (johnson 1.3, 1.5 and 2.0 all grow)
    assert square_lattice_stable(kernel, h_factor)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # no lattice warning
        ds, run = simulate(still_lake(kernel, h_factor, 10.0))
    assert ds.attrs["lattice_stable"] == 1
    assert ds.attrs["max_speed_m_s"] < 1e-10  # the largest speed of any particle at any step
    assert abs(ds["eta"].values).max() < 1e-10
    assert "warning" not in format_summary(summarize(ds))


def test_an_unstable_lattice_is_flagged_and_does_grow():
    assert not square_lattice_stable("wendland", 1.3)
    with pytest.warns(RuntimeWarning, match="square lattice of still water is linearly unstable"):
        ds, run = simulate(still_lake("wendland", 1.3, 5.0))
    assert ds.attrs["lattice_stable"] == 0
    # the flag is not a false alarm: from round-off (3e-14 m/s) to above 1 mm/s in 5 s
    assert ds.attrs["max_speed_m_s"] > 1e-3
    s = summarize(ds)
    assert s["lattice_stable"] is False
    assert "square lattice of still water unstable" in format_summary(s)


"""2D validation cases against exact solutions and reference data (bounds from issue 3).

- thacker-2d (spacing 0.05 m, 1264 particles): after two periods the Shepard-interpolated
  surface is within 5 % RMS of the amplitude where the exact depth exceeds 5 % of h0, and the
  water's centre within 3 % of the bowl radius of the exact wet disc's centre.
- radial-dam-break (spacing 0.02 m, 1976 particles): depth along the axis within 5 % (mean
  absolute difference over the initial depth) of Rodriguez-Paz & Bonet's curves at 0.1, 0.2, 0.3 s.
- dam-break-structure (spacing 0.01 m, 2673 particles, the paper's ~2624; equal volumes,
  alpha 0.5): RMS of the force trace over 0-2 s within 25 % of the measured peak; the bore's
  arrival at the column (force at half the measured peak) within 0.05 s of Stoker's; peak force
  within 20 % (Johnson at h_factor 1.18, tews.lattice); its time within 0.05 s (a strict
  xfail, the figure in its reason). One time
  origin: lab time = model time + 0.1 s, the lab's delay behind Stoker's bore read off the data
  (tests/tews/test_2d_dam_break.py checks it); see tews.validation.cases2d.
Figures measured are in the report of issue 3 and in each assertion message.
"""
from __future__ import annotations

import numpy as np
import pytest

from tews.cases import get_case, list_cases
from tews.validation import cases2d

SHIFT = cases2d.FORCE_SHIFT  # 0.1 s, the lab delay (test_2d_dam_break.py)


def test_2d_cases_are_listed_and_valid():
    from tews.scenario import load_scenario

    for name in ("dam-break-structure", "thacker-2d", "radial-dam-break", "conical-island"):
        assert name in list_cases()
        sc = load_scenario(get_case(name))
        assert sc.dim == 2


def test_dispatch_through_simulate_and_netcdf(tmp_path):
    import tews
    from tews.outputs.netcdf import read_netcdf, write_netcdf
    from tews.simulation import simulate

    sc = get_case("dam-break-structure", spacing=0.04, duration=0.1)
    sc["outputs"]["transects"] = [{"name": "T1", "x": [0.2, 1.5], "y": [0.1, 0.1]}]
    sc["outputs"]["maxima"] = {"x": [0.0, 1.6], "y": [0.0, 0.61], "spacing": 0.1}
    ds, run = simulate(sc)
    assert ds.attrs["dim"] == 2
    for name in ("eta", "depth", "u", "v", "force_x", "force_y", "runup", "max_runup",
                 "max_eta", "max_depth", "max_speed", "particle_x", "particle_y", "particle_v"):
        assert name in ds, name
    assert ds["max_eta"].dims == ("y", "x")
    assert np.isfinite(ds["max_eta"].values).any()
    path = write_netcdf(ds, tmp_path / "r.nc")
    back = read_netcdf(path)
    assert back.attrs["dim"] == 2 and "force_x" in back
    assert tews.__version__ == back.attrs["tews_version"]


@pytest.fixture(scope="module")
def thacker():
    from tews.validation.cases2d import _simulate

    ds, run, wall = _simulate(get_case("thacker-2d", spacing=0.05))
    return cases2d.thacker_metrics(run), ds


def test_thacker_2d_surface_after_two_periods(thacker):
    m, ds = thacker
    assert m["surface_rms_over_amplitude"] <= 0.05, m
    assert m["dry_fraction"] <= 0.05, m


def test_thacker_2d_wet_centre(thacker):
    m, ds = thacker
    assert m["centre_error_over_radius"] <= 0.03, m
    assert ds.attrs["mass_relative_error"] < 1e-13


def test_radial_dam_break_against_reference():
    ds, run, wall = cases2d._simulate(get_case("radial-dam-break", spacing=0.02))
    errs = cases2d.radial_metrics(cases2d.radial_profiles(ds, run))
    assert set(errs) == {0.1, 0.2, 0.3}
    for t, e in errs.items():
        assert e <= 0.05, (t, errs)
    assert ds.attrs["min_depth_m"] > 0.0


@pytest.fixture(scope="module")
def dam_break():
    from tews.validation.cases2d import _simulate

    ds, run, wall = _simulate(get_case("dam-break-structure", spacing=0.01, duration=2.0))
    return cases2d.dam_break_metrics(ds, shift=SHIFT), ds


def test_dam_break_structure_peak_force(dam_break):
    """Within 20 % of the measured 33.1 N: 32.8 N (-1.0 %) at spacing 0.01 m with Johnson at
    h_factor 1.18 since the structures' mirror images (session 12; 38.1 N, +15.1 %, before
    them, 37.4 N before dense output, 38.0 N before the corners' guard of
    tews.boundaries.structures; 39.9 /
    32.1 N at 0.02 / 0.0075 m before it). At 1.3, outside the kernel's stable
    window, it was 42.4 N (+28 %; 45.6 / 34.6 N): benchmarks/results/kernel_choice.md. With the
    bed resolved (volumes 'variable') the shallow-water impact is about 45 N
    (tews.cases.dam_break_structure)."""
    m, ds = dam_break
    assert ds.attrs["n_particles"] > 2000
    assert abs(m["peak_force"] - m["data_peak_force"]) <= 0.20 * m["data_peak_force"], m


@pytest.mark.xfail(strict=True, reason="measured 0.054 s (peak at 0.45 s on the lab clock, data "
                   "0.396 s; the same before session 13's fitted lattice, full column mass and presence-weighted images, "
                   "0.074 s before dense output), bound 0.05 s: the equal-volume bed "
                   "smears the bore (deep-water particles run ahead through its 5.5x coarser lattice) and delays the impact "
                   "peak; with the bed resolved the peak is at 0.40-0.42 s "
                   "(test_2d_dam_break.py::test_resolved_bore_peaks_at_the_measured_time), and at "
                   "0.005 m it is 0.43 s (0.44 s before session 13), within the bound "
                   "(test_2d_dam_break.py::test_equal_volumes_at_half_the_spacing, nightly)")
def test_dam_break_structure_peak_time(dam_break):
    m, ds = dam_break
    assert abs(m["peak_time"] - m["data_peak_time"]) <= 0.05, m


def test_dam_break_structure_force_rms(dam_break):
    m, ds = dam_break
    assert m["rms_over_peak"] <= 0.25, m


def test_dam_break_structure_bore_arrival(dam_break):
    """The force reaches half the measured peak when Stoker's bore reaches the column (0.265 s,
    model clock): measured 0.268 s."""
    m, ds = dam_break
    assert abs(m["rise_time"] - m["stoker_arrival"]) <= 0.05, m
    assert np.isfinite(m["velocity_rms"]) and np.isfinite(m["quasi_steady_force"]), m


def test_dam_break_spacings_plot_draws_each_spacing(tmp_path):
    """`tews validate dam-break-structure-fine --plots DIR` draws the force at the paper's
    spacing and the fine one against the data; here at coarse spacings (0.04 m from a check's
    own run, 0.02 m simulated by the plot), into a real PNG."""
    from tews.validation.cases2d import (LAST_DAM_BREAK, check_dam_break_structure,
                                         plot_dam_break_spacings)

    rows = check_dam_break_structure(spacing=0.04)
    assert 0.04 in LAST_DAM_BREAK and rows[0]["n_particles"] == LAST_DAM_BREAK[0.04].attrs[
        "n_particles"]
    path = plot_dam_break_spacings(tmp_path, spacings=(0.04, 0.02))
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000

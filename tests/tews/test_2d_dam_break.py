"""The dam break on the column: its time origin, its bore, and the force measure itself.

- The time origin (tews.validation.cases2d): lab time = model time + 0.1 s is the lab's delay
  behind Stoker's bore read off the data alone; the velocity series starts at the bore's
  arrival at the probe, not at the gate opening.
- The force measure (tews.boundaries.structures, the reaction of the repulsive particles): at
  rest it equals the hydrostatic force 0.5 rho g d^2 per unit length of a wall-to-wall box.
- With the wet bed resolved like the column of water (``volumes="variable"``), the force rises at
  Stoker's arrival and peaks at the measured time; its size is the shallow-water impact, about
  40 % above the 3D lab's (reported, not bounded).
Longer runs only with TEWS_NIGHTLY=1.
"""
from __future__ import annotations

import math
import os
import warnings

import numpy as np
import pytest

from tews.cases import get_case
from tews.validation import cases2d

NIGHTLY = os.environ.get("TEWS_NIGHTLY") == "1" or os.environ.get("TEWS_HYPOTHESIS_PROFILE") == "nightly"
nightly = pytest.mark.skipif(not NIGHTLY, reason="nightly profile: set TEWS_NIGHTLY=1")


def test_time_shift_is_the_labs_delay_behind_stokers_bore():
    """Both digitisations reach half the measured peak 0.098 / 0.100 s after Stoker's bore
    (S = 1.889 m/s) reaches the face 0.5 m from the gate (0.265 s): the 0.1 s shift."""
    assert cases2d.stoker_arrival(0.90) == pytest.approx(0.5 / 1.8892, rel=1e-3)
    for source in ("pysph", "anuga"):
        assert abs(cases2d.lab_delay(source) - cases2d.FORCE_SHIFT) <= 0.01, source
    assert cases2d.VELOCITY_ORIGIN == pytest.approx(0.414 / 1.8892, rel=1e-3)


def test_velocity_series_starts_at_the_bore_not_at_the_gate():
    """The velocity data read 2.1 m/s at 0.009 s; no front (not even Ritter's dry-bed front,
    2 sqrt(g d0) = 3.43 m/s) reaches the probe 0.414 m from the gate before 0.12 s: the series'
    t = 0 is not the gate opening, and the force's clock cannot be the velocity's."""
    from tews.validation.references import yeh_petroff_velocity

    tv, uv = yeh_petroff_velocity()
    ritter_arrival = 0.414 / (2.0 * math.sqrt(9.81 * 0.30))
    assert tv[0] < 0.02 and uv[0] > 2.0
    assert tv[0] < ritter_arrival


@pytest.mark.parametrize("kernel, h_factor, thickness", [("johnson", 1.3, 0.3),
                                                        ("quintic", 1.25, 0.3),
                                                        ("quintic", 1.25, 0.04)])
def test_structure_force_is_the_hydrostatic_force_at_rest(kernel, h_factor, thickness):
    """A box from wall to wall, 0.3 m thick, holding 0.1 m of water (dry beyond it), spacing
    0.02 m: the
    water stays at rest and its push on the box, averaged over 1-2 s, is 0.5 rho g d^2 W =
    9.81 N. Measured (session 13): 0.00 % for both kernels (and at spacing 0.01 m). Two fixes got there. The columns' mass is rho V S
    (tews.simulation2d.column_mass_per_volume; with rho V alone Johnson 1.3 read -5.0 %, -4.9 %
    at 0.01 m: 1 / S, S = 1.050 its lattice sum). The box's images are completed beyond the
    walls it touches (tews.boundaries.structures.add_structure_images; without them the
    quintic read -7.7 %, -3.5 % at 0.01 m, and the water beside the corners reached
    0.24 m/s). A wall 2 spacings thick (0.04 m) holds the water as well since the faces'
    shares of the images are weighted by their water's presence (add_structure_images):
    measured +0.01 % and 0.0021 m/s (before it -41 % and 0.16 m/s, and 0.0026 m/s at 5
    spacings: the dry far face took the share of the images past the middle). One spacing
    thick is not enough (-39 %, 0.17 m/s; the run warns)."""
    from tews.simulation2d import simulate_2d

    d0, width = 0.1, 0.2
    sc = {"name": "dam-at-rest", "dim": 2, "domain": {"x": [0.0, 1.0], "y": [0.0, width]},
          "bed": {"kind": "flat", "z": 0.0},
          "water": {"level": 0.0, "regions": [{"x": [0.0, 0.5], "y": [0.0, width], "level": d0}]},
          "walls": {"x_min": "wall", "x_max": "wall", "y_min": "wall", "y_max": "wall"},
          "structures": [{"name": "dam", "kind": "box", "x": [0.5, 0.5 + thickness],
                          "y": [0.0, width]}],
          "physics": {"gravity": 9.81, "manning": 0.0, "viscosity": {"alpha": 0.5, "epsilon": 0.01}},
          "numerics": {"spacing": 0.02, "kernel": kernel, "h_factor": h_factor, "dt": None,
                       "cfl": 0.25},
          "duration": 2.0, "outputs": {"gauges": [{"name": "G", "x": 0.25, "y": 0.1}],
                                       "gauge_dt": 0.05}}
    ds, run = simulate_2d(sc)
    t, f = ds["time"].values, ds["force_x"].values[0]
    exact = 0.5 * 1000.0 * 9.81 * d0 ** 2 * width
    mean = float(f[(t > 1.0 + 1e-9)].mean())
    assert abs(mean - exact) <= 0.005 * exact, (mean, exact)
    # the quintic at 1.25 is inside its stable window of the square lattice (tews.lattice):
    # 2e-10 m/s; Johnson at 1.3 is not, and round-off grows in the whole basin (0.0015 m/s
    # by 2 s, the interior's columns alike); before the corners' images 0.17-0.24 m/s
    assert ds.attrs["max_speed_m_s"] < (1e-6 if kernel == "quintic" and thickness > 0.1
                                        else 5e-3)
    # the result's mass is the water laid: 0.1 m x 0.5 m x 0.2 m
    assert ds.attrs["mass_initial_kg"] == pytest.approx(1000.0 * d0 * 0.5 * width, rel=1e-9)
    assert np.all(run.state[0, :run.n] < 0.5)


def test_a_structure_thinner_than_two_cells_is_reported():
    """A wall one cell thick holds water on one side only badly (a face mirrors only the water
    within the box's thickness of it: -39 % of the hydrostatic force, 0.17 m/s; the test
    above): the run warns, naming it. Two cells thick it does not."""
    from tews.simulation2d import simulate_2d

    def wall(thickness):
        return {"name": "thin", "dim": 2, "domain": {"x": [0.0, 1.0], "y": [0.0, 0.2]},
                "bed": {"kind": "flat", "z": 0.0},
                "water": {"level": 0.0,
                          "regions": [{"x": [0.0, 0.5], "y": [0.0, 0.2], "level": 0.1}]},
                "structures": [{"name": "seawall", "kind": "box",
                                "x": [0.5, 0.5 + thickness], "y": [0.0, 0.2]}],
                "numerics": {"spacing": 0.02, "settle": False}, "duration": 0.02,
                "outputs": {"gauge_dt": 0.01}}

    with pytest.warns(RuntimeWarning, match=r"structures: seawall thinner than two of the cells"):
        simulate_2d(wall(0.02))
    with warnings.catch_warnings():
        warnings.filterwarnings("error", message="structures:", category=RuntimeWarning)
        simulate_2d(wall(0.04))
        simulate_2d(get_case("dam-break-structure", duration=0.02))  # 0.12 m, two bed cells


def test_resolved_bore_peaks_at_the_measured_time():
    """Variable volumes (the bed's lattice as fine as the column of water's), spacing 0.04 m
    (588 particles): the force reaches half the measured peak 0.014 s after Stoker's arrival and
    peaks at 0.42 s on the lab clock (data 0.396 s); the peak is 58.5 N, 77 % above the measured
    33 N (Johnson at h_factor 1.18, with the column's mirror images of session 12; before them
    0.016 s, 0.41 s, 57 N; at 1.3: 0.006 s, 0.42 s, 55 N, and 47 N at 0.01 m: the
    shallow-water impact, reported)."""
    from tews.validation.cases2d import _simulate

    ds, run, wall = _simulate(get_case("dam-break-structure", spacing=0.04, volumes="variable"))
    m = cases2d.dam_break_metrics(ds)
    assert abs(m["rise_time"] - m["stoker_arrival"]) <= 0.02, m
    assert abs(m["peak_time"] - m["data_peak_time"]) <= 0.05, m
    assert m["peak_force"] > m["data_peak_force"], m


@nightly
def test_resolved_bore_at_the_papers_particle_count():
    """Variable volumes at spacing 0.02 m (2364 particles, the paper's ~2624; ~25-40 s here):
    rise 0.018 s after Stoker's arrival, peak at 0.41 s (data 0.396 s), RMS 19.0 % of the
    measured peak; the peak itself 50.7 N (+53 %) (h_factor 1.18, with the column's mirror
    images of session 12; before them 0.017 s, 0.41 s, 23.0 %, 52.9 N; at 1.3: 0.015 s,
    0.41 s, 22.0 %, 54.7 N)."""
    from tews.validation.cases2d import _simulate

    ds, run, wall = _simulate(get_case("dam-break-structure", spacing=0.02, volumes="variable"))
    m = cases2d.dam_break_metrics(ds)
    assert abs(m["rise_time"] - m["stoker_arrival"]) <= 0.05, m
    assert abs(m["peak_time"] - m["data_peak_time"]) <= 0.05, m
    assert m["rms_over_peak"] <= 0.25, m


@nightly
def test_equal_volumes_at_half_the_spacing():
    """The default layout at spacing 0.005 m (10,681 particles, ~15 s here; `tews validate
    dam-break-structure-fine`): every bound of issue 3 on the force holds. Measured in session
    12 (the column's mirror images): RMS 16.3 % of the measured peak, peak 32.1 N (-3.0 %) at
    0.44 s on the lab clock (data 33.1 N at 0.396 s: 0.044 s late; session 10: 19.8 %, 33.5 N,
    0.43 s; session 9: 19.5 %, 33.8 N, 0.43 s). At the
    paper's 0.01 m the peak is 0.054 s late (the strict xfail of test_2d_cases.py); the peak
    time over spacing, 0.01 / 0.007 / 0.006 / 0.005 / 0.004 m: 0.45 / 0.45 / 0.42 / 0.43 /
    0.42 s (tews.validation.cases2d, FINE_DAM_BREAK_SPACING)."""
    from tews.validation.cases2d import FINE_DAM_BREAK_SPACING, _simulate

    ds, run, wall = _simulate(get_case("dam-break-structure", spacing=FINE_DAM_BREAK_SPACING))
    m = cases2d.dam_break_metrics(ds)
    assert ds.attrs["n_particles"] > 10_000
    assert m["rms_over_peak"] <= 0.25, m
    assert abs(m["rise_time"] - m["stoker_arrival"]) <= 0.05, m
    assert abs(m["peak_force"] - m["data_peak_force"]) <= 0.20 * m["data_peak_force"], m
    assert abs(m["peak_time"] - m["data_peak_time"]) <= 0.05, m


def _water_against_a_box(box, domain_y, spacing, region, viscosity, cfl, volumes, duration,
                         snapshots):
    """A raised box of water (``region``: x, y, level) over a 0.05-0.125 m wet bed beside a
    structure ``box``, in a walled basin 1 m long: the scenes the nightly hypothesis profile
    found (tests/tews/test_2d_properties.py)."""
    x, y, level = region
    return {"name": "water-against-a-box", "dim": 2, "domain": {"x": [0.0, 1.0], "y": domain_y},
            "bed": {"kind": "flat", "z": 0.0},
            "water": {"level": level - 0.5, "regions": [{"x": x, "y": y, "level": level}]},
            "walls": {"x_min": "wall", "x_max": "wall", "y_min": "wall", "y_max": "wall"},
            "physics": {"viscosity": {"alpha": viscosity, "epsilon": 0.01}, "manning": 0.0},
            "numerics": {"spacing": spacing, "kernel": "quintic", "h_factor": 1.0, "cfl": cfl,
                         "volumes": volumes, "gradient_correction": True, "settle": False},
            "duration": duration, "outputs": {"gauges": [{"name": "g", "x": 0.5, "y": 0.3}],
                                              "gauge_dt": 0.05, "snapshots_at": snapshots},
            "structures": [box]}


def _inside(ds, box):
    x, y = ds["particle_x"].values, ds["particle_y"].values
    (x0, x1), (y0, y1) = box["x"], box["y"]
    return ((x > x0) & (x < x1) & (y > y0) & (y < y1)).any()


def test_a_bore_rounding_a_box_corner_does_not_enter_the_box():
    """Found by the nightly hypothesis profile (tests/tews/test_2d_properties.py): a 0.5 m dam
    break released against a box's face, no viscosity, equal volumes. A thin-film particle
    (h 0.096 m, 3x the spacing) rounded the box's corner diagonally at 2 m/s, where the edges'
    boundary particles reach only dp, and entered the box 0.4 mm past the corner at t = 0.33 s.
    The corner's guard (tews.boundaries.structures) kept it out with no reflection while the
    boundary particles' static push held the water off the faces. Since the structures' mirror
    images (session 12) hold the water at rest and the push is dynamic only, the water comes up
    to the faces and a step now and then carries a column past one (11 in this scene, at the
    box's corners): each is put back across the face and counted. The run ends, mass kept,
    and no particle is inside the box at the snapshots (the solver checks every step)."""
    from tews.simulation2d import simulate_2d

    box = {"name": "box", "x": [0.4375, 0.5625], "y": [0.3828, 0.4922]}
    ds, _ = simulate_2d(_water_against_a_box(
        box, [0.0, 0.875], 0.03084, ([0.5625, 0.8625], [0.2188, 0.5687], 0.625), 0.0, 0.25,
        "equal", 1.0, [0.3, 0.35, 0.5, 1.0]))
    assert not _inside(ds, box)
    assert ds.attrs["mass_relative_error"] < 1e-12


def _still_water_round_a_box(box_x, box_y):
    return {"name": "still-box", "dim": 2, "domain": {"x": [0.0, 1.0], "y": [0.0, 1.0]},
            "bed": {"kind": "flat", "z": -0.1}, "water": {"level": 0.0},
            "structures": [{"name": "b", "kind": "box", "x": box_x, "y": box_y}],
            "numerics": {"spacing": 0.025, "kernel": "quintic", "h_factor": 1.25,
                         "settle": False},
            "duration": 0.5,
            "outputs": {"gauges": [{"name": "face", "x": 0.3875, "y": 0.5}], "gauge_dt": 0.05}}


def test_still_water_round_a_box_stays_at_rest():
    """0.1 m of still water round a 0.2 m box whose faces lie on the lattice's cell edges
    (found by a user's-eye test, session 12): the box's mirror images fill the kernel sums
    the box cuts, so every column reads the still depth, nothing moves and the box feels no
    net force. Before the images the columns beside the faces read 31 mm too shallow at t = 0,
    the water reached 1.0 m/s within 0.5 s and the surface beside the face swung by 29 mm."""
    from tews.simulation2d import simulate_2d

    ds, run = simulate_2d(_still_water_round_a_box([0.4, 0.6], [0.4, 0.6]))
    # measured over 2 s: 6e-5 m/s (the images' blend at the corners), surface 7e-6 m, energy
    # +2e-7. (The net force is zero by the box's symmetry, with or without images: the force
    # of the water on one face is test_structure_force_is_the_hydrostatic_force_at_rest's.)
    assert ds.attrs["structure_face_offset"] < 1e-9
    assert ds.attrs["max_speed_m_s"] < 1e-4  # of sqrt(g d) = 0.99 m/s
    assert np.nanmax(np.abs(ds["eta"].values)) < 2e-5
    assert ds.attrs["structure_reflections"] == 0


def _seeded_still_water(with_pier, until=5.0, corner_alpha=None):
    """0.2 m of still water on a flat bed (2.5 x 1 m, spacing 0.025 m, quintic 1.3, the
    laid lattice, which is exactly at rest), every column given a random velocity of 1e-4
    m/s a component (seed 1), optionally a pier 1 x 0.5 m from the y = 0 wall (two convex
    corners): the largest speed at ``until`` s."""
    from tews import simulation2d as s2
    from tews.core import integrator2d as ig
    from tews.scenario import load_scenario

    scenario = {
        "name": "seeded", "dim": 2, "domain": {"x": [0.0, 2.5], "y": [0.0, 1.0]},
        "bed": {"kind": "flat", "z": -0.2}, "water": {"level": 0.0},
        "structures": [{"name": "pier", "kind": "box", "x": [1.0, 2.0], "y": [0.0, 0.5]}]
        if with_pier else [],
        "numerics": {"spacing": 0.025}, "duration": until, "outputs": {}}
    if corner_alpha is not None:
        scenario["physics"] = {"viscosity": {"corner_alpha": corner_alpha}}
    run = s2.build_run_2d(load_scenario(scenario))
    n = run.n
    s2.nudge(run, 1e-4)
    s2.advance(run, until)
    return float(np.hypot(run.state[ig.U, :n], run.state[ig.V, :n]).max())


def test_the_corners_viscosity_is_raised_where_the_kernel_needs_it():
    """physics.viscosity.corner_alpha: as given; by default tews.lattice.CORNER_ALPHA for the
    quintic from h_factor 1.2 (measured unstable round a convex corner without it), the
    bulk's alpha for the kernels measured stable (Johnson 1.18: the dam break keeps its
    0.5); 0 without viscosity. The result records it (``corner_alpha``)."""
    from tews.lattice import CORNER_ALPHA
    from tews.scenario import load_scenario
    from tews.simulation2d import corner_alpha

    def alpha(kernel, h_factor, viscosity=None):
        sc = _still_water_round_a_box([0.4, 0.6], [0.4, 0.6])
        sc["numerics"].update(kernel=kernel, h_factor=h_factor)
        if viscosity is not False:
            sc["physics"] = {"viscosity": viscosity or {}}
        else:
            sc["physics"] = {"viscosity": None}
        return corner_alpha(load_scenario(sc))

    assert alpha("quintic", 1.3) == alpha("quintic", 1.25) == CORNER_ALPHA == 2.0
    assert alpha("quintic", 0.9) == alpha("johnson", 1.18) == alpha("wendland", 0.96) == 0.05
    assert alpha("quintic", 1.3, {"alpha": 3.0}) == 3.0  # never below the bulk's
    assert alpha("johnson", 1.18, {"corner_alpha": 1.5}) == 1.5
    assert alpha("quintic", 1.3, False) == 0.0
    assert corner_alpha(load_scenario(get_case("dam-break-structure"))) == 0.5


def test_seeded_noise_in_still_water_dies_away_round_a_pier():
    """Still water round a pier from a wall, each column nudged: the noise dies away as it
    does without the pier (bound 1.5e-4 m/s at 5 s; measured 6.9e-5 m/s with the pier and
    6.9e-5 without it, the largest of the 4,000 nudges being about 4e-4).

    The control: the mirror images are not reciprocal at a box's convex corners (tews.
    boundaries.structures.corner_viscosity_factors), and with the viscosity there left at
    the bulk's alpha 0.05 the noise grows about 2x every 100 steps (measured 0.0073 m/s at
    5 s, the water running into the pier from 6 s; session 16)."""
    assert _seeded_still_water(False) < 1.5e-4
    assert _seeded_still_water(True) < 1.5e-4
    assert _seeded_still_water(True, corner_alpha=0.05) > 20 * 1.5e-4


def test_a_box_off_the_lattice_gets_a_lattice_fitted_to_its_faces():
    """The same box 0.4 and 0.6 spacings off the domain's lattice: the layout fits its cells
    to the faces (tews.setup2d._axis_cells: whole cells between the face lines), so the first
    row stands half a cell off every face and the water stays at rest. Before the fit (session
    12) the run warned and its still water reached 0.31 m/s within 0.5 s."""
    from tews.scenario import Scenario
    from tews.setup2d import layout_2d
    from tews.simulation2d import simulate_2d

    box_x, box_y = [0.41, 0.61], [0.42, 0.57]
    sc = _still_water_round_a_box(box_x, box_y)
    parts = layout_2d(Scenario.model_validate(sc))
    # every face is a cell edge: the columns beside it stand half their cell off it
    in_y = (parts.y > box_y[0]) & (parts.y < box_y[1])
    in_x = (parts.x > box_x[0]) & (parts.x < box_x[1])
    for dist, band, cell in ((box_x[0] - parts.x, in_y, parts.spacing_x),
                             (parts.x - box_x[1], in_y, parts.spacing_x),
                             (box_y[0] - parts.y, in_x, parts.spacing_y),
                             (parts.y - box_y[1], in_x, parts.spacing_y)):
        row = band & (dist > 0) & (dist < cell)
        assert row.sum() >= 5 and np.allclose(dist[row], 0.5 * cell[row], rtol=0, atol=1e-12)
    # the cells stretch by under 3 % to fit (0.024375-0.025625 m), and the depth sums still
    # read the still depth: the volumes carry each cell's area
    assert np.all(np.abs(parts.spacing_x / 0.025 - 1) < 0.03)
    assert np.all(np.abs(parts.spacing_y / 0.025 - 1) < 0.03)
    with warnings.catch_warnings():
        warnings.filterwarnings("error", message="structures:", category=RuntimeWarning)
        ds, _ = simulate_2d(sc)
    assert ds.attrs["structure_face_offset"] < 1e-9
    # measured: 0.0017 m/s within 0.5 s (and no more over 2 s), where the cells' widths jump
    # by 2.5 % at the face lines; the old layout 0.31 m/s
    assert ds.attrs["max_speed_m_s"] < 5e-3
    assert np.nanmax(np.abs(ds["eta"].values)) < 2e-4


def test_a_face_the_lattice_cannot_fit_is_reported():
    """A face within half a spacing of another structure's face line cannot get its own cell
    edge (it would leave cells thinner than half a spacing): the run warns, names the box
    moved onto the cell edges nearest it, and records the offset (tews.setup2d.
    structure_face_offsets). The box the warning suggests is fitted."""
    from tews.simulation2d import simulate_2d

    sc = _still_water_round_a_box([0.41, 0.61], [0.42, 0.57])
    a = {"name": "a", "kind": "box", "x": [0.2, 0.4], "y": [0.3, 0.45]}
    sc["structures"] = [a, {"name": "b", "kind": "box", "x": [0.41, 0.6], "y": [0.6, 0.8]}]
    sc["duration"] = 0.05
    with pytest.warns(RuntimeWarning, match=r"b: 0.40 spacings off, on the cell edges at "
                                            r"x \[0.4, 0.6\], y \[0.6, 0.8\]"):
        ds, _ = simulate_2d(sc)
    assert ds.attrs["structure_face_offset"] == pytest.approx(0.4)
    sc["structures"][1]["x"] = [0.4, 0.6]
    with warnings.catch_warnings():
        warnings.filterwarnings("error", message="structures:", category=RuntimeWarning)
        ds, _ = simulate_2d(sc)
    assert ds.attrs["structure_face_offset"] < 1e-9


def test_many_boxes_off_the_lattice_are_reported_worst_first_and_briefly():
    """A harbour of buildings the lattice cannot fit made one warning of 3,000 characters (30
    boxes, each with its suggested position): the warning names the farthest WARN_BOXES and
    counts the rest (tews.setup2d.structure_face_offsets lists them all); the thin-box
    warning likewise."""
    from tews.scenario import load_scenario
    from tews.setup2d import layout_2d, structure_face_offsets
    from tews.simulation2d import FACE_OFFSET_TOLERANCE, WARN_BOXES, simulate_2d

    sc = _still_water_round_a_box([0.2, 0.4], [0.05, 0.1])
    sc["structures"][0]["name"] = "a"
    # eight boxes 0.03 m wide (thinner than two cells) whose left faces, 0.4-0.6 spacings
    # past a's right face line, cannot all have their own cell edge
    for k in range(8):
        sc["structures"].append({"name": f"b{k}", "kind": "box",
                                 "x": [0.41 if k < 7 else 0.415, 0.44],
                                 "y": [round(0.2 + 0.08 * k, 3), round(0.25 + 0.08 * k, 3)]})
    sc["duration"] = 0.02
    sc["outputs"] = {}
    scenario = load_scenario(sc)
    faces = structure_face_offsets(scenario, layout_2d(scenario))
    off = sorted((r for r in faces if r["offset"] > FACE_OFFSET_TOLERANCE),
                 key=lambda r: -r["offset"])
    thin = [r["name"] for r in faces if r.get("thin")]
    assert len(off) > WARN_BOXES and len(thin) > WARN_BOXES  # the scene does what it says
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        simulate_2d(scenario)
    texts = [str(w.message) for w in caught if str(w.message).startswith("structures:")]
    text = next(t for t in texts if "could not be fitted" in t)
    assert text.count("spacings off, on the cell edges") == WARN_BOXES
    assert f"({off[0]['name']}: {off[0]['offset']:.2f} spacings off" in text  # worst first
    assert f"and {len(off) - WARN_BOXES} more boxes off" in text and len(text) < 1500
    text = next(t for t in texts if "thinner than two" in t)
    assert text.startswith(f"structures: {', '.join(thin[:WARN_BOXES])} and "
                           f"{len(thin) - WARN_BOXES} more thinner than two")


def test_a_thin_film_creeping_at_a_face_is_reflected_not_let_in():
    """Found by the nightly hypothesis profile: a thin-film particle (d 9 mm, h 0.077 m)
    sliding down a box's face at 1.5 m/s crept toward it at 0.1 m/s from 0.25 mm away, where
    the push is capped (tews.boundaries.structures, Q_MIN) at ~11 m/s^2, and entered the box
    by 7 um at t = 0.30 s. The step puts such a particle back at its mirror across the face and
    counts it, as at the walls: the run ends, mass kept, no particle inside the box, the
    reflection counted."""
    from tews.boundaries.structures import reflect_from_structures
    from tews.simulation2d import simulate_2d

    box = {"name": "box", "x": [0.375, 0.625], "y": [0.375, 0.625]}
    ds, _ = simulate_2d(_water_against_a_box(
        box, [0.0, 1.0], 0.03277, ([0.5, 0.8], [0.5, 0.9], 0.5508), 0.125, 0.125, "variable",
        0.4, [0.3, 0.4]))
    assert ds.attrs["structure_reflections"] >= 1 and ds.attrs["mass_relative_error"] < 1e-12
    assert not _inside(ds, box)
    # the summary (`tews run`, the service's stored JSON) says so
    from tews.cli import format_summary, summarize

    summary = summarize(ds)
    assert summary["structure_reflections"] == ds.attrs["structure_reflections"]
    assert f"{summary['structure_reflections']} structure reflections" in format_summary(summary)
    # the reflection itself: the mirror across the nearest face, the normal velocity outward
    boxes = np.array([[0.375, 0.625, 0.375, 0.625]])
    domain = np.array([0.0, 1.0, 0.0, 1.0])
    px, py = np.array([0.624993, 0.5, 0.38]), np.array([0.53, 0.376, 0.6249])
    pu, pv = np.array([-0.1, 0.3, 0.2]), np.array([-1.4, 0.5, -0.7])
    count, still = reflect_from_structures(boxes, px, py, pu, pv, 3, domain)
    assert count == 3 and still == -1
    assert np.allclose(px, [0.625007, 0.5, 0.38]) and np.allclose(py, [0.53, 0.374, 0.6251])
    assert np.allclose(pu, [0.1, 0.3, 0.2]) and np.allclose(pv, [-1.4, -0.5, 0.7])
    # a box from wall to wall (y 0 .. 1): its faces on the walls are not ways in, so a
    # particle 1 mm past the x face and 0.5 mm from the wall goes back across the x face,
    # not out of the domain; nothing inside, nothing moved (and no second pass)
    wall_to_wall = np.array([[0.4, 0.6, 0.0, 1.0]])
    px, py, pu, pv = np.array([0.401, 0.3]), np.array([0.0005, 0.5]), np.ones(2), -np.ones(2)
    count, still = reflect_from_structures(wall_to_wall, px, py, pu, pv, 1, domain)
    assert (count, still) == (1, -1)
    assert np.allclose([px[0], py[0], pu[0], pv[0]], [0.399, 0.0005, -1.0, -1.0])
    assert reflect_from_structures(wall_to_wall, px, py, pu, pv, 1, domain) == (0, -1)

"""Request and response bodies of the REST API (what /docs shows)."""
from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

Status = Literal["queued", "running", "done", "failed", "cancelled"]
SweepValue = float | int | str | bool


class Estimate(BaseModel):
    """The cost of a scenario predicted on submission (service.estimates, tews.estimate), and
    once it is done what was measured."""

    model_config = ConfigDict(extra="allow")

    available: bool = Field(True, description="false when nothing could be predicted "
                            "(``reason`` says why)")
    predicted_wall_time_s: float | None = Field(
        None, description="the time-stepping loop, once compiled (as timings.wall_time_s)")
    n_particles: int | None = None
    n_steps: int | None = Field(None, description="predicted time steps")
    step_s: float | None = Field(None, description="mean predicted step (s)")
    fixed_dt: bool | None = None
    dim: int | None = None
    preset: str | None = Field(None, description="the preset that will run "
                               "(numerics.preset, or the one a deadline picks)")
    preset_reason: str | None = None
    spacing_m: float | None = None
    error_band_pct: list[float] | None = Field(
        None, description="[low, high] headline errors (%) of the reference cases at this "
        "preset; null where not measured")
    error_band_note: str | None = None
    basis: dict[str, Any] | None = Field(
        None, description="what the prediction rests on: the model, the unit costs and the "
        "calibration they come from (workers, when measured), how the steps were counted")
    notes: list[str] | None = None
    reason: str | None = None
    elapsed_ms: float | None = Field(None, description="time taken to make the estimate")
    measured_wall_time_s: float | None = Field(None, description="once done: the loop's "
                                               "measured wall time")
    measured_n_steps: int | None = None
    measured_n_particles: int | None = None
    measured_over_predicted: float | None = Field(None, description="once done: measured / "
                                                  "predicted wall time")
    steps_measured_over_predicted: float | None = None


class Submitted(BaseModel):
    id: str = Field(description="the scenario's content hash (sha256 of its canonical JSON)")
    status: Status
    new: bool = Field(description="false when an identical scenario was already stored or queued")
    estimate: Estimate | None = Field(None, description="its predicted cost (made on the first "
                                      "submission; returned again for an identical one)")


class Timings(BaseModel):
    queued_s: float | None = None
    running_s: float | None = None
    run_time_s: float | None = Field(None, description="the whole job in the worker")
    wall_time_s: float | None = Field(None, description="the solver's time-stepping loop alone")
    compile_time_s: float | None = None


class GaugeSummary(BaseModel):
    name: str
    x: float | None = None
    y: float | None = None
    peak: float | None = None
    trough: float | None = None
    arrival_time: float | None = None


class Results(BaseModel):
    max_runup: float | None = None
    min_runup: float | None = None
    max_eta: float | None = Field(None, description="the highest peak at any gauge (m); in 2D "
                                  "the maxima grid's highest surface is max_eta_grid_peak")
    n_steps: int | None = None
    gauges: list[GaugeSummary] = []
    structures: list[dict[str, Any]] | None = None
    transects: list[dict[str, Any]] | None = Field(
        None, description="2D: each transect's name, max_runup and min_runup (m); max_runup and "
                          "min_runup above are the extremes over them")
    max_eta_grid_peak: float | None = Field(None, description="2D: the maxima grid's highest "
                                                               "surface (m)")
    guards: dict[str, int] | None = Field(
        None, description="wall_reflections, structure_reflections: particles a step carried "
                          "past a wall or into a structure, put back and counted (a health "
                          "figure)")
    settle: dict[str, Any] | None = Field(
        None, description="the still water's settle before t = 0, when it ran: steps, time_s "
                          "(not in timings.wall_time_s), converged, kept (false: the run "
                          "started from the laid state), final_speed_m_s, failure")
    file_size: int | None = None


class ScenarioStatus(BaseModel):
    id: str
    name: str
    status: Status
    progress: float = Field(description="fraction of simulated time done")
    submitted_at: float | None = None
    started_at: float | None = None
    finished_at: float | None = None
    timings: Timings
    attempts: int
    completions: int
    worker: str | None = None
    cancel_requested: bool = False
    error: dict[str, Any] | None = None
    n_particles: int | None = None
    duration: float | None = None
    results: Results | None = None
    estimate: Estimate | None = None
    scenario: dict[str, Any] | None = None


class ScenarioList(BaseModel):
    items: list[ScenarioStatus]
    total: int
    limit: int
    offset: int


class SweepRange(BaseModel):
    """``num`` evenly spaced values from ``min`` to ``max`` (both included)."""

    model_config = ConfigDict(extra="forbid")

    min: float
    max: float
    num: int = Field(ge=1, le=10_000)


class PrecomputeRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    base: dict[str, Any] = Field(description="a scenario (validated like POST /v1/scenarios)")
    sweep: dict[str, Annotated[list[SweepValue], Field(min_length=1)] | SweepRange] = Field(
        description="dotted paths into the scenario and the values of each (a list, or a "
        "range {min, max, num}); every combination is run",
        examples=[{"landslides.0.thickness": [0.03, 0.05],
                   "landslides.0.x0": {"min": 1.0, "max": 1.4, "num": 3}}])
    name: str | None = Field(None, max_length=128)
    priority: int = Field(-1, description="jobs of higher priority are run first; single "
                          "submissions have 0, so they overtake a precompute by default")


class BatchCreated(BaseModel):
    id: str
    count: int
    new: int = Field(description="how many of the scenarios were not already stored or queued")


class BatchStatus(BaseModel):
    id: str
    name: str | None = None
    count: int
    counts: dict[str, int]
    eta_s: float | None = Field(description="estimated seconds until every job has ended")
    created_at: float
    sweep: dict[str, list[SweepValue]]
    done: bool


class ForecastRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    batch: str
    parameters: dict[str, SweepValue] = Field(
        examples=[{"landslides.0.thickness": 0.04, "landslides.0.x0": 1.1}])


class GaugeForecast(BaseModel):
    name: str
    peak: float | None = None
    trough: float | None = None
    arrival_time: float | None = None
    uncertainty: dict[str, float | None]


class Forecast(BaseModel):
    batch: str
    parameters: dict[str, SweepValue]
    in_range: bool
    notes: list[str]
    method: Literal["multilinear", "idw"]
    max_runup: float | None
    uncertainty: float | None = Field(description="uncertainty of max_runup (m)")
    gauges: list[GaugeForecast]
    scenarios: list[str] = Field(description="ids of the stored scenarios used")
    weights: list[float]
    alert: str
    alert_basis: dict[str, float | None]
    units: dict[str, str]
    elapsed_ms: float

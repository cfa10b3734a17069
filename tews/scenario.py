"""The validated scenario model (pydantic v2), its canonical JSON and its content hash.

A scenario is the whole input of a run: domain, bed, initial water, walls, sources, structures,
physics, numerics, duration and outputs (``../shared/docs/contract.md``, "Scenario"). Units are SI,
z is positive up, the still-water level is z = 0.

Validation is strict: unknown fields, negative sizes, regions, gauges or slides outside the
domain, and a fixed step above the stability limit are rejected with a message that names the
field. The canonical JSON (every default filled in, keys sorted, no whitespace) is the scenario's
identity; its SHA-256 is the id used by the store and the REST API.
"""
from __future__ import annotations

import hashlib
import json
import math
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

GRAVITY = 9.81

PositiveFloat = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
Interval = Annotated[list[FiniteFloat], Field(min_length=2, max_length=2)]


class Strict(BaseModel):
    """Base: unknown fields are errors, values are re-validated on assignment."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True)


def _check_interval(value: list[float], name: str) -> list[float]:
    if not value[0] < value[1]:
        raise ValueError(f"{name} must be [low, high] with low < high, got {value}")
    return value


class Domain(Strict):
    x: Interval
    y: Interval | None = None

    @field_validator("x", "y")
    @classmethod
    def _ordered(cls, v, info):
        return v if v is None else _check_interval(v, info.field_name)


class FlatBed(Strict):
    kind: Literal["flat"] = "flat"
    z: FiniteFloat = 0.0


class SlopeBed(Strict):
    """z = z0 - (x - x0) tan(slope_deg), never below z_min: a plane beach falling toward +x."""

    kind: Literal["slope"] = "slope"
    x0: FiniteFloat = 0.0
    z0: FiniteFloat = 0.0
    slope_deg: Annotated[float, Field(gt=0.0, lt=90.0)]
    z_min: FiniteFloat = -1.0e30


class PointsBed(Strict):
    """Piecewise linear in x through the given points (constant beyond the ends)."""

    kind: Literal["points"] = "points"
    x: Annotated[list[FiniteFloat], Field(min_length=2)]
    z: Annotated[list[FiniteFloat], Field(min_length=2)]

    @model_validator(mode="after")
    def _shape(self):
        if len(self.x) != len(self.z):
            raise ValueError("bed.x and bed.z must have the same length")
        if any(b <= a for a, b in zip(self.x, self.x[1:])):
            raise ValueError("bed.x must be strictly increasing")
        return self


class GridBed(Strict):
    """Bilinear on a regular or irregular (strictly increasing) grid: z[iy][ix] (2D only)."""

    kind: Literal["grid"] = "grid"
    x: Annotated[list[FiniteFloat], Field(min_length=2)]
    y: Annotated[list[FiniteFloat], Field(min_length=2)]
    z: list[list[FiniteFloat]]

    @model_validator(mode="after")
    def _shape(self):
        if len(self.z) != len(self.y) or any(len(row) != len(self.x) for row in self.z):
            raise ValueError("bed.z must be a list of len(bed.y) rows of len(bed.x) values")
        for name in ("x", "y"):
            v = getattr(self, name)
            if any(b <= a for a, b in zip(v, v[1:])):
                raise ValueError(f"bed.{name} must be strictly increasing")
        return self


Bed = Annotated[FlatBed | SlopeBed | PointsBed | GridBed, Field(discriminator="kind")]


class Region(Strict):
    """A box in which the initial free surface is ``level`` (and the velocity ``velocity``)."""

    x: Interval
    y: Interval | None = None
    level: FiniteFloat
    velocity: list[FiniteFloat] | None = None

    @field_validator("x", "y")
    @classmethod
    def _ordered(cls, v, info):
        return v if v is None else _check_interval(v, info.field_name)


class InitialField(Strict):
    """Measured or analytical initial surface (and velocity): piecewise linear in 1D.

    1D: ``x`` (increasing), ``eta`` and optional ``u`` of the same length. Where given (inside
    [x[0], x[-1]]) it overrides ``water.level``; outside, ``level`` and regions apply.
    2D: ``x``, ``y``, ``eta[iy][ix]``, optional ``u``, ``v`` (bilinear).
    """

    x: Annotated[list[FiniteFloat], Field(min_length=2)]
    y: list[FiniteFloat] | None = None
    eta: list[Any]
    u: list[Any] | None = None
    v: list[Any] | None = None

    @model_validator(mode="after")
    def _shape(self):
        if any(b <= a for a, b in zip(self.x, self.x[1:])):
            raise ValueError("water.initial.x must be strictly increasing")
        if self.y is None:
            for name in ("eta", "u"):
                val = getattr(self, name)
                if val is None:
                    continue
                if len(val) != len(self.x) or not all(
                    isinstance(a, (int, float)) and math.isfinite(a) for a in val
                ):
                    raise ValueError(
                        f"water.initial.{name} must be {len(self.x)} finite numbers (one per x)"
                    )
        else:
            for name in ("eta", "u", "v"):
                val = getattr(self, name)
                if val is None:
                    continue
                if len(val) != len(self.y) or any(
                    not isinstance(row, list) or len(row) != len(self.x) for row in val
                ):
                    raise ValueError(f"water.initial.{name} must be len(y) rows of len(x) values")
        return self


class Water(Strict):
    level: FiniteFloat = 0.0
    velocity: list[FiniteFloat] | None = None
    regions: list[Region] = Field(default_factory=list)
    initial: InitialField | None = None


WallKind = Literal["wall", "open"]


class Walls(Strict):
    x_min: WallKind = "wall"
    x_max: WallKind = "wall"
    y_min: WallKind | None = None
    y_max: WallKind | None = None


class Motion(Strict):
    """A measured slide motion: displacement along the slope ``s`` (m) at times ``t`` (s)."""

    t: Annotated[list[NonNegativeFloat], Field(min_length=2)]
    s: Annotated[list[FiniteFloat], Field(min_length=2)]

    @model_validator(mode="after")
    def _shape(self):
        if len(self.t) != len(self.s):
            raise ValueError("motion.t and motion.s must have the same length")
        if any(b <= a for a, b in zip(self.t, self.t[1:])):
            raise ValueError("motion.t must be strictly increasing")
        return self


SAUCER_EPSILON = 0.717  # Enet & Grilli (2007)'s lab slide: the saucer's default epsilon


class Landslide(Strict):
    """A rigid semi-elliptical slide on a plane slope (Watts et al. 2001; Grilli & Watts 2005).

    Motion along the slope s(t) = s0 ln cosh(t / t0), s0 = ut^2 / a0, t0 = ut / a0, or a
    measured ``motion``. The middle starts at horizontal x0 and moves to x0 + s(t) cos(slope).
    ``transfer``: ``tinti`` filters the bed motion seen by the water by 1 / cosh(k H)
    (Tinti et al. 2005), ``none`` passes it unchanged.
    ``shape``: ``semi_ellipse`` (length b, thickness T), ``truncated_cosine``
    T (1 + cos(2 pi s / period)) / 2 for |s| <= length / 2, s along the slope (Zhou & Teng 2010),
    or ``saucer``, the quasi-Gaussian slide of Enet & Grilli (2007, NTHMP BP3),
    T / (1 - epsilon) (sech(C q) sech(C p) - epsilon) where positive, q = 2 s / length,
    p = 2 (y - y0) / width (p = 0 in 1D), C = acosh(1 / epsilon); ``epsilon`` (default 0.717,
    the lab slide's) sets how flat its edges are.
    """

    shape: Literal["semi_ellipse", "truncated_cosine", "saucer"] = "semi_ellipse"
    length: PositiveFloat
    thickness: PositiveFloat
    period: PositiveFloat | None = None
    epsilon: Annotated[float, Field(gt=0.0, lt=1.0)] | None = None
    x0: FiniteFloat
    slope_deg: Annotated[float, Field(gt=0.0, lt=90.0)]
    a0: PositiveFloat | None = None
    ut: PositiveFloat | None = None
    motion: Motion | None = None
    width: PositiveFloat | None = None
    y0: FiniteFloat | None = None
    transfer: Literal["tinti", "none"] = "none"

    @model_validator(mode="after")
    def _kinematics(self):
        if self.shape == "truncated_cosine" and (self.period is None or self.period < self.length):
            raise ValueError("a truncated_cosine landslide needs period >= length")
        if self.shape != "truncated_cosine" and self.period is not None:
            raise ValueError("period is only for shape truncated_cosine")
        if self.shape != "saucer" and self.epsilon is not None:
            raise ValueError("epsilon is only for shape saucer")
        if self.shape == "saucer" and self.epsilon is None:
            # explicit, so the canonical JSON (and the scenario's hash) names what ran
            self.epsilon = SAUCER_EPSILON
        if self.motion is None and (self.a0 is None or self.ut is None):
            raise ValueError("a landslide needs a0 and ut, or a measured motion")
        if self.motion is not None and (self.a0 is not None or self.ut is not None):
            raise ValueError("give either a0/ut or motion for a landslide, not both")
        return self


class Structure(Strict):
    name: Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.\-]+$")]
    kind: Literal["box"] = "box"
    x: Interval
    y: Interval

    @field_validator("x", "y")
    @classmethod
    def _ordered(cls, v, info):
        return _check_interval(v, info.field_name)


class Viscosity(Strict):
    """Monaghan (1992) artificial viscosity, depth in place of density."""

    alpha: NonNegativeFloat = 0.05
    epsilon: PositiveFloat = 0.01
    # alpha within 2.5 smoothing lengths of a 2D structure's convex corners, where the mirror
    # images are not reciprocal (tews.boundaries.structures.corner_viscosity_factors); None:
    # tews.lattice.CORNER_ALPHA where still water there is otherwise unstable (the quintic from
    # h_factor 1.2: tews.lattice.convex_corners_need_viscosity), else alpha (no raise); no
    # higher than alpha: not raised
    corner_alpha: NonNegativeFloat | None = None


class Physics(Strict):
    gravity: PositiveFloat = GRAVITY
    manning: NonNegativeFloat = 0.0
    viscosity: Viscosity | None = Field(default_factory=Viscosity)


KernelName = Literal["quintic", "cubic", "wendland", "johnson"]


class Numerics(Strict):
    spacing: PositiveFloat
    kernel: KernelName = "quintic"
    h_factor: Annotated[float, Field(ge=0.8, le=3.0)] = 1.3
    dt: PositiveFloat | None = None
    cfl: Annotated[float, Field(gt=0.0, le=1.0)] = 0.25
    gradient_correction: bool = False
    newton_tolerance: Annotated[float, Field(gt=0.0, le=0.1)] = 1.0e-6
    newton_max_iterations: Annotated[int, Field(ge=1, le=100)] = 30
    volumes: Literal["variable", "equal"] = "variable"
    # graded layout (1D): spacing * max(1, sqrt(d / grading_depth)), see tews.setup.graded_spacing
    grading_depth: PositiveFloat | None = None
    min_depth_factor: Annotated[float, Field(ge=0.0, lt=1.0)] = 0.01
    unsafe_dt: bool = False
    settle: bool = True
    # accuracy/cost presets (tews.estimate, README "Accuracy versus cost"): `standard` runs the
    # settings as written; `screening` / `high` multiply the spacing (and a fixed dt) by
    # PRESET_SPACING_FACTOR; `deadline_s` picks the finest preset predicted to fit
    preset: Literal["screening", "standard", "high"] = "standard"
    # quiet water sleeps (1D, tews.core.sleep): particles at rest far from any motion are not
    # advanced; ``sleep_tolerance`` is the speed (fraction of sqrt(g d_max)) and acceleration
    # (fraction of g) below which water counts as at rest. Off by default.
    sleep: bool = False
    sleep_tolerance: Annotated[float, Field(gt=0.0, le=0.1)] = 1.0e-4
    deadline_s: PositiveFloat | None = None

    def resolved(self, preset: str | None = None) -> "Numerics":
        """The concrete settings of ``preset`` (default: this one's): spacing and a fixed dt times
        PRESET_SPACING_FACTOR[preset] (the Courant number of a fixed step is kept), every other
        setting as given; the result is `standard` without a deadline (it runs as written)."""
        f = PRESET_SPACING_FACTOR[preset or self.preset]
        return self.model_copy(update={"spacing": self.spacing * f,
                                       "dt": None if self.dt is None else self.dt * f,
                                       "preset": "standard", "deadline_s": None})


# spacing multipliers of the presets, chosen on the measured Pareto front (`tews bench study`)
PRESET_SPACING_FACTOR = {"screening": 2.0, "standard": 1.0, "high": 0.5}


class Gauge(Strict):
    name: Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.\-]+$")]
    x: FiniteFloat
    y: FiniteFloat | None = None


class Transect(Strict):
    """A run-up line (2D): from its first point (seaward) to its second (landward)."""

    name: Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.\-]+$")]
    x: Annotated[list[FiniteFloat], Field(min_length=2, max_length=2)]
    y: Annotated[list[FiniteFloat], Field(min_length=2, max_length=2)]

    @model_validator(mode="after")
    def _has_a_direction(self):
        if self.x[0] == self.x[1] and self.y[0] == self.y[1]:
            raise ValueError(f"transect {self.name}: its two points are the same (a transect "
                             "runs from its seaward point to its landward one)")
        return self


class MaxGrid(Strict):
    """A regular grid (2D) on which the maxima over time of eta, depth and speed are kept."""

    x: Interval
    y: Interval
    spacing: PositiveFloat

    @field_validator("x", "y")
    @classmethod
    def _ordered(cls, v, info):
        return _check_interval(v, info.field_name)


class Outputs(Strict):
    gauges: list[Gauge] = Field(default_factory=list)
    gauge_dt: PositiveFloat | None = None
    snapshots_at: list[NonNegativeFloat] = Field(default_factory=list)
    runup: bool = False
    transects: list[Transect] = Field(default_factory=list)
    maxima: MaxGrid | None = None

    @field_validator("gauges")
    @classmethod
    def _unique(cls, v):
        names = [g.name for g in v]
        if len(set(names)) != len(names):
            raise ValueError("gauge names must be unique")
        return v


class Scenario(Strict):
    """A complete tews scenario. See ``../shared/docs/contract.md``."""

    name: Annotated[str, Field(min_length=1, max_length=128)] = "scenario"
    dim: Literal[1, 2] = 1
    domain: Domain
    bed: Bed = Field(default_factory=FlatBed)
    water: Water = Field(default_factory=Water)
    walls: Walls = Field(default_factory=Walls)
    landslides: list[Landslide] = Field(default_factory=list)
    structures: list[Structure] = Field(default_factory=list)
    physics: Physics = Field(default_factory=Physics)
    numerics: Numerics
    duration: PositiveFloat
    outputs: Outputs = Field(default_factory=Outputs)

    @model_validator(mode="after")
    def _consistent(self):
        x0, x1 = self.domain.x
        if self.numerics.grading_depth is not None and (self.dim == 2 or
                                                         self.numerics.volumes == "equal"):
            raise ValueError("numerics.grading_depth is a 1D layout of variable volumes: not "
                             "with dim: 2 or numerics.volumes 'equal'")
        width = 2 if self.dim == 2 else 1
        for name, vel in [("water.velocity", self.water.velocity)] + [
                (f"water.regions.{i}.velocity", r.velocity) for i, r in enumerate(self.water.regions)]:
            if vel is not None and len(vel) != width:
                raise ValueError(f"{name} must be {'[u, v]' if width == 2 else '[u]'} for "
                                 f"dim: {self.dim}, got {vel}")
        if self.dim == 2:
            return self._consistent_2d()
        if self.outputs.transects or self.outputs.maxima is not None:
            raise ValueError("outputs.transects/maxima are only for dim: 2")
        if self.domain.y is not None:
            raise ValueError("domain.y is only for dim: 2")
        if self.structures:
            raise ValueError("structures are only for dim: 2")
        if isinstance(self.bed, GridBed):
            raise ValueError("bed.kind 'grid' is only for dim: 2")
        if self.walls.y_min is not None or self.walls.y_max is not None:
            raise ValueError("walls.y_min/y_max are only for dim: 2")
        length = x1 - x0
        if self.numerics.spacing > length / 4:
            raise ValueError(
                f"numerics.spacing {self.numerics.spacing} is too coarse for a domain "
                f"{length} m long (at least 4 particles across)"
            )
        for i, region in enumerate(self.water.regions):
            if region.x[0] < x0 or region.x[1] > x1:
                raise ValueError(f"water.regions.{i}.x {region.x} lies outside domain.x {self.domain.x}")
            if region.y is not None:
                raise ValueError(f"water.regions.{i}.y is only for dim: 2")
        for i, g in enumerate(self.outputs.gauges):
            if not x0 <= g.x <= x1:
                raise ValueError(f"outputs.gauges.{i}.x = {g.x} lies outside domain.x {self.domain.x}")
            if g.y is not None:
                raise ValueError(f"outputs.gauges.{i}.y is only for dim: 2")
        for i, s in enumerate(self.landslides):
            half = 0.5 * s.length * math.cos(math.radians(s.slope_deg))
            if s.x0 - half < x0 or s.x0 + half > x1:
                raise ValueError(
                    f"landslides.{i}.x0 = {s.x0}: the slide [{s.x0 - half:.4g}, {s.x0 + half:.4g}] "
                    f"lies outside domain.x {self.domain.x}"
                )
            if s.width is not None or s.y0 is not None:
                raise ValueError(f"landslides.{i}.width/y0 are only for dim: 2")
        for i, t in enumerate(self.outputs.snapshots_at):
            if t > self.duration:
                raise ValueError(f"outputs.snapshots_at.{i} = {t} is after duration {self.duration}")
        if self.water.initial is not None and self.water.initial.y is not None:
            raise ValueError("water.initial.y is only for dim: 2")
        if self.numerics.dt is not None and not self.numerics.unsafe_dt:
            limit = self.stable_dt_limit()
            if self.numerics.dt > limit:
                raise ValueError(
                    f"numerics.dt = {self.numerics.dt} s is above the stability limit "
                    f"{limit:.3g} s (h_min / (sqrt(g d_max) + |u|_max) at the initial state); "
                    "lower it, use null for CFL steps, or set numerics.unsafe_dt"
                )
        return self

    def _consistent_2d(self):
        """The 2D rules: every box, point and slide inside the domain; each message names the field."""
        (x0, x1), y_dom = self.domain.x, self.domain.y
        if y_dom is None:
            raise ValueError("domain.y is required for dim: 2")
        y0, y1 = y_dom
        for side in ("y_min", "y_max"):
            if getattr(self.walls, side) is None:
                setattr(self.walls, side, "wall")
        if self.numerics.spacing > min(x1 - x0, y1 - y0) / 4:
            raise ValueError(f"numerics.spacing {self.numerics.spacing} is too coarse for the "
                             "domain (at least 4 particles across in x and in y)")

        def inside(name, xs, ys):
            if xs[0] < x0 or xs[1] > x1:
                raise ValueError(f"{name}.x {list(xs)} lies outside domain.x {self.domain.x}")
            if ys[0] < y0 or ys[1] > y1:
                raise ValueError(f"{name}.y {list(ys)} lies outside domain.y {self.domain.y}")

        for i, r in enumerate(self.water.regions):
            if r.y is None:
                raise ValueError(f"water.regions.{i}.y is required for dim: 2")
            inside(f"water.regions.{i}", r.x, r.y)
        for i, g in enumerate(self.outputs.gauges):
            if g.y is None:
                raise ValueError(f"outputs.gauges.{i}.y is required for dim: 2")
            inside(f"outputs.gauges.{i}", (g.x, g.x), (g.y, g.y))
        for i, t in enumerate(self.outputs.transects):
            inside(f"outputs.transects.{i}", sorted(t.x), sorted(t.y))
        names = [t.name for t in self.outputs.transects]
        if len(set(names)) != len(names):
            raise ValueError("outputs.transects: names must be unique")
        if self.outputs.runup:
            raise ValueError("outputs.runup is the 1D shoreline; in 2D run-up is recorded along "
                             "outputs.transects")
        if self.outputs.maxima is not None:
            inside("outputs.maxima", self.outputs.maxima.x, self.outputs.maxima.y)
        names = [s.name for s in self.structures]
        if len(set(names)) != len(names):
            raise ValueError("structures: names must be unique")
        for i, s in enumerate(self.structures):
            inside(f"structures.{i}", s.x, s.y)
            for j, o in enumerate(self.structures[:i]):
                if s.x[0] < o.x[1] and o.x[0] < s.x[1] and s.y[0] < o.y[1] and o.y[0] < s.y[1]:
                    raise ValueError(f"structures.{i} ({s.name}) overlaps structures.{j} "
                                     f"({o.name}): make them one box or keep them apart")
        for i, g in enumerate(self.outputs.gauges):
            for s in self.structures:
                if s.x[0] < g.x < s.x[1] and s.y[0] < g.y < s.y[1]:
                    raise ValueError(f"outputs.gauges.{i} ({g.name}) lies inside structure "
                                     f"{s.name}")
        for i, s in enumerate(self.landslides):
            if s.width is None or s.y0 is None:
                raise ValueError(f"landslides.{i}.width/y0 are required for dim: 2")
            half = 0.5 * s.length * math.cos(math.radians(s.slope_deg))
            inside(f"landslides.{i}", (s.x0 - half, s.x0 + half),
                   (s.y0 - 0.5 * s.width, s.y0 + 0.5 * s.width))
            if isinstance(self.bed, GridBed):
                raise ValueError(f"landslides.{i}: a 2D slide needs a flat, slope or points bed, "
                                 "not bed.kind 'grid'")
        for i, t in enumerate(self.outputs.snapshots_at):
            if t > self.duration:
                raise ValueError(f"outputs.snapshots_at.{i} = {t} is after duration {self.duration}")
        ini = self.water.initial
        if ini is not None:
            if ini.y is None:
                raise ValueError("water.initial.y is required for dim: 2")
            if any(b <= a for a, b in zip(ini.y, ini.y[1:])):
                raise ValueError("water.initial.y must be strictly increasing")
        if self.numerics.dt is not None and not self.numerics.unsafe_dt:
            limit = self.stable_dt_limit()
            if self.numerics.dt > limit:
                raise ValueError(
                    f"numerics.dt = {self.numerics.dt} s is above the stability limit "
                    f"{limit:.3g} s (h_min / (sqrt(g d_max) + |u|_max) at the initial state); "
                    "lower it, use null for CFL steps, or set numerics.unsafe_dt")
        return self

    # ---------------------------------------------------------------- derived quantities
    def max_initial_depth_and_speed(self) -> tuple[float, float]:
        """Upper bounds of the initial depth and speed (for the stability check and estimates)."""
        if self.dim == 2:
            from tews.setup2d import max_depth_and_speed_2d  # local: imports this module

            return max_depth_and_speed_2d(self)
        from tews.setup import bed_function  # local: setup imports this module

        bed = bed_function(self)
        x0, x1 = self.domain.x
        import numpy as np

        xs = np.linspace(x0, x1, 2001)
        zb = bed(xs)
        level = np.full_like(xs, self.water.level)
        speed = abs(self.water.velocity[0]) if self.water.velocity else 0.0
        for r in self.water.regions:
            inside = (xs >= r.x[0]) & (xs <= r.x[1])
            level[inside] = r.level
            if r.velocity:
                speed = max(speed, abs(r.velocity[0]))
        if self.water.initial is not None:
            ini = self.water.initial
            inside = (xs >= ini.x[0]) & (xs <= ini.x[-1])
            level[inside] = np.interp(xs[inside], ini.x, ini.eta)
            if ini.u is not None:
                speed = max(speed, float(np.max(np.abs(ini.u))))
        depth = np.maximum(level - zb, 0.0)
        return float(depth.max()), speed

    @property
    def output_dt(self) -> float:
        """Interval of gauge and run-up records: outputs.gauge_dt, else min(0.01 s, duration/100)."""
        return self.outputs.gauge_dt or min(0.01, self.duration / 100.0)

    def stable_dt_limit(self) -> float:
        """Largest stable fixed step, CFL number 1: h_min / (sqrt(g d_max) + |u|_max).

        h_min is the smallest initial smoothing length h_factor * spacing; the factor is an
        upper bound (the fronts of a dam break run faster, so CFL steps stay the safe choice).
        """
        d_max, u_max = self.max_initial_depth_and_speed()
        speed = math.sqrt(self.physics.gravity * max(d_max, 1e-12)) + u_max
        for s in self.landslides:
            if s.ut is not None:
                speed = max(speed, s.ut)
        return self.numerics.h_factor * self.numerics.spacing / max(speed, 1e-12)

    # ---------------------------------------------------------------- identity
    def canonical_json(self) -> str:
        """Every field with its default filled in, keys sorted, no whitespace. (Except
        numerics.preset `standard` and deadline_s null, and sleep off at its default tolerance, left out so that the hash of a scenario
        written before presets existed does not change.)"""
        data = self.model_dump(mode="json")
        if data["numerics"].get("preset") == "standard" and data["numerics"].get("deadline_s") is None:
            del data["numerics"]["preset"], data["numerics"]["deadline_s"]
        if data["numerics"].get("sleep") is False and data["numerics"].get("sleep_tolerance") == 1.0e-4:
            del data["numerics"]["sleep"], data["numerics"]["sleep_tolerance"]  # nor before sleep
        return canonical_dumps(data)

    def content_hash(self) -> str:
        """SHA-256 of the canonical JSON: the scenario's identity everywhere (store, API)."""
        return hashlib.sha256(self.canonical_json().encode()).hexdigest()

    @property
    def effects(self) -> dict[str, bool]:
        """Which physical effects and outputs this scenario calls for (all decided up front)."""
        return {
            "friction": self.physics.manning > 0.0,
            "viscosity": self.physics.viscosity is not None and self.physics.viscosity.alpha > 0,
            "landslides": bool(self.landslides),
            "structures": bool(self.structures),
            "gradient_correction": self.numerics.gradient_correction,
            "open_boundaries": "open" in (self.walls.x_min, self.walls.x_max, self.walls.y_min,
                                          self.walls.y_max),
            "gauges": bool(self.outputs.gauges),
            "snapshots": bool(self.outputs.snapshots_at),
            "runup": self.outputs.runup or bool(self.outputs.transects),  # 1D shoreline, 2D transects
            "maxima": self.outputs.maxima is not None,
        }


def canonical_dumps(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def load_scenario(data: dict | str | bytes) -> Scenario:
    """Parse and validate a scenario from a dict or JSON text (raises pydantic.ValidationError)."""
    if isinstance(data, (str, bytes)):
        return Scenario.model_validate_json(data)
    return Scenario.model_validate(data)


def scenario_schema() -> dict:
    return Scenario.model_json_schema()


def format_validation_error(exc) -> str:
    """One line per problem, each naming the field by its dotted path."""
    lines = []
    for err in exc.errors():
        loc = ".".join(str(p) for p in err["loc"]) or "scenario"
        lines.append(f"{loc}: {err['msg']}")
    return "\n".join(lines)

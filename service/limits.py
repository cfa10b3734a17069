"""Scenario size limits, checked before anything is queued (settings ``max_*``).

``check(scenario, settings)`` returns the particle count, or raises ``LimitError`` naming the
field to change. The particle count comes from ``tews.simulation.particle_count`` (it lays the
particles out without running anything).
"""
from __future__ import annotations

import math

from service.settings import Settings


class LimitError(ValueError):
    def __init__(self, loc: list[str | int], msg: str):
        self.loc = loc
        super().__init__(msg)


def particle_count(scenario) -> int:
    from tews.simulation import particle_count as count

    return int(count(scenario))


def check(scenario, settings: Settings) -> int:
    if scenario.duration > settings.max_duration_s:
        raise LimitError(["duration"], f"duration {scenario.duration} s is above the limit of "
                         f"{settings.max_duration_s} s (TEWS_MAX_DURATION_S)")
    n_gauges = len(scenario.outputs.gauges)
    if n_gauges > settings.max_gauges:
        raise LimitError(["outputs", "gauges"], f"{n_gauges} gauges is above the limit of "
                         f"{settings.max_gauges} (TEWS_MAX_GAUGES)")
    n_snap = len(scenario.outputs.snapshots_at)
    if n_snap > settings.max_snapshots:
        raise LimitError(["outputs", "snapshots_at"], f"{n_snap} snapshots is above the limit "
                         f"of {settings.max_snapshots} (TEWS_MAX_SNAPSHOTS)")
    records = math.ceil(scenario.duration / scenario.output_dt) + 1
    series = records * (4 * n_gauges + 2)
    if series > settings.max_output_records:
        raise LimitError(["outputs", "gauge_dt"], f"the outputs would hold {series:,} values "
                         f"(duration / gauge_dt x gauges), above the limit of "
                         f"{settings.max_output_records:,} (TEWS_MAX_OUTPUT_RECORDS); "
                         "raise outputs.gauge_dt or use fewer gauges")
    try:
        n = particle_count(scenario)
    except ValueError as exc:  # a layout with no water: bad input, not a server error
        raise LimitError(["water"], str(exc)) from None
    if scenario.dim == 2:
        from tews.setup2d import TransectDirectionError, check_transects

        try:
            check_transects(scenario)
        except TransectDirectionError as exc:  # drawn from the land to the sea
            raise LimitError(["outputs", "transects", exc.index], str(exc)) from None
    if n > settings.max_particles:
        raise LimitError(["numerics", "spacing"], f"the scenario lays out {n:,} particles, "
                         f"above the limit of {settings.max_particles:,} (TEWS_MAX_PARTICLES); "
                         "use a coarser numerics.spacing or a smaller domain")
    snap_values = n_snap * n * 6
    if series + snap_values > settings.max_output_records:
        raise LimitError(["outputs", "snapshots_at"], f"the snapshots would hold "
                         f"{snap_values:,} values, above the limit of "
                         f"{settings.max_output_records:,} (TEWS_MAX_OUTPUT_RECORDS)")
    return n

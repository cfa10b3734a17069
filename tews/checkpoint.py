"""Checkpoints of a run, 1D and 2D: the whole controller state at an output time, in one .npz file.

This module is the one place for what a checkpoint is: the file format (write, read, peek),
its name and folder, when periodic checkpoints fall due (``next_time``), and the generic save
and restore of an output writer's running state (``object_arrays``, ``restore_object``). What
goes into one is the controller's business: tews.simulation (1D, ``save_checkpoint``/
``load_checkpoint``) and tews.simulation2d (2D, ``save_checkpoint_2d``/``resume_2d``);
``tews.simulation.resume(path)`` (``tews run --resume``) carries on either, by the format
``peek`` reads.

A checkpoint holds everything the step loop and the output writers need to carry on exactly
where they stopped: the particle state (every field row, the original indices, the count), the
run statistics, the time and step count, the output arrays filled so far, the index of the next
stop, and the resolved scenario (canonical JSON) with its hash. Nothing is recomputed on resume
that could differ: the stop times are those of the run that wrote it, the work arrays of the
neighbour walk are refilled before each use, and the slide state is a function of t. So, for
the same build and thread count, a resumed run is bitwise identical to the uninterrupted one
(tests/tews/test_stability_checkpoint.py for 1D, tests/tews/test_2d_checkpoint.py for 2D:
the final state and every output with ``np.array_equal``).

In 2D the controller also carries the structures' force (the last evaluation's, which opens
the next step's impulse trapezoid) and impulse, and the writers' accumulators (the impulse at
the last output, the maxima grid): see tews.simulation2d.

Where checkpoints are taken
- ``simulate(scenario, checkpoint_every=S, checkpoint_dir=DIR)`` (``tews run
  --checkpoint-every S --checkpoint-dir DIR``), 1D or 2D: at the end of the first step past
  an output stop at or after each multiple of S seconds of simulated time that leaves no
  stop inside the step in hand (dense output, tews.outputs.dense: a checkpoint keeps no
  record of a step's start), as ``DIR/<name>-<hash12>-t<time>.ckpt.npz`` (the newest kept as
  well under ``...-latest.ckpt.npz``). Taking one changes neither the run nor its steps.
- On instability (a SimulationError from the step loop): the last good state, i.e. the state at
  the last output stop before the failing interval, is written to
  ``DIR/<name>-<hash12>-failed-t<time>.ckpt.npz`` (DIR: checkpoint_dir, else
  ``$TMPDIR/tews-checkpoints``) and its path is ``SimulationError.checkpoint``. No NaN is ever
  written into a result: a failed run returns no Dataset at all.

Format: ``numpy.savez`` (uncompressed; a 764-particle 1D run's checkpoint is about 0.1 MB, a 2D
run's about 120 bytes per particle plus its outputs) with the arrays under their names and one
JSON string ``meta`` (``format``: ``tews-checkpoint-1d`` or ``tews-checkpoint-2d``, format
version, scenario, scalars). It is written to ``<path>.part`` and renamed, so a crash while
writing never leaves a truncated checkpoint under the final name.
"""
from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

FORMAT = "tews-checkpoint-1d"
FORMAT_2D = "tews-checkpoint-2d"
VERSION = 2  # 2: the run-up extremes over every step
# 2D 2: a 10th statistic (structure reflections); 3: the run-up extremes; 4: an 11th statistic
# (structure images)
VERSIONS = {FORMAT: VERSION, FORMAT_2D: 4}


class CheckpointError(ValueError):
    """The file is not a tews checkpoint, or is of another format version."""


def default_dir() -> Path:
    return Path(tempfile.gettempdir()) / "tews-checkpoints"


def checkpoint_path(directory: str | os.PathLike | None, name: str, scenario_hash: str,
                    t: float | None, tag: str = "") -> Path:
    """``DIR/<name>-<hash12>[-tag][-t<time>].ckpt.npz`` (the time in ms, zero padded; none
    when t is None, as for the ``latest`` copy)."""
    d = Path(directory) if directory is not None else default_dir()
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in name)[:64]
    tag = f"-{tag}" if tag else ""
    when = "" if t is None else f"-t{int(round(t * 1000)):09d}ms"
    return d / f"{safe}-{scenario_hash[:12]}{tag}{when}.ckpt.npz"


def next_time(t: float, every: float) -> float:
    """The first multiple of ``every`` after t (a checkpoint falls due at the first output stop
    at or after it, tews.outputs.dense; the 1e-9 absorbs the round-off of t landing on a multiple)."""
    return (math.floor(t / every + 1e-9) + 1) * every


def write(path: str | os.PathLike, arrays: dict[str, np.ndarray], meta: dict,
          fmt: str = FORMAT) -> Path:
    """Write a checkpoint atomically (``.part`` then rename); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    part = path.with_name(path.name + ".part")
    meta = {"format": fmt, "version": VERSIONS[fmt], **meta}
    payload = {k: np.asarray(v) for k, v in arrays.items()}
    payload["meta"] = np.array(json.dumps(meta, allow_nan=True))
    try:
        with open(part, "wb") as fh:
            np.savez(fh, **payload)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(part, path)
    finally:
        if part.exists():
            part.unlink()
    return path


def _check_meta(path: Path, meta: dict, fmt: str | None) -> dict:
    found = meta.get("format")
    if fmt is not None and found != fmt:
        raise CheckpointError(f"{path}: format {found!r}, expected {fmt!r}")
    if found not in VERSIONS:
        raise CheckpointError(f"{path}: format {found!r}, not a tews checkpoint")
    if meta.get("version") != VERSIONS[found]:
        raise CheckpointError(f"{path}: checkpoint version {meta.get('version')}, "
                              f"this tews reads version {VERSIONS[found]}")
    return meta


def read(path: str | os.PathLike, fmt: str | None = FORMAT) -> tuple[dict[str, np.ndarray], dict]:
    """(arrays, meta) of a checkpoint of format ``fmt`` (None: either); raises
    CheckpointError if it is not one."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise CheckpointError(f"{path}: not a readable checkpoint ({exc})") from exc
    if "meta" not in arrays:
        raise CheckpointError(f"{path}: not a tews checkpoint (no meta)")
    meta = json.loads(str(arrays.pop("meta")))
    return arrays, _check_meta(path, meta, fmt)


def peek(path: str | os.PathLike) -> dict:
    """The meta of a checkpoint of either format, without loading its arrays."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            text = str(z["meta"]) if "meta" in z.files else None
    except (OSError, ValueError) as exc:
        raise CheckpointError(f"{path}: not a readable checkpoint ({exc})") from exc
    if text is None:
        raise CheckpointError(f"{path}: not a tews checkpoint (no meta)")
    return _check_meta(path, json.loads(text), None)


# ------------------------------------------------------------- output writers' running state
_SCALARS = (bool, int, float, np.bool_, np.integer, np.floating)


def object_arrays(obj, prefix: str) -> tuple[dict[str, np.ndarray], dict]:
    """An output writer's running state, generically: (arrays, scalars) of its attributes.

    Every ndarray attribute, every dict of ndarrays (one entry per key) and every number
    attribute is taken, under ``prefix.name[.key]``; other attributes (names, lists, tuples of
    geometry) are what the writer's constructor rebuilds from the scenario. A writer keeps its
    accumulators in attributes of these kinds, and a new one is then saved with no change here
    (tests/tews/test_2d_checkpoint.py checks every output of a resumed run bitwise).
    """
    arrays, scalars = {}, {}
    for name, val in vars(obj).items():
        key = f"{prefix}.{name}"
        if isinstance(val, np.ndarray):
            arrays[key] = val
        elif isinstance(val, dict) and val and all(isinstance(v, np.ndarray) for v in val.values()):
            for sub, v in val.items():
                arrays[f"{key}.{sub}"] = v
        elif isinstance(val, _SCALARS):
            scalars[key] = val.item() if isinstance(val, np.generic) else val
    return arrays, scalars


def restore_object(obj, prefix: str, arrays: dict, scalars: dict, path="checkpoint") -> None:
    """Put back what ``object_arrays`` took from a writer of the same scenario, in place.

    Raises CheckpointError when the checkpoint lacks a piece of the writer's state, or a piece
    has another shape or type (a checkpoint of another tews version).
    """
    want_a, want_s = object_arrays(obj, prefix)
    for key, cur in want_a.items():
        if key not in arrays:
            raise CheckpointError(f"{path}: no {key} (written by another tews version?)")
        got = arrays[key]
        if got.shape != cur.shape or got.dtype != cur.dtype:
            raise CheckpointError(f"{path}: {key} is {got.dtype}{got.shape}, this run's "
                                  f"{cur.dtype}{cur.shape}")
        cur[...] = got
    for key, cur in want_s.items():
        if key not in scalars:
            raise CheckpointError(f"{path}: no {key} (written by another tews version?)")
        setattr(obj, key[len(prefix) + 1:], type(cur)(scalars[key]))

"""Where Numba caches tews's compiled kernels: a directory keyed by the jitted sources.

Numba's own cache is checked against the time stamp and size of each function's *own* source
file only. A kernel that inlines or calls one from another module (``inline="always"``
helpers, the kernels of tews.core.kernels, the cells' walk) keeps its cached machine code when
only that other module changes: it then runs the old code with the new data layout. Measured
on this repository (2026-12-17): after a change in tews.core.cells alone, the cached 2D step
segfaulted the test run until the caches were deleted. A user who updates a checkout (``git
pull``) would meet the same.

So unless the user chose ``NUMBA_CACHE_DIR`` themselves, tews points Numba at

    <tews package>/__pycache__/numba/<version>-<key>   (or, if the package is not writable,
    $XDG_CACHE_HOME/tews/numba/<version>-<key>, ~/.cache by default)

where ``key`` is a hash of the content of every tews module that defines a kernel (``njit``).
Any change to any of them gives a fresh directory, so no cached kernel can outlive a source it
was compiled from; the first run after a change compiles again (67 s for the 2D kernels on
2026-12-17, 20 s for 1D, see `tews bench speed` / `speed2d`). The keyed directories of earlier sources are removed, except
the KEEP most recently used (another checkout or a still running service may be using them).

The key costs about 2 ms at import (reading some 70 files); ``import tews`` still does not
import Numba: the directory is handed over in the environment, which Numba reads when first
imported, or set in numba.config if Numba is already loaded. Child processes (the service's
workers, the benchmarks' fresh interpreters) inherit it; ``TEWS_NUMBA_CACHE_DIR`` marks it as
tews's choice rather than the user's, so a child recomputes it from its own sources.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import sys

KEEP = 2  # earlier keyed directories kept besides the current one
_MARK = "TEWS_NUMBA_CACHE_DIR"


def digest(root: str, paths) -> str:
    """A hash of the path (relative to ``root``) and content of each file of ``paths``."""
    h = hashlib.sha1()
    for path in paths:
        try:
            with open(path, "rb") as fh:
                text = fh.read()
        except OSError:
            continue
        h.update(os.path.relpath(path, root).encode() + b"\0" + text + b"\0")
    return h.hexdigest()[:16]


def jitted_sources(root: str) -> list[str]:
    """The .py files under ``root`` that define Numba kernels (``njit``), in a fixed order;
    this file is not one of them."""
    found = []
    for folder, dirs, files in os.walk(root):  # top-down, in sorted order: deterministic
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        for name in sorted(files):
            path = os.path.join(folder, name)
            if not name.endswith(".py") or os.path.abspath(path) == os.path.abspath(__file__):
                continue
            with open(path, "rb") as fh:
                if b"njit" in fh.read():
                    found.append(path)
    return found


def source_key(root: str) -> str:
    """The cache key: ``digest`` of the jitted sources under ``root``."""
    return digest(root, jitted_sources(root))


def _writable_base(package_dir: str) -> str:
    base = os.path.join(package_dir, "__pycache__", "numba")
    try:
        os.makedirs(base, exist_ok=True)
        if os.access(base, os.W_OK):
            return base
    except OSError:
        pass
    home = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(home, "tews", "numba")


def _prune(base: str, current: str) -> None:
    try:
        others = [e for e in os.scandir(base) if e.is_dir() and e.path != current]
    except OSError:
        return
    others.sort(key=lambda e: e.stat().st_mtime, reverse=True)
    for entry in others[KEEP:]:
        shutil.rmtree(entry.path, ignore_errors=True)


def configure(version: str) -> str | None:
    """Point Numba's cache at the keyed directory (module docstring); returns it, or None when
    the user chose NUMBA_CACHE_DIR."""
    chosen = os.environ.get("NUMBA_CACHE_DIR")
    if chosen and chosen != os.environ.get(_MARK):
        return None
    package_dir = os.path.dirname(os.path.abspath(__file__))
    base = _writable_base(package_dir)
    directory = os.path.join(base, f"{version}-{source_key(package_dir)}")
    try:
        os.makedirs(directory, exist_ok=True)
        os.utime(directory)  # "most recently used", for _prune
    except OSError:
        return None  # nowhere to write: Numba's own default
    if not os.path.exists(os.path.join(directory, ".pruned")):
        _prune(base, directory)
        open(os.path.join(directory, ".pruned"), "w").close()
    os.environ["NUMBA_CACHE_DIR"] = directory
    os.environ[_MARK] = directory
    numba = sys.modules.get("numba")
    if numba is not None:  # already imported (and its config read): set it there too
        numba.config.CACHE_DIR = directory
    return directory

"""Numba's cache directory is keyed by the jitted sources (tews/_cache.py): a cached kernel can
never outlive a module it inlined, and a user's own NUMBA_CACHE_DIR is respected."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time

from tews import _cache


def _tree(root, files):
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def test_the_key_follows_the_kernel_modules_only(tmp_path):
    _tree(tmp_path, {"core/a.py": "import numba\n@numba.njit\ndef f(): pass\n",
                     "core/b.py": "from numba import njit\n",
                     "cli.py": "import numba  # no kernel here\n", "core/__pycache__/junk.py": "njit\n"})
    key = _cache.source_key(str(tmp_path))
    (tmp_path / "cli.py").write_text("import numba  # still no kernel\n")
    (tmp_path / "core/__pycache__/junk.py").write_text("njit changed\n")
    assert _cache.source_key(str(tmp_path)) == key  # neither file is a jitted source
    (tmp_path / "core/b.py").write_text("from numba import njit\nY = 2\n")
    changed = _cache.source_key(str(tmp_path))
    assert changed != key
    (tmp_path / "core/b.py").write_text("from numba import njit\n")
    assert _cache.source_key(str(tmp_path)) == key  # content, not time stamps


def _probe(code: str, **env) -> dict:
    base = {k: v for k, v in os.environ.items()
            if k not in ("NUMBA_CACHE_DIR", "TEWS_NUMBA_CACHE_DIR")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, env={**base, **env})
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


PROBE = ("import json, tews, numba\n"
         "print(json.dumps({'tews': tews.NUMBA_CACHE, 'numba': numba.config.CACHE_DIR}))")


def test_a_fresh_interpreter_caches_in_the_keyed_directory():
    got = _probe(PROBE)
    key = _cache.source_key(os.path.dirname(_cache.__file__))
    assert got["tews"] is not None and got["tews"].endswith(key)
    assert got["numba"] == got["tews"] and os.path.isdir(got["tews"])
    # numba imported before tews: its config is set too
    first = _probe("import numba, json, tews\n"
                   "print(json.dumps({'tews': tews.NUMBA_CACHE, 'numba': numba.config.CACHE_DIR}))")
    assert first == got
    # a child of a tews process (the service's workers) recomputes it: the same directory
    child = _probe("import os, subprocess, sys, tews\n"
                   "print(subprocess.run([sys.executable, '-c', " + repr(PROBE) + "],"
                   " capture_output=True, text=True).stdout)")
    assert child == got


def test_a_users_own_cache_directory_is_respected(tmp_path):
    got = _probe(PROBE, NUMBA_CACHE_DIR=str(tmp_path))
    assert got == {"tews": None, "numba": str(tmp_path)}


def test_earlier_keyed_directories_are_pruned_to_the_most_recent(tmp_path):
    for i, name in enumerate(["0.1.0-old1", "0.1.0-old2", "0.1.0-old3", "0.1.0-old4"]):
        (tmp_path / name).mkdir()
        os.utime(tmp_path / name, (time.time() - 100 * (4 - i),) * 2)  # old4 the most recent
    current = tmp_path / "0.1.0-now"
    current.mkdir()
    _cache._prune(str(tmp_path), str(current))
    left = sorted(p.name for p in tmp_path.iterdir())
    assert _cache.KEEP == 2
    assert left == ["0.1.0-now", "0.1.0-old3", "0.1.0-old4"]

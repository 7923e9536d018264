"""The numba kernel cache is keyed by every model source (no stale inlined callee)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import wheelrail_ros.model as model


def test_key_changes_with_any_source_file(tmp_path: Path) -> None:
    (tmp_path / "kernel.py").write_text("def f():\n    return 1\n")
    (tmp_path / "callee.py").write_text("def g():\n    return 2\n")
    (tmp_path / "notes.txt").write_text("not a source")
    before = model.numba_cache_key(tmp_path)
    (tmp_path / "notes.txt").write_text("still not a source, now longer")
    assert model.numba_cache_key(tmp_path) == before
    # An edit of the callee alone (what numba's own check misses) changes the key.
    (tmp_path / "callee.py").write_text("def g():\n    return 3 + 0\n")
    assert model.numba_cache_key(tmp_path) != before


def test_numba_cache_dir_is_keyed_in_every_process(tmp_path: Path) -> None:
    here = Path(model.__file__).parent
    key = model.numba_cache_key(here)
    assert Path(os.environ["NUMBA_CACHE_DIR"]).name == f"numba-{key}"
    code = (
        "import os, wheelrail_ros.model, numba; "
        "print(os.environ['NUMBA_CACHE_DIR']); print(numba.config.CACHE_DIR)"
    )
    env = {k: v for k, v in os.environ.items() if "NUMBA_CACHE" not in k}
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "mine")
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    keyed = str(tmp_path / "mine" / f"numba-{key}")
    # The user's directory is the base, and numba itself uses the keyed one.
    assert out.stdout.split() == [keyed, keyed]

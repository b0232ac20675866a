"""numba's cache directory follows the package's sources (stale inlined kernels are a
silent error: numba keys a function on its own file, not on its callees')."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from microgait import _numba_cache


def _tree(root: Path) -> None:
    (root / "sub").mkdir(parents=True)
    (root / "a.py").write_text("x = 1\n")
    (root / "sub" / "b.py").write_text("y = 2\n")


def test_the_key_changes_with_any_source_file(tmp_path: Path) -> None:
    _tree(tmp_path)
    key = _numba_cache.source_key(tmp_path)
    assert key == _numba_cache.source_key(tmp_path)  # stable
    (tmp_path / "sub" / "b.py").write_text("y = 3\n")  # same size, later mtime
    os.utime(tmp_path / "sub" / "b.py", ns=(1, 10**18))
    changed = _numba_cache.source_key(tmp_path)
    assert changed != key
    (tmp_path / "c.py").write_text("")
    assert _numba_cache.source_key(tmp_path) != changed
    (tmp_path / "notes.txt").write_text("not source")
    assert _numba_cache.source_key(tmp_path) == _numba_cache.source_key(tmp_path)


def _cache_dir_seen(env: dict[str, str]) -> str:
    code = "import microgait, numba.core.config as c; print(c.CACHE_DIR)"
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    return run.stdout.strip()


def test_numba_caches_under_the_key_unless_the_user_chose(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    expected = tmp_path / "microgait" / "numba" / _numba_cache.source_key()
    assert _cache_dir_seen(env) == str(expected)
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "mine")
    assert _cache_dir_seen(env) == str(tmp_path / "mine")


def test_old_key_directories_are_pruned(tmp_path: Path) -> None:
    root = tmp_path / "numba"
    old, recent, keep = root / "old", root / "recent", root / "new"
    for path in (old, recent):
        path.mkdir(parents=True)
        (path / "f.nbi").write_text("")
    now = 1e9
    os.utime(old, (now - _numba_cache.STALE_AFTER_S - 10, now - _numba_cache.STALE_AFTER_S - 10))
    os.utime(recent, (now - 10, now - 10))
    _numba_cache.prune(keep, now=now)
    assert not old.exists() and recent.exists()

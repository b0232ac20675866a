"""Where numba caches microgait's compiled kernels: one directory per state of the sources.

numba's on-disk cache (``cache=True``) keys a function's machine code on the source file
that defines it, not on the files of the functions it calls and inlines: after an edit
(or a ``git pull``) of, say, ``kinematics/ik_kernels.py``, the cached 1 kHz loop of
``execution/_jit_loop.py`` would still hold the old IK, silently. So the cache lives in
a directory keyed by every source file of the package (path, size and modification
time): any change to any file starts a fresh cache, and unchanged installs share theirs.

The directory is ``$XDG_CACHE_HOME/microgait/numba/<key>`` (default ``~/.cache``). Set
``NUMBA_CACHE_DIR`` to choose another place (numba then uses it as it is, without the
key). Key directories unused for a week are removed when a new one is started.
Imported by ``microgait/__init__.py`` before any module imports numba.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
import time
from pathlib import Path

#: The package's source tree.
PACKAGE = Path(__file__).resolve().parent


def source_key(root: Path = PACKAGE) -> str:
    """A short hash of every ``.py`` file under ``root``: its relative path, size and
    modification time (changes with any edit, install or checkout of a file)."""
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        stat = path.stat()
        digest.update(f"{path.relative_to(root)}:{stat.st_size}:{stat.st_mtime_ns};".encode())
    return digest.hexdigest()[:16]


def cache_dir(key: str) -> Path:
    """The cache directory of the sources with ``key``."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "microgait" / "numba" / key


#: Key directories unused for this long are removed [s] (each holds a few MB).
STALE_AFTER_S = 7 * 24 * 3600.0


def prune(keep: Path, now: float | None = None) -> None:
    """Remove the sibling key directories of ``keep`` unused for ``STALE_AFTER_S``."""
    now = time.time() if now is None else now
    try:
        siblings = [p for p in keep.parent.iterdir() if p.is_dir() and p.name != keep.name]
        for path in siblings:
            if now - path.stat().st_mtime > STALE_AFTER_S:
                shutil.rmtree(path, ignore_errors=True)
    except OSError:
        pass


def configure() -> None:
    """Point numba's cache at :func:`cache_dir` of the current sources, unless the user
    chose one (``NUMBA_CACHE_DIR``)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    try:
        path = str(cache_dir(source_key()))
    except OSError:  # sources not readable as files (a zip import): numba's default
        return
    if os.path.isdir(path):
        try:
            os.utime(path)  # in use: not stale
        except OSError:
            pass
    else:  # a new state of the sources: old caches may go
        prune(Path(path))
    os.environ["NUMBA_CACHE_DIR"] = path
    config = sys.modules.get("numba.core.config")
    if config is not None:  # numba was imported before microgait: it read the variable
        config.CACHE_DIR = path  # type: ignore[attr-defined]


configure()

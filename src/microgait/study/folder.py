"""The study folder (``--out``): created or recognised, checked, and held by one study.

* :func:`prepare_out_dir` creates the folder or checks an existing one. A folder with
  files in it that is not a study (no ledger, manifest or lock file of microgait) is
  refused unless ``force``: a study would overwrite ``report.md``, ``trials.csv`` or
  ``study.toml`` there. The input config itself (``--config DIR/study.toml --out DIR``)
  does not count: the runner never overwrites it.
* :class:`StudyLock` holds an exclusive lock (``fcntl.flock``; ``msvcrt.locking`` on
  Windows) on ``DIR/.microgait.lock`` while a study runs, so that two studies never write
  one folder. The lock file holds the pid of its holder; the kernel releases the lock
  when the holder dies, even by SIGKILL, so a killed study never blocks its resume.
"""

from __future__ import annotations

import errno
import os
import re
import tempfile
from collections.abc import Iterable
from pathlib import Path
from typing import Self

from microgait.errors import ConfigError

#: The lock file of a study folder.
LOCK_FILE = ".microgait.lock"
#: Files that make a folder a study folder (the ledger, the manifest, the lock).
STUDY_MARKERS = ("trials.sqlite", "manifest.json", LOCK_FILE)
#: Files microgait itself leaves in a folder (write checks and temporary files of a
#: killed run): they do not make a folder "hold files".
_OWN_LEFTOVERS = re.compile(r"\.write-check-.*|\..*\.tmp(\.[A-Za-z0-9]+)?")
#: Longest pid text read from a lock file [characters].
_MAX_PID_CHARS = 20


def is_study_folder(folder: Path) -> bool:
    """Whether ``folder`` holds a microgait study (or the lock of one that started)."""
    return any((Path(folder) / name).exists() for name in STUDY_MARKERS)


def prepare_out_dir(out_dir: str | Path, *, force: bool = False, keep: Iterable[Path] = ()) -> Path:
    """Create ``out_dir`` if needed and check that a study may write there.

    Args:
        out_dir: the study folder.
        force: write into a non-empty folder that is not a study.
        keep: files of the user's that may be in the folder (the input config): they do
            not make it non-empty, and the runner does not overwrite them.

    Raises:
        ConfigError: naming ``--out``: not a directory, not creatable, not writable, or a
            non-empty folder that is not a study (without ``force``).
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ConfigError("--out", f"{out} exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ConfigError("--out", f"cannot create {out}: {error.strerror or error}") from None
    try:
        with tempfile.NamedTemporaryFile(dir=out, prefix=".write-check-"):
            pass
    except OSError as error:
        raise ConfigError("--out", f"cannot write in {out}: {error.strerror or error}") from None
    if not force and not is_study_folder(out):
        kept = {_identity(path) for path in keep}
        others = sorted(
            entry.name
            for entry in out.iterdir()
            if not _OWN_LEFTOVERS.fullmatch(entry.name) and _identity(entry) not in kept
        )
        if others:
            listed = ", ".join(others[:3]) + (", ..." if len(others) > 3 else "")
            raise ConfigError(
                "--out",
                f"{out} holds files ({listed}) and is not a microgait study: a study would "
                "overwrite them; use an empty or new folder, or --force to write there anyway",
            )
    return out


def same_file(a: Path, b: Path) -> bool:
    """Whether ``a`` and ``b`` are one existing file."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _identity(path: Path) -> tuple[int, int] | None:
    try:
        stat = os.stat(path)
    except OSError:
        return None
    return (stat.st_dev, stat.st_ino)


class StudyLock:
    """An exclusive lock on a study folder, held from ``__enter__`` to ``__exit__``.

    Raises:
        ConfigError: naming ``--out``: another process holds the lock (its pid is named),
            or the lock file cannot be created.
    """

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self.path = self.folder / LOCK_FILE
        self._fd: int | None = None

    def __enter__(self) -> Self:
        flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
        try:
            fd = os.open(self.path, flags, 0o644)
        except OSError as error:
            raise ConfigError(
                "--out", f"cannot create the lock file {self.path}: {error.strerror or error}"
            ) from None
        try:
            _lock(fd)
        except OSError as error:
            holder = _read_pid(fd)
            os.close(fd)
            if error.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                raise ConfigError(
                    "--out", f"cannot lock {self.path}: {error.strerror or error}"
                ) from None
            who = f"pid {holder}" if holder else "another process"
            raise ConfigError(
                "--out",
                f"another microgait study ({who}) is running in {self.folder}: wait for it to "
                "end, or use another --out",
            ) from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode("ascii"))
        self._fd = fd
        return self

    def __exit__(self, *exc: object) -> None:
        if self._fd is not None:
            try:
                os.ftruncate(self._fd, 0)
            except OSError:
                pass
            os.close(self._fd)  # closing releases the lock
            self._fd = None


def _lock(fd: int) -> None:
    """Take an exclusive, non-blocking lock on ``fd`` (OSError with EAGAIN when held)."""
    try:
        import fcntl
    except ImportError:  # Windows
        import msvcrt

        msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)  # type: ignore[attr-defined]  # Windows only
        return
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)


def _read_pid(fd: int) -> int | None:
    try:
        os.lseek(fd, 0, os.SEEK_SET)
        text = os.read(fd, _MAX_PID_CHARS).decode("ascii").strip()
    except (OSError, UnicodeDecodeError):
        return None
    return int(text) if text.isdigit() else None

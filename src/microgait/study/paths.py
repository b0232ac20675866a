"""Output files of a study folder: safe names from untrusted labels, writes that stay inside.

A study folder is input too: its ledger and manifest may come from another machine, an
old microgait, or someone hostile. Robot and condition labels read from them must never
steer a write outside the folder (``x/../../PWNED``) or make a name the file system
refuses (over 255 bytes). So:

* :func:`file_label` turns any label into a short name of ``[A-Za-z0-9_.-]`` characters
  (a changed label gets a hash suffix, so two labels never share a file);
* :func:`output_path` joins a file name to the folder and checks that it lies inside;
* :func:`write_atomic` writes through a fresh temporary file in the folder and renames it
  over the target, so an existing symlink at the target is replaced, never followed, and
  a reader never sees half a file. Every failure is a :class:`ConfigError` naming the file.
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
from collections.abc import Callable
from pathlib import Path

from microgait.errors import ConfigError

#: Longest label part of a file name [characters] (the name stays far below 255 bytes).
MAX_LABEL_CHARS = 48


def _file_mode() -> int:
    """The mode a plainly created file gets: 0666 less the process umask."""
    umask = os.umask(0o022)
    os.umask(umask)
    return 0o666 & ~umask


#: Mode of the files written (as ``open(path, "w")`` would create them).
_FILE_MODE = _file_mode()
#: Characters kept in a file label; every other run of characters becomes one "_".
_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]+|\.{2,}")


def file_label(label: str) -> str:
    """A file-name-safe form of ``label``: itself when it is short and plain, else its safe
    characters (at most MAX_LABEL_CHARS) and 8 hex digits of its hash.

    >>> file_label("ypp")
    'ypp'
    >>> file_label("x/../../PWNED")  # doctest: +ELLIPSIS
    'x_____PWNED-...'
    """
    text = str(label)
    safe = _UNSAFE.sub("_", text).strip(".") or "_"
    if safe == text and len(text) <= MAX_LABEL_CHARS:
        return text
    digest = hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest()[:8]
    return f"{safe[:MAX_LABEL_CHARS]}-{digest}"


def output_path(folder: Path, name: str) -> Path:
    """``folder / name``, checked to be a plain name directly inside ``folder``.

    Raises:
        ConfigError: a name with a separator or a parent reference (a programming error or
            an unsanitized label), naming the path.
    """
    path = Path(folder) / name
    if (
        not name
        or name in (".", "..")
        or Path(name).name != name
        or os.sep in name
        or (os.altsep and os.altsep in name)
        or path.resolve().parent != Path(folder).resolve()
    ):
        raise ConfigError(str(path), "refusing to write outside the study folder")
    return path


def write_atomic(path: Path, write: Callable[[Path], object]) -> Path | None:
    """Write ``path`` by calling ``write(temporary_path)``, then renaming it over ``path``.

    The temporary file is new (``mkstemp``) and keeps ``path``'s suffix (matplotlib picks
    the format from it). ``write`` returns False to write nothing (the result is None).

    Raises:
        ConfigError: the folder or the file cannot be written (read-only, full disk, a
            directory in the way), naming the file.
    """
    path = Path(path)
    try:
        handle, name = tempfile.mkstemp(
            dir=path.parent, prefix=f".{path.name[:60]}.", suffix=f".tmp{path.suffix}"
        )
    except OSError as error:
        raise ConfigError(str(path), f"cannot write: {error.strerror or error}") from None
    os.close(handle)
    tmp = Path(name)
    try:
        if write(tmp) is False:
            return None
        os.chmod(tmp, _FILE_MODE)  # mkstemp's 0600 would hide the report from others
        os.replace(tmp, path)
    except OSError as error:
        raise ConfigError(str(path), f"cannot write: {error.strerror or error}") from None
    finally:
        tmp.unlink(missing_ok=True)
    return path


def write_text_atomic(path: Path, text: str) -> Path:
    """:func:`write_atomic` of UTF-8 text."""
    written = write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    assert written is not None  # the writer never declines
    return written

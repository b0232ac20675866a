"""Reading a user's config file (robot, study or disturbance TOML) safely.

Every failure is a :class:`~microgait.errors.ConfigError` naming the field the file was
given for: a missing or unreadable file, one too large (an endless ``/dev/zero`` ends
too), malformed TOML, and keys nested deeply enough to stall the parser.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path
from typing import Any

from microgait.errors import ConfigError

#: Largest config file (robot or study TOML) read [bytes]: a study listing 100 000 course
#: seeds takes about 0.7 MB.
MAX_CONFIG_BYTES = 2 * 1024 * 1024
#: Deepest dotted key of a config file (``a.b.c = 1`` is 3 deep; microgait's are <= 3).
MAX_TOML_KEY_DEPTH = 32


def read_config_text(path: Path, field: str) -> str:
    """A user's config file as text; every failure is a ConfigError naming ``field``.

    At most MAX_CONFIG_BYTES are read, so an endless file (``/dev/zero``) ends too.
    """
    try:
        with open(path, "rb") as handle:
            raw = handle.read(MAX_CONFIG_BYTES + 1)
        if len(raw) > MAX_CONFIG_BYTES:
            raise ConfigError(
                field, f"{path} is larger than {MAX_CONFIG_BYTES // 2**20} MiB (not a config file?)"
            )
        return raw.decode("utf-8")
    except FileNotFoundError:
        raise ConfigError(field, f"file not found: {path}") from None
    except (OSError, UnicodeDecodeError, ValueError) as error:  # ValueError: a NUL in the path
        raise ConfigError(field, f"cannot read {path}: {error}") from None


def parse_toml(text: str, path: Path, field: str) -> dict[str, Any]:
    """Parse TOML text with the safe parser; every failure is a ConfigError naming ``field``.

    Besides malformed TOML this covers integers beyond Python's digit limit (ValueError)
    and arrays nested too deeply for the recursive parser (RecursionError). Dotted keys
    deeper than MAX_TOML_KEY_DEPTH are refused before parsing: tomllib's time and memory
    grow with the square of a key's depth (50 000 levels: 53 s and 9.9 GB).
    """
    depth = toml_key_depth(text)
    if depth > MAX_TOML_KEY_DEPTH:
        raise ConfigError(
            field,
            f"malformed TOML in {path}: a key {depth} levels deep (at most {MAX_TOML_KEY_DEPTH})",
        )
    try:
        return tomllib.loads(text)
    except ValueError as error:  # tomllib.TOMLDecodeError is a ValueError
        raise ConfigError(field, f"malformed TOML in {path}: {error}") from None
    except RecursionError:
        raise ConfigError(field, f"malformed TOML in {path}: nested too deeply") from None


#: One part of a TOML key: bare, a basic string or a literal string.
_KEY_PART = r"""(?:[A-Za-z0-9_-]+|"(?:[^"\\\n]|\\.)*"|'[^'\n]*')"""
_KEY_CHAIN = re.compile(rf"{_KEY_PART}(?:[ \t]*\.[ \t]*{_KEY_PART})*")
_QUOTED = re.compile(r""""(?:[^"\\\n]|\\.)*"|'[^'\n]*'""")


def toml_key_depth(text: str) -> int:
    """An upper bound of the depth of the deepest dotted key in ``text`` (linear time).

    Counts the dots between key parts of every chain ``a.b."c".d``; a value such as
    ``1.5`` counts as a chain of two, so the bound is loose but never too small.
    """
    deepest = 0
    for match in _KEY_CHAIN.finditer(text):
        chain = match.group()
        if "." in chain:
            deepest = max(deepest, _QUOTED.sub("q", chain).count(".") + 1)
    return deepest

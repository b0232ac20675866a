"""``--set key=value``: typed overrides of :class:`~microgait.planning.gait.GaitParams`
fields from command-line text, with one-line errors naming the key."""

from __future__ import annotations

import math
import re
from typing import Any

from microgait.errors import ConfigError

#: GaitParams fields that ``--set`` passes on as text, and those it reads as booleans.
_TEXT_FIELDS = ("swing_order", "overlap", "grasp_yaw", "monitor_contact_model", "repair_triggers")
_BOOL_FIELDS = ("limb_collisions",)
_TUPLE_FIELDS = ("monitor_patch_moment_nm", "monitor_force_derating", "monitor_torque_derating")
#: A number as ``--set`` takes it: ASCII digits, an optional sign, point and exponent (no
#: "1_000", no digits of other scripts, which float() would take), or inf/nan (refused as
#: not finite, by name).
_NUMBER_TEXT = re.compile(
    r"[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|inf(?:inity)?|nan)", re.IGNORECASE
)


def _set_number(key: str, raw: str, what: str) -> float:
    """One finite number of a ``--set`` value, or a ConfigError naming the key."""
    if not _NUMBER_TEXT.fullmatch(raw.strip()):  # float() also takes "1_000", other scripts
        raise ConfigError(f"--set {key}", f"must be {what}, got {raw!r}")
    try:
        number = float(raw)
    except ValueError:
        raise ConfigError(f"--set {key}", f"must be {what}, got {raw!r}") from None
    if not math.isfinite(number):
        raise ConfigError(f"--set {key}", f"must be finite, got {raw!r}")
    return number


def parse_set_option(items: tuple[str, ...] | list[str]) -> dict[str, Any]:
    """Parse ``key=value`` strings (``--set``) into typed overrides of GaitParams fields."""
    from microgait.planning.gait import GaitParams  # gait.py re-exports this module

    fields = GaitParams.model_fields
    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError("--set", f"expected key=value, got {item!r}")
        if key not in fields:
            raise ConfigError(f"--set {key}", "unknown gait parameter")
        raw = raw.strip()
        value: Any = raw
        if key in _TUPLE_FIELDS:
            value = [_set_number(key, part, "3 numbers a,b,c") for part in raw.split(",")]
        elif key == "overlap" and raw != "opt" and _NUMBER_TEXT.fullmatch(raw):
            value = float(raw)  # --set passes text: a number here is the fraction
        elif key in _BOOL_FIELDS:
            if raw.lower() not in ("true", "false"):
                raise ConfigError(f"--set {key}", f"must be true or false, got {raw!r}")
            value = raw.lower() == "true"
        elif key not in _TEXT_FIELDS:
            number = _set_number(key, raw, "a number")
            annotation = str(fields[key].annotation)
            if "int" in annotation and number.is_integer():
                value = int(number)
            else:
                value = number
        out[key] = value
    return out

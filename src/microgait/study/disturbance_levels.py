"""A disturbance kind's level: its principal size, both ways.

The level of a kind is one number in a unit of its own (``LEVEL_UNITS``):
:func:`level_disturbance` makes the disturbance of a level from a template, and
:func:`condition_level` reads the (kind, level) back from a condition's disturbance list.
:func:`parse_levels` reads ``--levels``. The table of the kinds' principal fields is in
:mod:`microgait.study.robustness`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from microgait.disturbances import KINDS, Disturbances, parse_disturbances
from microgait.errors import ConfigError

#: The principal field of each kind and the factor from a level to its value.
LEVEL_FIELDS: dict[str, tuple[str, float]] = {
    "impulse": ("magnitude_n", 1.0),
    "constant": ("force_n", 1.0),
    "payload": ("mass_kg", 1.0),
    "noise": ("position_std_m", 1.0e-3),
}
#: Unit of a level, per kind.
LEVEL_UNITS: dict[str, str] = {"impulse": "N", "constant": "N", "payload": "kg", "noise": "mm"}
#: A kind's template when none is given: what the level scales.
DEFAULT_TEMPLATES: dict[str, dict[str, Any]] = {
    "impulse": {"kind": "impulse", "rate_hz": 0.5, "magnitude_n": 1.0, "duration_s": 0.05},
    "constant": {"kind": "constant", "force_n": [0.0, 1.0, 0.0]},
    "payload": {"kind": "payload", "mass_kg": 1.0},
    "noise": {"kind": "noise", "position_std_m": 0.001, "rotation_std_rad": 0.001},
}
#: Most levels of one curve.
MAX_LEVELS = 50


def parse_levels(text: str, field_name: str = "--levels") -> tuple[float, ...]:
    """``"0,50,100,200"`` -> (0.0, 50.0, 100.0, 200.0): distinct, finite, >= 0.

    Raises:
        ConfigError: naming ``field_name``.
    """
    parts = [p.strip() for p in str(text).split(",") if p.strip()]
    if not parts:
        raise ConfigError(field_name, "expected comma-separated levels, e.g. 0,50,100,200")
    if len(parts) > MAX_LEVELS:
        raise ConfigError(field_name, f"{len(parts)} levels (at most {MAX_LEVELS})")
    levels = []
    for part in parts:
        try:
            value = float(part)
        except ValueError:
            raise ConfigError(field_name, f"not a number: {part!r}") from None
        if not math.isfinite(value) or value < 0.0:
            raise ConfigError(field_name, f"levels are finite and >= 0, got {part!r}")
        levels.append(value)
    if len(set(levels)) != len(levels):
        raise ConfigError(field_name, f"duplicate levels in {text!r}")
    return tuple(sorted(levels))


def level_label(level: float) -> str:
    """A level in a condition name: ``50``, ``2p5`` (names allow no dots)."""
    return f"{level:g}".replace(".", "p").replace("+", "")


def level_disturbance(
    kind: str, level: float, template: Mapping[str, Any] | None = None
) -> Disturbances:
    """The disturbance of one level: ``template`` (default :data:`DEFAULT_TEMPLATES`) with
    its principal field set to the level (see the module docstring).

    Raises:
        ConfigError: an unknown kind, a template of another kind, or a level the kind's
            limits refuse.
    """
    if kind not in LEVEL_FIELDS:
        raise ConfigError("--kind", f"expected one of {', '.join(KINDS)}, got {kind!r}")
    table = dict(template if template is not None else DEFAULT_TEMPLATES[kind])
    if table.get("kind") != kind:
        raise ConfigError(
            "--disturbance", f"the template's kind is {table.get('kind')!r}, not {kind!r}"
        )
    name, factor = LEVEL_FIELDS[kind]
    if kind == "constant":
        force = [float(v) for v in table.get("force_n", (0.0, 1.0, 0.0))]
        norm = math.sqrt(sum(v * v for v in force))
        if norm == 0.0:
            raise ConfigError("--disturbance", "the constant template needs a nonzero force_n")
        table["force_n"] = [v / norm * level for v in force]
    elif kind == "noise":
        table["position_std_m"] = level * factor
        table["rotation_std_rad"] = level * factor
    else:
        table[name] = level * factor
    return parse_disturbances(table, "--levels")


def condition_level(disturbances: Sequence[Mapping[str, Any]]) -> tuple[str, float] | None:
    """(kind, level) of a condition's disturbance list, or None unless it holds one
    disturbance of one kind ((``""``, 0) for none)."""
    if not disturbances:
        return ("", 0.0)
    if len(disturbances) != 1:
        return None
    table = disturbances[0]
    kind = str(table.get("kind"))
    if kind not in LEVEL_FIELDS:
        return None
    name, factor = LEVEL_FIELDS[kind]
    value = table.get(name)
    if kind == "constant":
        level = math.sqrt(sum(float(v) ** 2 for v in value or ()))
    else:
        level = float(value or 0.0) / factor
    return (kind, level)

"""Back end of ``microgait wrench --input FILE.json``: validate a stance, analyse it, report.

Input schema (JSON object; only ``contacts`` is required)::

    {"contacts": [{"position": [x, y, z], "normal": [nx, ny, nz]}, ...],   # base frame [m]
     "friction": 1.0, "push_force": 260, "grasp_force": 260, "facets": 8,
     "directions": [[dx, dy, dz], ...],        # U_a and the reported support directions
     "wrench": [fx, fy, fz, tx, ty, tz],      # [N, N m] about "reference"
     "weights": {"a": 1, "s": 0, "b": 0},      # missing keys are 0
     "dx": 0.01, "dtheta": 0.01,               # [m], [rad]
     "reference": [0, 0, 0],                   # torque reference point [m]
     "length_scale": 1.0,                      # L [m] of the normalized margin space
     "swing_directions": [[...]], "base_directions": [[...]]}   # U_s, U_b (force and torque)

Every field is validated; a bad one raises :class:`~microgait.errors.ConfigError` naming it
(``contacts.2.normal: must be a non-zero 3-vector``). Unknown keys are errors. Every number
is finite and within ``MAX_MAGNITUDE`` (1e6 in its unit), ``facets`` within [3, 64], at most
``MAX_CONTACTS`` contacts and ``MAX_DIRECTIONS`` directions per list, in a file of at most
``MAX_STANCE_FILE_BYTES``: larger values make the analysis overflow or run for minutes.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from microgait.errors import ConfigError
from microgait.wrench.contact import MIN_CONE_FACETS, ContactModel
from microgait.wrench.directions import fibonacci_sphere
from microgait.wrench.feasible_set import FeasibleWrenchSet
from microgait.wrench.score import (
    DisturbanceDirections,
    ScoreParams,
    contact_configuration_score,
)

TOP_LEVEL_KEYS = frozenset(
    {
        "contacts",
        "friction",
        "push_force",
        "grasp_force",
        "facets",
        "directions",
        "wrench",
        "weights",
        "dx",
        "dtheta",
        "reference",
        "length_scale",
        "swing_directions",
        "base_directions",
    }
)
CONTACT_KEYS = frozenset({"position", "normal"})
WEIGHT_KEYS = ("a", "s", "b")
_REPORT_DIRECTIONS = 3
"""Weakest directions listed in the text report."""
MAX_CONE_FACETS = 64
"""Most sides of the friction polygon (the analysis grows with it; 64 keeps 99.9 %)."""
MAX_MAGNITUDE = 1.0e6
"""Largest absolute value of any number of a stance, in its unit (m, N, N m, rad, -):
beyond it the support functions and the score overflow to inf/NaN."""
MIN_DIRECTION_NORM = 1.0e-9
"""Shortest direction or normal vector that can be scaled to unit length."""
MAX_CONTACTS = 64
"""Most contacts of a stance: 64 take about 2 s and 0.4 GB with a wrench to test (the
exact margin grows faster than linearly: 128 contacts take 13 s and 1.4 GB, 2000 asked
for 202 GiB). A quadruped with 12 peripheral spheres per gripper has 52."""
MAX_DIRECTIONS = 4096
"""Most directions of any direction list (the default Fibonacci set has a few hundred)."""
MAX_STANCE_FILE_BYTES = 1024 * 1024
"""Largest stance file read [bytes] (the largest accepted stance is a few KB)."""


def _finite(value: Any) -> float | None:
    """``value`` as a float when it is a finite number within MAX_MAGNITUDE, else None."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    try:
        number = float(value)  # an int beyond the float range raises OverflowError
    except OverflowError:
        return None
    return number if math.isfinite(number) and abs(number) <= MAX_MAGNITUDE else None


def _brief(value: Any) -> str:
    """repr of ``value``, shortened when long (a 400-digit integer)."""
    text = repr(value)
    return text if len(text) <= 40 else f"{text[:20]}... ({len(text)} characters)"


def _number(value: Any, field: str, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(field, f"must be a number, got {type(value).__name__}")
    number = _finite(value)
    if number is None:
        raise ConfigError(
            field, f"must be finite, of magnitude <= {MAX_MAGNITUDE:g}, got {_brief(value)}"
        )
    if number < 0.0 or (positive and number == 0.0):
        raise ConfigError(field, f"must be {'> 0' if positive else '>= 0'}, got {value!r}")
    return number


def _vector(value: Any, field: str, size: int, *, nonzero: bool = False) -> list[float]:
    message = f"must be a {'non-zero ' if nonzero else ''}{size}-vector"
    if not isinstance(value, list) or len(value) != size:
        raise ConfigError(field, message)
    numbers = [_finite(item) for item in value]
    if any(number is None for number in numbers):
        raise ConfigError(field, f"{message} of finite numbers within +-{MAX_MAGNITUDE:g}")
    if nonzero and math.hypot(*numbers) < MIN_DIRECTION_NORM:  # type: ignore[arg-type]
        raise ConfigError(field, message)
    return numbers  # type: ignore[return-value]


def _vector_list(value: Any, field: str) -> np.ndarray:
    if not isinstance(value, list) or not value:
        raise ConfigError(field, "must be a non-empty list of 3-vectors")
    if len(value) > MAX_DIRECTIONS:
        raise ConfigError(field, f"{len(value)} directions (at most {MAX_DIRECTIONS})")
    rows = [_vector(row, f"{field}.{i}", 3, nonzero=True) for i, row in enumerate(value)]
    array = np.asarray(rows)
    return array / np.linalg.norm(array, axis=1, keepdims=True)


def _contacts(value: Any) -> tuple[np.ndarray, np.ndarray]:
    if not isinstance(value, list) or not value:
        raise ConfigError("contacts", "must be a non-empty list of contacts")
    if len(value) > MAX_CONTACTS:
        raise ConfigError("contacts", f"{len(value)} contacts (at most {MAX_CONTACTS})")
    positions, normals = [], []
    for i, contact in enumerate(value):
        field = f"contacts.{i}"
        if not isinstance(contact, dict):
            raise ConfigError(field, "must be an object with 'position' and 'normal'")
        unknown = sorted(set(contact) - CONTACT_KEYS)
        if unknown:
            raise ConfigError(f"{field}.{unknown[0]}", "unknown key")
        for key in sorted(CONTACT_KEYS - set(contact)):
            raise ConfigError(f"{field}.{key}", "is required")
        positions.append(_vector(contact["position"], f"{field}.position", 3))
        normals.append(_vector(contact["normal"], f"{field}.normal", 3, nonzero=True))
    return np.asarray(positions), np.asarray(normals)


def _weights(value: Any) -> tuple[float, float, float]:
    if not isinstance(value, dict):
        raise ConfigError("weights", "must be an object with keys among a, s, b")
    unknown = sorted(set(value) - set(WEIGHT_KEYS))
    if unknown:
        raise ConfigError(f"weights.{unknown[0]}", "unknown key (use a, s, b)")
    weights = tuple(_number(value.get(key, 0.0), f"weights.{key}") for key in WEIGHT_KEYS)
    if sum(weights) <= 0.0:
        raise ConfigError("weights", "at least one weight must be > 0")
    return weights  # type: ignore[return-value]


def _model(data: dict[str, Any]) -> ContactModel:
    defaults = ContactModel()
    facets = data.get("facets", defaults.cone_facets)
    if (
        isinstance(facets, bool)
        or not isinstance(facets, int)
        or not MIN_CONE_FACETS <= facets <= MAX_CONE_FACETS
    ):
        raise ConfigError(
            "facets",
            f"must be an integer in [{MIN_CONE_FACETS}, {MAX_CONE_FACETS}], got {_brief(facets)}",
        )
    push = _number(data.get("push_force", defaults.max_push_force_n), "push_force")
    grasp = _number(data.get("grasp_force", defaults.grasp_force_n), "grasp_force")
    if push == 0.0 and grasp == 0.0:
        raise ConfigError("grasp_force", "push_force and grasp_force cannot both be 0")
    return ContactModel(
        friction_coefficient=_number(
            data.get("friction", defaults.friction_coefficient), "friction"
        ),
        cone_facets=facets,
        max_push_force_n=push,
        grasp_force_n=grasp,
    )


def _params(data: dict[str, Any]) -> ScoreParams:
    defaults = ScoreParams()
    w_a, w_s, w_b = (
        _weights(data["weights"])
        if "weights" in data
        else (defaults.w_a, defaults.w_s, defaults.w_b)
    )
    return ScoreParams(
        w_a=w_a,
        w_s=w_s,
        w_b=w_b,
        dx_m=_number(data.get("dx", defaults.dx_m), "dx"),
        dtheta_rad=_number(data.get("dtheta", defaults.dtheta_rad), "dtheta"),
    )


def _disturbance(data: dict[str, Any], key: str) -> DisturbanceDirections | None:
    if key not in data:
        return None
    directions = _vector_list(data[key], key)
    return DisturbanceDirections(force=directions, torque=directions)


def analyse_stance(data: dict[str, Any]) -> dict[str, Any]:
    """Validate a stance description and analyse its feasible wrench set.

    Args:
        data: parsed JSON object, schema in the module docstring.

    Returns:
        ``{"n_contacts", "directions", "force_support" [N], "torque_support" [N m],
        "score": {"total", "a", "s", "b"} [J]}`` plus ``"contains"`` and ``"margin"`` [N]
        when a wrench is given. ``directions`` are the unit directions of the support values
        (the input ones normalized, else the default Fibonacci set). ``directions`` is also U_a of
        the score; absent swing/base directions fall back to U_a.

    Raises:
        ConfigError: any invalid field, named in the error.
    """
    if not isinstance(data, dict):
        raise ConfigError("", "a stance must be a JSON object")
    unknown = sorted(set(data) - TOP_LEVEL_KEYS)
    if unknown:
        raise ConfigError(unknown[0], "unknown key")
    if "contacts" not in data:
        raise ConfigError("contacts", "is required")
    positions, normals = _contacts(data["contacts"])
    model = _model(data)
    reference = (
        np.array(_vector(data["reference"], "reference", 3)) if "reference" in data else None
    )
    length = _number(data.get("length_scale", 1.0), "length_scale", positive=True)
    given = _vector_list(data["directions"], "directions") if "directions" in data else None
    params = _params(data)
    directions = fibonacci_sphere(params.n_directions) if given is None else given
    swing, base = _disturbance(data, "swing_directions"), _disturbance(data, "base_directions")
    wrench = _vector(data["wrench"], "wrench", 6) if "wrench" in data else None

    wrench_set = FeasibleWrenchSet(positions, normals, model, reference, length)
    score = _score(wrench_set, params, given, swing, base)
    result: dict[str, Any] = {
        "n_contacts": wrench_set.n_contacts,
        "directions": directions.tolist(),
        "force_support": wrench_set.force_support(directions).tolist(),
        "torque_support": wrench_set.torque_support(directions).tolist(),
        "score": score,
    }
    if wrench is not None:
        details = wrench_set.margin_details(np.asarray(wrench))
        result["contains"] = details.contains
        result["margin"] = details.margin_n
    return result


def _score(
    wrench_set: FeasibleWrenchSet,
    params: ScoreParams,
    directions: np.ndarray | None,
    swing: DisturbanceDirections | None,
    base: DisturbanceDirections | None,
) -> dict[str, float]:
    arbitrary = None if directions is None else DisturbanceDirections(directions, directions)
    score = contact_configuration_score(wrench_set, params, swing, base, arbitrary)
    return {"total": score.total, "a": score.a, "s": score.s, "b": score.b}


def load_stance_file(path: str | Path) -> dict[str, Any]:
    """Read a stance JSON file.

    Raises:
        ConfigError: missing/unreadable file or invalid JSON (field = the path).
    """
    try:
        with open(path, "rb") as handle:
            raw = handle.read(MAX_STANCE_FILE_BYTES + 1)  # bounded: /dev/zero ends too
    except (OSError, ValueError) as exc:  # ValueError: a NUL in the path
        reason = getattr(exc, "strerror", None) or exc
        raise ConfigError(str(path), f"cannot read stance file ({reason})") from None
    if len(raw) > MAX_STANCE_FILE_BYTES:
        raise ConfigError(
            str(path), f"larger than {MAX_STANCE_FILE_BYTES // 2**20} MiB (not a stance file?)"
        )
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(str(path), f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError(str(path), f"invalid JSON at line {exc.lineno}: {exc.msg}") from exc
    except ValueError as exc:  # an integer literal beyond Python's digit limit
        raise ConfigError(str(path), f"invalid JSON: {exc}") from None
    except RecursionError:
        raise ConfigError(str(path), "invalid JSON: nested too deeply") from None
    if not isinstance(data, dict):
        raise ConfigError(str(path), "a stance file must hold a JSON object")
    return data


def format_stance_report(result: dict[str, Any]) -> str:
    """Human-readable summary of :func:`analyse_stance` output."""
    score = result["score"]
    force = np.asarray(result["force_support"])
    torque = np.asarray(result["torque_support"])
    directions = np.asarray(result["directions"])
    lines = [
        f"contacts: {result['n_contacts']}",
        (
            f"score s = {score['total']:.4g} J  (s_a = {score['a']:.4g}, "
            f"s_s = {score['s']:.4g}, s_b = {score['b']:.4g})"
        ),
        (
            f"force support  [N]:   min {force.min():.1f}  max {force.max():.1f}  "
            f"over {force.size} directions"
        ),
        f"torque support [N m]: min {torque.min():.1f}  max {torque.max():.1f}",
    ]
    for name, values in (("force", force), ("torque", torque)):
        weakest = np.argsort(values)[:_REPORT_DIRECTIONS]
        listed = ", ".join(
            f"[{', '.join(f'{c:+.2f}' for c in directions[i])}] {values[i]:.1f}" for i in weakest
        )
        lines.append(f"weakest {name} directions: {listed}")
    if "contains" in result:
        verdict = "inside" if result["contains"] else "OUTSIDE"
        lines.append(f"wrench: {verdict} the feasible set, margin {result['margin']:+.2f} N")
    return "\n".join(lines)

"""The trial result record: field names, failure reasons, and normalisation to plain values.

A trial function returns a dict (see ``docs/study.md``). Before it is stored it is made
plain: numpy scalars become Python numbers, tuples become lists and non-finite floats
(NaN, inf) become ``None``, so the ledger holds standard JSON and never a pickle.
"""

from __future__ import annotations

import math
import traceback
from collections.abc import Mapping
from typing import Any

import numpy as np

from microgait.metrics.accumulators import METRIC_NAMES
from microgait.outcome import FAILURE_REASONS as _FAILURE_REASONS

#: Scalar fields of a result and their SQL column types.
SCALAR_FIELDS: dict[str, str] = {
    "distance_m": "REAL",
    "traversal_time_s": "REAL",
    "strides": "INTEGER",
    "sim_steps": "INTEGER",
    "wall_time_s": "REAL",
}

#: Wrench-stability fields of a result and their SQL column types: the trial's smallest
#: wrench margin [N] (negative: outside the feasible set), the monitor's stability
#: threshold [N] and the simulated time the motion wrench spent outside the set [s].
#: None when the result predates them or the trial never reached the monitor.
STABILITY_FIELDS: dict[str, str] = {
    "min_wrench_margin_n": "REAL",
    "wrench_threshold_n": "REAL",
    "time_outside_set_s": "REAL",
}

#: Flat ledger columns derived from a result's stability and plan-modification fields
#: (:func:`derived_columns`).
DERIVED_COLUMNS: dict[str, str] = {
    "n_modifications": "INTEGER",
    **STABILITY_FIELDS,
    "nominal_failure": "TEXT",
}

#: Why a trial failed (None when it succeeded): every :class:`~microgait.outcome.FailureReason`
#: value, ``worker_lost`` and ``error`` included.
FAILURE_REASONS: tuple[str, ...] = _FAILURE_REASONS

#: Longest error message kept in a result (the traceback is kept separately).
_MAX_MESSAGE_CHARS = 2000


def to_plain(value: Any) -> Any:
    """A JSON-safe copy of ``value`` (non-finite floats -> None).

    Raises:
        TypeError: a value that has no plain form (an object, bytes, ...).
    """
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        number = float(value)
        return number if math.isfinite(number) else None
    if isinstance(value, Mapping):
        return {str(k): to_plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_plain(value.tolist())
    raise TypeError(f"{type(value).__name__} is not a plain value")


def error_result(
    job: Mapping[str, Any], message: str, tb: str | None = None, reason: str = "error"
) -> dict[str, Any]:
    """The result recorded for a trial that raised (``error``) or whose worker died
    (``worker_lost``)."""
    result: dict[str, Any] = {
        "robot": job["robot_name"],
        "condition": job["condition"],
        "course_seed": int(job["course_seed"]),
        "success": False,
        "failure_reason": reason,
        "failure_detail": message[:_MAX_MESSAGE_CHARS],
        **{name: None for name in SCALAR_FIELDS},
        **{name: None for name in STABILITY_FIELDS},
        "nominal_failure": None,
        "params": to_plain(job.get("params")),
        "metrics": {name: None for name in METRIC_NAMES},
    }
    if tb:
        result["traceback"] = tb
    return result


def exception_result(job: Mapping[str, Any], error: BaseException) -> dict[str, Any]:
    """:func:`error_result` of an exception: ``"Type: message"`` and its traceback."""
    message = f"{type(error).__name__}: {error}".replace("\n", " ")
    tb = "".join(traceback.format_exception(error))
    return error_result(job, message, tb)


def normalize_result(job: Mapping[str, Any], raw: Any) -> dict[str, Any]:
    """Check a trial's result against its job and make it plain.

    A result that is not a dict, names another trial, or holds non-plain values becomes an
    :func:`error_result` saying why: a bad result is recorded, never raised.
    """
    if not isinstance(raw, Mapping):
        return error_result(job, f"trial returned {type(raw).__name__}, not a dict")
    try:
        result = to_plain(raw)
    except TypeError as error:
        return error_result(job, f"trial result is not plain data: {error}")
    expected = {
        "robot": job["robot_name"],
        "condition": job["condition"],
        "course_seed": int(job["course_seed"]),
    }
    for name, value in expected.items():
        if result.get(name, value) != value:
            return error_result(
                job, f"trial returned {name}={result.get(name)!r} for a job with {name}={value!r}"
            )
        result[name] = value
    success = result.get("success")
    if not isinstance(success, bool):
        return error_result(job, f"trial result 'success' must be a bool, got {success!r}")
    reason = result.get("failure_reason")
    if success and reason is not None:
        return error_result(job, f"successful trial has failure_reason {reason!r}")
    if not success and not (isinstance(reason, str) and reason):
        return error_result(job, "failed trial has no failure_reason")
    metrics = result.get("metrics") or {}
    if not isinstance(metrics, dict):
        return error_result(job, "trial result 'metrics' must be a dict")
    result["metrics"] = {**{name: None for name in METRIC_NAMES}, **metrics}
    for name in (*SCALAR_FIELDS, *STABILITY_FIELDS, "nominal_failure"):
        result.setdefault(name, None)
    numbers = {
        **{f"metrics.{k}": v for k, v in result["metrics"].items()},
        **{k: result[k] for k in (*SCALAR_FIELDS, *STABILITY_FIELDS)},
    }
    for name, value in numbers.items():
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
            return error_result(job, f"trial result {name} must be a number, got {value!r}")
    if result["nominal_failure"] is not None and not isinstance(result["nominal_failure"], str):
        return error_result(job, "trial result 'nominal_failure' must be a string or None")
    modifications = result.get("modifications")
    if modifications is not None and not (
        isinstance(modifications, list) and all(isinstance(m, dict) for m in modifications)
    ):
        return error_result(job, "trial result 'modifications' must be a list of dicts")
    return result


def derived_columns(result: Mapping[str, Any]) -> dict[str, Any]:
    """The flat columns of :data:`DERIVED_COLUMNS` from a (plain) result dict.

    ``n_modifications`` is the length of ``modifications`` (0 for the nominal plan), None
    when the result has no ``modifications`` list (it predates them, or the trial raised).
    A field missing from the result, or of the wrong type, is None: this also reads the
    results of older ledgers.
    """
    modifications = result.get("modifications")
    out: dict[str, Any] = {
        "n_modifications": len(modifications) if isinstance(modifications, list) else None
    }
    for name in STABILITY_FIELDS:
        value = result.get(name)
        number = isinstance(value, (int, float)) and not isinstance(value, bool)
        out[name] = float(value) if number and math.isfinite(value) else None  # type: ignore[arg-type]
    nominal = result.get("nominal_failure")
    out["nominal_failure"] = nominal if isinstance(nominal, str) else None
    return out

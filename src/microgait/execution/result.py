"""The result of one trial: its outcome, metrics, stability figures and plan changes.

``TrialResult.to_dict()`` is the JSON of ``microgait trial --json`` and the record the
study's ledger stores; ``TrialResult.units`` gives the unit of every number in it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from microgait import __version__
from microgait.outcome import FAILURE_REASONS, FailureReason

if TYPE_CHECKING:
    from microgait.execution.series import TrialSeries

__all__ = ["FAILURE_REASONS", "UNITS", "FailureReason", "Outcome", "TrialResult", "versions"]


class Outcome(str, Enum):
    """How a trial ended."""

    #: the base advanced the traversal distance (10 m) without a failure
    TRAVERSED = "traversed"
    #: the requested number of strides (``--strides N``) ran without a failure
    COMPLETED_STRIDES = "completed_strides"
    #: a failure ended it (``failure_reason`` says which)
    FAILED = "failed"

    def __str__(self) -> str:
        return self.value


#: Unit of every number of a result (metrics included; ``-`` for counts and flags).
UNITS: dict[str, str] = {
    "distance_m": "m",
    "traversal_time_s": "s",
    "strides": "-",
    "sim_steps": "-",
    "wall_time_s": "s",
    "min_wrench_margin_n": "N",
    "wrench_threshold_n": "N",
    "time_outside_set_s": "s",
    "contact_score": "J",
    "wb_force_rms": "N",
    "wb_force_peak": "N",
    "wb_torque_rms": "N m",
    "wb_torque_peak": "N m",
    "swing_force_rms": "N",
    "swing_force_peak": "N",
    "swing_torque_rms": "N m",
    "swing_torque_peak": "N m",
    "mechanical_work": "J",
    "joint_torque_rms": "N m",
    "joint_velocity_rms": "rad/s",
    "traversal_time": "s",
}


def versions() -> dict[str, str]:
    """Versions stored with every result."""
    return {"microgait": __version__, "mujoco": mujoco.__version__, "numpy": np.__version__}


@dataclass
class TrialResult:
    """Outcome of one trial (``to_dict`` is the JSON of ``microgait trial --json``).

    Attributes:
        success: the base traversed the distance without a failure (a run limited by
            ``max_strides`` is not a traversal: its ``outcome`` is ``completed_strides``).
        failure_reason: a :data:`FAILURE_REASONS` value, or None.
        metrics: the paper's metrics (names in :data:`microgait.metrics.METRIC_NAMES`,
            units in :data:`UNITS`).
        modifications: the plan modification module's changes, one dict per change.
        series: the recorded time series (None unless the trial recorded one).
        disturbances: every disturbance applied (W_others, docs/disturbances.md): one
            dict per wrench, pose error or payload, with its time, body, wrench and kind;
            None for a trial without disturbances (``to_dict`` then leaves it out).
    """

    robot: str
    condition: str
    course_seed: int
    success: bool
    failure_reason: str | None
    failure_detail: str | None
    distance_m: float
    traversal_time_s: float
    strides: int
    sim_steps: int
    wall_time_s: float
    params: dict[str, Any]
    metrics: dict[str, Any]
    min_wrench_margin_n: float = float("nan")
    wrench_threshold_n: float = float("nan")
    time_outside_set_s: float = 0.0
    modifications: list[dict[str, Any]] = field(default_factory=list)
    nominal_failure: str | None = None
    versions: dict[str, str] = field(default_factory=versions)
    outcome: str = Outcome.TRAVERSED.value
    series: TrialSeries | None = field(default=None, repr=False, compare=False)
    disturbances: list[dict[str, Any]] | None = None

    @property
    def units(self) -> dict[str, str]:
        """Per numeric field and metric, its unit."""
        return dict(UNITS)

    @property
    def completed_strides(self) -> int:
        """Strides executed to their end."""
        return self.strides

    def summary(self) -> str:
        """A readable multi-line summary."""
        if self.success:
            status = "success"
        elif self.outcome == Outcome.COMPLETED_STRIDES.value:
            status = f"completed_strides ({self.strides}; no traversal)"
        else:
            status = f"FAILED ({self.failure_reason})"
        lines = [
            f"{self.robot} / {self.condition} / course {self.course_seed}: {status}",
            f"  distance {self.distance_m:.2f} m in {self.traversal_time_s:.1f} s simulated, "
            f"{self.strides} strides, {self.sim_steps} steps, {self.wall_time_s:.1f} s wall",
        ]
        if self.failure_detail:
            lines.append(f"  reason: {self.failure_detail}")
        for key, value in self.metrics.items():
            if isinstance(value, float) and math.isfinite(value):
                lines.append(f"  {key:<20} {value:12.4g}")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """The result as plain JSON-safe data (non-finite floats -> None; no series)."""

        def clean(value: Any) -> Any:
            if isinstance(value, float) and not math.isfinite(value):
                return None
            return value

        out = {
            "robot": self.robot,
            "condition": self.condition,
            "course_seed": self.course_seed,
            "success": self.success,
            "outcome": self.outcome,
            "failure_reason": self.failure_reason,
            "failure_detail": self.failure_detail,
            "distance_m": clean(float(self.distance_m)),
            "traversal_time_s": clean(float(self.traversal_time_s)),
            "strides": self.strides,
            "sim_steps": self.sim_steps,
            "wall_time_s": clean(float(self.wall_time_s)),
            "min_wrench_margin_n": clean(self.min_wrench_margin_n),
            "wrench_threshold_n": clean(self.wrench_threshold_n),
            "time_outside_set_s": clean(float(self.time_outside_set_s)),
            "modifications": list(self.modifications),
            "nominal_failure": self.nominal_failure,
            "params": self.params,
            "versions": self.versions,
            "metrics": {k: clean(v) for k, v in self.metrics.items()},
        }
        if self.disturbances is not None:
            out["disturbances"] = list(self.disturbances)
        return out

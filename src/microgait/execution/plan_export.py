"""A trial's executed stride plans as JSON (``microgait trial --plan-out plan.json``).

:class:`PlanRecorder` stands in for a trial's planner (``runner.planner``) and keeps every
plan it hands out, with the simulated time its stride started; :func:`plan_document` turns
them into one JSON-safe dict that follows ``microgait/schemas/plan.schema.json``
(:func:`plan_schema`)::

    {"format": "microgait.plan", "version": 1, "robot": ..., "frames": ..., "units": ...,
     "strides": [{"index": 0, "start_time_s": 0.0, "duration_s": ..., "completed": true,
                  "targets": ..., "modifications": [...], "base_trajectory": {"knots": ...},
                  "swings": {"LF": {"stage_times_s": ..., "waypoints": ...}, ...},
                  "joint_trajectory": {"rate_hz": 50.0, "t_s": ..., "q_rad": ...}}, ...]}

Everything is in the world frame (x along the course, z up from the first handrail pair),
quaternions are (w, x, y, z), times of a stride count from its start. The joint
trajectories are the planned targets, the clamped cubic spline through the planner's IK
samples that the 1 kHz controller follows, resampled at JOINT_RATE_HZ; during execution
the swing feedback and the re-grasp rebase add small corrections to them
(:mod:`microgait.execution.feedback`), which the plan does not contain.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation

from microgait import __version__
from microgait.planning.gait import GaitParams
from microgait.planning.stride import StanceState, StridePlan, StridePlanner
from microgait.planning.swing import SwingPlan
from microgait.robots.mjcf import joint_name
from microgait.robots.spec import RobotSpec

__all__ = [
    "JOINT_RATE_HZ",
    "PLAN_FORMAT",
    "PLAN_VERSION",
    "PlanRecorder",
    "RecordedStride",
    "plan_document",
    "plan_joint_names",
    "plan_schema",
    "stride_dict",
    "write_plan",
]

#: The document's ``format`` and ``version`` (bumped when a field changes meaning).
PLAN_FORMAT = "microgait.plan"
PLAN_VERSION = 1
#: Rate of the exported joint trajectories [Hz].
JOINT_RATE_HZ = 50.0
#: The five swing stages (sigma_1 ... sigma_5 of the method).
SWING_STAGES = ("release", "retreat", "transit", "approach", "grasp")
#: The frames and units the document states (copied into it).
FRAMES = {
    "world": "the course frame: x along the direction of travel, y to the left, z up; "
    "origin at the course start",
    "base": "the robot's base body frame; base poses are base-to-world",
    "gripper": "the grasp frame at the gripper centre: z along the contact normal (rail "
    "to robot); swing waypoints are gripper-to-world",
    "quaternion": "unit quaternion (w, x, y, z) of the frame's rotation to the world",
    "time": "t_s counts from the stride's start; start_time_s is the trial's simulated "
    "time at that start",
}
UNITS = {
    "position_m": "m",
    "quaternion_wxyz": "-",
    "linear_velocity_m_s": "m/s",
    "angular_velocity_rad_s": "rad/s (world frame)",
    "t_s": "s",
    "q_rad": "rad",
    "qd_rad_s": "rad/s",
    "s": "- (path parameter, 0 to 1)",
    "sdot_per_s": "1/s",
}


@dataclass(frozen=True)
class RecordedStride:
    """One plan a trial asked for: the plan, the stance it starts from, and the simulated
    time [s] at which its stride began."""

    plan: StridePlan
    stance: StanceState
    start_time_s: float


class PlanRecorder:
    """A trial's planner that keeps every plan it returns (everything else is the planner's).

    ``runner.planner = PlanRecorder(runner.planner, clock=lambda: runner.data.time)``
    before ``runner.run()``; afterwards ``recorder.strides`` holds one
    :class:`RecordedStride` per stride the trial started.

    Args:
        planner: the trial's :class:`~microgait.planning.stride.StridePlanner`.
        clock: the trial's simulated time [s] (default: 0 for every stride).
    """

    def __init__(self, planner: StridePlanner, clock: Callable[[], float] | None = None) -> None:
        self._planner = planner
        self._clock = clock or (lambda: 0.0)
        self.strides: list[RecordedStride] = []

    def plan(self, stance: StanceState, deadline: float | None = None) -> StridePlan:
        plan = self._planner.plan(stance, deadline)
        self.strides.append(RecordedStride(plan, stance, float(self._clock())))
        return plan

    def __getattr__(self, name: str) -> Any:  # iks, gait, robot, ...: the planner's own
        return getattr(self._planner, name)


def _vector(values: Any) -> list[float]:
    return [float(v) for v in np.asarray(values, dtype=float).ravel()]


def _quaternion(rotation: np.ndarray) -> list[float]:
    x, y, z, w = Rotation.from_matrix(rotation).as_quat()
    return _vector([w, x, y, z] if w >= 0.0 else [-w, -x, -y, -z])


def _base_trajectory(plan: StridePlan) -> dict[str, Any]:
    base = plan.base
    duration = base.duration_s
    blend = base.profile.blend_duration_s
    times = np.unique(np.clip([0.0, blend, duration - blend, duration], 0.0, duration))
    samples = base.sample(times)
    s, sdot, _ = base.profile.evaluate(times)
    knots = [
        {
            "t_s": float(t),
            "s": float(s[i]),
            "sdot_per_s": float(sdot[i]),
            "position_m": _vector(samples.positions[i]),
            "quaternion_wxyz": _quaternion(samples.rotations[i]),
            "linear_velocity_m_s": _vector(samples.linear_velocity[i]),
            "angular_velocity_rad_s": _vector(samples.angular_velocity[i]),
        }
        for i, t in enumerate(times)
    ]
    return {
        "profile": "trapezoid",
        "description": "position (1 - s) p0 + s p1 and rotation slerp(R0, R1, s); s(t) "
        "blends with a smoothstep acceleration over blend_duration_s at each end and "
        "cruises linearly between (knots at the blend ends)",
        "duration_s": float(duration),
        "blend_fraction": float(base.blend_fraction),
        "blend_duration_s": float(blend),
        "knots": knots,
    }


def _swing(swing: SwingPlan, start_s: float, end_s: float) -> dict[str, Any]:
    boundaries = np.asarray(swing.stage_times, dtype=float)
    samples = swing.sample(boundaries)
    names = ["release_start", *(f"{stage}_end" for stage in SWING_STAGES)]
    waypoints = [
        {
            "at": names[k],
            "t_s": float(start_s + boundaries[k]),
            "position_m": _vector(samples.positions[k]),
            "quaternion_wxyz": _quaternion(samples.rotations[k]),
        }
        for k in range(len(boundaries))
    ]
    return {
        "start_s": float(start_s),
        "end_s": float(end_s),
        "stages": list(SWING_STAGES),
        "stage_times_s": _vector(start_s + boundaries),
        "clearance_m": float(swing.clearance_m),
        "lift_m": float(swing.lift_m),
        "preload_m": float(swing.preload_m),
        "waypoints": waypoints,
    }


def plan_joint_names(robot: RobotSpec) -> list[str]:
    """Names of the robot's joints in the plan's ``q_rad`` column order (each limb's own
    joint count, limbs in spec order), e.g. ``LF_j1 ... LF_j7`` for a 7-joint limb."""
    return [
        joint_name(limb.name, i) for limb in robot.limbs for i in range(1, len(limb.joints) + 1)
    ]


def _joint_trajectory(
    plan: StridePlan, joint_names: Sequence[str], rate_hz: float
) -> dict[str, Any]:
    duration = plan.duration_s
    n = int(np.floor(duration * rate_hz + 1e-9)) + 1
    t = np.arange(n) / rate_hz
    if t[-1] < duration - 1e-9:
        t = np.append(t, duration)
    spline = CubicSpline(plan.times, plan.q, axis=0, bc_type="clamped")
    return {
        "rate_hz": float(rate_hz),
        "joint_names": list(joint_names),
        "t_s": _vector(t),
        "q_rad": [_vector(row) for row in spline(t)],
        "qd_rad_s": [_vector(row) for row in spline(t, 1)],
    }


def stride_dict(
    recorded: RecordedStride,
    index: int,
    completed: bool,
    joint_names: Sequence[str],
    rate_hz: float = JOINT_RATE_HZ,
) -> dict[str, Any]:
    """One stride of the document (see the module docstring and the schema);
    ``joint_names`` name the columns of the plan's joint trajectory
    (:func:`plan_joint_names`)."""
    plan = recorded.plan
    schedule = plan.schedule
    targets = {
        limb: {
            "anchor_id": int(anchor.id),
            "pair": int(anchor.pair),
            "side": anchor.side,
            "position_m": _vector(anchor.position),
            "quaternion_wxyz": _vector(anchor.quaternion),
        }
        for limb, anchor in plan.targets.items()
    }
    swings = {}
    for limb in schedule.order:
        start, end = schedule.swing_window(limb)
        swings[limb] = _swing(plan.swings[limb], start, end)
    return {
        "index": index,
        "start_time_s": recorded.start_time_s,
        "duration_s": float(plan.duration_s),
        "completed": completed,
        "swing_order": list(schedule.order),
        "overlap": float(schedule.overlap),
        "start_anchors": {
            limb: int(contact.anchor.id) for limb, contact in recorded.stance.contacts.items()
        },
        "targets": targets,
        "modifications": [m.at_stride(index).to_dict() for m in plan.modifications],
        "nominal_failure": plan.nominal_failure,
        "base_trajectory": _base_trajectory(plan),
        "swings": swings,
        "joint_trajectory": _joint_trajectory(plan, joint_names, rate_hz),
    }


def plan_document(
    strides: list[RecordedStride],
    robot: RobotSpec,
    course_seed: int,
    condition: str,
    gait: GaitParams,
    completed_strides: int,
    rate_hz: float = JOINT_RATE_HZ,
) -> dict[str, Any]:
    """The whole ``--plan-out`` document of a trial.

    Args:
        strides: the recorder's strides, in order.
        completed_strides: how many of them ran to their end (``runner.strides``); the
            others (at most one, the stride a failure cut short) have ``completed`` false.
    """
    limbs = robot.limb_names
    joints = plan_joint_names(robot)
    return {
        "format": PLAN_FORMAT,
        "version": PLAN_VERSION,
        "microgait": __version__,
        "robot": robot.name,
        "course_seed": int(course_seed),
        "condition": condition,
        "gait": gait.to_dict(),
        "limbs": list(limbs),
        "frames": dict(FRAMES),
        "units": dict(UNITS),
        "strides": [
            stride_dict(s, i, i < completed_strides, joints, rate_hz) for i, s in enumerate(strides)
        ],
    }


def write_plan(path: str | Path, document: dict[str, Any]) -> Path:
    """Write ``document`` as compact JSON (strict: no NaN) and return the path."""
    path = Path(path)
    text = json.dumps(document, allow_nan=False, separators=(",", ":"))
    path.write_text(text + "\n", encoding="utf-8")
    return path


def plan_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of the document, shipped with the package."""
    text = resources.files("microgait").joinpath("schemas/plan.schema.json").read_text("utf-8")
    return json.loads(text)

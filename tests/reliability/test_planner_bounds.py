"""Issue 15, items 5 and 11: the planner enforces joint velocity limits, and one slow
stride cannot outrun the wall budget or memory."""

from __future__ import annotations

import pytest

from microgait.execution.trial import TrialOptions, run_trial
from microgait.planning.gait import condition_params
from microgait.robots import load_robot
from microgait.robots.spec import robot_from_dict


def _with_velocity_limit(limit: float):
    data = load_robot("ypp").model_dump(mode="json")
    for limb in data["limbs"]:
        for joint in limb["joints"]:
            joint["velocity_limit_rad_s"] = limit
    data["name"] = "ypp_slow_joints"
    return robot_from_dict(data)


def test_joint_velocity_limits_are_enforced_by_the_planner() -> None:
    """A limit below what the stride asks fails the plan naming the joint and its speed
    (before, 1e-300 rad/s gave a bit-identical trial)."""
    result = run_trial(
        _with_velocity_limit(0.05),
        0,
        condition_params("baseline"),
        "x",
        TrialOptions(traversal_m=1.0),
    )
    assert result.failure_reason == "planning"
    assert "exceeds its velocity limit 0.05 rad/s" in result.failure_detail
    assert "velocity_limit" in result.failure_detail


@pytest.mark.slow
def test_the_default_limits_leave_the_baseline_alone() -> None:
    result = run_trial(
        load_robot("ypp"), 0, condition_params("baseline"), "x", TrialOptions(max_strides=1)
    )
    assert result.failure_reason is None and result.strides == 1


def test_a_slow_stride_at_a_high_planning_rate_is_bounded() -> None:
    """The issue's repro (0.01 m/s, 1000 Hz, 10 s budget) ran 63 s and 3 GB; now the
    stride's sample count is checked before any IK and the trial ends at once."""
    gait = condition_params(
        "baseline",
        {"max_base_speed_m_s": 0.01, "swing_speed_limit_m_s": 0.01, "planning_rate_hz": 1000.0},
    )
    result = run_trial(
        load_robot("ypp"), 0, gait, "x", TrialOptions(traversal_m=1.0, wall_time_budget_s=10.0)
    )
    assert result.failure_reason == "planning"
    assert "planning_rate_hz" in result.failure_detail and "samples" in result.failure_detail
    assert result.wall_time_s < 10.0  # behaviour: it ended within its budget

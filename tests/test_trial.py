"""End-to-end trials: both robots walk a few strides along a randomized course."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from microgait.execution.trial import TrialOptions, run_trial
from microgait.metrics import METRIC_NAMES
from microgait.planning.gait import condition_params
from microgait.robots import load_robot


@pytest.mark.slow
@pytest.mark.parametrize("robot_name", ["ypp", "rpp"])
def test_short_traversal_succeeds(robot_name: str) -> None:
    result = run_trial(
        load_robot(robot_name),
        5,
        condition_params("baseline"),
        "baseline",
        TrialOptions(traversal_m=1.5),
    )
    assert result.success, result.failure_detail
    assert result.failure_reason is None
    assert result.distance_m >= 1.5
    assert result.strides >= 2
    metrics = result.metrics
    assert set(metrics) == set(METRIC_NAMES)
    for name in METRIC_NAMES:
        assert math.isfinite(metrics[name]) and metrics[name] >= 0.0, name
    assert metrics["traversal_time"] == pytest.approx(result.traversal_time_s)
    # loads from the planned motion are far below the 260 N grasp capacity
    assert metrics["wb_force_peak"] < 260.0


@pytest.mark.slow
def test_cli_trial_json() -> None:
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "microgait.cli",
            "trial",
            "--robot",
            "rpp",
            "--course-seed",
            "1",
            "--strides",
            "1",
            "--json",
            "--set",
            "swing_speed_limit_m_s=0.8",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    for key in (
        "robot",
        "condition",
        "course_seed",
        "success",
        "failure_reason",
        "distance_m",
        "traversal_time_s",
        "strides",
        "sim_steps",
        "wall_time_s",
        "params",
        "versions",
        "metrics",
    ):
        assert key in data
    assert data["outcome"] == "completed_strides" and not data["success"]
    assert data["failure_reason"] is None and data["strides"] == 1
    assert data["params"]["swing_speed_limit_m_s"] == 0.8
    assert set(data["versions"]) == {"microgait", "mujoco", "numpy"}

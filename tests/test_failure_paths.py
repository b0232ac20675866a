"""Every failure channel, end to end in real simulated trials (crafted robots and gaits).

* an overloaded wrench stops a trial (``wrench_infeasible``): grippers of 60 N;
* a grasp lets go in the physics (``grasp_lost``): grippers of 15 N, monitor off;
* a physical self-collision (``self_collision``): the planner's predictor told to accept
  overlaps (negative margin) on a hind-first gait, so MuJoCo's contacts decide;
* a planning failure after the plan modification module exhausted its candidates;
* a rail touched by a limb that does not grasp it (``rail_collision``).
"""

from __future__ import annotations

import numpy as np
import pytest

from microgait.execution.trial import TrialOptions, TrialRunner, run_trial
from microgait.planning.gait import condition_params
from microgait.robots import load_robot
from microgait.robots.spec import robot_from_dict

#: The monitor switched off (a residual threshold no wrench reaches) [N].
MONITOR_OFF = {"wrench_residual_threshold_n": 10000.0}


def _with_grasp_force(force_n: float):
    data = load_robot("ypp").model_dump(mode="json")
    data["gripper"]["grasp_force_n"] = force_n
    data["name"] = f"ypp_grip{force_n:g}"
    return robot_from_dict(data)


@pytest.mark.slow
def test_an_overloaded_wrench_stops_the_trial() -> None:
    result = run_trial(
        _with_grasp_force(60.0),
        0,
        condition_params("baseline"),
        "weak",
        TrialOptions(traversal_m=2.0),
    )
    assert result.failure_reason == "wrench_infeasible"
    assert result.min_wrench_margin_n < -result.wrench_threshold_n
    assert result.time_outside_set_s > 0.0
    assert "wrench residual" in result.failure_detail


@pytest.mark.slow
def test_a_grasp_lets_go_in_the_physics() -> None:
    result = run_trial(
        _with_grasp_force(15.0),
        0,
        condition_params("baseline", MONITOR_OFF),
        "weak",
        TrialOptions(traversal_m=2.0),
    )
    assert result.failure_reason == "grasp_lost"
    assert "detached" in result.failure_detail


@pytest.mark.slow
def test_a_physical_self_collision_ends_the_trial() -> None:
    gait = condition_params("amble", {"self_collision_margin_m": -0.2, **MONITOR_OFF})
    result = run_trial(load_robot("ypp"), 2, gait, "amble", TrialOptions(traversal_m=3.0))
    assert result.failure_reason == "self_collision"
    assert "touched" in result.failure_detail  # MuJoCo's contact, not the planner's check
    assert result.strides >= 1  # the planner accepted the strides; the physics did not


@pytest.mark.slow
def test_planning_fails_after_the_modifications_are_exhausted() -> None:
    gait = condition_params("baseline", {"singularity_threshold": 0.3, "repair_radius_m": 0.5})
    result = run_trial(load_robot("ypp"), 0, gait, "strict", TrialOptions(traversal_m=2.0))
    assert result.failure_reason == "planning"
    assert "after 3 target set(s)" in result.failure_detail  # the nominal set + 2 refinements
    assert "near_singular" in result.failure_detail
    assert result.strides == 0


def test_a_rail_the_limb_does_not_grasp_is_a_rail_collision() -> None:
    runner = TrialRunner(load_robot("ypp"), 0, condition_params("baseline"), "x")
    watch = runner.collisions
    assert watch.enabled
    for k, name in enumerate(runner.robot.limb_names):
        watch.allow(k, {runner.scene.start_anchors[name].id})
    assert watch.check(runner.data) is None  # every gripper on its own rail
    watch.allow(0, set())  # limb 0 may touch no rail: its own is now foreign
    collision = watch.check(runner.data)
    assert collision is not None and collision.reason == "rail_collision"
    assert runner.robot.limb_names[0] in collision.detail


def test_limbs_collide_only_when_asked() -> None:
    on = TrialRunner(load_robot("ypp"), 0, condition_params("baseline"), "x")
    off = TrialRunner(
        load_robot("ypp"), 0, condition_params("baseline", {"limb_collisions": False}), "x"
    )
    assert on.collisions.enabled and not off.collisions.enabled
    assert on.model.ngeom > off.model.ngeom
    # collision geoms carry no mass: the dynamics are those of the same robot
    np.testing.assert_allclose(on.model.body_mass, off.model.body_mass)

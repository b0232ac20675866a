"""The stride planner on real courses: opt order = argmax of the score, plan modification."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from microgait.courses.anchors import Course
from microgait.execution.trial import TrialRunner
from microgait.planning.gait import condition_params
from microgait.planning.repair import alternative_anchors
from microgait.planning.stride import PlanningFailure, StridePlanner, select_targets
from microgait.robots import load_robot


def _start(robot_name: str, seed: int, condition: str = "baseline", course: Course | None = None):
    robot = load_robot(robot_name)
    runner = TrialRunner(robot, seed, condition_params(condition), condition)
    stance = runner._initial_stance()
    planner = StridePlanner(robot, course or runner.course, runner.gait)
    return robot, runner, stance, planner


@pytest.mark.parametrize("robot_name", ["ypp", "rpp"])
def test_opt_order_is_the_argmax_of_the_score(robot_name: str) -> None:
    _, _, stance, planner = _start(robot_name, 3)
    plan = planner.plan(stance)
    scores = planner.last_order_scores
    assert len(scores) == 24
    best = max(scores, key=scores.get)
    if not plan.modifications:
        assert plan.schedule.order == best
    else:  # the best order was infeasible: the chosen one is the best feasible
        assert scores[plan.schedule.order] <= scores[best]
    # the orders really differ (the score is not constant over orders)
    assert max(scores.values()) > min(scores.values())


def test_canonical_orders_are_fixed() -> None:
    _, _, stance, planner = _start("ypp", 1, "trot")
    plan = planner.plan(stance)
    assert plan.schedule.order == ("LF", "RH", "RF", "LH")
    assert planner.last_order_scores is None


def _move_anchor(course: Course, anchor_id: int, offset) -> Course:
    anchors = list(course.anchors)
    a = anchors[anchor_id]
    anchors[anchor_id] = dataclasses.replace(a, position=a.position + np.asarray(offset))
    return Course(course.seed, tuple(anchors), course.rail_half_size_m)


def test_plan_modification_recovers_from_an_unreachable_anchor() -> None:
    robot, runner, stance, _ = _start("ypp", 2)
    nominal = select_targets(runner.course, robot, stance.contacts, runner.gait.stride_length_m)
    blocked = nominal["LF"]
    course = _move_anchor(runner.course, blocked.id, [0.0, 0.0, 3.0])  # 3 m out of reach
    gait = runner.gait.model_copy(update={"repair_radius_m": 0.45})
    planner = StridePlanner(robot, course, gait)
    plan = planner.plan(stance)
    assert plan.targets["LF"].id != blocked.id
    assert plan.targets["LF"].side == "left"
    goal_x = stance.contacts["LF"].anchor.position[0] + gait.stride_length_m
    assert abs(plan.targets["LF"].position[0] - goal_x) <= gait.repair_radius_m
    target_changes = [m for m in plan.modifications if m.from_anchor is not None]
    assert len(target_changes) == 1
    change = target_changes[0]
    assert (change.limb, change.trigger) == ("LF", "ik_failure")
    assert (change.from_anchor, change.to_anchor) == (blocked.id, plan.targets["LF"].id)
    assert plan.nominal_failure.startswith("ik_failure: ")
    for name in robot.limb_names:
        if name != "LF":
            assert plan.targets[name].id == nominal[name].id


def test_the_default_repair_radius_keeps_the_stride_length() -> None:
    """With 0.15 m no alternative anchor lies farther from the goal point than half the
    nominal pair spacing: a refined stride is as long as the nominal rule allows."""
    robot, runner, stance, _ = _start("ypp", 2)
    nominal = select_targets(runner.course, robot, stance.contacts, runner.gait.stride_length_m)
    held = {c.anchor.id for c in stance.contacts.values()}
    for name in robot.limb_names:
        current = stance.contacts[name].anchor
        goal_x = float(current.position[0]) + runner.gait.stride_length_m
        found = alternative_anchors(
            runner.course,
            robot,
            name,
            current,
            nominal[name],
            goal_x,
            runner.gait.repair_radius_m,
            held,
        )
        assert all(abs(a.position[0] - goal_x) <= 0.15 for a in found)
        assert all(a.id != nominal[name].id and a.id not in held for a in found)


def test_fixed_orders_are_never_changed_by_the_modification() -> None:
    robot, runner, stance, _ = _start("ypp", 2, "trot")
    nominal = select_targets(runner.course, robot, stance.contacts, runner.gait.stride_length_m)
    course = _move_anchor(runner.course, nominal["LF"].id, [0.0, 0.0, 3.0])
    gait = runner.gait.model_copy(update={"repair_radius_m": 0.45})
    plan = StridePlanner(robot, course, gait).plan(stance)
    assert plan.schedule.order == ("LF", "RH", "RF", "LH")
    assert all(m.from_order is None for m in plan.modifications)


def test_plan_modification_exhausted_is_a_planning_failure() -> None:
    robot, runner, stance, _ = _start("ypp", 2)
    course = runner.course
    current = stance.contacts["LF"].anchor.pair
    for pair in range(current + 1, current + 6):
        course = _move_anchor(course, course.anchor(pair, "left").id, [0.0, 0.0, 3.0])
    with pytest.raises(PlanningFailure) as failure:
        StridePlanner(robot, course, runner.gait).plan(stance)
    assert failure.value.reason == "planning"

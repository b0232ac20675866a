"""The target rule for sides of more than two limbs (planning/targets.py).

With the per-limb rule a hexapod side settles with its front and middle limbs on adjacent
rails, and on course 2 hex6's third stride then finds every candidate order colliding
(L1's and L2's wrists); the joint rule keeps neighbouring limbs two or more pairs apart.
"""

from __future__ import annotations

import numpy as np
import pytest

from microgait.courses.handrails import generate_course
from microgait.envs.reference import PlannedStride
from microgait.execution.scene import initial_stance
from microgait.execution.trial import TrialRunner
from microgait.planning.gait import condition_params
from microgait.planning.stride import LimbContact, StridePlanner
from microgait.planning.targets import (
    MIN_NEIGHBOUR_PAIR_GAP,
    select_targets,
    side_limbs,
    valid_assignment,
)
from microgait.robots import load_robot

STRIDE_M = 0.6


def _nominal_chain(robot_name: str, seed: int, strides: int) -> list[dict[str, int]]:
    """Pairs held at the start and after each stride, were every stride to reach its
    nominal targets (the target rule alone, no planning)."""
    robot = load_robot(robot_name)
    course = generate_course(seed)
    held = initial_stance(robot, course, 0.9)
    chain = [{n: a.pair for n, a in held.items()}]
    for _ in range(strides):
        contacts = {n: LimbContact(a, a.position, a.rotation) for n, a in held.items()}
        held = select_targets(course, robot, contacts, STRIDE_M)
        assert valid_assignment(robot, held)
        chain.append({n: a.pair for n, a in held.items()})
    return chain


@pytest.mark.parametrize("seed", [2, 11, 12])
def test_a_hexapod_side_keeps_its_neighbours_off_adjacent_rails(seed: int) -> None:
    robot = load_robot("hex6")
    chain = _nominal_chain("hex6", seed, 8)
    for pairs in chain[1:]:
        for side in ("left", "right"):
            side_pairs = [pairs[l.name] for l in side_limbs(robot, side)]
            gaps = np.diff(side_pairs)
            assert gaps.min() >= MIN_NEIGHBOUR_PAIR_GAP, (seed, pairs)
    # the side settles three pairs apart and advances by the stride (two pairs)
    last, before = chain[-1], chain[-2]
    assert [last["L1"] - last["L2"], last["L2"] - last["L3"]] == [3, 3]
    assert all(last[n] - before[n] == 2 for n in robot.limb_names)


@pytest.mark.parametrize("robot_name", ["ypp", "rpp", "ypp7"])
def test_two_limbs_a_side_keep_the_per_limb_rule(robot_name: str) -> None:
    """Quadrupeds: each limb's target is the nearest anchor ahead, not held, to its own
    goal point, whatever its neighbour takes."""
    robot = load_robot(robot_name)
    course = generate_course(4)
    held = initial_stance(robot, course, 0.9)
    for _ in range(6):
        contacts = {n: LimbContact(a, a.position, a.rotation) for n, a in held.items()}
        targets = select_targets(course, robot, contacts, STRIDE_M)
        ids = {a.id for a in held.values()}
        for limb in robot.limbs:
            current = held[limb.name]
            goal_x = current.position[0] + STRIDE_M
            ahead = [a for a in course.side(limb.side) if a.pair > current.pair and a.id not in ids]
            nearest = min(ahead, key=lambda a: abs(a.position[0] - goal_x))
            assert targets[limb.name].id == nearest.id
        held = targets


@pytest.mark.slow
def test_hex6_plans_course_2_past_the_stride_that_self_collided() -> None:
    """Course 2, opt baseline: with the per-limb rule the third stride (L1 on pair 7, L2 on
    6) had every one of its 69 candidate orders self-colliding; now the first three strides
    plan, each with neighbouring limbs two or more pairs apart at its start and end."""
    robot = load_robot("hex6")
    runner = TrialRunner(robot, 2, condition_params("baseline"), "baseline")
    planner = StridePlanner(robot, runner.course, runner.gait)
    stance = runner._initial_stance()
    for _ in range(3):
        plan = planner.plan(stance)  # raises PlanningFailure (self_collision) without the rule
        for side in ("left", "right"):
            pairs = [plan.targets[l.name].pair for l in side_limbs(robot, side)]
            assert min(np.diff(pairs)) >= MIN_NEIGHBOUR_PAIR_GAP
        stance = PlannedStride(plan, robot.limb_names, 0.01).end  # as planned
    assert {n: c.anchor.pair for n, c in stance.contacts.items()}["L1"] == 10

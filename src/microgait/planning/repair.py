"""The locomotion plan modification module (methods.tex, "Execution Support Modules").

"It is triggered when the key-stage IK solver fails or when the resulting configuration is
judged to be near a kinematic singularity. [...] Depending on when the failure is
detected, the module modifies swing order and/or refines the target contact pose using
nearby reachable anchors while keeping the remaining gait parameters fixed. The process is
repeated until a feasible solution is found or all candidate modifications are exhausted,
in which case the trial is classified as a motion-planning failure."

This module holds the module's vocabulary and its candidate generator; the stride planner
(:mod:`microgait.planning.stride`) runs the search:

1. the nominal plan: the nominal targets and, for ``opt``, the best-scored order;
2. for ``opt`` only, the other swing orders by falling score (swing-order changes come
   first; ``amble``/``trot`` keep their order);
3. on a key-stage failure of a limb, its alternative target anchors within
   ``repair_radius_m`` of the limb's nominal target point (its current anchor's x plus
   the stride length), nearest first; then again from each modified target set.

Other failures (a swing that cannot clear a handrail, a branch switch between key stages,
a predicted self-collision, a joint speed beyond its limit) do not trigger a modification: they end the search for that
target set with their own reason.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from enum import Enum
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from microgait.courses.anchors import Anchor, Course
    from microgait.robots.spec import RobotSpec


class PlanProblem(str, Enum):
    """What made one candidate plan (targets and order) infeasible."""

    IK_FAILURE = "ik_failure"
    NEAR_SINGULAR = "near_singular"
    RAIL_CLEARANCE = "rail_clearance"
    BRANCH_SWITCH = "branch_switch"
    SELF_COLLISION = "self_collision"
    VELOCITY_LIMIT = "velocity_limit"
    ASSIGNMENT = "target_assignment"

    @property
    def triggers_modification(self) -> bool:
        """Key-stage failures trigger the module; the others do not (see module doc)."""
        return self in (PlanProblem.IK_FAILURE, PlanProblem.NEAR_SINGULAR)


@dataclass(frozen=True)
class Modification:
    """One change the module made to a stride's nominal plan.

    Attributes:
        stride: the stride's index in the trial (set by the trial; -1 in a lone plan).
        limb: the limb whose key-stage failure triggered it.
        trigger: the :class:`PlanProblem` value that triggered it (``ik_failure`` or
            ``near_singular``; any kind with ``repair_triggers = "any"``).
        from_anchor / to_anchor: anchor ids of a target change (None for an order change).
        from_order / to_order: swing orders of an order change (None for a target change).
    """

    stride: int
    limb: str | None
    trigger: str
    from_anchor: int | None = None
    to_anchor: int | None = None
    from_order: str | None = None
    to_order: str | None = None

    def at_stride(self, stride: int) -> Modification:
        """The same modification, numbered with its stride."""
        return Modification(**{**asdict(self), "stride": stride})

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def alternative_anchors(
    course: Course,
    robot: RobotSpec,
    limb: str,
    current: Anchor,
    nominal: Anchor,
    goal_x: float,
    radius_m: float,
    held: set[int],
) -> list[Anchor]:
    """Nearby reachable-candidate anchors for ``limb``, nearest to its goal point first.

    Args:
        course: the course.
        robot: the robot (the limb's side).
        limb: the limb's name.
        current: the anchor it holds now.
        nominal: its nominal target (excluded).
        goal_x: the nominal target point along the course, current x + stride length [m].
        radius_m: ``GaitParams.repair_radius_m``: how far from the goal point an
            alternative may lie along the course [m].
        held: ids of anchors other limbs hold (never a target).
    """
    side = robot.limb(limb).side
    out = [
        a
        for a in course.side(side)
        if a.pair > current.pair
        and a.id != nominal.id
        and a.id not in held
        and abs(float(a.position[0]) - goal_x) <= radius_m
    ]
    return sorted(out, key=lambda a: (abs(float(a.position[0]) - goal_x), a.pair))


def order_name(order: tuple[str, ...] | list[str]) -> str:
    """``LF-RF-LH-RH``."""
    return "-".join(order)

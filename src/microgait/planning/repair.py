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

import dataclasses
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from enum import Enum
from typing import TYPE_CHECKING, Any, NamedTuple

from microgait.errors import MicrogaitError
from microgait.outcome import FailureReason

if TYPE_CHECKING:
    from microgait.courses.anchors import Anchor, Course
    from microgait.planning.stance import StridePlan
    from microgait.robots.spec import RobotSpec

#: One target anchor per limb.
Targets = dict[str, "Anchor"]
#: A swing order: limb names in swing order.
Order = tuple[str, ...]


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


class PlanIssue(NamedTuple):
    """Why one candidate plan failed: the problem, the limb it concerns, a sentence."""

    kind: PlanProblem
    limb: str
    text: str


class PlanningFailure(MicrogaitError):
    """No feasible stride plan: ``reason`` is ``planning``, ``self_collision`` (predicted
    self-collision was the only problem) or ``timeout`` (the deadline passed)."""

    def __init__(self, reason: FailureReason, detail: str) -> None:
        self.reason = FailureReason(reason)
        self.detail = detail
        super().__init__(f"{self.reason.value}: {detail}")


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


def try_orders(
    orders: Sequence[Order],
    plan_order: Callable[[Order], StridePlan | PlanIssue],
    modifications: list[Modification],
    before_each: Callable[[], None] = lambda: None,
) -> StridePlan | list[PlanIssue]:
    """The module's swing-order step: the first order (by rank) whose plan is feasible.

    Args:
        orders: the candidate orders, best first (one for a fixed-order condition).
        plan_order: the plan of one order, or its first problem.
        modifications: the target changes that led to this target set.
        before_each: called before each order (the planner's deadline check).

    Returns:
        The plan, carrying ``modifications`` plus the order change when it is not the
        first order, or the problems of every order tried.
    """
    problems: list[PlanIssue] = []
    for order in orders:
        before_each()
        outcome = plan_order(order)
        if isinstance(outcome, PlanIssue):
            problems.append(outcome._replace(text=f"order {order_name(order)}: {outcome.text}"))
            continue
        changes = list(modifications)
        if order != orders[0]:
            first = problems[0]
            changes.append(
                Modification(
                    -1,
                    first.limb,
                    first.kind.value,
                    from_order=order_name(orders[0]),
                    to_order=order_name(order),
                )
            )
        return dataclasses.replace(outcome, modifications=changes)
    return problems


def modify_plan(
    nominal: Targets,
    plan_targets: Callable[[Targets, list[Modification]], StridePlan | list[PlanIssue]],
    alternatives: Callable[[str, Targets], list[Anchor]],
    valid: Callable[[Targets], bool],
    any_trigger: bool = False,
) -> StridePlan:
    """The plan modification module: search target sets until one has a feasible plan.

    Breadth first from the nominal targets: a target set whose plans fail with a
    key-stage problem of a limb (any problem with ``any_trigger``) queues the sets that
    replace that limb's target by each of its ``alternatives``, nearest first; each set
    is tried once.

    Args:
        nominal: the nominal targets.
        plan_targets: the plan of one target set (over its candidate orders, e.g. with
            :func:`try_orders`), or its problems.
        alternatives: the candidate anchors of a limb given the current target set
            (:func:`alternative_anchors`).
        valid: whether a target set is a valid assignment (limbs of one side keep their
            order and do not share an anchor).
        any_trigger: every problem triggers target refinement (``repair_triggers="any"``).

    Returns:
        The feasible plan, with its ``modifications`` and the unmodified plan's
        ``nominal_failure``.

    Raises:
        PlanningFailure: every candidate failed (``self_collision`` when predicted
            self-collision was the only problem, else ``planning``).
    """
    queue: list[tuple[Targets, list[Modification]]] = [(nominal, [])]
    seen = {_target_key(nominal)}
    problems: list[PlanIssue] = []
    nominal_failure: str | None = None
    while queue:
        targets, mods = queue.pop(0)
        if not valid(targets):
            ids = ", ".join(f"{n} {a.id}" for n, a in targets.items())
            problems.append(
                PlanIssue(
                    PlanProblem.ASSIGNMENT,
                    "",
                    f"targets ({ids}): limbs of one side would share an anchor or swap "
                    "their front-to-back order",
                )
            )
            continue
        result = plan_targets(targets, mods)
        if not isinstance(result, list):
            return dataclasses.replace(result, nominal_failure=nominal_failure)
        if nominal_failure is None and problems == []:
            first = result[0]
            nominal_failure = f"{first.kind.value}: {first.text}"
        problems += result
        for issue in result:
            if not (issue.kind.triggers_modification or any_trigger):
                continue
            for anchor in alternatives(issue.limb, targets):
                changed = {**targets, issue.limb: anchor}
                key = _target_key(changed)
                if key in seen:
                    continue
                seen.add(key)
                mod = Modification(
                    -1, issue.limb, issue.kind.value, targets[issue.limb].id, anchor.id
                )
                queue.append((changed, [*mods, mod]))
    kinds = Counter(issue.kind.value for issue in problems)
    only_collisions = bool(kinds) and set(kinds) == {PlanProblem.SELF_COLLISION.value}
    reason = FailureReason.SELF_COLLISION if only_collisions else FailureReason.PLANNING
    texts = "; ".join(issue.text for issue in problems[:3]) or "no candidate plan"
    raise PlanningFailure(
        reason,
        f"no feasible stride after {len(seen)} target set(s) "
        f"({', '.join(f'{k} {v}' for k, v in kinds.items())}): {texts}",
    )


def _target_key(targets: Targets) -> tuple[tuple[str, int], ...]:
    return tuple(sorted((name, anchor.id) for name, anchor in targets.items()))

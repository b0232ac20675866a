"""High-level target selection: the next anchor of every limb.

The paper's rule (methods.tex, "for each stride, the planner selects an initial subset of
candidate contact anchors based on the prescribed stride length"): a limb's target is the
anchor on its side, ahead of its current one and not held by another limb, nearest to its
current anchor's x plus the stride length.

The paper plans quadrupeds, one limb a side per end. With more than two limbs a side the
per-limb rule packs neighbouring limbs onto neighbouring rails: with a stride of two rail
pairs a limb may not take the rail its neighbour ahead holds, so it takes the one behind,
and a hexapod side settles on rails 3 and 1 pairs apart, its front and middle limbs on
adjacent rails for the rest of the course. For such sides the limbs choose their targets
jointly (:func:`side_targets`): the same nearest-to-goal criterion summed over the side,
subject to neighbouring limbs keeping at least :data:`MIN_NEIGHBOUR_PAIR_GAP` pairs apart,
as their mounts do; only when no such choice exists among each limb's nearest candidates
does the per-limb rule stand. Sides of one or two limbs (the paper's quadrupeds) keep the
per-limb rule unchanged.
"""

from __future__ import annotations

import itertools
from typing import TYPE_CHECKING

from microgait.outcome import FailureReason
from microgait.planning.repair import PlanningFailure

if TYPE_CHECKING:
    from microgait.courses.anchors import Anchor, Course
    from microgait.planning.stance import LimbContact
    from microgait.robots.spec import LimbSpec, RobotSpec

#: Fewest rail pairs between the targets of two neighbouring limbs of one side, for sides
#: of more than two limbs: neighbouring limbs do not take adjacent rails where the side has
#: another choice (their mounts are farther apart than one rail spacing, and limbs reaching
#: for adjacent rails meet). With a stride of two pairs a gap of two does not last (the
#: rear limb's goal is the rail its neighbour ahead holds, so it takes the one before or
#: after), so such a side settles three pairs apart.
MIN_NEIGHBOUR_PAIR_GAP = 2
#: Candidates per limb (nearest to its goal first) in the joint choice of a side.
JOINT_CANDIDATES = 4
#: Sides with more limbs than this choose their targets jointly.
_PER_LIMB_RULE_MAX_LIMBS = 2


def select_targets(
    course: Course, robot: RobotSpec, contacts: dict[str, LimbContact], stride_length_m: float
) -> dict[str, Anchor]:
    """Nominal next anchor of every limb: on its side, ahead of its current anchor and not
    held by another limb, the one nearest to the current anchor's x plus the stride length;
    a side of more than two limbs chooses jointly (:func:`side_targets`)."""
    targets = {}
    held = {c.anchor.id for c in contacts.values()}
    for limb in robot.limbs:
        ahead = _ahead(course, limb, contacts, held)
        goal_x = contacts[limb.name].anchor.position[0] + stride_length_m
        targets[limb.name] = min(ahead, key=lambda a: abs(a.position[0] - goal_x))
    for side in ("left", "right"):
        limbs = side_limbs(robot, side)
        if len(limbs) > _PER_LIMB_RULE_MAX_LIMBS:
            joint = side_targets(course, limbs, contacts, held, stride_length_m)
            if joint is not None:
                targets.update(joint)
    return targets


def side_limbs(robot: RobotSpec, side: str) -> list[LimbSpec]:
    """The limbs of one side, hindmost first (by mount x)."""
    return sorted((l for l in robot.limbs if l.side == side), key=lambda l: l.mount_position_m[0])


def side_targets(
    course: Course,
    limbs: list[LimbSpec],
    contacts: dict[str, LimbContact],
    held: set[int],
    stride_length_m: float,
) -> dict[str, Anchor] | None:
    """The joint choice of one side's targets, or None when there is none.

    Among each limb's :data:`JOINT_CANDIDATES` nearest candidates of the per-limb rule
    (ahead, not held), the assignment with pairs increasing from hind to front by at least
    :data:`MIN_NEIGHBOUR_PAIR_GAP` whose summed distance from the limbs' goal points (current
    x plus the stride length) is least; ties go to the first in candidate order.

    Args:
        course: the course.
        limbs: the side's limbs, hindmost first (:func:`side_limbs`).
        contacts: every limb's current grasp.
        held: ids of the anchors held now.
        stride_length_m: the prescribed stride length [m].
    """
    options = []
    for limb in limbs:
        goal_x = float(contacts[limb.name].anchor.position[0]) + stride_length_m
        ahead = sorted(
            _ahead(course, limb, contacts, held), key=lambda a: abs(float(a.position[0]) - goal_x)
        )
        options.append([(a, abs(float(a.position[0]) - goal_x)) for a in ahead[:JOINT_CANDIDATES]])
    best: tuple[Anchor, ...] | None = None
    best_cost = float("inf")
    for choice in itertools.product(*options):
        pairs = [a.pair for a, _ in choice]
        if any(b - a < MIN_NEIGHBOUR_PAIR_GAP for a, b in zip(pairs, pairs[1:])):
            continue
        cost = sum(d for _, d in choice)
        if cost < best_cost:
            best, best_cost = tuple(a for a, _ in choice), cost
    if best is None:
        return None
    return {limb.name: anchor for limb, anchor in zip(limbs, best)}


def valid_assignment(robot: RobotSpec, targets: dict[str, Anchor]) -> bool:
    """Limbs on one side keep their front-to-back order and never share an anchor."""
    for side in ("left", "right"):
        pairs = [targets[l.name].pair for l in side_limbs(robot, side)]
        if any(b <= a for a, b in zip(pairs, pairs[1:])):
            return False
    return True


def _ahead(
    course: Course, limb: LimbSpec, contacts: dict[str, LimbContact], held: set[int]
) -> list[Anchor]:
    """The limb's candidate targets: on its side, ahead of its current anchor, not held."""
    current = contacts[limb.name].anchor
    # an anchor another limb is holding is not a suitable target
    ahead = [a for a in course.side(limb.side) if a.pair > current.pair and a.id not in held]
    if not ahead:
        raise PlanningFailure(
            FailureReason.PLANNING, f"limb {limb.name}: no anchor ahead (end of course)"
        )
    return ahead

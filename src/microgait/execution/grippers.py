"""The grippers' event machine: when each gripper releases, swings freely and re-grasps.

Each limb's swing (:mod:`microgait.planning.swing`) has five stages; the executor acts on
four instants of it, the :class:`GripperEvent` values, and each limb's gripper moves
through the :class:`GripperState` values in a fixed cycle::

    HOLDING --RELEASE--> RELEASING --FREE--> SWINGING --GRASP--> GRASPING --GRASP_DONE--> HOLDING
            (σ1 starts)            (σ2 starts)          (σ5 starts)          (σ5 ends)

``RELEASE`` switches the adhesion off (the limb no longer counts as a stance limb),
``FREE`` marks it as swinging freely (the swing-induced wrench metric counts it),
``GRASP`` switches the adhesion on, and ``GRASP_DONE`` checks the touch sensor: a gripper
that does not touch its anchor has missed its re-grasp.
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import IntEnum
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from microgait.planning.swing import GRASP, RELEASE, RETREAT

if TYPE_CHECKING:
    from microgait.planning.stride import StridePlan


class GripperEvent(IntEnum):
    """An instant of a limb's swing the executor acts on (in the order they happen)."""

    RELEASE = 0  # adhesion off at the start of σ1
    FREE = 1  # the gripper has left the rail: σ2 starts
    GRASP = 2  # adhesion on at the start of σ5
    GRASP_DONE = 3  # the end of σ5: the gripper must touch its new anchor


class GripperState(IntEnum):
    """Where a limb's gripper is in its cycle."""

    HOLDING = 0
    RELEASING = 1
    SWINGING = 2
    GRASPING = 3


#: The state each event leads to, and the state it must come from.
TRANSITIONS: dict[GripperEvent, tuple[GripperState, GripperState]] = {
    GripperEvent.RELEASE: (GripperState.HOLDING, GripperState.RELEASING),
    GripperEvent.FREE: (GripperState.RELEASING, GripperState.SWINGING),
    GripperEvent.GRASP: (GripperState.SWINGING, GripperState.GRASPING),
    GripperEvent.GRASP_DONE: (GripperState.GRASPING, GripperState.HOLDING),
}

#: The swing-stage boundary (index into ``SwingPlan.stage_times``) of each event.
_STAGE_BOUNDARY = {
    GripperEvent.RELEASE: RELEASE - 1,
    GripperEvent.FREE: RETREAT - 1,
    GripperEvent.GRASP: GRASP - 1,
    GripperEvent.GRASP_DONE: GRASP,
}


class Event(NamedTuple):
    """One gripper event of a stride: at ``step`` (of the stride), ``kind``, for ``limb``
    (index in spec order). Events sort by step, then kind, then limb."""

    step: int
    kind: GripperEvent
    limb: int


def stride_events(
    plan: StridePlan, limb_names: Sequence[str], dt: float, n_steps: int
) -> list[Event]:
    """The gripper events of a stride, in execution order.

    Args:
        plan: the stride's plan (swing windows and stage times).
        limb_names: the robot's limbs in spec order.
        dt: the simulation step [s].
        n_steps: the stride's step count (``GRASP_DONE`` falls on its last step at most).
    """
    events: list[Event] = []
    for k, name in enumerate(limb_names):
        stage_times = plan.schedule.swing_window(name)[0] + plan.swings[name].stage_times
        for kind, boundary in _STAGE_BOUNDARY.items():
            step = int(round(stage_times[boundary] / dt))
            if kind is GripperEvent.GRASP_DONE:
                step = min(step, n_steps - 1)
            events.append(Event(step, kind, k))
    return sorted(events)


class GripperCycle:
    """Every limb's :class:`GripperState`, with the two masks the executor reads.

    Attributes:
        states: per limb, its state.
        stance: (n_limbs,) bool, which limbs are holding (``HOLDING``): the stance limbs
            the grasp monitor and the wrench set count.
        free: (n_limbs,) bool, which limbs swing freely (``SWINGING``).
    """

    def __init__(self, n_limbs: int) -> None:
        self.states = [GripperState.HOLDING] * n_limbs
        self.stance = np.ones(n_limbs, dtype=bool)
        self.free = np.zeros(n_limbs, dtype=bool)

    def apply(self, kind: GripperEvent, limb: int) -> None:
        """Move ``limb`` through ``kind``.

        Raises:
            RuntimeError: the event does not follow from the limb's state (a planner bug:
                the events of a stride always come in cycle order).
        """
        before, after = TRANSITIONS[kind]
        if self.states[limb] is not before:
            raise RuntimeError(
                f"gripper {limb}: event {kind.name} in state {self.states[limb].name}"
            )
        self.states[limb] = after
        self.stance[limb] = after is GripperState.HOLDING
        self.free[limb] = after is GripperState.SWINGING

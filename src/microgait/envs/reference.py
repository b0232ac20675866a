"""The planner's targets as a reference for HandrailCrawl's residual actions.

Stride after stride, the trial's planner plans from the previous stride's *planned* end
(its base goal, its target anchors at their planned grasp poses, its last joint
targets): the reference is open loop, a function of the course alone, and the same in
every episode on it. Per 1 kHz step it gives the joint targets with their first two
derivatives (the trial's clamped cubic spline of the planning-rate samples) and each
gripper's planned adhesion (off from its release at the start of sigma_1, on again from
the start of sigma_5; :func:`microgait.execution.grippers.stride_events`). The trial's
executor adds two corrections to such a plan from the measured base (swing feedback and
rebase, :mod:`microgait.execution.feedback`); the reference does not: that is the
residual's job.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from microgait.execution.grippers import GripperEvent, stride_events
from microgait.planning.stride import LimbContact, StanceState, StridePlan, StridePlanner


class PlannedStride:
    """One planned stride sampled at the simulation step.

    Attributes:
        plan: the planner's stride.
        q, qd, qdd: (n_steps, n_joints) joint targets [rad] and derivatives.
        adhesion: (n_steps, n_limbs) planned adhesion command [0 or 1].
        end: the planned stance at the stride's end (where the next one starts).
    """

    def __init__(
        self, plan: StridePlan, limb_names: tuple[str, ...] | list[str], dt: float
    ) -> None:
        n_steps = int(round(plan.duration_s / dt)) + 1
        t = np.arange(n_steps) * dt
        spline = CubicSpline(plan.times, plan.q, axis=0, bc_type="clamped")
        self.plan = plan
        self.q, self.qd, self.qdd = spline(t), spline(t, 1), spline(t, 2)
        self.adhesion = np.ones((n_steps, len(limb_names)))
        for event in stride_events(plan, list(limb_names), dt, n_steps):
            if event.kind is GripperEvent.RELEASE:
                self.adhesion[event.step :, event.limb] = 0.0
            elif event.kind is GripperEvent.GRASP:
                self.adhesion[event.step :, event.limb] = 1.0
        base_end = plan.base.sample(np.array([plan.duration_s]))
        contacts = {}
        for name in limb_names:
            swing = plan.swings[name]
            end = swing.sample(np.array([swing.swing_duration_s]))
            contacts[name] = LimbContact(plan.targets[name], end.positions[0], end.rotations[0])
        self.end = StanceState(
            base_end.positions[0], base_end.rotations[0], contacts, self.q[-1].copy()
        )

    def __len__(self) -> int:
        return len(self.q)


class PlannedReference:
    """The reference of one course, read as consecutive windows of steps.

    Args:
        planner: the trial's planner.
        start: the trial's start stance.
        dt: the simulation step [s].
        strides: strides planned before (of the same course and planner, e.g. from an
            earlier episode); the list grows as the reference plans more.

    Raises (from :meth:`window`):
        PlanningFailure: the planner found no next stride.
    """

    def __init__(
        self,
        planner: StridePlanner,
        start: StanceState,
        dt: float,
        strides: list[PlannedStride] | None = None,
    ) -> None:
        self.planner = planner
        self.start = start
        self.dt = dt
        self.strides = strides if strides is not None else []
        self.stride = 0  # index of the stride being read
        self.cursor = 0  # its next step

    def _current(self) -> PlannedStride:
        while self.stride >= len(self.strides):
            stance = self.strides[-1].end if self.strides else self.start
            plan = self.planner.plan(stance)
            self.strides.append(PlannedStride(plan, self.planner.limb_names, self.dt))
        return self.strides[self.stride]

    def window(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The next ``n`` steps: q, qd, qdd (n, n_joints) and adhesion (n, n_limbs)."""
        parts = []
        left = n
        while left > 0:
            stride = self._current()
            take = min(left, len(stride) - self.cursor)
            sl = slice(self.cursor, self.cursor + take)
            parts.append((stride.q[sl], stride.qd[sl], stride.qdd[sl], stride.adhesion[sl]))
            self.cursor += take
            left -= take
            if self.cursor >= len(stride):
                self.stride, self.cursor = self.stride + 1, 0
        if len(parts) == 1:
            return parts[0]
        return tuple(np.concatenate(p) for p in zip(*parts))  # type: ignore[return-value]

    def peek(self) -> tuple[np.ndarray, np.ndarray]:
        """The joint targets (n_joints,) and adhesion (n_limbs,) of the next step."""
        stride = self._current()
        return stride.q[self.cursor], stride.adhesion[self.cursor]

    @property
    def strides_done(self) -> int:
        """Strides of the reference read to their end."""
        return self.stride

"""The executor's two corrections for the unactuated base: swing feedback and rebase.

The base is not actuated: while few limbs hold it (two-contact phases have no moment
capacity about their contact line) its pose drifts from the plan, by centimetres in long
two-contact phases. Two corrections keep the limbs on task:

* :class:`SwingFeedback`: the swinging limbs re-solve their IK against the measured base
  pose (the relative anchor pose a perception module would provide) and a low-passed
  correction is added to their planned joint targets;
* :func:`rebase`: after each re-grasp the stance limbs' remaining targets are re-solved
  from the measured base pose, blending back to the plan.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation

from microgait.execution.feedback_kernels import correct, limb_feedback, limb_target
from microgait.execution.grippers import Event, GripperEvent
from microgait.execution.joint_targets import write_blended
from microgait.kinematics.ik import LimbIK
from microgait.planning.swing import APPROACH

if TYPE_CHECKING:
    from microgait.kinematics import LimbSolver
    from microgait.planning.stride import LimbContact, StridePlan

#: Rate of the swing limbs' world-frame feedback in the transit [steps].
SWING_FEEDBACK_EVERY = 50
#: Rate of that feedback in the normal approach and the grasp stage [steps].
SWING_FEEDBACK_FINE = 10
#: Duration over which a re-solved stance target blends in after a re-grasp [s].
REGRASP_BLEND_S = 0.2
#: Shortest time over which a measured base offset is blended back to the plan [s].
REBASE_MIN_S = 0.5


def _joint_columns(iks: dict[str, LimbSolver], limb_names: Sequence[str]) -> list[slice]:
    """Per limb (in ``limb_names`` order), its columns of a whole-body joint vector."""
    out, start = [], 0
    for name in limb_names:
        count = iks[name].kin.n_joints
        out.append(slice(start, start + count))
        start += count
    return out


def _closed_form_inputs(ik: LimbSolver) -> tuple[np.ndarray, np.ndarray] | None:
    """The closed-form IK's constants and wrist indices for the compiled feedback, or
    None for another solver."""
    if isinstance(ik, LimbIK):
        return ik.constants, ik.wrist_axes
    return None


def _quintic_fade(x: np.ndarray) -> np.ndarray:
    """1 at x = 0 to 0 at x = 1 with zero slope and curvature at both ends."""
    out: np.ndarray = 1.0 - (10 * x**3 - 15 * x**4 + 6 * x**5)
    return out


class SwingFeedback:
    """Track the planned world-frame gripper paths of the swinging limbs.

    Every ``SWING_FEEDBACK_EVERY`` steps in the transit (at gain ``SWING_FEEDBACK_GAIN``)
    and every ``SWING_FEEDBACK_FINE`` steps at full gain in the approach and the grasp, a
    swinging limb re-solves its IK for its planned gripper pose against the measured base
    pose; the low-passed difference to its planned joints is ``correction``, which the
    1 kHz loop adds to the joint command. During the grasp stage a gripper that does not
    touch yet keeps moving along the contact normal into the rail (a guarded approach, up
    to ``GRASP_SEARCH_M``). The arithmetic is compiled
    (:mod:`~microgait.execution.feedback_kernels`, which holds those two constants).

    Args:
        limb_names: the robot's limbs in spec order.
        iks: per limb, its IK solver.
        dt: the simulation step [s].
        correction: (n_joints,) the joint-command correction [rad], updated in place
            (the compiled loop holds a view of it).
    """

    def __init__(
        self,
        limb_names: Sequence[str],
        iks: dict[str, LimbSolver],
        dt: float,
        correction: np.ndarray,
    ) -> None:
        self.limb_names = limb_names
        self.iks = iks
        self.dt = dt
        self.correction = correction
        #: per limb, its columns of a whole-body joint vector
        self.columns = _joint_columns(iks, limb_names)
        self._samples: dict[int, tuple[np.ndarray, ...]] = {}
        #: per limb, the closed-form IK's kernel inputs (constants, wrist), or None for
        #: another solver (it solves in Python between the feedback's kernels)
        self._closed_form = [_closed_form_inputs(iks[name]) for name in limb_names]
        self._col0 = np.array([cols.start for cols in self.columns], dtype=np.int64)
        #: every limb's closed-form constants and wrist indices stacked (the compiled
        #: loop's feedback), None where a limb has another solver
        self._kernel_ik: tuple[np.ndarray, np.ndarray] | None = None
        if all(inputs is not None for inputs in self._closed_form):
            self._kernel_ik = (
                np.array([c[0] for c in self._closed_form if c is not None]),
                np.array([c[1] for c in self._closed_form if c is not None], dtype=np.int64),
            )
        self._plan: StridePlan | None = None
        self._stride: tuple[np.ndarray, ...] = ()

    def schedule(self, plan: StridePlan, n_steps: int, events: list[Event]) -> dict[int, list[int]]:
        """Prepare a stride: when each swinging limb's feedback runs, and its planned pose.

        A limb is in swing from its release event to its grasp-done event. The planned
        swing time, stage, gripper position and rotation at every ``SWING_FEEDBACK_FINE``-th
        step are sampled once per stride, in one vectorized call per limb.

        Returns:
            per feedback step, the limbs whose feedback runs then.
        """
        steps = np.arange(0, n_steps, SWING_FEEDBACK_FINE)
        window = {(e.kind, e.limb): e.step for e in events}
        self._plan = plan
        n_limbs, n_samples = len(self.limb_names), len(steps)
        times, stages = np.zeros((n_limbs, n_samples)), np.zeros((n_limbs, n_samples), np.int64)
        positions, rotations = (
            np.zeros((n_limbs, n_samples, 3)),
            np.zeros((n_limbs, n_samples, 3, 3)),
        )
        windows, due = np.zeros((n_limbs, 2)), np.zeros((n_samples, n_limbs), dtype=bool)
        self._samples = {}
        calls: dict[int, list[int]] = {}
        for k, name in enumerate(self.limb_names):
            swing = plan.swings.get(name)
            if swing is None or (GripperEvent.RELEASE, k) not in window:
                continue
            times[k] = steps * self.dt - plan.schedule.swing_window(name)[0]
            stages[k] = swing.stage_at(times[k])
            sample = swing.sample(times[k])
            positions[k], rotations[k] = sample.positions, sample.rotations
            windows[k] = swing.stage_times[4], swing.stage_times[5]
            self._samples[k] = (times[k], stages[k], positions[k], rotations[k], windows[k])
            in_swing = (steps >= window[(GripperEvent.RELEASE, k)]) & (
                steps < window[(GripperEvent.GRASP_DONE, k)]
            )
            due[:, k] = in_swing & ((stages[k] >= APPROACH) | (steps % SWING_FEEDBACK_EVERY == 0))
            for step in steps[due[:, k]]:
                calls.setdefault(int(step), []).append(k)
        self._stride = (due, times, stages, positions, rotations, windows)
        return calls

    def loop_inputs(
        self, base_position: np.ndarray, base_rotation: np.ndarray, touch_adr: np.ndarray
    ) -> tuple[Any, ...] | None:
        """What the compiled 1 kHz loop needs to run this stride's feedback itself (see
        :func:`~microgait.execution._jit_loop.step_loop`), reading the base pose from the
        live views ``base_position`` (3,) and ``base_rotation`` (9,) and the touch flags
        from the sensors at ``touch_adr``; None where a limb's IK is not the closed form
        (its feedback solves in Python, at the loop's hand-backs)."""
        if self._kernel_ik is None:
            return None
        return (
            SWING_FEEDBACK_FINE,
            *self._stride,
            self._col0,
            *self._kernel_ik,
            np.asarray(touch_adr, dtype=np.int64),
            base_position,
            base_rotation,
        )

    def update(
        self,
        q_des: np.ndarray,
        s: int,
        limbs: list[int],
        base_position: np.ndarray,
        base_rotation: np.ndarray,
        touching: np.ndarray,
    ) -> None:
        """Run the feedback of ``limbs`` at stride step ``s`` (a step :meth:`schedule`
        returned) from the measured base pose (world) and the grippers' touch flags."""
        assert self._plan is not None, "schedule() prepares the stride"
        i = s // SWING_FEEDBACK_FINE
        correction = self.correction
        for k in limbs:
            samples = self._samples[k]
            col0 = self.columns[k].start
            touched = bool(touching[k])
            closed_form = self._closed_form[k]
            if closed_form is not None:
                limb_feedback(
                    i, s, col0, q_des, correction, base_position, base_rotation, touched,
                    *samples, *closed_form,
                )  # type: ignore[call-arg]  # fmt: skip
                continue
            name = self.limb_names[k]
            n_cols = self.columns[k].stop - col0
            position, rotation, q_ref, gain = limb_target(
                i, s, col0, n_cols, q_des, correction, base_position, base_rotation, touched,
                *samples,
            )  # fmt: skip
            q = self.iks[name].solve_one(position, rotation, q_ref)
            if q is not None:
                correct(np.asarray(q, dtype=float), s, col0, q_des, correction, gain)

    def bake_in(self, q_des: np.ndarray, s: int, limb: int) -> None:
        """A limb that re-grasped keeps its correction in its targets from step ``s`` on."""
        cols = self.columns[limb]
        q_des[s:, cols] += self.correction[cols]
        self.correction[cols] = 0.0


def rebase(
    plan: StridePlan,
    limb_names: Sequence[str],
    iks: dict[str, LimbSolver],
    contacts: dict[str, LimbContact],
    stance: np.ndarray,
    base_position: np.ndarray,
    base_rotation: np.ndarray,
    q_des: np.ndarray,
    qd_des: np.ndarray,
    qdd_des: np.ndarray,
    s: int,
    dt: float,
) -> None:
    """Re-solve every stance limb's remaining targets after a re-grasp, in place.

    The rest of the stride's base trajectory starts from the measured base pose and blends
    back to the planned one (quintic weight, over at least ``REBASE_MIN_S``): by the end
    of the stride for limbs that do not swing again in it, by their swing start for limbs
    that do (their plan from their swing on is kept). Every stance limb is re-solved
    against that base path and its measured gripper pose, and the new targets blend in
    over ``REGRASP_BLEND_S``, so nothing jumps and the limbs stop fighting each other over
    a base pose they cannot reach. The re-solved targets are C1 at both ends: they leave
    the re-grasp with the planned joint speed and join the plan at a later limb's swing
    start with its target and speed (the stride end is at rest). A limb whose re-solve
    fails keeps its planned targets (the grasp monitor watches its grasp).

    Args:
        plan: the stride's plan.
        limb_names: the robot's limbs in spec order.
        iks: per limb, its IK solver.
        contacts: per limb, its grasp as measured.
        stance: (n_limbs,) bool, the limbs holding now.
        base_position, base_rotation: the measured base pose (world).
        q_des, qd_des, qdd_des: (n_steps, n_joints) the stride's joint targets and
            their derivatives, rewritten from step ``s`` on.
        s: the step of the re-grasp.
        dt: the simulation step [s].
    """
    n_steps = len(q_des)
    if s >= n_steps - 2:
        return
    t = np.arange(s, n_steps) * dt
    grid = np.unique(np.concatenate([[t[0]], plan.times[plan.times > t[0]], [t[-1]]]))
    if len(grid) < 3:
        return
    planned = plan.base.sample(grid[:1])
    p_err = base_position - planned.positions[0]
    rot_err = Rotation.from_matrix(base_rotation @ planned.rotations[0].T).as_rotvec()
    xb = np.clip((t - t[0]) / REGRASP_BLEND_S, 0.0, 1.0)
    wb = _quintic_fade(xb)
    wbd = -(30 * xb**2 - 60 * xb**3 + 30 * xb**4) / REGRASP_BLEND_S
    wbdd = -(60 * xb - 180 * xb**2 + 120 * xb**3) / REGRASP_BLEND_S**2
    columns = _joint_columns(iks, limb_names)
    # limbs that swing later keep their plan from their swing on: the offset fades out
    # by their swing start; the others follow it to the stride end. Limbs with the same
    # horizon share its base path and one spline fit (scipy fits columns independently:
    # the same bits as one fit per limb)
    groups: dict[float, list[int]] = {}
    for k, name in enumerate(limb_names):
        if stance[k]:
            swing_start = plan.schedule.swing_window(name)[0]
            groups.setdefault(swing_start if swing_start > grid[0] else grid[-1], []).append(k)
    for horizon, limbs in groups.items():
        n_h = int(np.searchsorted(t, horizon, side="right"))
        if n_h < 2:
            continue
        # the knots: the planning samples before the horizon's last step, and that step
        t_h = t[n_h - 1]
        g = np.concatenate([grid[grid < t_h], [t_h]])
        if len(g) < 3:
            continue
        span = max(g[-1] - g[0], REBASE_MIN_S)
        w = _quintic_fade(np.clip((g - g[0]) / span, 0.0, 1.0))
        planned_g = plan.base.sample(g)
        p_b = planned_g.positions + w[:, None] * p_err
        R_b = Rotation.from_rotvec(w[:, None] * rot_err).as_matrix() @ planned_g.rotations
        last = s + n_h - 1
        solved = []  # (columns, knots' targets, start and end joint speeds)
        for k in limbs:
            name, cols = limb_names[k], columns[k]
            contact = contacts[name]
            P = np.einsum("nji,nj->ni", R_b, contact.position - p_b)
            R = np.einsum("nji,jk->nik", R_b, contact.rotation)
            q_grid, ok, _ = iks[name].solve_many(P, R, q_des[s, cols])
            if not ok.all():
                continue
            end_velocity = np.zeros(cols.stop - cols.start)
            if horizon < grid[-1]:  # join the plan at the swing start: same target and speed
                q_grid[-1] = q_des[last, cols]
                end_velocity = qd_des[last, cols]
            solved.append((cols, q_grid, qd_des[s, cols].copy(), end_velocity))
        if not solved:
            continue
        # C1 at both ends: the re-grasp's planned joint speed, and the plan's (or rest)
        spline = CubicSpline(
            g,
            np.hstack([q for _, q, _, _ in solved]),
            axis=0,
            bc_type=(
                (1, np.concatenate([v0 for _, _, v0, _ in solved])),
                (1, np.concatenate([v1 for _, _, _, v1 in solved])),
            ),
        )
        first = 0
        for cols, *_ in solved:
            width = cols.stop - cols.start
            write_blended(
                spline,
                s,
                dt,
                (q_des, qd_des, qdd_des),
                n_h,
                cols,
                (wb, wbd, wbdd),
                slice(first, first + width),
            )
            first += width

"""Low-level planning of one stride: whole-body IK at the key stages (reachability and
near-singularity, what the plan modification module checks) and at the planning rate
(continuity across samples, branch switches, joint speeds)."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from microgait.outcome import FailureReason
from microgait.planning.repair import PlanIssue, PlanningFailure, PlanProblem

if TYPE_CHECKING:
    from microgait.kinematics import LimbSolver
    from microgait.planning.base_trajectory import BaseTrajectory
    from microgait.planning.coordination import SwingSchedule
    from microgait.planning.gait import GaitParams
    from microgait.planning.stance import Poses, StanceState
    from microgait.planning.swing import SwingPlan
    from microgait.robots.spec import RobotSpec

#: Largest joint change between two planning samples before it counts as a branch switch [rad].
_MAX_BRANCH_JUMP_RAD = 0.5
#: Passes of the vectorized IK that use the previous sample as the branch reference.
_BRANCH_PASSES = 2
#: Most whole-body IK samples of one stride (memory stays bounded: a 0.6 m stride at the
#: slowest speeds lasts about a minute, 3000 samples at the default 50 Hz).
MAX_PLAN_SAMPLES = 20_000


class StrideMotion(NamedTuple):
    """The planned motion of one stride that the IK follows.

    Attributes:
        stance: where the stride starts (grasps, joint targets).
        schedule: the swing windows.
        base: the base trajectory.
        swings: per limb, its swing (time 0 = the swing's start).
        poses: per limb, its gripper's target position and rotation (world).
    """

    stance: StanceState
    schedule: SwingSchedule
    base: BaseTrajectory
    swings: dict[str, SwingPlan]
    poses: Poses


class StrideIK:
    """Whole-body IK of a stride's plan for one robot and gait.

    Args:
        robot: the robot.
        gait: the gait parameters (the planning rate, the singularity threshold, the
            approach preload).
        iks: per limb, its IK (:func:`microgait.kinematics.limb_ik`).
        check_deadline: raises ``PlanningFailure`` (``timeout``) once the planner's wall
            budget is spent; called before each limb's solve.
    """

    def __init__(
        self,
        robot: RobotSpec,
        gait: GaitParams,
        iks: dict[str, LimbSolver],
        check_deadline: Callable[[], None],
    ) -> None:
        self.robot = robot
        self.gait = gait
        self.iks = iks
        self.limb_names = robot.limb_names
        self.joint_slices = robot.joint_slices()
        self.velocity_limits = np.array(
            [j.velocity_limit_rad_s for l in robot.limbs for j in l.joints]
        )
        self._check_deadline = check_deadline

    def velocity_problem(self, times: np.ndarray, q: np.ndarray) -> PlanIssue | None:
        """The first planned joint speed beyond its limit (Table I), between planning
        samples; the plan is not retimed (the gait parameters fix its timing)."""
        if len(times) < 2:
            return None
        speed = np.abs(np.diff(q, axis=0)) / np.diff(times)[:, None]
        ratio = speed / self.velocity_limits
        i, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
        if ratio[i, j] <= 1.0:
            return None
        k, joint = self.robot.joint_owner(int(j))
        limb = self.limb_names[k]
        return PlanIssue(
            PlanProblem.VELOCITY_LIMIT,
            limb,
            f"limb {limb} joint {joint + 1} at {speed[i, j]:.3g} rad/s exceeds its velocity "
            f"limit {self.velocity_limits[j]:.3g} rad/s at t={times[i]:.2f} s",
        )

    # -- low level ---------------------------------------------------------------------
    def _limb_poses_world(
        self, name: str, times: np.ndarray, motion: StrideMotion
    ) -> tuple[np.ndarray, np.ndarray]:
        """Planned end-effector poses (n, 3), (n, 3, 3) of limb ``name`` at stride times."""
        start, end = motion.schedule.swing_window(name)
        n = len(times)
        c = motion.stance.contacts[name]
        p_t, R_t = motion.poses[name]
        positions = np.empty((n, 3))
        rotations = np.empty((n, 3, 3))
        before, after = times < start, times >= end
        during = ~before & ~after
        positions[before], rotations[before] = c.position, c.rotation
        positions[after], rotations[after] = p_t - R_t[:, 2] * self.gait.approach_preload_m, R_t
        if during.any():
            samples = motion.swings[name].sample(times[during] - start)
            positions[during], rotations[during] = samples.positions, samples.rotations
        return positions, rotations

    def _solve_all(
        self,
        times: np.ndarray,
        motion: StrideMotion,
        with_conditioning: bool,
        dense: bool = True,
    ) -> tuple[np.ndarray, tuple[int, str, str] | None, dict[str, np.ndarray | None]]:
        """Whole-body IK at many stride times.

        Returns:
            q (n, n_joints), the first failure (time index, limb, reason) or None, and
            per limb the inverse condition numbers (when requested).
        """
        samples = motion.base.sample(times)
        R_b, p_b = samples.rotations, samples.positions
        q = np.empty((len(times), self.robot.n_joints))
        failure = None
        conds = {}
        for k, name in enumerate(self.limb_names):
            self._check_deadline()  # a long stride at a high rate costs seconds per limb
            P, R = self._limb_poses_world(name, times, motion)
            P_base = np.einsum("nji,nj->ni", R_b, P - p_b)
            R_base = np.einsum("nji,njk->nik", R_b, R)
            ik = self.iks[name]
            cols = self.joint_slices[k]
            q0 = motion.stance.q[cols]
            # continuity: each sample's branch near its predecessor's solution
            qk, ok, cond = ik.solve_continuous(
                P_base, R_base, q0, _BRANCH_PASSES, with_conditioning
            )
            if not ok.all():
                i = int(np.flatnonzero(~ok)[0])
                if failure is None or i < failure[0]:
                    failure = (i, name, "unreachable or outside joint limits")
            q[:, cols] = qk
            conds[name] = cond
        if failure is None and dense:
            jumps = np.abs(np.diff(q, axis=0)).max(axis=1) if len(times) > 1 else np.zeros(0)
            if len(jumps) and jumps.max() > _MAX_BRANCH_JUMP_RAD:
                i = int(np.argmax(jumps)) + 1
                column = int(np.argmax(np.abs(q[i] - q[i - 1])))
                limb = self.limb_names[self.robot.joint_owner(column)[0]]
                failure = (i, limb, "IK branch switch")
        return q, failure, conds

    def key_stage_problem(self, motion: StrideMotion) -> PlanIssue | None:
        """Full-body IK at every swing-stage boundary; (kind, limb, text) on failure."""
        schedule, swings = motion.schedule, motion.swings
        times = np.array(
            sorted(
                {
                    float(schedule.swing_window(n)[0] + s)
                    for n in self.limb_names
                    for s in swings[n].stage_times
                }
            )
        )
        _, failure, conds = self._solve_all(times, motion, True, dense=False)
        if failure is not None:
            i, limb, why = failure
            return PlanIssue(
                PlanProblem.IK_FAILURE, limb, f"limb {limb} {why} at t={times[i]:.2f} s"
            )
        for name, cond in conds.items():
            assert cond is not None  # computed with the conditioning
            if np.any(cond < self.gait.singularity_threshold):
                i = int(np.argmin(cond))
                return PlanIssue(
                    PlanProblem.NEAR_SINGULAR,
                    name,
                    f"limb {name} near-singular at t={times[i]:.2f} s (key stage)",
                )
        return None

    def whole_body_ik(
        self, motion: StrideMotion
    ) -> tuple[np.ndarray, np.ndarray, PlanIssue | None]:
        """Whole-body IK at the planning rate over the whole stride: the joint targets, or
        the first sample out of reach or switching branch."""
        schedule = motion.schedule
        duration = schedule.stride_duration_s
        n = max(2, int(np.ceil(duration * self.gait.planning_rate_hz)) + 1)
        if n > MAX_PLAN_SAMPLES:
            raise PlanningFailure(
                FailureReason.PLANNING,
                f"a {duration:.1f} s stride at planning_rate_hz={self.gait.planning_rate_hz:g} "
                f"needs {n} whole-body IK samples (at most {MAX_PLAN_SAMPLES}): lower "
                "planning_rate_hz or raise the speeds",
            )
        times = np.linspace(0.0, duration, n)
        q, failure, _ = self._solve_all(times, motion, False)
        if failure is not None:
            i, limb, why = failure
            kind = (
                PlanProblem.BRANCH_SWITCH if why == "IK branch switch" else PlanProblem.IK_FAILURE
            )
            return (
                times,
                q,
                PlanIssue(
                    kind, limb, f"limb {limb} {why} at t={times[i]:.2f} s (between key stages)"
                ),
            )
        return times, q, None

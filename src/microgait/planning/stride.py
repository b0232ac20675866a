"""One stride, planned through the three layers and checked by the plan modification module.

High level: the next anchor of every limb (by the prescribed stride length) and the
target base pose. Mid level: the base trajectory, the swing trajectories, and the
interlimb schedule (swing order, overlap, durations). Low level: whole-body IK at the
planning rate. Before a stride is executed the plan modification module checks the
key stages (full-body IK at every swing-stage boundary: reachability and
near-singularity) and self-collision along the whole stride; on failure it tries the
next swing order (unless the condition fixes the order) and nearby anchors, until a
feasible plan is found or the candidates are exhausted.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from microgait.courses.anchors import Anchor, Course
from microgait.kinematics import limb_ik
from microgait.outcome import FailureReason
from microgait.planning.base_trajectory import BaseTrajectory, TrapezoidProfile
from microgait.planning.collision import SelfCollisionChecker, point_box_distances
from microgait.planning.coordination import (
    SwingSchedule,
    all_orders,
    build_schedule,
    canonical_order,
)
from microgait.planning.gait import GaitParams
from microgait.planning.order_score import OrderScorer
from microgait.planning.orders import canonical_candidates, ranked, search_orders
from microgait.planning.repair import (
    Modification,
    Order,
    PlanIssue,
    PlanningFailure,
    PlanProblem,
    Targets,
    alternative_anchors,
    modify_plan,
    try_orders,
)
from microgait.planning.stride_goal import base_pose_from_contacts, grasp_frame
from microgait.planning.swing import SwingPlan, plan_swing, swing_path_length, swing_path_points
from microgait.planning.targets import select_targets, valid_assignment
from microgait.robots.spec import RobotSpec


@dataclass(frozen=True)
class LimbContact:
    """A grasped anchor and the gripper's pose on it (world frame, as measured)."""

    anchor: Anchor
    position: np.ndarray
    rotation: np.ndarray


@dataclass(frozen=True)
class StanceState:
    """Where a stride starts: the planned base pose, the grasps and the joint targets."""

    base_position: np.ndarray
    base_rotation: np.ndarray
    contacts: dict[str, LimbContact]
    q: np.ndarray


@dataclass
class StridePlan:
    """A feasible stride, ready for execution.

    Attributes:
        schedule: swing order, overlap, swing windows and stride duration.
        base: the base trajectory over the stride.
        swings: per limb, its swing (time 0 = the swing's start).
        targets: per limb, the anchor it re-grasps.
        times: (n,) planning-rate sample times [s], from 0 to the stride duration.
        q: (n, n_joints) joint targets at ``times`` [rad] (limbs in spec order).
        score: duration-weighted contact configuration score of the stride.
        configurations: (t0, t1, score) of each contact configuration.
        modifications: what the plan modification module changed (empty: nominal).
        nominal_failure: why the unmodified plan failed (None when it did not).
    """

    schedule: SwingSchedule
    base: BaseTrajectory
    swings: dict[str, SwingPlan]
    targets: dict[str, Anchor]
    times: np.ndarray
    q: np.ndarray
    score: float
    configurations: list[tuple[float, float, float]]
    modifications: list[Modification] = field(default_factory=list)
    nominal_failure: str | None = None

    @property
    def duration_s(self) -> float:
        return self.schedule.stride_duration_s


#: Per limb, a gripper target pose: position (3,) [m] and rotation (3, 3), world frame.
Poses = dict[str, tuple[np.ndarray, np.ndarray]]


#: Clearance the swinging gripper keeps from other handrails (sphere surface to box) [m].
RAIL_CLEARANCE_M = 0.02
#: Largest joint change between two planning samples before it counts as a branch switch [rad].
_MAX_BRANCH_JUMP_RAD = 0.5
#: Passes of the vectorized IK that use the previous sample as the branch reference.
_BRANCH_PASSES = 2
#: Iterations of the lift search and samples of the swing it checks.
_LIFT_ITERATIONS = 10
_CLEARANCE_SAMPLES = 160
#: Most whole-body IK samples of one stride (memory stays bounded: a 0.6 m stride at the
#: slowest speeds lasts about a minute, 3000 samples at the default 50 Hz).
MAX_PLAN_SAMPLES = 20_000
#: Largest transit lift the planner may use to clear handrails [m].
MAX_TRANSIT_LIFT_M = 0.35


@dataclass(frozen=True)
class TargetSetup:
    """What every swing order of one target set shares (see ``_target_setup``).

    Attributes:
        targets: per limb, its target anchor.
        poses: per limb, its gripper's target position and rotation (world).
        lengths: per limb, its swing path length [m].
        lifts: per limb, its rail-safe transit lift [m].
        base_for: the base trajectory to the goal pose for a stride duration [s].
        base_duration: the shortest base motion to the goal pose [s].
    """

    targets: Targets
    poses: dict[str, tuple[np.ndarray, np.ndarray]]
    lengths: dict[str, float]
    lifts: dict[str, float]
    base_for: Callable[[float], BaseTrajectory]
    base_duration: float


class StridePlanner:
    """Plans strides for one robot on one course with one set of gait parameters."""

    def __init__(self, robot: RobotSpec, course: Course, gait: GaitParams) -> None:
        self.robot = robot
        self.course = course
        self.gait = gait
        self.limb_names = robot.limb_names
        self.iks = {l.name: limb_ik(l, gait.singularity_threshold) for l in robot.limbs}
        self.joint_slices = robot.joint_slices()
        self.hips = {l.name: np.array(l.mount_position_m) for l in robot.limbs}
        self.collision = SelfCollisionChecker(robot, gait.self_collision_margin_m)
        self.scorer = OrderScorer(robot, gait)
        self.fixed_order = (
            canonical_order(robot, gait.swing_order) if gait.swing_order != "opt" else None
        )
        self.orders = all_orders(self.limb_names)
        self.canonical_orders = canonical_candidates(robot)
        self.velocity_limits = np.array(
            [j.velocity_limit_rad_s for l in robot.limbs for j in l.joints]
        )
        self.gripper_offset = robot.gripper.sphere_radius_m
        self.jaw_yaw_rad = float(np.radians(robot.gripper.jaw_yaw_deg))
        self._deadline: float | None = None

    # -- plan --------------------------------------------------------------------------
    def plan(self, stance: StanceState, deadline: float | None = None) -> StridePlan:
        """Plan the next stride from ``stance``, through the plan modification module.

        The nominal plan (nominal targets; for ``opt`` the best-scored order) is tried
        first; the module (:func:`microgait.planning.repair.modify_plan`) then tries the
        other orders (``opt`` only) and, on key-stage failures, nearby anchors of the
        failing limbs.

        Args:
            stance: where the stride starts.
            deadline: ``time.perf_counter()`` value after which the search stops with a
                ``timeout`` failure (the trial's wall budget), or None.

        Raises:
            PlanningFailure: no feasible plan among the candidate modifications
                (``planning`` or, when predicted self-collision was the only problem,
                ``self_collision``), or the deadline passed (``timeout``).
        """
        self._deadline = deadline
        gait = self.gait
        nominal = select_targets(self.course, self.robot, stance.contacts, gait.stride_length_m)
        held = {c.anchor.id for c in stance.contacts.values()}

        def alternatives(limb: str, targets: Targets) -> list[Anchor]:
            current = stance.contacts[limb].anchor
            goal_x = float(current.position[0]) + gait.stride_length_m
            return alternative_anchors(
                self.course,
                self.robot,
                limb,
                current,
                targets[limb],
                goal_x,
                gait.repair_radius_m,
                held,
            )

        return modify_plan(
            nominal,
            lambda targets, mods: self._plan_targets(stance, targets, mods),
            alternatives,
            lambda targets: valid_assignment(self.robot, targets),
            any_trigger=gait.repair_triggers == "any",
        )

    def _plan_targets(
        self, stance: StanceState, targets: Targets, mods: list[Modification]
    ) -> StridePlan | list[PlanIssue]:
        """The plan for one target set over its candidate orders, or its problems."""
        setup = self._target_setup(stance, targets)
        if isinstance(setup, PlanIssue):
            return [setup]
        self.last_order_scores = None
        if self.fixed_order is not None:
            orders = [self.fixed_order]
        else:  # every order of a quadruped, a beam search's for more limbs
            self.last_order_scores = search_orders(
                self.limb_names,
                lambda candidates: self.scorer.scores(
                    candidates,
                    stance,
                    targets,
                    setup.poses,
                    setup.lengths,
                    setup.lifts,
                    setup.base_for,
                    setup.base_duration,
                ),
                self.canonical_orders,
            )
            orders = ranked(self.last_order_scores)
        return try_orders(
            orders,
            lambda order: self._plan_order(stance, setup, order),
            mods,
            self._check_deadline,
        )

    def _target_setup(self, stance: StanceState, targets: Targets) -> TargetSetup | PlanIssue:
        """What every order of one target set shares: the goal base pose, the gripper
        target poses, the rail-safe lifts and the swing lengths; or the rail-clearance
        problem of a limb whose swing cannot clear the handrails."""
        gait = self.gait
        points = np.array([targets[n].position for n in self.limb_names])
        sides = [l.side for l in self.robot.limbs]
        goal_p, goal_R = base_pose_from_contacts(points, sides, gait.base_height_m)
        distance = float(np.linalg.norm(goal_p - stance.base_position))
        base_duration = TrapezoidProfile.duration_for(
            distance, gait.max_base_speed_m_s, gait.base_blend_fraction
        )
        poses: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        lengths: dict[str, float] = {}
        lifts: dict[str, float] = {}
        for name in self.limb_names:
            anchor = targets[name]
            hip_goal = goal_p + goal_R @ self.hips[name]
            R_t = grasp_frame(gait.grasp_yaw, anchor, hip_goal, goal_R[:, 0], self.jaw_yaw_rad)
            p_t = anchor.position + anchor.normal * self.gripper_offset
            poses[name] = (p_t, R_t)
            c = stance.contacts[name]
            lift, clearance = self._rail_safe_lift(c, anchor, p_t, R_t)
            if clearance < 0.0:
                return PlanIssue(
                    PlanProblem.RAIL_CLEARANCE,
                    name,
                    f"limb {name}: its swing to anchor {anchor.id} passes through a handrail "
                    f"({clearance * 1000:.0f} mm) even with the largest transit lift",
                )
            lifts[name] = lift
            lengths[name] = swing_path_length(
                c.position,
                c.rotation,
                p_t,
                R_t,
                gait.swing_clearance_m,
                lift,
                gait.approach_preload_m,
            )

        def base_for(duration: float) -> BaseTrajectory:
            return BaseTrajectory(
                stance.base_position,
                stance.base_rotation,
                goal_p,
                goal_R,
                duration,
                gait.base_blend_fraction,
            )

        return TargetSetup(targets, poses, lengths, lifts, base_for, base_duration)

    def _plan_order(
        self, stance: StanceState, setup: TargetSetup, order: Order
    ) -> StridePlan | PlanIssue:
        """The stride for one target set and one swing order, or its first problem."""
        gait = self.gait
        schedule = build_schedule(order, setup.lengths, gait, setup.base_duration)
        base = setup.base_for(schedule.stride_duration_s)
        swings = {}
        for name in self.limb_names:
            c = stance.contacts[name]
            p_t, R_t = setup.poses[name]
            start, end = schedule.swing_window(name)
            swings[name] = plan_swing(
                c.position,
                c.rotation,
                p_t,
                R_t,
                clearance_m=gait.swing_clearance_m,
                lift_m=setup.lifts[name],
                preload_m=gait.approach_preload_m,
                release_time_s=gait.release_time_s,
                grasp_time_s=gait.grasp_time_s,
                swing_duration_s=end - start,
            )
        problem = self._key_stage_problem(stance, schedule, base, swings, setup.poses)
        if problem is not None:
            return problem
        times, q, problem = self._whole_body_ik(stance, schedule, base, swings, setup.poses)
        if problem is not None:
            return problem
        problem = self._velocity_problem(times, q)
        if problem is not None:
            return problem
        report = self.collision.check(q)
        if not report.ok:
            limb = str(report.worst_pair[0]).split(".")[0] if report.worst_pair else ""
            return PlanIssue(
                PlanProblem.SELF_COLLISION,
                limb,
                f"self-collision {report.worst_pair} ({report.min_clearance_m * 1000:.0f} mm)",
            )
        score, configs = self.scorer.stride_score(schedule, stance, setup.targets, base, swings)
        return StridePlan(schedule, base, swings, setup.targets, times, q, score, configs)

    # -- handrail clearance -------------------------------------------------------------
    def _rail_safe_lift(
        self, contact: LimbContact, target: Anchor, p_t: np.ndarray, R_t: np.ndarray
    ) -> tuple[float, float]:
        """Transit lift that keeps the gripper sphere RAIL_CLEARANCE_M from every other rail.

        Starts from the nominal lift; while the sampled swing (sigma_2 to sigma_4) comes
        closer than the clearance to a handrail box during the transit, the lift bump is
        raised by the deficit over 4u(1-u) at the worst point. Returns the lift and the
        smallest clearance left [m] (negative: the swing cannot avoid a rail, e.g. in a
        normal retreat or approach, which the lift does not change).
        """
        gait = self.gait
        lift = gait.transit_lift_m
        lo, hi = sorted((contact.anchor.pair, target.pair))
        rails = [a for a in self.course.side(target.side) if lo - 1 <= a.pair <= hi + 1]
        # the start rail is left by the retreat and the target rail reached by the approach:
        # they are checked during the transit only
        is_start = np.array([a.id == contact.anchor.id for a in rails])
        is_target = np.array([a.id == target.id for a in rails])
        centres = np.array([self.course.rail_centre(a) for a in rails])
        rotations = np.array([a.rotation for a in rails])
        half = np.array(self.course.rail_half_size_m)
        clearance = -np.inf
        for _ in range(_LIFT_ITERATIONS):
            points, stage, u_of = swing_path_points(
                contact.position,
                contact.rotation,
                p_t,
                R_t,
                gait.swing_clearance_m,
                lift,
                gait.approach_preload_m,
                _CLEARANCE_SAMPLES,
            )
            local = np.einsum("rji,rnj->rni", rotations, points[None] - centres[:, None])
            gaps = point_box_distances(local, half) - self.gripper_offset  # (rails, samples)
            gaps[np.ix_(is_start, stage <= 2)] = np.inf
            gaps[np.ix_(is_target, stage >= 4)] = np.inf
            worst = np.unravel_index(int(np.argmin(gaps)), gaps.shape)
            clearance = float(gaps[worst])
            if clearance >= RAIL_CLEARANCE_M:
                return lift, clearance
            if stage[worst[1]] != 3 or lift >= MAX_TRANSIT_LIFT_M:
                break
            u = float(np.clip(u_of[worst[1]], 0.05, 0.95))
            lift = min(
                MAX_TRANSIT_LIFT_M,
                lift + (RAIL_CLEARANCE_M - clearance) / (4 * u * (1 - u)) + 0.005,
            )
        return lift, clearance

    def _velocity_problem(self, times: np.ndarray, q: np.ndarray) -> PlanIssue | None:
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

    def _check_deadline(self) -> None:
        if self._deadline is not None and time.perf_counter() > self._deadline:
            raise PlanningFailure(FailureReason.TIMEOUT, "wall-time budget exceeded while planning")

    # -- low level ---------------------------------------------------------------------
    def _limb_poses_world(
        self,
        name: str,
        times: np.ndarray,
        stance: StanceState,
        schedule: SwingSchedule,
        swings: dict[str, SwingPlan],
        target_poses: Poses,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Planned end-effector poses (n, 3), (n, 3, 3) of limb ``name`` at stride times."""
        start, end = schedule.swing_window(name)
        n = len(times)
        c = stance.contacts[name]
        p_t, R_t = target_poses[name]
        positions = np.empty((n, 3))
        rotations = np.empty((n, 3, 3))
        before, after = times < start, times >= end
        during = ~before & ~after
        positions[before], rotations[before] = c.position, c.rotation
        positions[after], rotations[after] = p_t - R_t[:, 2] * self.gait.approach_preload_m, R_t
        if during.any():
            samples = swings[name].sample(times[during] - start)
            positions[during], rotations[during] = samples.positions, samples.rotations
        return positions, rotations

    def _solve_all(
        self,
        times: np.ndarray,
        base: BaseTrajectory,
        stance: StanceState,
        schedule: SwingSchedule,
        swings: dict[str, SwingPlan],
        target_poses: Poses,
        with_conditioning: bool,
        dense: bool = True,
    ) -> tuple[np.ndarray, tuple[int, str, str] | None, dict[str, np.ndarray | None]]:
        """Whole-body IK at many stride times.

        Returns:
            q (n, n_joints), the first failure (time index, limb, reason) or None, and
            per limb the inverse condition numbers (when requested).
        """
        samples = base.sample(times)
        R_b, p_b = samples.rotations, samples.positions
        q = np.empty((len(times), self.robot.n_joints))
        failure = None
        conds = {}
        for k, name in enumerate(self.limb_names):
            self._check_deadline()  # a long stride at a high rate costs seconds per limb
            P, R = self._limb_poses_world(name, times, stance, schedule, swings, target_poses)
            P_base = np.einsum("nji,nj->ni", R_b, P - p_b)
            R_base = np.einsum("nji,njk->nik", R_b, R)
            ik = self.iks[name]
            cols = self.joint_slices[k]
            q0 = stance.q[cols]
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

    def _key_stage_problem(
        self,
        stance: StanceState,
        schedule: SwingSchedule,
        base: BaseTrajectory,
        swings: dict[str, SwingPlan],
        target_poses: Poses,
    ) -> PlanIssue | None:
        """Full-body IK at every swing-stage boundary; (kind, limb, text) on failure."""
        times = np.array(
            sorted(
                {
                    float(schedule.swing_window(n)[0] + s)
                    for n in self.limb_names
                    for s in swings[n].stage_times
                }
            )
        )
        _, failure, conds = self._solve_all(
            times, base, stance, schedule, swings, target_poses, True, dense=False
        )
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

    def _whole_body_ik(
        self,
        stance: StanceState,
        schedule: SwingSchedule,
        base: BaseTrajectory,
        swings: dict[str, SwingPlan],
        target_poses: Poses,
    ) -> tuple[np.ndarray, np.ndarray, PlanIssue | None]:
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
        q, failure, _ = self._solve_all(times, base, stance, schedule, swings, target_poses, False)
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

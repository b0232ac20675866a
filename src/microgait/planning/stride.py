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
from dataclasses import dataclass

import numpy as np

from microgait.courses.anchors import Anchor, Course
from microgait.kinematics import limb_ik
from microgait.outcome import FailureReason
from microgait.planning.base_trajectory import BaseTrajectory, TrapezoidProfile
from microgait.planning.collision import SelfCollisionChecker
from microgait.planning.coordination import all_orders, build_schedule, canonical_order
from microgait.planning.gait import GaitParams
from microgait.planning.order_score import OrderScorer
from microgait.planning.orders import canonical_candidates, ranked, search_orders
from microgait.planning.rail_lift import MAX_TRANSIT_LIFT_M, RAIL_CLEARANCE_M, rail_safe_lift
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
from microgait.planning.stance import LimbContact, Poses, StanceState, StridePlan
from microgait.planning.stride_goal import base_pose_from_contacts, grasp_frame
from microgait.planning.stride_ik import MAX_PLAN_SAMPLES, StrideIK, StrideMotion
from microgait.planning.swing import plan_swing, swing_path_length
from microgait.planning.targets import select_targets, valid_assignment
from microgait.robots.spec import RobotSpec

__all__ = [  # the planner and what its callers import from here (re-exported)
    "MAX_PLAN_SAMPLES",
    "MAX_TRANSIT_LIFT_M",
    "RAIL_CLEARANCE_M",
    "LimbContact",
    "PlanningFailure",
    "Poses",
    "StanceState",
    "StridePlan",
    "StridePlanner",
    "TargetSetup",
    "select_targets",
]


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
        self.hips = {l.name: np.array(l.mount_position_m) for l in robot.limbs}
        self.collision = SelfCollisionChecker(robot, gait.self_collision_margin_m)
        self.scorer = OrderScorer(robot, gait)
        self.fixed_order = (
            canonical_order(robot, gait.swing_order) if gait.swing_order != "opt" else None
        )
        self.orders = all_orders(self.limb_names)
        self.canonical_orders = canonical_candidates(robot)
        self.gripper_offset = robot.gripper.sphere_radius_m
        self.jaw_yaw_rad = float(np.radians(robot.gripper.jaw_yaw_deg))
        self._deadline: float | None = None
        self.ik = StrideIK(robot, gait, self.iks, self._check_deadline)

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
            lift, clearance = rail_safe_lift(
                self.course, gait, self.gripper_offset, c, anchor, p_t, R_t
            )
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
        motion = StrideMotion(stance, schedule, base, swings, setup.poses)
        problem = self.ik.key_stage_problem(motion)
        if problem is not None:
            return problem
        times, q, problem = self.ik.whole_body_ik(motion)
        if problem is not None:
            return problem
        problem = self.ik.velocity_problem(times, q)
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

    def _check_deadline(self) -> None:
        if self._deadline is not None and time.perf_counter() > self._deadline:
            raise PlanningFailure(FailureReason.TIMEOUT, "wall-time budget exceeded while planning")

"""One trial: a 10 m traversal planned stride by stride and executed at 1 kHz in MuJoCo.

Event-driven planning: when the executor finishes a stride it asks the planner for the
next one (the request propagates from the low level up through the coordination layer to
the stride goal). Within a stride the joint targets come from the whole-body IK at the
planning rate, interpolated with cubic splines to the 1 kHz computed-torque controller;
grippers release at the start of sigma_1 and grasp at the start of sigma_5
(:mod:`microgait.execution.grippers`). The swing limbs track their paths from the
measured base pose, and after every re-grasp the stance limbs' targets are re-solved
against where the base actually is (:mod:`microgait.execution.feedback`). Every 10 ms the
monitors check the grasps, collisions and Eq. (1) (:mod:`microgait.execution.wrench_check`).

:class:`TrialRunner` runs a trial whole (:meth:`~TrialRunner.run`) or stride by stride
(:meth:`~TrialRunner.stride`, for environments that choose each stride's gait).
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import numpy as np

from microgait.control.computed_torque import ComputedTorqueController, ControlGains
from microgait.control.stability import check_controller_stability
from microgait.courses import generate_course
from microgait.courses.anchors import Anchor
from microgait.execution import kernel, stride_run
from microgait.execution.collisions import CollisionWatch
from microgait.execution.feedback import SwingFeedback
from microgait.execution.grasp_monitor import GraspMonitor
from microgait.execution.grippers import GripperCycle
from microgait.execution.kernel import PythonStepLoop, StepLoop
from microgait.execution.monitor import MonitorSettings, WrenchMonitor
from microgait.execution.options import (
    CHUNK_STEPS,
    SIM_BUDGET_FACTOR,
    TrialOptions,
    install_mujoco_warning_hook,
)
from microgait.execution.proximity import GripperRanges
from microgait.execution.quiet_chunks import QuietChunks
from microgait.execution.recorder import StrideRecorder
from microgait.execution.result import Outcome, TrialResult, versions
from microgait.execution.scene import Scene, build_scene
from microgait.execution.series import SeriesBuilder, TrialSeries
from microgait.execution.trial_end import Traversed, TrialEnd
from microgait.execution.wrench_check import WrenchCheck
from microgait.metrics import MetricAccumulator
from microgait.outcome import FailureReason
from microgait.planning.coordination import overlap_group_size
from microgait.planning.gait import GaitParams
from microgait.planning.stride import (
    LimbContact,
    PlanningFailure,
    StanceState,
    StridePlan,
    StridePlanner,
)
from microgait.robots.spec import RobotSpec

if TYPE_CHECKING:
    from microgait.disturbances import Disturbances
    from microgait.disturbances.application import DisturbanceRun

__all__ = [
    "CHUNK_STEPS",
    "SIM_BUDGET_FACTOR",
    "TrialOptions",
    "TrialResult",
    "TrialRunner",
    "run_trial",
    "run_trial_job",
    "versions",
]


def run_trial_job(job: dict[str, Any]) -> dict[str, Any]:
    """Run a study job (see :func:`microgait.execution.job.run_trial_job`)."""
    from microgait.execution.job import run_trial_job as run

    return run(job)


class TrialRunner:
    """Executes one trial (see :func:`run_trial`).

    Use :meth:`run` for the whole trial, or :meth:`stride` once per stride (each call
    plans the next stride, with an optional planner of other gait decisions, and executes
    it) and :meth:`result` at the end.
    """

    def __init__(
        self,
        robot: RobotSpec,
        course_seed: int,
        gait: GaitParams,
        condition: str,
        options: TrialOptions | None = None,
        scene: Scene | None = None,
    ) -> None:
        install_mujoco_warning_hook()
        self.robot = robot
        self.course_seed = course_seed
        self.gait = gait
        self.condition = condition
        self.options = options or TrialOptions()
        self.course = generate_course(course_seed)
        self.scene = scene or build_scene(
            robot,
            self.course,
            gait.base_height_m,
            gait.stance_length_m,
            gait.grasp_yaw,
            gait.limb_collisions,
            self.options.disturbance.payload if self.options.disturbance else None,
        )
        self.model = self.scene.model
        self.data = self.scene.new_data()
        self.index = self.scene.index
        self.dt = float(self.model.opt.timestep)
        self.limb_names = robot.limb_names
        self.controller = ComputedTorqueController(
            self.model, self.index, robot, ControlGains(gait.kp_per_s2, gait.kd_per_s)
        )
        #: Eq. (3)'s discrete stability at the start stance, a swing group released; past
        #: its limit a warning on the ``microgait`` logger, the trial and its gains as they
        #: are (control.stability)
        self.controller_stability = check_controller_stability(
            self.model,
            self.data,
            self.index.dof_limb,
            self.index.gripper_body,
            self.controller.gains,
            robot.name,
            overlap_group_size(gait.swing_order),
        )
        self.planner = StridePlanner(robot, self.course, gait)
        self.metrics = MetricAccumulator(self.dt, robot.total_mass_kg)
        self.grasp_monitor = GraspMonitor(len(robot.limbs), robot.gripper.sphere_radius_m)
        self.wrench_monitor = WrenchMonitor(robot, MonitorSettings.of(gait))
        self.wrench_check = WrenchCheck(self.wrench_monitor, self.limb_names, CHUNK_STEPS * self.dt)
        self.modifications: list[dict[str, Any]] = []
        self.nominal_failure: str | None = None
        # per limb: the anchors its gripper may touch this stride (held, targeted)
        self.stride_anchors: list[tuple[Any, Any]] = []
        self.recorder = StrideRecorder(self.model, self.index, robot, gait.monitor_window_s)
        self.collisions = CollisionWatch(self.model, robot, self.course)
        self.ranges = GripperRanges(self.model, self.index, self.limb_names)
        self.grippers = GripperCycle(len(robot.limbs))
        self.steps = 0
        self.strides = 0
        self.series_builder = SeriesBuilder(self.limb_names, [len(l.joints) for l in robot.limbs])
        self._built_series: TrialSeries | None = None
        self.x_start = float(self.data.qpos[0])
        self.correction = np.zeros(robot.n_joints)
        self.feedback = SwingFeedback(self.limb_names, self.planner.iks, self.dt, self.correction)
        self._q_cmd = np.zeros(robot.n_joints)
        self.sim_budget_s = self.options.sim_time_budget_s
        # where the trial stands: None until it ends; then its reason (None: no failure)
        self._ended = False
        self._reason: FailureReason | None = None
        self._detail: str | None = None
        self._traversal_time: float | None = None
        self.wall0: float | None = None
        self._stance: StanceState | None = None
        self.disturbance: DisturbanceRun | None = None
        if self.options.disturbance:
            self._start_disturbances(self.options.disturbance)
        # the compiled 1 kHz loop where it loads (bitwise the same as the Python loop)
        # the compiled 1 kHz loop where it loads, else the Python reference (bitwise equal)
        loop_kind = (
            StepLoop if self.options.compiled_loop and kernel.available() else PythonStepLoop
        )
        #: the 1 kHz loop (:class:`~microgait.execution.kernel.StepLoop` or its Python
        #: reference), shared with environments that run the same world
        self.loop: StepLoop | PythonStepLoop = loop_kind(
            self.model,
            self.data,
            self.controller,
            self.data.actuator_force[self.index.motor_slice],
            self.correction,
        )
        #: steps between progress reports and budget checks (0.1 s)
        self.progress_steps = int(round(0.1 / self.dt))
        #: what the compiled loop reads to settle quiet chunks itself
        self.quiet = QuietChunks.of(self, compiled=loop_kind is StepLoop)

    def _start_disturbances(self, disturbances: Disturbances) -> None:
        """Set up W_others: the metrics count a payload's mass (the momentum is measured
        with the payload), the monitor only when it is known; the first wrenches act
        from the first step."""
        from microgait.disturbances.application import DisturbanceRun

        payload = disturbances.payload
        if payload is not None:
            mass = self.robot.total_mass_kg + payload.mass_kg
            self.metrics = MetricAccumulator(self.dt, mass)
            if payload.known:
                self.recorder.mass = mass
        self.disturbance = DisturbanceRun(
            disturbances, self.model, self.data, self.options.study_seed, self.course_seed
        )
        self.disturbance.update()

    def base_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The base pose (world) the swing feedback and the rebase use: the measured one,
        with the estimate's error where a ``noise`` disturbance is on."""
        idx, data = self.index, self.data
        position, rotation = data.xpos[idx.base_body], data.xmat[idx.base_body].reshape(3, 3)
        if self.disturbance is not None:
            return self.disturbance.base_pose(position, rotation)
        return position, rotation

    # -- state -------------------------------------------------------------------------
    @property
    def stance_mask(self) -> np.ndarray:
        """(n_limbs,) bool, which limbs hold a grasp now."""
        return self.grippers.stance

    @property
    def min_margin(self) -> float:
        return self.wrench_check.min_margin

    @property
    def time_outside_s(self) -> float:
        return self.wrench_check.time_outside_s

    @property
    def series(self) -> TrialSeries:
        """The recorded time series (empty unless ``record_every``)."""
        if self._built_series is None or self._built_series.n_samples != len(self.series_builder):
            self._built_series = self.series_builder.build()
        return self._built_series

    @property
    def ended(self) -> bool:
        """Whether the trial is over (traversed, failed, or its strides are done)."""
        return self._ended

    @property
    def stance(self) -> StanceState:
        """Where the next stride starts."""
        if self._stance is None:
            self._stance = self._initial_stance()
        return self._stance

    def measured_contact(self, k: int, anchor: Anchor) -> LimbContact:
        site = self.index.ee_site[k]
        return LimbContact(
            anchor,
            self.data.site_xpos[site].copy(),
            self.data.site_xmat[site].reshape(3, 3).copy(),
        )

    def _initial_stance(self) -> StanceState:
        contacts = {
            limb.name: self.measured_contact(k, self.scene.start_anchors[limb.name])
            for k, limb in enumerate(self.robot.limbs)
        }
        base_R = self.data.xmat[self.index.base_body].reshape(3, 3).copy()
        return StanceState(
            self.data.qpos[0:3].copy(),
            base_R,
            contacts,
            self.data.qpos[self.index.qpos_limb].copy(),
        )

    def distance(self) -> float:
        return float(self.data.qpos[0]) - self.x_start

    def touching(self) -> np.ndarray:
        return self.data.sensordata[self.index.touch_adr] > 0.0

    # -- trial -------------------------------------------------------------------------
    def run(self) -> TrialResult:
        """Run the whole trial and return its result."""
        while self.stride():
            pass
        return self.result()

    def stride(self, planner: StridePlanner | None = None) -> bool:
        """Plan the next stride and execute it; returns whether the trial goes on.

        Args:
            planner: plans this stride (default: the trial's own, with its gait); a
                planner of the same robot and course with other gait decisions lets an
                environment choose each stride's swing order, overlap or speed.
        """
        if self._ended:
            return False
        if self.wall0 is None:
            self.wall0 = time.perf_counter()
        opts = self.options
        if opts.max_strides is not None and self.strides >= opts.max_strides:
            self._end(None, None, traversal_time=self.data.time)
            return False
        budget = opts.wall_time_budget_s
        try:
            try:
                plan = (planner or self.planner).plan(
                    self.stance, self.wall0 + budget if budget is not None else None
                )
            except PlanningFailure as failure:
                raise TrialEnd(FailureReason(failure.reason), failure.detail) from None
            if plan.modifications:
                self.modifications += [
                    m.at_stride(self.strides).to_dict() for m in plan.modifications
                ]
                if self.nominal_failure is None:
                    self.nominal_failure = plan.nominal_failure
            if self.sim_budget_s is None:
                self.sim_budget_s = SIM_BUDGET_FACTOR * self._planned_need(plan)
            self._stance = self.execute(plan, self.stance)
            self.strides += 1
        except TrialEnd as end:
            self._end(end.reason, end.detail)
            return False
        except Traversed:
            self._end(None, None, traversal_time=self.data.time)
            return False
        if self.distance() >= opts.traversal_m:
            self._end(None, None, traversal_time=self.data.time)
            return False
        return True

    def _planned_need(self, plan: StridePlan) -> float:
        """The simulated time the trial plans to need [s], from its first stride."""
        if self.options.max_strides is not None:
            return plan.duration_s * self.options.max_strides
        end = plan.base.sample(np.array([plan.duration_s])).positions[0]
        advance = float(end[0] - self.stance.base_position[0])
        if advance <= 1e-6:
            return float("inf")
        return plan.duration_s * float(np.ceil(self.options.traversal_m / advance))

    def _end(
        self, reason: FailureReason | None, detail: str | None, traversal_time: float | None = None
    ) -> None:
        self._ended = True
        self._reason, self._detail = reason, detail
        if self.disturbance is not None:
            self.disturbance.close()
        self._traversal_time = traversal_time

    def result(self) -> TrialResult:
        """The trial's result (after :meth:`run`, or once :meth:`stride` returned False;
        before that, the result so far)."""
        traversed = self._reason is None and self.distance() >= self.options.traversal_m
        if traversed:
            outcome = Outcome.TRAVERSED
        elif self._reason is None and self._ended:
            outcome = Outcome.COMPLETED_STRIDES
        else:
            outcome = Outcome.FAILED
        wall0 = self.wall0 if self.wall0 is not None else time.perf_counter()
        return TrialResult(
            robot=self.robot.name,
            condition=self.condition,
            course_seed=self.course_seed,
            success=traversed,
            failure_reason=None if self._reason is None else self._reason.value,
            failure_detail=self._detail,
            distance_m=self.distance(),
            traversal_time_s=float(self.data.time),
            strides=self.strides,
            sim_steps=self.steps,
            wall_time_s=time.perf_counter() - wall0,
            params=self.gait.to_dict(),
            metrics=self.metrics.result(self._traversal_time if traversed else None),
            min_wrench_margin_n=self.min_margin,
            wrench_threshold_n=self.wrench_monitor.threshold,
            time_outside_set_s=self.time_outside_s,
            modifications=self.modifications,
            nominal_failure=self.nominal_failure,
            outcome=outcome.value,
            series=self.series if self.options.record_every else None,
            disturbances=None if self.disturbance is None else list(self.disturbance.log),
        )

    # -- one stride --------------------------------------------------------------------
    def execute(self, plan: StridePlan, stance: StanceState) -> StanceState:
        """Run one stride at 1 kHz (:func:`~microgait.execution.stride_run.execute_stride`)."""
        return stride_run.execute_stride(self, plan, stance)

    def gripper_range(self, k: int) -> float:
        """Gripper ``k``'s range now, for the grasp monitor (execution/proximity.py)."""
        return self.ranges.cast(self.data, k)


def run_trial(
    robot: RobotSpec,
    course_seed: int,
    gait: GaitParams,
    condition: str = "custom",
    options: TrialOptions | None = None,
) -> TrialResult:
    """Run one 10 m traversal and return its result (failures are results, not errors)."""
    runner = TrialRunner(robot, course_seed, gait, condition, options)
    return runner.run()

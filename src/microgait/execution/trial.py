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

import mujoco
import numpy as np
from scipy.interpolate import CubicSpline

from microgait.control.computed_torque import ComputedTorqueController, ControlGains
from microgait.courses import generate_course
from microgait.courses.anchors import Anchor
from microgait.execution import kernel
from microgait.execution.collisions import CollisionWatch
from microgait.execution.feedback import SwingFeedback, rebase
from microgait.execution.grippers import Event, GripperCycle, GripperEvent, stride_events
from microgait.execution.kernel import PythonStepLoop, StepLoop
from microgait.execution.monitor import GraspMonitor, MonitorSettings, WrenchMonitor
from microgait.execution.options import (
    CHUNK_STEPS,
    SIM_BUDGET_FACTOR,
    TrialOptions,
    install_mujoco_warning_hook,
)
from microgait.execution.proximity import GripperRanges
from microgait.execution.quiet_chunks import WALL_CLOCK_CHUNKS, QuietChunks
from microgait.execution.recorder import StrideRecorder
from microgait.execution.result import Outcome, TrialResult, versions
from microgait.execution.scene import Scene, build_scene
from microgait.execution.series import SeriesBuilder, TrialSeries
from microgait.execution.wrench_check import WrenchCheck
from microgait.metrics import MetricAccumulator
from microgait.outcome import FailureReason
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


#: Per limb, its grasp (anchor and measured gripper pose).
Contacts = dict[str, LimbContact]


class _TrialEnd(Exception):
    """A failure that ends the trial."""

    def __init__(self, reason: FailureReason, detail: str) -> None:
        self.reason = reason
        self.detail = detail


class _Traversed(Exception):
    """The base reached the traversal distance (mid-stride)."""


def _bad_state(data: mujoco.MjData) -> _TrialEnd:
    """The end of a trial whose step raised one of MuJoCo's bad-state counters."""
    return _TrialEnd(
        FailureReason.DIVERGED, f"non-finite or huge state or control at t={data.time:.3f} s"
    )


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
        self.planner = StridePlanner(robot, self.course, gait)
        self.metrics = MetricAccumulator(self.dt, robot.total_mass_kg)
        self.grasp_monitor = GraspMonitor(len(robot.limbs), robot.gripper.sphere_radius_m)
        self.wrench_monitor = WrenchMonitor(robot, MonitorSettings.of(gait))
        self.wrench_check = WrenchCheck(self.wrench_monitor, self.limb_names, CHUNK_STEPS * self.dt)
        self.modifications: list[dict[str, Any]] = []
        self.nominal_failure: str | None = None
        # per limb: the anchors its gripper may touch this stride (held, targeted)
        self._stride_anchors: list[tuple[Any, Any]] = []
        self.recorder = StrideRecorder(self.model, self.index, robot, gait.monitor_window_s)
        self.collisions = CollisionWatch(self.model, robot, self.course)
        self.ranges = GripperRanges(self.model, self.index, self.limb_names)
        self.grippers = GripperCycle(len(robot.limbs))
        self.steps = 0
        self.strides = 0
        self._series = SeriesBuilder(self.limb_names, [len(l.joints) for l in robot.limbs])
        self._built_series: TrialSeries | None = None
        self.x_start = float(self.data.qpos[0])
        self.correction = np.zeros(robot.n_joints)
        self.feedback = SwingFeedback(self.limb_names, self.planner.iks, self.dt, self.correction)
        self._q_cmd = np.zeros(robot.n_joints)
        self._sim_budget = self.options.sim_time_budget_s
        # where the trial stands: None until it ends; then its reason (None: no failure)
        self._ended = False
        self._reason: FailureReason | None = None
        self._detail: str | None = None
        self._traversal_time: float | None = None
        self._wall0: float | None = None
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
        opts = self.options
        #: steps between progress reports and budget checks (0.1 s)
        self.progress_steps = int(round(0.1 / self.dt))
        #: what the compiled loop reads to settle quiet chunks itself
        self.quiet = QuietChunks(
            self.model,
            self.data,
            self.index,
            self.recorder,
            self.collisions,
            self.grippers.stance,
            self.x_start,
            opts.traversal_m,
            CHUNK_STEPS,
            self.progress_steps
            if opts.progress
            else WALL_CLOCK_CHUNKS * CHUNK_STEPS
            if opts.wall_time_budget_s is not None
            else 0,
            enabled=loop_kind is StepLoop
            and self.disturbance is None
            and not opts.record_every
            and opts.frame_callback is None,
        )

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

    def _base_pose(self) -> tuple[np.ndarray, np.ndarray]:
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
        if self._built_series is None or self._built_series.n_samples != len(self._series):
            self._built_series = self._series.build()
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

    def _measured_contact(self, k: int, anchor: Anchor) -> LimbContact:
        site = self.index.ee_site[k]
        return LimbContact(
            anchor,
            self.data.site_xpos[site].copy(),
            self.data.site_xmat[site].reshape(3, 3).copy(),
        )

    def _initial_stance(self) -> StanceState:
        contacts = {
            limb.name: self._measured_contact(k, self.scene.start_anchors[limb.name])
            for k, limb in enumerate(self.robot.limbs)
        }
        base_R = self.data.xmat[self.index.base_body].reshape(3, 3).copy()
        return StanceState(
            self.data.qpos[0:3].copy(),
            base_R,
            contacts,
            self.data.qpos[self.index.qpos_limb].copy(),
        )

    def _distance(self) -> float:
        return float(self.data.qpos[0]) - self.x_start

    def _touching(self) -> np.ndarray:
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
        if self._wall0 is None:
            self._wall0 = time.perf_counter()
        opts = self.options
        if opts.max_strides is not None and self.strides >= opts.max_strides:
            self._end(None, None, traversal_time=self.data.time)
            return False
        budget = opts.wall_time_budget_s
        try:
            try:
                plan = (planner or self.planner).plan(
                    self.stance, self._wall0 + budget if budget is not None else None
                )
            except PlanningFailure as failure:
                raise _TrialEnd(FailureReason(failure.reason), failure.detail) from None
            if plan.modifications:
                self.modifications += [
                    m.at_stride(self.strides).to_dict() for m in plan.modifications
                ]
                if self.nominal_failure is None:
                    self.nominal_failure = plan.nominal_failure
            if self._sim_budget is None:
                self._sim_budget = SIM_BUDGET_FACTOR * self._planned_need(plan)
            self._stance = self._execute(plan, self.stance)
            self.strides += 1
        except _TrialEnd as end:
            self._end(end.reason, end.detail)
            return False
        except _Traversed:
            self._end(None, None, traversal_time=self.data.time)
            return False
        if self._distance() >= opts.traversal_m:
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
        traversed = self._reason is None and self._distance() >= self.options.traversal_m
        if traversed:
            outcome = Outcome.TRAVERSED
        elif self._reason is None and self._ended:
            outcome = Outcome.COMPLETED_STRIDES
        else:
            outcome = Outcome.FAILED
        wall0 = self._wall0 if self._wall0 is not None else time.perf_counter()
        return TrialResult(
            robot=self.robot.name,
            condition=self.condition,
            course_seed=self.course_seed,
            success=traversed,
            failure_reason=None if self._reason is None else self._reason.value,
            failure_detail=self._detail,
            distance_m=self._distance(),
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
    def _spline(self, plan: StridePlan, n_steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.arange(n_steps) * self.dt
        spline = CubicSpline(plan.times, plan.q, axis=0, bc_type="clamped")
        return spline(t), spline(t, 1), spline(t, 2)

    def _execute(self, plan: StridePlan, stance: StanceState) -> StanceState:
        """Run one stride at 1 kHz. Per step only the controller runs in Python; signals
        are copied into per-stride buffers, and monitors, metrics and callbacks work on
        chunks of CHUNK_STEPS steps."""
        model, data, opts = self.model, self.data, self.options
        n_steps = int(round(plan.duration_s / self.dt)) + 1
        q_des, qd_des, qdd_des = self._spline(plan, n_steps)
        events = stride_events(plan, self.limb_names, self.dt, n_steps)
        feedback_calls = self.feedback.schedule(plan, n_steps, events)
        feedback_steps = sorted(feedback_calls)
        fb = 0
        next_feedback = feedback_steps[0] if feedback_steps else n_steps
        contacts = dict(stance.contacts)
        self._stride_anchors = [
            (contacts[name].anchor, plan.targets[name]) for name in self.limb_names
        ]
        for k, name in enumerate(self.limb_names):
            self.collisions.allow(k, {contacts[name].anchor.id, plan.targets[name].id})
        for t0, t1, score in plan.configurations:
            self.metrics.add_configuration_score(score, t1 - t0)
        rec = self.recorder
        rec.start_stride(n_steps)
        self.quiet.start_stride(rec, self._sim_budget)
        ev = 0
        frame_every = (
            max(1, int(round(1.0 / (opts.frame_rate_hz * self.dt)))) if opts.frame_callback else 0
        )
        progress_every = self.progress_steps
        sens, tau_buf, qvel_buf, q_buf = rec.sens, rec.tau, rec.qvel, rec.q
        rec.free[:n_steps] = self.grippers.free  # events update it from their step on
        ctrl_log = opts.ctrl_log
        next_event = events[0].step if events else n_steps
        loop, quiet = self.loop, self.quiet
        ctrl_rec = np.zeros((n_steps, model.nu)) if ctrl_log is not None else None
        done = 0  # steps of this stride completed
        try:
            s = 0
            while s < n_steps:
                if s >= next_event:
                    while ev < len(events) and events[ev].step <= s:
                        self._event(events[ev], plan, contacts, q_des, qd_des, qdd_des, s)
                        ev += 1
                    next_event = events[ev].step if ev < len(events) else n_steps
                if s == next_feedback:
                    self.feedback.update(
                        q_des, s, feedback_calls[s], *self._base_pose(), self._touching()
                    )
                    fb += 1
                    next_feedback = feedback_steps[fb] if fb < len(feedback_steps) else n_steps
                # the steps up to the next event, feedback call or stride end; the loop
                # stops early at a chunk end it cannot prove quiet (quiet_chunks.py), or
                # at every chunk end where the fast path is off
                end = min(next_event, next_feedback, n_steps)
                if not quiet.enabled:
                    end = min(end, (s // CHUNK_STEPS + 1) * CHUNK_STEPS)
                reached, status = loop.run_watched(
                    s,
                    end,
                    q_des,
                    qd_des,
                    qdd_des,
                    sens,
                    tau_buf,
                    qvel_buf,
                    q_buf,
                    ctrl_rec,
                    quiet.before_run(self.steps - rec.written, self.grasp_monitor),
                )
                if ctrl_log is not None and ctrl_rec is not None:
                    ctrl_log.extend(ctrl_rec[s:reached].copy())
                # MuJoCo counts bad states and controls; auto-reset is disabled, so any
                # count ends the trial as diverged at the step it happens
                if status == 1:
                    done = reached + 1
                    raise _bad_state(data)
                # the chunks that ended up to ``reached`` were proven quiet, but the one
                # ending at ``reached`` when the status says so
                proven = reached - 1 if status == 2 else reached
                rec.mark_checked((proven // CHUNK_STEPS) * CHUNK_STEPS)
                done = s = reached
                if status == 2 or (done == n_steps and done % CHUNK_STEPS != 0):
                    self.steps += rec.advance(done)
                    self._chunk(done, contacts, frame_every, progress_every)
        finally:
            self.steps += rec.advance(done)
            rec.flush(self.metrics)
        last = plan.base.sample(np.array([plan.duration_s]))
        return StanceState(last.positions[0], last.rotations[0], contacts, q_des[-1].copy())

    def _chunk(
        self, n_done: int, contacts: Contacts, frame_every: int, progress_every: int
    ) -> None:
        """Monitors and bookkeeping for the steps recorded since the last chunk."""
        data, opts = self.data, self.options
        rec = self.recorder
        if self.disturbance is not None:
            self.disturbance.update()
        lo = rec.take_unchecked(n_done)
        # divergence: MuJoCo's auto-reset is disabled; a bad state ends the trial
        if not np.isfinite(data.qacc).all():
            raise _TrialEnd(
                FailureReason.DIVERGED, f"non-finite or huge acceleration at t={data.time:.3f} s"
            )
        if opts.record_every and self.steps % opts.record_every < CHUNK_STEPS:
            self._sample(n_done)
        lost = self.grasp_monitor.update_block(
            rec.touch(lo, n_done), self._range, self.grippers.stance
        )
        if lost is not None:
            name = self.limb_names[lost]
            raise _TrialEnd(
                FailureReason.GRASP_LOST, f"limb {name} detached at t={data.time:.3f} s"
            )
        if self.collisions.enabled:
            collision = self.collisions.check(data)
            if collision is not None:
                raise _TrialEnd(FailureReason(collision.reason), collision.detail)
        self._check_wrench(contacts, rec.filtered_wrench(n_done - 1, rec.monitor_window))
        if frame_every and opts.frame_callback and self.steps % frame_every < CHUNK_STEPS:
            opts.frame_callback(self.model, data)
        if self.steps % progress_every < CHUNK_STEPS:
            if opts.progress:
                opts.progress(self._distance(), self.strides, data.time)
            wall_budget, sim_budget = opts.wall_time_budget_s, self._sim_budget
            wall0 = self._wall0 if self._wall0 is not None else time.perf_counter()
            if wall_budget is not None and time.perf_counter() - wall0 > wall_budget:
                raise _TrialEnd(
                    FailureReason.TIMEOUT, f"wall-time budget {wall_budget:g} s exceeded"
                )
            if sim_budget is not None and data.time > sim_budget:
                raise _TrialEnd(
                    FailureReason.TIMEOUT, f"simulated-time budget {sim_budget:g} s exceeded"
                )
        if self._distance() >= self.options.traversal_m:
            raise _Traversed

    def _range(self, k: int) -> float:
        """Gripper ``k``'s range now, for the grasp monitor (execution/proximity.py)."""
        return self.ranges.cast(self.data, k)

    def _sample(self, n_done: int) -> None:
        """One sample of the time series (see :data:`microgait.execution.series.SIGNALS`)."""
        data, idx, rec = self.data, self.index, self.recorder
        wrench = rec.filtered_wrench(n_done - 1)
        self._series.append(
            time=data.time,
            stride=self.strides,
            distance=self._distance(),
            speed=float(np.linalg.norm(data.qvel[0:3])),
            base_position=data.qpos[0:3],
            base_quaternion=data.qpos[3:7],
            base_linear_velocity=data.qvel[0:3],
            base_angular_velocity=data.qvel[3:6],
            joint_position=data.qpos[idx.qpos_slice],
            joint_velocity=data.qvel[idx.dof_slice],
            joint_torque=data.actuator_force[idx.motor_slice],
            holding=self.grippers.stance,
            adhesion=data.ctrl[idx.adhesion],
            touch=data.sensordata[idx.touch_adr],
            wholebody_wrench=wrench if wrench is not None else np.full(6, np.nan),
            swing_wrench=rec.swing_wrench(n_done - 1, n_done)[0],
            margin=self.wrench_monitor.last_margin,
        )

    def _event(
        self,
        event: Event,
        plan: StridePlan,
        contacts: Contacts,
        q_des: np.ndarray,
        qd_des: np.ndarray,
        qdd_des: np.ndarray,
        s: int,
    ) -> None:
        """Act on one gripper event (see :mod:`microgait.execution.grippers`)."""
        data, idx = self.data, self.index
        kind, k = event.kind, event.limb
        name = self.limb_names[k]
        if kind is GripperEvent.RELEASE:
            data.ctrl[idx.adhesion[k]] = 0.0
        elif kind is GripperEvent.FREE:
            self.recorder.free[s:, k] = True
        elif kind is GripperEvent.GRASP:
            data.ctrl[idx.adhesion[k]] = 1.0
            self.recorder.free[s:, k] = False
        else:
            if data.sensordata[idx.touch_adr[k]] <= 0.0:
                raise _TrialEnd(
                    FailureReason.GRASP_LOST,
                    f"limb {name} missed its re-grasp of anchor {plan.targets[name].id}",
                )
            contacts[name] = self._measured_contact(k, plan.targets[name])
            self.collisions.allow(k, {plan.targets[name].id})
        self.grippers.apply(kind, k)
        if kind is GripperEvent.GRASP_DONE:
            self.feedback.bake_in(q_des, s, k)
            rebase(
                plan,
                self.limb_names,
                self.planner.iks,
                contacts,
                self.grippers.stance,
                *self._base_pose(),
                q_des,
                qd_des,
                qdd_des,
                s,
                self.dt,
            )

    def _check_wrench(self, contacts: Contacts, wrench_world: np.ndarray | None) -> None:
        """Eq. (1) for the current stance, in the world frame about the robot COM."""
        if wrench_world is None:
            return
        if not self.grippers.stance.any():
            raise _TrialEnd(FailureReason.GRASP_LOST, "no limb is holding")
        data, idx = self.data, self.index
        key = WrenchCheck.stance_key(
            self.limb_names,
            self.grippers.stance,
            self._touching(),
            data.ctrl[idx.adhesion] > 0.0,
        )
        check = self.wrench_check
        residual = check.check(
            key,
            lambda key: check.stance_contacts(
                key,
                self.grippers.stance,
                contacts,
                data.site_xpos[idx.ee_site],
                self._stride_anchors,
            ),
            data.subtree_com[idx.base_body],
            wrench_world,
            exact=bool(self.options.record_every),
            others=None
            if self.disturbance is None
            else self.disturbance.others(
                data.subtree_com[idx.base_body], self.recorder.monitor_window * self.dt
            ),
        )
        self.quiet.after_wrench_check(self.wrench_monitor, check, self.limb_names)
        if residual is not None:
            raise _TrialEnd(
                FailureReason.WRENCH_INFEASIBLE,
                f"wrench residual {residual:.1f} N at t={data.time:.3f} s",
            )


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

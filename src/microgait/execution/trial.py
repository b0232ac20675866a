"""One trial: a 10 m traversal planned stride by stride and executed at 1 kHz in MuJoCo.

Event-driven planning: when the executor finishes a stride it asks the planner for the
next one (the request propagates from the low level up through the coordination layer to
the stride goal). Within a stride the joint targets come from the whole-body IK at the
planning rate, interpolated with cubic splines to the 1 kHz computed-torque controller;
grippers release at the start of sigma_1 and grasp at the start of sigma_5. After every
re-grasp the limb's stance targets are re-solved against where its gripper actually is.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation

from microgait import __version__
from microgait.control.computed_torque import ComputedTorqueController, ControlGains
from microgait.courses import generate_course
from microgait.execution import kernel
from microgait.execution.collisions import CollisionWatch
from microgait.execution.kernel import StepLoop
from microgait.execution.monitor import GraspMonitor, MonitorSettings, WrenchMonitor
from microgait.execution.recorder import StrideRecorder
from microgait.execution.scene import Scene, build_scene
from microgait.metrics import MetricAccumulator
from microgait.planning.gait import GaitParams
from microgait.planning.stride import (
    LimbContact,
    PlanningFailure,
    StanceState,
    StridePlan,
    StridePlanner,
)
from microgait.robots.spec import RobotSpec


def _mujoco_warning(message: str) -> None:
    """MuJoCo's warnings go to Python logging (not to stdout or MUJOCO_LOG.TXT in the
    working directory); the trial detects bad states through data.warning itself."""
    logging.getLogger("microgait.mujoco").debug("MuJoCo: %s", message.strip())


mujoco.set_mju_user_warning(_mujoco_warning)

#: Distance the base must advance along x for success [m].
TRAVERSAL_M = 10.0
#: Duration over which a re-solved stance target blends in after a re-grasp [s].
REGRASP_BLEND_S = 0.2
#: Shortest time over which a measured base offset is blended back to the plan [s].
REBASE_MIN_S = 0.5
#: Rate of the swing limbs' world-frame feedback (IK against the measured base pose) [steps].
SWING_FEEDBACK_EVERY = 50
#: Rate of that feedback in the normal approach and the grasp stage [steps].
SWING_FEEDBACK_FINE = 10
#: How far a gripper that has not touched yet keeps moving into the rail in sigma_5 [m].
GRASP_SEARCH_M = 0.015
#: Low-pass gain of that feedback per update (time constant ~ every / gain ms).
SWING_FEEDBACK_GAIN = 0.5
#: Steps per monitoring chunk: monitors, callbacks and budgets run once per chunk.
CHUNK_STEPS = 10

def versions() -> dict[str, str]:
    """Versions stored with every result."""
    return {"microgait": __version__, "mujoco": mujoco.__version__, "numpy": np.__version__}


@dataclass
class TrialResult:
    """Outcome of one trial (``to_dict`` is the JSON of ``microgait trial --json``)."""

    robot: str
    condition: str
    course_seed: int
    success: bool
    failure_reason: str | None
    failure_detail: str | None
    distance_m: float
    traversal_time_s: float
    strides: int
    sim_steps: int
    wall_time_s: float
    params: dict[str, Any]
    metrics: dict[str, Any]
    min_wrench_margin_n: float = float("nan")
    wrench_threshold_n: float = float("nan")
    time_outside_set_s: float = 0.0
    modifications: list[dict[str, Any]] = field(default_factory=list)
    nominal_failure: str | None = None
    versions: dict[str, str] = field(default_factory=versions)

    def summary(self) -> str:
        """A readable multi-line summary."""
        status = "success" if self.success else f"FAILED ({self.failure_reason})"
        lines = [
            f"{self.robot} / {self.condition} / course {self.course_seed}: {status}",
            f"  distance {self.distance_m:.2f} m in {self.traversal_time_s:.1f} s simulated, "
            f"{self.strides} strides, {self.sim_steps} steps, {self.wall_time_s:.1f} s wall",
        ]
        if self.failure_detail:
            lines.append(f"  reason: {self.failure_detail}")
        for key, value in self.metrics.items():
            if isinstance(value, float) and math.isfinite(value):
                lines.append(f"  {key:<20} {value:12.4g}")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        def clean(value: Any) -> Any:
            if isinstance(value, float) and not math.isfinite(value):
                return None
            return value

        return {
            "robot": self.robot,
            "condition": self.condition,
            "course_seed": self.course_seed,
            "success": self.success,
            "failure_reason": self.failure_reason,
            "failure_detail": self.failure_detail,
            "distance_m": clean(float(self.distance_m)),
            "traversal_time_s": clean(float(self.traversal_time_s)),
            "strides": self.strides,
            "sim_steps": self.sim_steps,
            "wall_time_s": clean(float(self.wall_time_s)),
            "min_wrench_margin_n": clean(self.min_wrench_margin_n),
            "wrench_threshold_n": clean(self.wrench_threshold_n),
            "time_outside_set_s": clean(float(self.time_outside_set_s)),
            "modifications": list(self.modifications),
            "nominal_failure": self.nominal_failure,
            "params": self.params,
            "versions": self.versions,
            "metrics": {k: clean(v) for k, v in self.metrics.items()},
        }


class _TrialEnd(Exception):
    def __init__(self, reason: str | None, detail: str | None = None) -> None:
        self.reason = reason
        self.detail = detail


def _bad_state(data: mujoco.MjData) -> _TrialEnd:
    """The end of a trial whose step raised one of MuJoCo's bad-state counters."""
    return _TrialEnd("diverged", f"non-finite or huge state or control at t={data.time:.3f} s")


@dataclass
class TrialOptions:
    """Budgets and optional outputs of a trial.

    Attributes:
        wall_time_budget_s: wall-clock budget [s] (None: unlimited); past it -> timeout.
        sim_time_budget_s: simulated-time budget [s] (None: 4x the planned need, set at start).
        max_strides: stop after this many strides (None: until the traversal is done).
        traversal_m: distance the base must advance for success [m].
        progress: called with (distance_m, stride, sim_time_s) about 10 times per second.
        frame_callback: called with (model, data) at ``frame_rate_hz`` (video, viewer).
        record_every: keep a time series every N steps for plots (0: none).
        ctrl_log: a list that receives a copy of ``data.ctrl`` after every step (for the
            replay benchmark; None: nothing is logged).
    """

    wall_time_budget_s: float | None = None
    sim_time_budget_s: float | None = None
    max_strides: int | None = None
    traversal_m: float = TRAVERSAL_M
    progress: Callable[[float, int, float], None] | None = None
    frame_callback: Callable[[mujoco.MjModel, mujoco.MjData], None] | None = None
    frame_rate_hz: float = 30.0
    record_every: int = 0
    ctrl_log: list | None = None
    #: run the 1 kHz loop compiled (numba) where it loads; False: the Python loop
    compiled_loop: bool = True


class TrialRunner:
    """Executes one trial (see :func:`run_trial`)."""

    def __init__(
        self,
        robot: RobotSpec,
        course_seed: int,
        gait: GaitParams,
        condition: str,
        options: TrialOptions | None = None,
        scene: Scene | None = None,
    ) -> None:
        self.robot = robot
        self.course_seed = course_seed
        self.gait = gait
        self.condition = condition
        self.options = options or TrialOptions()
        self.course = generate_course(course_seed)
        self.scene = scene or build_scene(
            robot, self.course, gait.base_height_m, gait.stance_length_m, gait.grasp_yaw,
            gait.limb_collisions,
        )
        self.model = self.scene.model
        self.data = self.scene.new_data()
        self.index = self.scene.index
        self.dt = float(self.model.opt.timestep)
        self.controller = ComputedTorqueController(
            self.model, self.index, robot, ControlGains(gait.kp_per_s2, gait.kd_per_s)
        )
        self.planner = StridePlanner(robot, self.course, gait)
        self.metrics = MetricAccumulator(self.dt, robot.total_mass_kg)
        g = robot.gripper
        self.grasp_monitor = GraspMonitor(len(robot.limbs), g.sphere_radius_m)
        self.wrench_monitor = WrenchMonitor(robot, MonitorSettings.of(gait))
        self.time_outside_s = 0.0
        self.modifications: list[dict[str, Any]] = []
        self.nominal_failure: str | None = None
        # per limb: the anchors its gripper may touch this stride (held, targeted)
        self._stride_anchors: list[tuple[Any, Any]] = []
        self.recorder = StrideRecorder(self.model, self.index, robot, gait.monitor_window_s)
        self.collisions = CollisionWatch(self.model, robot, self.course)
        self.steps = 0
        self.strides = 0
        self.min_margin = float("inf")
        self.series: list[tuple] = []
        self.x_start = float(self.data.qpos[0])
        self.stance_mask = np.ones(len(robot.limbs), dtype=bool)
        self.swinging_free = np.zeros(len(robot.limbs), dtype=bool)
        self.correction = np.zeros(6 * len(robot.limbs))
        self._q_cmd = np.zeros(6 * len(robot.limbs))
        self._feedback: dict[int, tuple] = {}
        # the compiled 1 kHz loop where it loads (bitwise the same as the Python loop)
        self._loop = (
            StepLoop(self.model, self.data, self.controller,
                     self.data.actuator_force[self.index.motor_slice], self.correction)
            if self.options.compiled_loop and kernel.available() else None
        )

    # -- helpers -----------------------------------------------------------------------
    def _measured_contact(self, k: int, anchor) -> LimbContact:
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

    # -- main loop ---------------------------------------------------------------------
    def run(self) -> TrialResult:
        wall0 = time.perf_counter()
        reason: str | None = None
        detail: str | None = None
        traversal_time: float | None = None
        stance = self._initial_stance()
        try:
            while True:
                if (
                    self.options.max_strides is not None
                    and self.strides >= self.options.max_strides
                ):
                    break
                budget = self.options.wall_time_budget_s
                try:
                    plan = self.planner.plan(stance, wall0 + budget if budget is not None else None)
                except PlanningFailure as failure:
                    raise _TrialEnd(failure.reason, failure.detail) from None
                if plan.modifications:
                    self.modifications += [
                        m.at_stride(self.strides).to_dict() for m in plan.modifications
                    ]
                    if self.nominal_failure is None:
                        self.nominal_failure = plan.nominal_failure
                stance = self._execute(plan, stance, wall0)
                self.strides += 1
                if self._distance() >= self.options.traversal_m:
                    break
            if self._distance() >= self.options.traversal_m or self.options.max_strides is not None:
                traversal_time = self.data.time
        except _TrialEnd as end:
            reason, detail = end.reason, end.detail
            if reason is None:  # reached 10 m mid-stride
                traversal_time = self.data.time
        success = reason is None and (
            self._distance() >= self.options.traversal_m or self.options.max_strides is not None
        )
        return TrialResult(
            robot=self.robot.name,
            condition=self.condition,
            course_seed=self.course_seed,
            success=success,
            failure_reason=reason,
            failure_detail=detail,
            distance_m=self._distance(),
            traversal_time_s=float(self.data.time),
            strides=self.strides,
            sim_steps=self.steps,
            wall_time_s=time.perf_counter() - wall0,
            params=self.gait.to_dict(),
            metrics=self.metrics.result(traversal_time if success else None),
            min_wrench_margin_n=self.min_margin,
            wrench_threshold_n=self.wrench_monitor.threshold,
            time_outside_set_s=self.time_outside_s,
            modifications=self.modifications,
            nominal_failure=self.nominal_failure,
        )

    def _spline(self, plan: StridePlan, n_steps: int):
        t = np.arange(n_steps) * self.dt
        spline = CubicSpline(plan.times, plan.q, axis=0, bc_type="clamped")
        return spline(t), spline(t, 1), spline(t, 2)

    def _events(self, plan: StridePlan, n_steps: int) -> list[tuple[int, int, int]]:
        """(step, kind, limb) of the gripper events: 0 release (adhesion off), 1 gripper
        free (sigma_2 starts), 2 grasp (adhesion on, sigma_5), 3 grasp done."""
        events: list[tuple[int, int, int]] = []
        for k, name in enumerate(self.robot.limb_names):
            st = plan.schedule.swing_window(name)[0] + plan.swings[name].stage_times
            events += [
                (int(round(st[0] / self.dt)), 0, k),
                (int(round(st[1] / self.dt)), 1, k),
                (int(round(st[4] / self.dt)), 2, k),
                (min(int(round(st[5] / self.dt)), n_steps - 1), 3, k),
            ]
        return sorted(events)

    def _execute(self, plan: StridePlan, stance: StanceState, wall0: float) -> StanceState:
        """Run one stride at 1 kHz. Per step only the controller runs in Python; signals
        are copied into per-stride buffers, and monitors, metrics and callbacks work on
        chunks of CHUNK_STEPS steps."""
        model, data, idx, opts = self.model, self.data, self.index, self.options
        n_steps = int(round(plan.duration_s / self.dt)) + 1
        q_des, qd_des, qdd_des = self._spline(plan, n_steps)
        events = self._events(plan, n_steps)
        self._feedback, feedback_calls = self._feedback_schedule(plan, n_steps, events)
        feedback_steps = sorted(feedback_calls)
        fb = 0
        next_feedback = feedback_steps[0] if feedback_steps else n_steps
        contacts = dict(stance.contacts)
        self._stride_anchors = [
            (contacts[name].anchor, plan.targets[name]) for name in self.robot.limb_names
        ]
        for k, name in enumerate(self.robot.limb_names):
            self.collisions.allow(k, {contacts[name].anchor.id, plan.targets[name].id})
        for t0, t1, score in plan.configurations:
            self.metrics.add_configuration_score(score, t1 - t0)
        rec = self.recorder
        rec.start_stride(n_steps)
        ev = 0
        frame_every = (
            max(1, int(round(1.0 / (opts.frame_rate_hz * self.dt)))) if opts.frame_callback else 0
        )
        progress_every = int(round(0.1 / self.dt))
        controller = self.controller
        step1, step2 = mujoco.mj_step1, mujoco.mj_step2
        correction, q_cmd = self.correction, self._q_cmd
        sens, tau_buf, qvel_buf, q_buf = rec.sens, rec.tau, rec.qvel, rec.q
        rec.free[:n_steps] = self.swinging_free  # events update it from their step on
        # views of MjData buffers (they never move): no per-step attribute lookups
        sensordata, motor_force = data.sensordata, data.actuator_force[idx.motor_slice]
        qvel_limb, qpos_limb = data.qvel[idx.dof_slice], data.qpos[idx.qpos_slice]
        ctrl_log = opts.ctrl_log
        # MuJoCo counts bad states and controls; auto-reset is disabled, so any count ends
        # the trial as diverged at the step it happens (live views of data.warning)
        bad_qacc, bad_ctrl, bad_qvel, bad_qpos = (data.warning[w] for w in kernel.BAD_STATE_WARNINGS)
        next_event = events[0][0] if events else n_steps
        loop = self._loop
        if loop is not None:
            ctrl_rec = np.zeros((n_steps, model.nu)) if ctrl_log is not None else None
        done = 0  # steps of this stride completed
        try:
            s = 0
            while s < n_steps:
                if s >= next_event:
                    while ev < len(events) and events[ev][0] <= s:
                        _, kind, k = events[ev]
                        ev += 1
                        self._event(kind, k, plan, contacts, q_des, qd_des, qdd_des, s)
                    next_event = events[ev][0] if ev < len(events) else n_steps
                if s == next_feedback:
                    self._swing_feedback(plan, q_des, s, feedback_calls[s])
                    fb += 1
                    next_feedback = feedback_steps[fb] if fb < len(feedback_steps) else n_steps
                # the steps up to the next event, feedback call or chunk end
                end = min(next_event, next_feedback, n_steps, (s // CHUNK_STEPS + 1) * CHUNK_STEPS)
                if loop is not None:
                    reached = loop.run(s, end, q_des, qd_des, qdd_des,
                                       sens, tau_buf, qvel_buf, q_buf, ctrl_rec)
                    if ctrl_log is not None:
                        ctrl_log.extend(ctrl_rec[s:reached].copy())
                    if reached < end:
                        done = reached + 1
                        raise _bad_state(data)
                    done = s = end
                else:
                    for step in range(s, end):
                        np.add(q_des[step], correction, out=q_cmd)
                        step1(model, data)
                        controller.apply(data, q_cmd, qd_des[step], qdd_des[step])
                        step2(model, data)
                        done = step + 1
                        if bad_qacc.number or bad_ctrl.number or bad_qvel.number or bad_qpos.number:
                            raise _bad_state(data)
                        sens[step] = sensordata
                        tau_buf[step] = motor_force
                        qvel_buf[step] = qvel_limb
                        q_buf[step] = qpos_limb
                        if ctrl_log is not None:
                            ctrl_log.append(data.ctrl.copy())
                    s = end
                if done % CHUNK_STEPS == 0 or done == n_steps:
                    self.steps += done - rec.written
                    rec.written = done
                    self._chunk(done, contacts, wall0, frame_every, progress_every)
        finally:
            self.steps += done - rec.written
            rec.written = done
            rec.flush(self.metrics)
        end = plan.base.sample(np.array([plan.duration_s]))
        return StanceState(end.positions[0], end.rotations[0], contacts, q_des[-1].copy())

    def _chunk(self, n_done: int, contacts, wall0: float, frame_every: int, progress_every: int) -> None:
        """Monitors and bookkeeping for the steps recorded since the last chunk."""
        data, opts = self.data, self.options
        rec = self.recorder
        lo = rec.checked
        rec.checked = n_done
        # divergence: MuJoCo's auto-reset is disabled; a bad state ends the trial
        if not np.isfinite(data.qacc).all():
            raise _TrialEnd("diverged", f"non-finite or huge acceleration at t={data.time:.3f} s")
        if opts.record_every and self.steps % opts.record_every < CHUNK_STEPS:
            wrench = rec.filtered_wrench(n_done - 1)
            self.series.append(
                (data.time, self._distance(), float(np.linalg.norm(data.qvel[0:3])),
                 *(wrench if wrench is not None else np.full(6, np.nan)),
                 self.wrench_monitor.last_margin, *self.stance_mask.astype(float))
            )
        lost = self.grasp_monitor.update_block(
            rec.touch(lo, n_done), rec.proximity(lo, n_done), self.stance_mask
        )
        if lost is not None:
            name = self.robot.limb_names[lost]
            raise _TrialEnd("grasp_lost", f"limb {name} detached at t={data.time:.3f} s")
        if self.collisions.enabled:
            collision = self.collisions.check(data)
            if collision is not None:
                raise _TrialEnd(collision.reason, collision.detail)
        self._check_wrench(contacts, rec.filtered_wrench(n_done - 1, rec.monitor_window))
        if frame_every and self.steps % frame_every < CHUNK_STEPS:
            opts.frame_callback(self.model, data)
        if self.steps % progress_every < CHUNK_STEPS:
            if opts.progress:
                opts.progress(self._distance(), self.strides, data.time)
            wall_budget, sim_budget = opts.wall_time_budget_s, opts.sim_time_budget_s
            if wall_budget is not None and time.perf_counter() - wall0 > wall_budget:
                raise _TrialEnd("timeout", f"wall-time budget {wall_budget:g} s exceeded")
            if sim_budget is not None and data.time > sim_budget:
                raise _TrialEnd("timeout", f"simulated-time budget {sim_budget:g} s exceeded")
        if self._distance() >= self.options.traversal_m:
            raise _TrialEnd(None)

    def _event(self, kind, k, plan, contacts, q_des, qd_des, qdd_des, s) -> None:
        data, idx = self.data, self.index
        name = self.robot.limb_names[k]
        if kind == 0:
            data.ctrl[idx.adhesion[k]] = 0.0
            self.stance_mask[k] = False
        elif kind == 1:
            self.swinging_free[k] = True
            self.recorder.free[s:, k] = True
        elif kind == 2:
            data.ctrl[idx.adhesion[k]] = 1.0
            self.swinging_free[k] = False
            self.recorder.free[s:, k] = False
        else:
            if data.sensordata[idx.touch_adr[k]] <= 0.0:
                raise _TrialEnd(
                    "grasp_lost",
                    f"limb {name} missed its re-grasp of anchor {plan.targets[name].id}",
                )
            contacts[name] = self._measured_contact(k, plan.targets[name])
            self.collisions.allow(k, {plan.targets[name].id})
            self.stance_mask[k] = True
            cols = slice(6 * k, 6 * k + 6)
            q_des[s:, cols] += self.correction[cols]  # bake the swing feedback in
            self.correction[cols] = 0.0
            self._rebase(plan, contacts, q_des, qd_des, qdd_des, s)

    def _feedback_schedule(
        self, plan: StridePlan, n_steps: int, events: list[tuple[int, int, int]]
    ) -> tuple[dict[int, tuple], dict[int, list[int]]]:
        """When each swinging limb's feedback runs in this stride, and its planned pose.

        A limb is in swing from its release event to its grasp-done event; in that window
        its feedback runs every SWING_FEEDBACK_FINE steps in the approach and the grasp
        and every SWING_FEEDBACK_EVERY steps before. The planned swing time, stage, gripper
        position and rotation at every SWING_FEEDBACK_FINE-th step are sampled once per
        stride, in one vectorized call per limb.

        Returns:
            per limb index (swing time, stage, position, rotation) arrays indexed by
            ``step // SWING_FEEDBACK_FINE``, and per feedback step the limbs that run.
        """
        steps = np.arange(0, n_steps, SWING_FEEDBACK_FINE)
        window = {(kind, k): step for step, kind, k in events}
        samples: dict[int, tuple] = {}
        calls: dict[int, list[int]] = {}
        for k, name in enumerate(self.robot.limb_names):
            swing = plan.swings.get(name)
            if swing is None or (0, k) not in window:
                continue
            local_t = steps * self.dt - plan.schedule.swing_window(name)[0]
            stages = swing.stage_at(local_t)
            sample = swing.sample(local_t)
            samples[k] = (local_t, stages, sample.positions, sample.rotations)
            in_swing = (steps >= window[(0, k)]) & (steps < window[(3, k)])
            due = in_swing & ((stages >= 4) | (steps % SWING_FEEDBACK_EVERY == 0))
            for step in steps[due]:
                calls.setdefault(int(step), []).append(k)
        return samples, calls

    def _swing_feedback(self, plan: StridePlan, q_des: np.ndarray, s: int, limbs: list[int]) -> None:
        """Track the planned world-frame gripper path from the measured base pose.

        The base is not actuated: its pose drifts from the plan (by centimetres in long
        two-contact phases). The swing limbs re-solve their IK against the measured base
        pose (the relative anchor pose a perception module would provide) and the low-passed
        difference is added to their planned joint targets: every SWING_FEEDBACK_EVERY steps
        in the transit, every SWING_FEEDBACK_FINE steps at full gain in the approach and the
        grasp. During the grasp stage a gripper that does not touch yet keeps moving along
        the contact normal into the rail (a guarded approach, up to GRASP_SEARCH_M).
        """
        data, idx = self.data, self.index
        base_R = data.xmat[idx.base_body].reshape(3, 3)
        base_p = data.xpos[idx.base_body]
        i = s // SWING_FEEDBACK_FINE
        for k in limbs:
            name = self.robot.limb_names[k]
            times, stages, positions, rotations = self._feedback[k]
            local_t, stage = times[i], int(stages[i])
            fine = stage >= 4
            target, rotation = positions[i], rotations[i]
            if stage == 5 and data.sensordata[idx.touch_adr[k]] <= 0.0:
                st = plan.swings[name].stage_times
                depth = GRASP_SEARCH_M * min(1.0, (local_t - st[4]) / max(st[5] - st[4], 1e-9))
                target = target - rotation[:, 2] * depth
            cols = slice(6 * k, 6 * k + 6)
            q_plan = q_des[s, cols]
            q = self.planner.iks[name].solve_one(
                base_R.T @ (target - base_p),
                base_R.T @ rotation,
                q_plan + self.correction[cols],
            )
            if q is not None:
                gain = 1.0 if fine else SWING_FEEDBACK_GAIN
                self.correction[cols] += gain * ((q - q_plan) - self.correction[cols])

    def _rebase(self, plan: StridePlan, contacts, q_des, qd_des, qdd_des, s) -> None:
        """Re-solve every stance limb's remaining targets after a re-grasp.

        The base is unactuated: while few limbs hold it (two-contact phases have no moment
        capacity about their contact line) it drifts from the plan. After each grasp the
        rest of the stride's base trajectory starts from the measured base pose and blends
        back to the planned one by the end of the stride (quintic weight), and all stance
        limbs are re-solved against it and their measured gripper poses. The new targets
        are blended in over REGRASP_BLEND_S, so nothing jumps and the limbs stop fighting
        each other over a base pose they cannot reach.
        """
        n_steps = len(q_des)
        if s >= n_steps - 2:
            return
        data, idx = self.data, self.index
        t = np.arange(s, n_steps) * self.dt
        grid = np.unique(np.concatenate([[t[0]], plan.times[plan.times > t[0]], [t[-1]]]))
        if len(grid) < 3:
            return
        planned = plan.base.sample(grid)
        p_err = data.xpos[idx.base_body] - planned.positions[0]
        R_meas = data.xmat[idx.base_body].reshape(3, 3)
        rot_err = Rotation.from_matrix(R_meas @ planned.rotations[0].T).as_rotvec()
        xb = np.clip((t - t[0]) / REGRASP_BLEND_S, 0.0, 1.0)
        wb = 1.0 - (10 * xb**3 - 15 * xb**4 + 6 * xb**5)
        wbd = -(30 * xb**2 - 60 * xb**3 + 30 * xb**4) / REGRASP_BLEND_S
        wbdd = -(60 * xb - 180 * xb**2 + 120 * xb**3) / REGRASP_BLEND_S**2
        for k, name in enumerate(self.robot.limb_names):
            if not self.stance_mask[k]:
                continue
            swing_start = plan.schedule.swing_window(name)[0]
            # limbs that swing later keep their plan from their swing on: the offset
            # fades out by their swing start; the others follow it to the stride end
            horizon = swing_start if swing_start > grid[0] else grid[-1]
            n_h = int(np.searchsorted(t, horizon, side="right"))
            g = grid[grid <= horizon]
            if len(g) < 3 or n_h < 2:
                continue
            span = max(g[-1] - g[0], REBASE_MIN_S)
            x = np.clip((g - g[0]) / span, 0.0, 1.0)
            w = 1.0 - (10 * x**3 - 15 * x**4 + 6 * x**5)
            rows = slice(0, len(g))
            p_b = planned.positions[rows] + w[:, None] * p_err
            R_b = Rotation.from_rotvec(w[:, None] * rot_err).as_matrix() @ planned.rotations[rows]
            contact = contacts[name]
            cols = slice(6 * k, 6 * k + 6)
            P = np.einsum("nji,nj->ni", R_b, contact.position - p_b)
            R = np.einsum("nji,jk->nik", R_b, contact.rotation)
            q_grid, ok, _ = self.planner.iks[name].solve_many(P, R, q_des[s, cols])
            if not ok.all():
                continue  # keep the planned targets; the monitor watches the grasp
            if horizon < grid[-1]:  # end exactly on the planned targets at the swing start
                q_grid[-1] = q_des[min(s + n_h - 1, n_steps - 1), cols]
            spline = CubicSpline(g, q_grid, axis=0, bc_type="clamped")
            th = t[:n_h]
            new_q, new_qd, new_qdd = spline(th), spline(th, 1), spline(th, 2)
            offset = q_des[s, cols] - new_q[0]
            end = s + n_h
            q_des[s:end, cols] = new_q + wb[:n_h, None] * offset
            qd_des[s:end, cols] = new_qd + wbd[:n_h, None] * offset
            qdd_des[s:end, cols] = new_qdd + wbdd[:n_h, None] * offset

    def _stance_key(self) -> tuple[tuple[str, bool], ...]:
        """The touching grippers and whether each is engaged: a stance limb always (its
        grasp monitor watches the touch), a swinging one while its touch sensor reads a
        force, engaged when its adhesion is on."""
        data, idx = self.data, self.index
        key = []
        for k, name in enumerate(self.robot.limb_names):
            if self.stance_mask[k]:
                key.append((name, True))
            elif data.sensordata[idx.touch_adr[k]] > 0.0:
                key.append((name, bool(data.ctrl[idx.adhesion[k]] > 0.0)))
        return tuple(key)

    def _stance_contacts(self, key, contacts) -> dict[str, tuple[np.ndarray, np.ndarray, bool]]:
        """Gripper centre, anchor normal and engagement of every limb in ``key``."""
        out = {}
        for name, engaged in key:
            k = self.robot.limb_names.index(name)
            if self.stance_mask[k]:
                c = contacts[name]
                out[name] = (c.position, c.anchor.normal, True)
                continue
            centre = self.data.site_xpos[self.index.ee_site[k]].copy()
            anchors = self._stride_anchors[k] if self._stride_anchors else (contacts[name].anchor,)
            anchor = min(anchors, key=lambda a: float(np.linalg.norm(a.position - centre)))
            out[name] = (centre, anchor.normal, engaged)
        return out

    def _check_wrench(self, contacts, wrench_world: np.ndarray | None) -> None:
        """Eq. (1) for the current stance, in the world frame about the robot COM."""
        if wrench_world is None:
            return
        if not self.stance_mask.any():
            raise _TrialEnd("grasp_lost", "no limb is holding")
        data = self.data
        com = data.subtree_com[self.index.base_body]
        key = self._stance_key()
        monitor = self.wrench_monitor
        if not self.options.record_every:  # the time series records every exact margin
            # the query is skipped where a bound proves it would change nothing: no new
            # minimum, no failure, not outside the set (a 1e-6 N slack covers the
            # rounding of the bound)
            bound = monitor.lower_bound(key, com, wrench_world) - 1e-6
            if bound >= self.min_margin and bound >= -monitor.threshold and bound >= 0.0:
                return
        if not monitor.current(key):
            monitor.rebuild(key, self._stance_contacts(key, contacts), com)
        margin = monitor.margin(com, wrench_world)
        self.min_margin = min(self.min_margin, margin)
        if margin < 0.0:
            self.time_outside_s += CHUNK_STEPS * self.dt
        if monitor.infeasible(margin):
            raise _TrialEnd(
                "wrench_infeasible", f"wrench residual {-margin:.1f} N at t={data.time:.3f} s"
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


def run_trial_job(job: dict[str, Any]) -> dict[str, Any]:
    """Run a study job (a plain dict, see :mod:`microgait.study.jobs`) and return its result.

    The job carries the robot spec as data, the gait parameters, the course seed and the
    budgets; the result is ``TrialResult.to_dict()``.
    """
    from microgait.planning.gait import gait_from_dict
    from microgait.robots.spec import robot_from_dict

    robot = robot_from_dict(job["robot"])
    gait = gait_from_dict(job["params"])
    options = TrialOptions(
        wall_time_budget_s=job.get("wall_time_budget_s"),
        sim_time_budget_s=job.get("sim_time_budget_s"),
        max_strides=job.get("max_strides"),
        traversal_m=float(job.get("traversal_m", TRAVERSAL_M)),
    )
    result = run_trial(robot, int(job["course_seed"]), gait, job.get("condition", "custom"), options)
    out = result.to_dict()
    out["robot"] = job.get("robot_name", out["robot"])
    return out

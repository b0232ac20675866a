"""``microgait/HandrailCrawl-v0``: joint-level control at 50 Hz over the 1 kHz tracker.

Action (a flat ``Box``, docs/rl.md): the robot's ``n_joints`` joint targets then one
adhesion command per gripper.

* ``action_mode="absolute"``: joint position targets [rad] within the joints' limits, and
  adhesion commands in [0, 1] (the actuator's command: 1 pulls with the full 260 N);
* ``action_mode="residual"``: joint offsets [rad] in ``+-residual_scale_rad`` added to the
  planner's targets (:mod:`microgait.envs.reference`), and adhesion offsets in [-1, 1]
  added to the planner's adhesion (then clipped to [0, 1]); the zero action follows the
  plan, open loop.

Each step holds the action for one control period (``control_hz``, 50 Hz: 20 simulation
steps). The joint targets ramp linearly from the last period's to the new ones over the
period (the target speed is that ramp's slope, its acceleration zero; in residual mode
the ramp of the residual adds to the planner's 1 kHz targets, speeds and accelerations),
and the computed-torque law of Eq. (3) tracks them at 1 kHz. The monitors check every
period (:mod:`microgait.envs.joint_world`).

Observation (a ``Dict``): joint positions [rad] and velocities [rad/s], the base state,
each gripper's touch [N] and range [m] (-1: nothing in range), the holding flags, each
gripper's pose and its ``N_NEAREST`` nearest anchors' poses in the base frame, the
smallest wrench margin so far [N], and in residual mode the planner's next targets.
"""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np
from gymnasium import spaces

from microgait.constants import TRAVERSAL_M
from microgait.envs import fast
from microgait.envs._base import BUDGET, FAILED, RUNNING, TRAVERSED, MicrogaitEnv
from microgait.envs.joint_world import JointLevelWorld
from microgait.envs.observe import BASE_SIZE, MARGIN_CAP_N, POSE_SIZE, box
from microgait.envs.reference import PlannedReference, PlannedStride
from microgait.envs.reward import RewardWeights
from microgait.errors import ConfigError
from microgait.outcome import FailureReason
from microgait.planning.stride import PlanningFailure
from microgait.robots.spec import RobotSpec

log = logging.getLogger(__name__)

#: Default control rate [Hz] (20 simulation steps of 1 ms per period).
CONTROL_HZ = 50.0
#: Default episode budget [control periods] (150 s at 50 Hz; a baseline 10 m traversal
#: takes about 90 s).
MAX_STEPS = 7500
#: Default bound of a residual joint offset [rad].
RESIDUAL_SCALE_RAD = 0.1
#: Anchors observed per gripper (the nearest to it).
N_NEAREST = 2
ACTION_MODES = ("absolute", "residual")


class HandrailCrawlEnv(MicrogaitEnv):
    """Joint-level crawling on a randomized course (see the module docstring).

    Args:
        robot, condition, gait_overrides, traversal_m, reward_weights, render_mode: see
            :class:`~microgait.envs._base.MicrogaitEnv` (the gait sets the controller's
            gains, the monitor and, in residual mode, the planner).
        action_mode: ``"absolute"`` or ``"residual"``.
        control_hz: control rate [Hz]; 1 kHz must be a whole multiple of it.
        max_steps: episode budget [control periods]: the episode truncates after it.
        residual_scale_rad: bound of a residual joint offset [rad].
    """

    def __init__(
        self,
        robot: str | RobotSpec = "ypp",
        condition: str = "baseline",
        gait_overrides: dict[str, Any] | None = None,
        traversal_m: float = TRAVERSAL_M,
        action_mode: str = "absolute",
        control_hz: float = CONTROL_HZ,
        max_steps: int = MAX_STEPS,
        residual_scale_rad: float = RESIDUAL_SCALE_RAD,
        reward_weights: RewardWeights | dict[str, float] | None = None,
        render_mode: str | None = None,
    ) -> None:
        super().__init__(robot, condition, gait_overrides, traversal_m, reward_weights, render_mode)
        if action_mode not in ACTION_MODES:
            raise ConfigError("action_mode", f"one of {ACTION_MODES}, got {action_mode!r}")
        self.action_mode = action_mode
        self.residual = action_mode == "residual"
        dt = 1e-3  # the scene's step (set_physics_options); checked at reset
        steps = 1.0 / (float(control_hz) * dt)
        if not (math.isfinite(steps) and steps >= 1.0 and abs(steps - round(steps)) < 1e-9):
            raise ConfigError(
                "control_hz", f"1 kHz must be a whole multiple of it, got {control_hz!r}"
            )
        self.steps_per_period = int(round(steps))
        self._fraction = np.arange(1, self.steps_per_period + 1)[:, None] / self.steps_per_period
        self.control_hz = float(control_hz)
        self.metadata = {**self.metadata, "render_fps": self.control_hz}  # a frame per step
        if int(max_steps) < 1:
            raise ConfigError("max_steps", f"must be at least 1, got {max_steps!r}")
        self.max_steps = int(max_steps)
        if not (math.isfinite(residual_scale_rad) and residual_scale_rad > 0.0):
            raise ConfigError("residual_scale_rad", f"must be positive, got {residual_scale_rad!r}")
        joints = [j for limb in self.robot.limbs for j in limb.joints]
        self.n_joints = len(joints)
        self.joint_low = np.radians([j.range_deg[0] for j in joints])
        self.joint_high = np.radians([j.range_deg[1] for j in joints])
        L = self.n_limbs
        if self.residual:
            low = np.concatenate([np.full(self.n_joints, -residual_scale_rad), -np.ones(L)])
            high = -low
        else:
            low = np.concatenate([self.joint_low, np.zeros(L)])
            high = np.concatenate([self.joint_high, np.ones(L)])
        self.action_space = spaces.Box(
            low.astype(np.float32), high.astype(np.float32), dtype=np.float32
        )
        observation = {
            "joint_position": box((self.n_joints,)),
            "joint_velocity": box((self.n_joints,)),
            "base": box((BASE_SIZE,)),
            "touch": box((L,), 0.0),
            "range": box((L,), -1.0),
            "holding": spaces.MultiBinary(L),
            "gripper": box((L, POSE_SIZE)),
            "anchors": box((L, N_NEAREST, POSE_SIZE)),
            "margin": box((1,)),
        }
        if self.residual:
            observation["reference"] = box((self.n_joints + L,))
        self.observation_space = spaces.Dict(observation)
        # where each piece lies in the flat observation fast.fill_observation writes
        self._layout: dict[str, tuple[int, int, tuple[int, ...]]] = {}
        start = 0
        for key in (
            "joint_position",
            "joint_velocity",
            "base",
            "touch",
            "range",
            "gripper",
            "anchors",
            "margin",
        ):
            shape = tuple(observation[key].shape or ())
            size = int(np.prod(shape))
            self._layout[key] = (start, start + size, shape)
            start += size
        self._obs_size = start
        self._fill = fast.functions()[1]
        self._low = self.action_space.low.astype(np.float64)
        self._high = self.action_space.high.astype(np.float64)
        self.world: JointLevelWorld | None = None
        self.reference: PlannedReference | None = None
        self.steps = 0
        self._planned: tuple[int, list[PlannedStride]] | None = None
        self._last_residual = np.zeros(self.n_joints)
        self._last_target = np.zeros(self.n_joints)

    # -- gymnasium ---------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        course_seed = self._course_seed(seed, options)
        runner = self._new_runner(course_seed)
        if abs(runner.dt * self.steps_per_period * self.control_hz - 1.0) > 1e-9:
            raise ConfigError("control_hz", f"the scene's step {runner.dt} s does not divide it")
        self.world = JointLevelWorld(runner, self.steps_per_period)
        anchors = runner.course.anchors
        self._anchor_xyz = np.array([a.position for a in anchors])
        self._anchor_R = np.array([a.rotation for a in anchors])
        idx = runner.index
        self._sites = np.asarray(idx.ee_site, dtype=np.int64)
        self._sensor_adr = np.concatenate([idx.touch_adr, idx.range_adr]).astype(np.int64)
        self._sensor_low = np.concatenate([np.zeros(self.n_limbs), -np.ones(self.n_limbs)])
        self.steps = 0
        self._last_target = runner.data.qpos[runner.index.qpos_slice].copy()
        self._last_residual = np.zeros(self.n_joints)
        if self.residual:
            if self._planned is None or self._planned[0] != course_seed:
                self._planned = (course_seed, [])
            self.reference = PlannedReference(
                runner.planner, runner.stance, runner.dt, self._planned[1]
            )
        self.rewards.reset(*self._totals())
        return self._observation(), self._info()

    def step(
        self, action: np.ndarray
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        world = self.world
        if world is None:
            raise RuntimeError("call reset() before step()")
        if self._outcome != RUNNING:
            return self._finished_step()
        action = np.asarray(action, dtype=np.float64).reshape(-1)
        if action.shape != (self.n_joints + self.n_limbs,):
            raise ValueError(f"action of shape {action.shape}, expected {self.action_space.shape}")
        if math.isnan(action.sum()):  # NaN (or inf - inf) reads as 0; inf is clipped
            action = np.nan_to_num(action)
        action = np.minimum(np.maximum(action, self._low), self._high)
        try:
            failure = world.period(self._targets(world, action))
        except PlanningFailure as error:
            failure = (error.reason, error.detail)
        except Exception as error:
            log.exception("period %d of course %s raised", self.steps, self.course_seed)
            failure = (FailureReason.ERROR, f"{type(error).__name__}: {error}")
        self.steps += 1
        if self.reference is not None:
            self.strides = self.reference.strides_done
        totals = self._totals()
        if failure is not None:
            self._fail(*failure)
        elif totals[0] >= self.traversal_m:
            self._outcome = TRAVERSED
        elif self.steps >= self.max_steps:
            self._outcome = BUDGET
        if self._outcome != RUNNING:
            world.flush()  # the metrics of the whole episode
        failed = self._outcome == FAILED
        reward = self.rewards.step(*totals, failed=failed)
        truncated = self._outcome in (TRAVERSED, BUDGET)
        return self._observation(), reward, failed, truncated, self._info()

    def _targets(self, world: JointLevelWorld, action: np.ndarray) -> np.ndarray:
        """Write the period's joint targets and derivatives to ``world``'s next rows;
        returns the adhesion commands."""
        q, qd, qdd = world.targets()
        joints, adhesion = action[: self.n_joints], action[self.n_joints :]
        last = self._last_target if self.reference is None else self._last_residual
        change = joints - last
        # the ramp from the last period's targets (or residuals) to the new ones
        np.multiply(self._fraction, change, out=q)
        q += last
        rate = change * self.control_hz
        if self.reference is None:
            self._last_target = joints
            qd[:] = rate
            qdd[:] = 0.0
            return adhesion
        self._last_residual = joints
        ref_q, ref_qd, ref_qdd, ref_adhesion = self.reference.window(self.steps_per_period)
        q += ref_q
        np.add(ref_qd, rate, out=qd)
        qdd[:] = ref_qdd
        # the plan's command at the period's end holds for the whole period
        return np.minimum(np.maximum(ref_adhesion[-1] + adhesion, 0.0), 1.0)

    # -- observation and info ----------------------------------------------------------
    def _work_j(self) -> float:
        return 0.0 if self.world is None else self.world.work_j

    def _observation(self) -> dict[str, np.ndarray]:
        runner, world = self._require_runner(), self.world
        assert world is not None
        data, idx = runner.data, runner.index
        base = idx.base_body
        world.update_ranges()
        flat = np.empty(self._obs_size, dtype=np.float32)
        self._fill(
            flat,
            (data.qpos[idx.qpos_slice], data.qvel[idx.dof_slice], data.qpos[0:7], data.qvel[0:6]),
            (data.sensordata, self._sensor_adr, self._sensor_low),
            (data.site_xpos, data.site_xmat, self._sites),
            (data.xpos[base], data.xmat[base].reshape(3, 3), runner.x_start),
            (self._anchor_xyz, self._anchor_R, world.nearest_index[:, :N_NEAREST]),
            (float(runner.wrench_check.min_margin), MARGIN_CAP_N),
        )
        obs = {key: flat[lo:hi].reshape(shape) for key, (lo, hi, shape) in self._layout.items()}
        obs["holding"] = world.holding.astype(np.int8)
        if self.residual:
            reference = np.zeros(self.n_joints + self.n_limbs, dtype=np.float32)
            if self._outcome == RUNNING and self.reference is not None:
                try:
                    q, adhesion = self.reference.peek()
                    reference[: self.n_joints], reference[self.n_joints :] = q, adhesion
                except Exception:  # noqa: BLE001 - the next step meets it again and records it
                    pass  # (a planning failure, or an error)
            obs["reference"] = reference
        return obs

    def _info(self) -> dict[str, Any]:
        info = self._common_info()
        info["steps"] = self.steps
        info["holding"] = None if self.world is None else self.world.holding.copy()
        if self._outcome != RUNNING:
            info["episode_result"] = self.result().to_dict()
        return info

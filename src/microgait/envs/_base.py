"""What both environments share: the robot and gait, the course of a reset, the trial's
world (a :class:`~microgait.execution.trial.TrialRunner`), the episode's end, the reward,
the info dict and the renderer."""

from __future__ import annotations

import dataclasses
import logging
from typing import Any

import gymnasium as gym
import numpy as np

from microgait.constants import TRAVERSAL_M
from microgait.courses.handrails import MAX_SEED
from microgait.envs.render import EnvFrames, frame_of
from microgait.envs.reward import RewardTracker, RewardWeights
from microgait.errors import ConfigError
from microgait.execution.result import Outcome, TrialResult
from microgait.execution.scene import Scene, build_scene
from microgait.execution.trial import TrialOptions, TrialRunner
from microgait.outcome import FailureReason
from microgait.planning.gait import condition_params
from microgait.robots import load_robot
from microgait.robots.spec import RobotSpec

log = logging.getLogger(__name__)

#: Courses a reset without a seed draws from: seeds 0 .. COURSE_SEEDS - 1.
COURSE_SEEDS = 2**31 - 1
#: How the episode ended, as ``info["outcome"]``: still running, a failure, the traversal
#: done, or the step (stride) budget spent.
RUNNING, FAILED, TRAVERSED, BUDGET = "running", "failed", "traversed", "budget"


class MicrogaitEnv(gym.Env):
    """The part of both environments that is not their spaces or their step.

    Args:
        robot: a builtin robot name (``ypp``, ``rpp``) or a :class:`RobotSpec`.
        condition: the study condition whose gait parameters the episode uses.
        gait_overrides: GaitParams fields that replace the condition's.
        traversal_m: the base advance that ends an episode as traversed [m].
        reward_weights: the reward's weights (a :class:`RewardWeights` or its fields).
        render_mode: None or ``"rgb_array"``.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 30}  # noqa: RUF012

    def __init__(
        self,
        robot: str | RobotSpec = "ypp",
        condition: str = "baseline",
        gait_overrides: dict[str, Any] | None = None,
        traversal_m: float = TRAVERSAL_M,
        reward_weights: RewardWeights | dict[str, float] | None = None,
        render_mode: str | None = None,
    ) -> None:
        super().__init__()
        self.robot = load_robot(robot) if isinstance(robot, str) else robot
        self.condition = condition
        self.gait = condition_params(condition, gait_overrides)
        if not (np.isfinite(traversal_m) and traversal_m > 0.0):
            raise ConfigError("traversal_m", f"must be finite and positive, got {traversal_m!r}")
        self.traversal_m = float(traversal_m)
        if isinstance(reward_weights, dict):
            reward_weights = RewardWeights(**reward_weights)
        self.reward_weights = reward_weights or RewardWeights()
        self.rewards = RewardTracker(self.reward_weights)
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ConfigError("render_mode", f"one of {self.metadata['render_modes']} or None")
        self.render_mode = render_mode
        self.n_limbs = len(self.robot.limbs)
        self.runner: TrialRunner | None = None
        self.course_seed: int | None = None
        self.strides = 0  # the overlay's stride count
        self._scene: tuple[int, Scene] | None = None
        self._frames: EnvFrames | None = None
        self._reason: FailureReason | None = None
        self._detail: str | None = None
        self._outcome = RUNNING

    # -- reset -------------------------------------------------------------------------
    def _course_seed(self, seed: int | None, options: dict[str, Any] | None) -> int:
        """The course of a reset: ``options["course_seed"]``, else the reset's seed, else
        one drawn from the environment's generator (seeded by the last seed)."""
        if options and options.get("course_seed") is not None:
            value = options["course_seed"]
        elif seed is not None:
            value = seed
        else:
            value = int(self.np_random.integers(0, COURSE_SEEDS))
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise ConfigError("course_seed", f"must be an integer, got {value!r}")
        if not 0 <= int(value) <= MAX_SEED:
            raise ConfigError("course_seed", f"must lie in [0, {MAX_SEED}], got {value}")
        return int(value)

    def _new_runner(self, course_seed: int) -> TrialRunner:
        """A fresh trial on the course (its compiled scene is kept for the next reset)."""
        if self._scene is None or self._scene[0] != course_seed:
            from microgait.courses import generate_course

            g = self.gait
            scene = build_scene(
                self.robot,
                generate_course(course_seed),
                g.base_height_m,
                g.stance_length_m,
                g.grasp_yaw,
                g.limb_collisions,
            )
            self._scene = (course_seed, scene)
        options = TrialOptions(traversal_m=self.traversal_m)
        runner = TrialRunner(
            self.robot, course_seed, self.gait, self.condition, options, scene=self._scene[1]
        )
        self.runner, self.course_seed, self.strides = runner, course_seed, 0
        self._reason, self._detail, self._outcome = None, None, RUNNING
        if self._frames is not None:
            self._frames.close()
            self._frames = None
        return runner

    # -- the episode's end -------------------------------------------------------------
    def _fail(self, reason: FailureReason, detail: str | None) -> None:
        self._reason, self._detail, self._outcome = FailureReason(reason), detail, FAILED

    @property
    def failure_reason(self) -> FailureReason | None:
        """Why the episode failed (None: it did not, or goes on)."""
        return self._reason

    def result(self) -> TrialResult:
        """The episode as a trial result: the trial's metrics over the steps run, with
        the episode's end (a stride or step budget reads ``completed_strides``)."""
        result = self._require_runner().result()
        if self._outcome == RUNNING:
            return result
        outcome = {
            FAILED: Outcome.FAILED,
            TRAVERSED: Outcome.TRAVERSED,
            BUDGET: Outcome.COMPLETED_STRIDES,
        }[self._outcome]
        return dataclasses.replace(
            result,
            success=self._outcome == TRAVERSED,
            outcome=outcome.value,
            failure_reason=None if self._reason is None else self._reason.value,
            failure_detail=self._detail,
        )

    def _finished_step(self) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """A step of an episode that has ended: nothing changes, no reward."""
        self.rewards.step(*self._totals(), failed=False)  # its terms: zeros
        failed = self._outcome == FAILED
        return self._observation(), 0.0, failed, not failed, self._info()

    def _observation(self) -> dict[str, np.ndarray]:
        raise NotImplementedError

    def _info(self) -> dict[str, Any]:
        raise NotImplementedError

    def _require_runner(self) -> TrialRunner:
        if self.runner is None:
            raise RuntimeError("call reset() before step()")
        return self.runner

    def _work_j(self) -> float:
        """The mechanical work so far [J]."""
        return float(self._require_runner().metrics.work)

    def _totals(self) -> tuple[float, float, float, float]:
        """Advance [m], work [J], smallest wrench margin [N] and simulated time [s] so far."""
        runner = self._require_runner()
        return (
            float(runner.data.qpos[0]) - runner.x_start,
            self._work_j(),
            float(runner.wrench_check.min_margin),
            float(runner.data.time),
        )

    def _common_info(self) -> dict[str, Any]:
        distance, work, margin, sim_time = self._totals()
        return {
            "course_seed": self.course_seed,
            "outcome": self._outcome,
            "failure_reason": None if self._reason is None else self._reason.value,
            "failure_detail": self._detail,
            "distance_m": distance,
            "sim_time_s": sim_time,
            "mechanical_work_j": work,
            "min_wrench_margin_n": margin,
            "reward_terms": dict(self.rewards.terms),
        }

    # -- rendering ---------------------------------------------------------------------
    def render(self) -> np.ndarray | None:
        """The current frame, (480, 640, 3) uint8, for ``render_mode="rgb_array"``."""
        if self.render_mode != "rgb_array" or self.runner is None:
            return None
        runner = self.runner
        if self._frames is None:
            self._frames = EnvFrames(runner.model, runner.data, runner.index, self.robot, self)
            self._frames.x_start = runner.x_start
        return frame_of(self._frames, runner.data)

    def close(self) -> None:
        if self._frames is not None:
            self._frames.close()
            self._frames = None
        super().close()

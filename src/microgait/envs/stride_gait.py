"""``microgait/StrideGait-v0``: one step chooses one stride's gait decisions.

The planner (:class:`~microgait.planning.stride.StridePlanner`, with its plan modification
module) plans the stride with the chosen decisions and the trial's 1 kHz executor runs it
whole (:meth:`~microgait.execution.trial.TrialRunner.stride`), with the trial's monitors.

Action (a ``Dict``; docs/rl.md):

* ``swing_order``: ``Discrete(n! + 1)``: ``i < n!`` swings the limbs in
  ``all_orders(limbs)[i]`` (the 24 orders of a quadruped; the order is fixed: the plan
  modification module may refine target anchors, never the order); ``n!``
  (:data:`OPT_ORDER` for a quadruped) is the planner's ``opt`` policy (the best Eq. (2)
  score, the other orders tried on failure);
* ``overlap``: ``Box(0, 0.5)``, the phase overlap fraction of swing pairs (1-2), (3-4);
* ``stride_length_m`` (option ``decide_stride_length``): ``Box(0.3, 0.6)`` [m];
* ``max_base_speed_m_s`` (option ``decide_base_speed``): ``Box(0.10, 0.15)`` [m/s].

The boxes span the paper's values (overlap 0.3, 0.5 and opt capped at 0.5; stride 0.3 and
0.6 m; speed 0.10 and 0.15 m/s). Continuous values are rounded to a grid (overlap and
stride length to 0.01, speed to 0.005 m/s): a float32 0.3 is the baseline's 0.3, and one
planner per distinct decision is built and kept for the episode.

:func:`expert_action` is the condition's own decision (for ``baseline``: the ``opt`` order
and overlap 0.3): taken at every step it reproduces ``run_trial(robot, seed, gait,
condition)`` exactly (the environment then plans with the trial's own planner).
"""

from __future__ import annotations

import logging
import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
from gymnasium import spaces

from microgait.constants import TRAVERSAL_M
from microgait.envs._base import BUDGET, FAILED, RUNNING, TRAVERSED, MicrogaitEnv
from microgait.envs.observe import (
    BASE_SIZE,
    POSE_SIZE,
    anchor_poses_in_base,
    base_pose,
    base_state,
    box,
    clipped_margin,
)
from microgait.envs.reward import RewardWeights
from microgait.errors import ConfigError
from microgait.outcome import FailureReason
from microgait.planning.coordination import all_orders, canonical_order
from microgait.planning.gait import GaitParams, gait_from_dict
from microgait.planning.stride import StanceState, StridePlan, StridePlanner
from microgait.robots.spec import RobotSpec

log = logging.getLogger(__name__)

#: ``swing_order`` of the planner's opt policy for a quadruped (24 orders: 0 .. 23).
OPT_ORDER = 24
#: The paper's ranges of the decisions: overlap fraction [-], stride length [m], maximum
#: base speed [m/s].
OVERLAP_RANGE = (0.0, 0.5)
STRIDE_LENGTH_RANGE_M = (0.3, 0.6)
BASE_SPEED_RANGE_M_S = (0.10, 0.15)
#: Grid points per unit the continuous decisions are rounded to (0.01, 0.01 m, 0.005 m/s).
OVERLAP_PER_UNIT = 100
STRIDE_LENGTH_PER_M = 100
BASE_SPEED_PER_M_S = 200
#: Default stride budget of an episode (a 10 m traversal takes 17 strides of 0.6 m).
MAX_STRIDES = 60
#: Candidate anchors observed per limb: the next ones ahead of its anchor on its side.
N_CANDIDATES = 3
#: Planners kept per episode (one per distinct decision, least recently used dropped).
PLANNER_CACHE = 64


def _on_grid(value: float, per_unit: int, bounds: tuple[float, float]) -> float:
    """``value`` clipped to ``bounds`` and rounded to ``1 / per_unit`` (the double
    nearest to the grid point: ``round(x * n) / n`` is correctly rounded)."""
    x = float(np.clip(float(np.asarray(value).reshape(-1)[0]), *bounds))
    return round(x * per_unit) / per_unit


@dataclass(frozen=True)
class Decision:
    """One stride's gait decisions, on the action grid.

    Attributes:
        order: index into ``all_orders(limbs)``, or ``n!`` for the opt policy.
        overlap: overlap fraction [-].
        stride_length_m: prescribed stride length [m].
        max_base_speed_m_s: maximum base travel speed [m/s].
    """

    order: int
    overlap: float
    stride_length_m: float
    max_base_speed_m_s: float


class _PlanWatch:
    """A planner that remembers its last plan (the executed stride's order, overlap)."""

    def __init__(self, planner: StridePlanner) -> None:
        self.planner = planner
        self.last: StridePlan | None = None

    def plan(self, stance: StanceState, deadline: float | None = None) -> StridePlan:
        self.last = None
        self.last = self.planner.plan(stance, deadline)
        return self.last


class StrideGaitEnv(MicrogaitEnv):
    """Stride-level gait decisions on a randomized course (see the module docstring).

    Args:
        robot, condition, gait_overrides, traversal_m, reward_weights, render_mode: see
            :class:`~microgait.envs._base.MicrogaitEnv`; the condition's overlap must be
            a number (the action's overlap replaces it).
        max_strides: stride budget: the episode truncates after this many strides.
        decide_stride_length: the action also sets the stride length.
        decide_base_speed: the action also sets the maximum base speed.
    """

    def __init__(
        self,
        robot: str | RobotSpec = "ypp",
        condition: str = "baseline",
        gait_overrides: dict[str, Any] | None = None,
        traversal_m: float = TRAVERSAL_M,
        max_strides: int = MAX_STRIDES,
        decide_stride_length: bool = False,
        decide_base_speed: bool = False,
        reward_weights: RewardWeights | dict[str, float] | None = None,
        render_mode: str | None = None,
    ) -> None:
        super().__init__(robot, condition, gait_overrides, traversal_m, reward_weights, render_mode)
        if self.gait.overlap == "opt":
            raise ConfigError(
                "condition", "StrideGait needs a numeric overlap (the action sets it)"
            )
        if int(max_strides) < 1:
            raise ConfigError("max_strides", f"must be at least 1, got {max_strides!r}")
        self.max_strides = int(max_strides)
        self.decide_stride_length = bool(decide_stride_length)
        self.decide_base_speed = bool(decide_base_speed)
        self.orders = all_orders(self.robot.limb_names)
        self.opt_order = len(self.orders)
        action: dict[str, spaces.Space] = {
            "swing_order": spaces.Discrete(self.opt_order + 1),
            "overlap": box((1,), *OVERLAP_RANGE),
        }
        if self.decide_stride_length:
            action["stride_length_m"] = box((1,), *STRIDE_LENGTH_RANGE_M)
        if self.decide_base_speed:
            action["max_base_speed_m_s"] = box((1,), *BASE_SPEED_RANGE_M_S)
        self.action_space = spaces.Dict(action)
        L = self.n_limbs
        self.observation_space = spaces.Dict(
            {
                "stance": box((L, POSE_SIZE)),
                "candidates": box((L, N_CANDIDATES, POSE_SIZE)),
                "candidate_mask": spaces.MultiBinary((L, N_CANDIDATES)),
                "base": box((BASE_SIZE,)),
                "margin": box((1,)),
                "grasp": spaces.MultiBinary(L),
            }
        )
        self._planners: OrderedDict[tuple, StridePlanner] = OrderedDict()
        self._last_plan: StridePlan | None = None

    # -- the decisions -----------------------------------------------------------------
    def condition_order(self) -> int:
        """The condition's own ``swing_order`` action (opt, or its canonical order)."""
        if self.gait.swing_order == "opt":
            return self.opt_order
        return self.orders.index(canonical_order(self.robot, self.gait.swing_order))

    def expert_action(self) -> dict[str, Any]:
        """The condition's own decisions as an action (see :func:`expert_action`)."""
        g = self.gait
        action: dict[str, Any] = {
            "swing_order": self.condition_order(),
            "overlap": np.array([g.overlap], dtype=np.float32),
        }
        if self.decide_stride_length:
            action["stride_length_m"] = np.array([g.stride_length_m], dtype=np.float32)
        if self.decide_base_speed:
            action["max_base_speed_m_s"] = np.array([g.max_base_speed_m_s], dtype=np.float32)
        return action

    def expert_order(self) -> int:
        """The order the condition's planner would execute from the current stance (an
        index into ``all_orders``): it plans the stride (about as long as planning one
        stride of a trial) and executes nothing."""
        runner = self._require_runner()
        plan = runner.planner.plan(runner.stance)
        return self.orders.index(tuple(plan.schedule.order))

    def decode(self, action: dict[str, Any]) -> Decision:
        """The decisions of an action, on the grid (out-of-range values are clipped)."""
        g = self.gait
        order = int(np.asarray(action["swing_order"]).reshape(-1)[0])
        if not 0 <= order <= self.opt_order:
            raise ConfigError("swing_order", f"must lie in [0, {self.opt_order}], got {order}")
        overlap = _on_grid(action["overlap"], OVERLAP_PER_UNIT, OVERLAP_RANGE)
        stride = g.stride_length_m
        if self.decide_stride_length:
            stride = _on_grid(action["stride_length_m"], STRIDE_LENGTH_PER_M, STRIDE_LENGTH_RANGE_M)
        speed = g.max_base_speed_m_s
        if self.decide_base_speed:
            speed = _on_grid(action["max_base_speed_m_s"], BASE_SPEED_PER_M_S, BASE_SPEED_RANGE_M_S)
        return Decision(order, overlap, stride, speed)

    def _gait_of(self, decision: Decision) -> GaitParams:
        update: dict[str, Any] = {
            "overlap": decision.overlap,
            "stride_length_m": decision.stride_length_m,
            "max_base_speed_m_s": decision.max_base_speed_m_s,
        }
        if decision.order == self.opt_order:
            update["swing_order"] = "opt"
        return gait_from_dict({**self.gait.to_dict(), **update})

    def planner_for(self, decision: Decision) -> StridePlanner:
        """The planner of a decision: the trial's own for the condition's decisions,
        else one built for it (kept for the episode)."""
        runner = self._require_runner()
        gait = self._gait_of(decision)
        if decision.order == self.condition_order() and gait == self.gait:
            return runner.planner
        key = (decision.order, gait.overlap, gait.stride_length_m, gait.max_base_speed_m_s)
        planner = self._planners.get(key)
        if planner is None:
            planner = StridePlanner(self.robot, runner.course, gait)
            if decision.order != self.opt_order:
                planner.fixed_order = self.orders[decision.order]
            self._planners[key] = planner
            if len(self._planners) > PLANNER_CACHE:
                self._planners.popitem(last=False)
        else:
            self._planners.move_to_end(key)
        return planner

    # -- gymnasium ---------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        self._new_runner(self._course_seed(seed, options))
        self._planners.clear()
        self._last_plan = None
        self.rewards.reset(*self._totals())
        return self._observation(), self._info()

    def step(
        self, action: dict[str, Any]
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        runner = self._require_runner()
        if self._outcome != RUNNING:
            return self._finished_step()
        watch = _PlanWatch(self.planner_for(self.decode(action)))
        try:
            runner.stride(cast(StridePlanner, watch))  # stride() calls plan() only
        except Exception as error:
            log.exception("stride %d of course %s raised", runner.strides, self.course_seed)
            self._fail(FailureReason.ERROR, f"{type(error).__name__}: {error}")
        self._last_plan = watch.last
        self.strides = runner.strides
        if self._outcome == RUNNING:
            if runner.ended:
                result = runner.result()
                if result.failure_reason is not None:
                    self._fail(FailureReason(result.failure_reason), result.failure_detail)
                else:
                    self._outcome = TRAVERSED if result.success else BUDGET
            elif self.strides >= self.max_strides:
                self._outcome = BUDGET
        failed = self._outcome == FAILED
        reward = self.rewards.step(*self._totals(), failed=failed)
        truncated = self._outcome in (TRAVERSED, BUDGET)
        return self._observation(), reward, failed, truncated, self._info()

    # -- observation and info ----------------------------------------------------------
    def _observation(self) -> dict[str, np.ndarray]:
        runner = self._require_runner()
        base_p, base_R = base_pose(runner.data, runner.index)
        stance = runner.stance
        held = [stance.contacts[name].anchor for name in self.robot.limb_names]
        held_ids = {a.id for a in held}
        L = self.n_limbs
        candidates = np.zeros((L, N_CANDIDATES, POSE_SIZE), dtype=np.float32)
        mask = np.zeros((L, N_CANDIDATES), dtype=np.int8)
        for k, (limb, anchor) in enumerate(zip(self.robot.limbs, held)):
            ahead = [
                a
                for a in runner.course.side(limb.side)
                if a.pair > anchor.pair and a.id not in held_ids
            ][:N_CANDIDATES]
            candidates[k, : len(ahead)] = anchor_poses_in_base(ahead, base_p, base_R)
            mask[k, : len(ahead)] = 1
        return {
            "stance": anchor_poses_in_base(held, base_p, base_R).astype(np.float32),
            "candidates": candidates,
            "candidate_mask": mask,
            "base": base_state(runner.data, runner.x_start),
            "margin": clipped_margin(runner.wrench_check.min_margin),
            "grasp": runner.grippers.stance.astype(np.int8),
        }

    def _info(self) -> dict[str, Any]:
        info = self._common_info()
        plan = self._last_plan
        info["strides"] = self.strides
        info["swing_order"] = -1 if plan is None else self.orders.index(tuple(plan.schedule.order))
        info["overlap"] = math.nan if plan is None else float(plan.schedule.overlap)
        info["stride_duration_s"] = math.nan if plan is None else float(plan.duration_s)
        if self._outcome != RUNNING:
            info["episode_result"] = self.result().to_dict()
        return info


def expert_action(env: Any) -> dict[str, Any]:
    """The expert's action for a StrideGait environment (wrapped or not): the condition's
    own decisions, i.e. what the condition's trial does (for ``baseline`` the planner
    scores the 24 orders by Eq. (2) and takes the best, at overlap 0.3)."""
    return env.unwrapped.expert_action()

"""``env_steps_per_s``: the environments' speed, and HandrailCrawl's cost over its physics.

Figures (one process, measured side by side):

* ``stride_gait_steps_per_s`` — StrideGait steps (whole strides) per wall second, expert
  actions on a short traversal (planning, the 1 kHz execution and the monitors included);
* ``handrail_crawl_cold_steps_per_s`` — HandrailCrawl control periods per wall second in
  residual mode with zero residuals on a new course: the planner's reference is planned
  as the episode reaches each stride (planning included);
* ``handrail_crawl_steps_per_s`` — the same periods again (the reference is planned once
  per course and kept): the environment alone;
* ``crawl_sim_step_us`` and ``bare_step_us`` — the environment's wall time per simulated
  step, and plain ``mj_step`` of the same periods (each period replayed right after it ran,
  from the state it started in, with the controls of that moment held);
  ``handrail_crawl_overhead_ratio`` = crawl / bare (median over ``repeats`` rounds, with
  their range; target <= 1.3).
"""

from __future__ import annotations

import statistics
import time
from typing import Any

import mujoco
import numpy as np

from microgait.envs.handrail_crawl import CONTROL_HZ, HandrailCrawlEnv
from microgait.envs.stride_gait import StrideGaitEnv

#: Course and traversal of the StrideGait figure [m] (two to three strides).
BENCH_COURSE_SEED = 1
BENCH_TRAVERSAL_M = 1.2
#: Control periods per round of the side-by-side HandrailCrawl measurement, and rounds.
CRAWL_PERIODS = 250
CRAWL_REPEATS = 5


def _stride_gait(robot: str, course_seed: int) -> float:
    env = StrideGaitEnv(robot, traversal_m=BENCH_TRAVERSAL_M)
    env.reset(seed=course_seed)
    steps, done, start = 0, False, time.perf_counter()
    while not done:
        _, _, terminated, truncated, _ = env.step(env.expert_action())
        steps, done = steps + 1, terminated or truncated
    return steps / (time.perf_counter() - start)


def _crawl_round(env: HandrailCrawlEnv, course_seed: int, periods: int) -> tuple[float, float]:
    """Wall time of ``periods`` environment steps from the course's start and of their
    bare replay [s]: after each step, plain ``mj_step`` of the same period from the state
    it started in (with the controls of that moment held), so both see the machine in the
    same few milliseconds."""
    env.reset(seed=course_seed)
    runner = env._require_runner()
    model, data = runner.model, runner.data
    replay = mujoco.MjData(model)
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.empty(mujoco.mj_stateSize(model, spec))
    action = np.zeros(env.n_joints + env.n_limbs, dtype=np.float32)
    env_s = bare_s = 0.0
    for _ in range(periods):
        mujoco.mj_getState(model, data, state, spec)
        start = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(action)
        env_s += time.perf_counter() - start
        mujoco.mj_setState(model, replay, state, spec)
        start = time.perf_counter()
        for _ in range(env.steps_per_period):
            mujoco.mj_step(model, replay)
        bare_s += time.perf_counter() - start
        if terminated or truncated:  # not timed: a reset on the same course
            env.reset(seed=course_seed)
            runner = env._require_runner()
            model, data = runner.model, runner.data
            replay = mujoco.MjData(model)
    return env_s, bare_s


def env_steps_per_s(
    robot: str = "ypp",
    course_seed: int = BENCH_COURSE_SEED,
    periods: int = CRAWL_PERIODS,
    repeats: int = CRAWL_REPEATS,
    control_hz: float = CONTROL_HZ,
) -> dict[str, Any]:
    """Steps per second of both environments and HandrailCrawl's overhead ratio (at
    ``control_hz``, by default the environment's 50 Hz)."""
    out: dict[str, Any] = {"stride_gait_steps_per_s": _stride_gait(robot, course_seed)}
    env = HandrailCrawlEnv(robot, action_mode="residual", control_hz=control_hz)
    env.reset(seed=course_seed)
    action = np.zeros(env.n_joints + env.n_limbs, dtype=np.float32)
    start = time.perf_counter()
    for _ in range(periods):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset(seed=course_seed)
    out["handrail_crawl_cold_steps_per_s"] = periods / (time.perf_counter() - start)
    rounds = [_crawl_round(env, course_seed, periods) for _ in range(repeats)]
    sim_steps = periods * env.steps_per_period
    crawl_us = [1e6 * e / sim_steps for e, _ in rounds]
    bare_us = [1e6 * b / sim_steps for _, b in rounds]
    ratios = [e / b for e, b in rounds]
    out["handrail_crawl_steps_per_s"] = periods / statistics.median(e for e, _ in rounds)
    out["crawl_sim_step_us"] = statistics.median(crawl_us)
    out["bare_step_us"] = statistics.median(bare_us)
    out["handrail_crawl_overhead_ratio"] = statistics.median(ratios)
    out["handrail_crawl_overhead_ratio_range"] = (min(ratios), max(ratios))
    out["control_hz"] = env.control_hz
    env.close()
    return out


if __name__ == "__main__":  # pragma: no cover
    for key, value in env_steps_per_s().items():
        print(f"{key:38} {value}")

"""``microgait bench``: where a trial's time goes, measured side by side in one run.

Figures (medians over repeats, with min/max):

* ``bare_step_us`` — ``mj_step`` of the walking scene replaying a recorded trial's controls
  (grippers attached, contacts as in the trial);
* ``contact_free_step_us`` — the same replay with contacts disabled (the floor);
* ``trial_step_us`` — a trial's wall time per simulated step (planning, IK, control,
  monitor, metrics included); ``overhead_ratio`` = trial / bare, ``contact_ratio`` = bare /
  contact-free;
* ``plan_stride_ms`` — planning one stride (all layers, 24 opt orders scored);
  ``score_orders_ms`` — the scoring of the 24 orders alone;
* ``trials_per_core_hour`` — 10 m trials per core-hour at the measured trial speed;
* ``parallel_efficiency`` — throughput of 2 worker processes over twice that of 1;
* ``peak_rss_mb`` — peak resident memory of this process;
* ``rss_growth_mb_per_100_trials`` — growth of one worker's resident memory over a series
  of trials (a least-squares slope over trials 3..n, scaled to 100 trials; flat is ~0).
"""

from __future__ import annotations

import os
import resource
import statistics
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import mujoco
import numpy as np

from microgait.execution import kernel
from microgait.execution.trial import TrialOptions, TrialRunner, run_trial_job
from microgait.planning.gait import condition_params
from microgait.robots import load_robot

#: Traversal of the benchmark trials [m] (two to three strides).
BENCH_TRAVERSAL_M = 1.2
#: Traversal of the memory-growth trials [m] (one to two strides each).
MEMORY_TRAVERSAL_M = 0.4


def _stats(values: list[float]) -> dict[str, float]:
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


def _replay(model: mujoco.MjModel, home: np.ndarray, ctrl: np.ndarray, contacts: bool) -> float:
    """Seconds per step of plain mj_step replaying ``ctrl`` (n, nu)."""
    model = mujoco.MjModel.from_xml_string("<mujoco/>") if model is None else model
    saved = int(model.opt.disableflags)
    if not contacts:
        model.opt.disableflags = saved | int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    try:
        data = mujoco.MjData(model)
        data.qpos[:] = home
        mujoco.mj_forward(model, data)
        start = time.perf_counter()
        for row in ctrl:
            data.ctrl[:] = row
            mujoco.mj_step(model, data)
        return (time.perf_counter() - start) / len(ctrl)
    finally:
        model.opt.disableflags = saved


def _job(robot: str, seed: int) -> dict[str, Any]:
    spec = load_robot(robot)
    return {
        "robot_name": robot,
        "robot": spec.to_dict(),
        "condition": "baseline",
        "params": condition_params("baseline").to_dict(),
        "course_seed": seed,
        "study_seed": 0,
        "traversal_m": BENCH_TRAVERSAL_M,
    }


def _rss_mb() -> float:
    """Current resident set size of this process [MB] (Linux /proc; peak elsewhere)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except OSError:
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def rss_series(robot: str, n_trials: int) -> list[float]:
    """RSS [MB] after each of ``n_trials`` short trials run one after another in this
    process (different courses, as a study worker runs them)."""
    series = []
    for seed in range(n_trials):
        job = _job(robot, seed)
        job["traversal_m"] = MEMORY_TRAVERSAL_M
        run_trial_job(job)
        series.append(_rss_mb())
    return series


def memory_growth(robot: str, n_trials: int = 12) -> dict[str, float]:
    """Resident memory of a fresh worker process over ``n_trials`` trials [MB]: after the
    first and the last trial, the maximum, and the growth per 100 trials (least-squares
    slope over trials 3..n: the first ones import modules and fill caches)."""
    with ProcessPoolExecutor(1) as pool:
        series = pool.submit(rss_series, robot, n_trials).result()
    tail = np.array(series[2:])
    slope = float(np.polyfit(np.arange(len(tail)), tail, 1)[0]) if len(tail) > 1 else 0.0
    return {
        "trials": n_trials,
        "rss_after_first_mb": series[0],
        "rss_after_last_mb": series[-1],
        "rss_max_mb": max(series),
        "growth_mb_per_100_trials": slope * 100.0,
    }


def _throughput(jobs: list[dict[str, Any]], workers: int) -> float:
    """Trials per second of a pool of ``workers`` processes, started and warmed first."""
    with ProcessPoolExecutor(workers) as pool:
        list(pool.map(_warm_job, range(workers)))
        start = time.perf_counter()
        list(pool.map(run_trial_job, jobs))
        return len(jobs) / (time.perf_counter() - start)


def _warm_job(_: int) -> None:
    """Import what a trial needs (module loading is not trial throughput); the sleep keeps
    this worker busy so that every worker gets one warm-up job."""
    import microgait.execution.trial  # noqa: F401

    time.sleep(0.2)


def _parallel_efficiency(robot: str, n_trials: int = 8) -> float:
    """Throughput of 2 workers over twice that of 1, on ``n_trials`` copies of one trial
    (equal jobs: the figure measures contention, not how unequal trials pack)."""
    jobs = [_job(robot, 0)] * n_trials
    return _throughput(jobs, 2) / (2.0 * _throughput(jobs, 1))


def run_bench(
    robot: str = "ypp", repeats: int = 3, parallel: bool = True, memory_trials: int = 12
) -> dict[str, Any]:
    """Measure every figure (see the module docstring)."""
    gait = condition_params("baseline")
    trial_us, bare_us, free_us, plan_ms, score_ms, steps_per_m = [], [], [], [], [], []
    for r in range(repeats):
        log: list[np.ndarray] = []
        runner = TrialRunner(
            load_robot(robot),
            r,
            gait,
            "baseline",
            TrialOptions(traversal_m=BENCH_TRAVERSAL_M, ctrl_log=log),
        )
        home = runner.data.qpos.copy()
        planner = runner.planner
        scores_fn = planner.scorer.scores

        def timed_scores(*args: Any, _fn: Any = scores_fn) -> Any:
            t = time.perf_counter()
            out = _fn(*args)
            score_ms.append((time.perf_counter() - t) * 1e3)
            return out

        setattr(planner.scorer, "scores", timed_scores)  # time the scoring in place
        plan_fn = planner.plan

        def timed_plan(stance: Any, deadline: float | None = None, _fn: Any = plan_fn) -> Any:
            t = time.perf_counter()
            out = _fn(stance, deadline)
            plan_ms.append((time.perf_counter() - t) * 1e3)
            return out

        setattr(planner, "plan", timed_plan)
        result = runner.run()
        trial_us.append(result.wall_time_s / max(result.sim_steps, 1) * 1e6)
        steps_per_m.append(result.sim_steps / max(result.distance_m, 1e-9))
        ctrl = np.array(log)
        bare_us.append(_replay(runner.model, home, ctrl, contacts=True) * 1e6)
        free_us.append(_replay(runner.model, home, ctrl, contacts=False) * 1e6)
    out: dict[str, Any] = {
        "robot": robot,
        "step_loop": "compiled"
        if kernel.available()
        else f"python ({kernel.unavailable_reason()})",
        "bare_step_us": _stats(bare_us),
        "contact_free_step_us": _stats(free_us),
        "trial_step_us": _stats(trial_us),
        "overhead_ratio": _stats([t / b for t, b in zip(trial_us, bare_us)]),
        "contact_ratio": _stats([b / f for b, f in zip(bare_us, free_us)]),
        "plan_stride_ms": _stats(plan_ms),
        "score_orders_ms": _stats(score_ms),
        "trials_per_core_hour": _stats(
            [3600.0 / (t * 1e-6 * s * 10.0) for t, s in zip(trial_us, steps_per_m)]
        ),
        "planning_share": _stats(
            [
                sum(plan_ms)
                / 1e3
                / (
                    statistics.mean(trial_us)
                    * 1e-6
                    * sum(steps_per_m)
                    / len(steps_per_m)
                    * BENCH_TRAVERSAL_M
                    * repeats
                )
            ]
        ),
    }
    if parallel and (os.cpu_count() or 1) >= 2:
        out["parallel_efficiency"] = _stats([_parallel_efficiency(robot)])
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    if memory_trials >= 4:
        out["rss_growth_mb_per_100_trials"] = memory_growth(robot, memory_trials)[
            "growth_mb_per_100_trials"
        ]
    return out


def format_bench(result: dict[str, Any]) -> str:
    lines = [f"microgait bench ({result['robot']}, medians [min, max])"]
    for key, value in result.items():
        if isinstance(value, dict):
            lines.append(
                f"  {key:<22} {value['median']:10.3f}   [{value['min']:.3f}, {value['max']:.3f}]"
            )
        elif isinstance(value, float):
            lines.append(f"  {key:<22} {value:10.3f}")
        elif key == "step_loop":
            lines.append(f"  {key:<22} {value}")
    return "\n".join(lines)

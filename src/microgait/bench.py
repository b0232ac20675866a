"""``microgait bench``: where a trial's time goes, measured side by side in one run.

Any robot (``--robot``: a built-in or a robot TOML file). Figures (medians over repeats,
with min/max); every ratio is taken within one repeat, from figures measured
interleaved, so the machine's drifting speed cancels. A repeat runs its trial and the
trial's replays twice, alternating (trial, bare, physics, contact-free, then again), and
each figure is the better of its two runs: the same estimator on both sides of a ratio,
which a single trial against the best of two replays was not (a passing disturbance of
the machine then inflated the trial alone):

* ``bare_step_us`` — ``mj_step`` of the walking scene replaying a recorded trial's controls
  (grippers attached, contacts and sensors as in the trial);
* ``physics_step_us`` — the same replay with MuJoCo's sensors disabled (``mjDSBL_SENSOR``):
  the physics floor; ``sensor_overhead_ratio`` = bare / physics;
* ``contact_free_step_us`` — the replay with contacts disabled; ``contact_ratio`` = bare /
  contact-free (the five-point grippers' contacts are part of the simulated physics);
* ``trial_step_us`` — a trial's wall time per simulated step (planning, IK, control,
  monitors, metrics included); ``overhead_ratio`` = trial / bare, ``floor_ratio`` = trial /
  physics;
* ``plan_stride_ms`` — planning one stride (all layers, the opt orders scored: the 24 of
  a quadruped, the beam search's of a hexapod); ``score_orders_ms`` — that scoring alone; ``planning_share`` — planning's
  share of the trial's wall time;
* ``trials_per_core_hour`` — 10 m trials per core-hour at the measured trial speed;
* ``parallel_efficiency`` — throughput of 2 worker processes over twice that of 1 (warm
  pools, equal jobs, the 1- and 2-worker runs interleaved);
* ``study_floor_ratio`` (``--study``) — the wall time of a 2-worker study of 20 10 m trials
  over (its simulated steps × ``physics_step_us`` / 2);
* ``env_steps_per_s`` — steps per second of the Gymnasium environments (when gymnasium is
  installed), and the joint-level one's overhead over the MuJoCo steps it runs;
* ``peak_rss_mb`` — peak resident memory of this process;
* ``rss_growth_mb_per_100_trials`` — growth of one worker's resident memory over a series
  of trials (a least-squares slope over the series' second half, scaled to 100 trials;
  flat is ~0).
"""

from __future__ import annotations

import os
import resource
import statistics
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import mujoco
import numpy as np

from microgait.constants import TRAVERSAL_M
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


def _replay(model: mujoco.MjModel, home: np.ndarray, ctrl: np.ndarray, disable: int = 0) -> float:
    """Seconds per step of plain mj_step replaying ``ctrl`` (n, nu), with the MuJoCo
    features in ``disable`` (``mjtDisableBit`` flags) switched off."""
    saved = int(model.opt.disableflags)
    model.opt.disableflags = saved | disable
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


_SENSORS_OFF = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
_CONTACTS_OFF = int(mujoco.mjtDisableBit.mjDSBL_CONTACT)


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


def memory_growth(robot: str, n_trials: int = 30) -> dict[str, float]:
    """Resident memory of a fresh worker process over ``n_trials`` trials [MB]: after the
    first and the last trial, the maximum, and the growth per 100 trials (least-squares
    slope over the series' second half: the first trials import modules, fill caches,
    compile new kernel signatures and grow the stride buffers to the longest stride, steps
    that a fit over a short series' start read as growth)."""
    with ProcessPoolExecutor(1) as pool:
        series = pool.submit(rss_series, robot, n_trials).result()
    tail = np.array(series[len(series) // 2 :])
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


def _parallel_efficiency(robot: str, n_trials: int = 8, rounds: int = 3) -> list[float]:
    """Throughput of 2 workers over twice that of 1, on ``n_trials`` copies of one trial
    (equal jobs: the figure measures contention, not how unequal trials pack); the 1- and
    2-worker runs alternate ``rounds`` times, and each round gives one ratio (three, so
    that the median is one round's and a round disturbed by the machine cannot move it)."""
    jobs = [_job(robot, 0)] * n_trials
    out = []
    for _ in range(rounds):
        one = _throughput(jobs, 1)
        two = _throughput(jobs, 2)
        out.append(two / (2.0 * one))
    return out


def _study_floor(robot: str, physics_us: float, log: Callable[[str], None]) -> dict[str, float]:
    """A 2-worker study of 20 10 m baseline trials (courses 0-9 of ``robot`` and of the
    other built-in quadruped): its wall time against its physics floor."""
    import tempfile

    from microgait.study.config import study_from_dict
    from microgait.study.ledger import Ledger, ledger_path
    from microgait.study.runner import run_study

    robots = [robot, "rpp" if robot != "rpp" else "ypp"]
    study = study_from_dict(
        {
            "study": {"name": "bench", "courses": list(range(10)), "robots": robots},
            "conditions": {"baseline": {}},
        }
    )
    with tempfile.TemporaryDirectory(prefix="microgait-bench-") as out:
        log("bench: study of 20 trials (10 m, 2 workers) ...")
        start = time.perf_counter()
        run_study(study, out, workers=2, progress=False, report=False)
        wall = time.perf_counter() - start
        with Ledger(ledger_path(out)) as ledger:
            rows = ledger.rows()
    steps = sum(int(r.get("sim_steps") or 0) for r in rows)
    floor = steps * physics_us * 1e-6 / 2.0
    return {
        "study_wall_s": wall,
        "study_sim_steps": float(steps),
        "study_floor_ratio": wall / floor if floor > 0 else float("nan"),
    }


def _timed_trial(
    robot: str, course: int, gait: Any, plan_ms: list[float], score_ms: list[float]
) -> tuple[dict[str, float], mujoco.MjModel, np.ndarray, list[np.ndarray]]:
    """One bench trial on ``course`` with its planning timed in place (each stride's plan
    appended to ``plan_ms``, its order scoring to ``score_ms``): its figures, its model,
    home pose and logged controls (for the replays)."""
    log_ctrl: list[np.ndarray] = []
    runner = TrialRunner(
        load_robot(robot),
        course,
        gait,
        "baseline",
        TrialOptions(traversal_m=BENCH_TRAVERSAL_M, ctrl_log=log_ctrl),
    )
    home = runner.data.qpos.copy()
    planner = runner.planner
    scores_fn = planner.scorer.scores
    plans_before = len(plan_ms)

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
    steps = max(result.sim_steps, 1)
    figures = {
        "trial": result.wall_time_s / steps * 1e6,
        "steps_per_m": result.sim_steps / max(result.distance_m, 1e-9),
        "planning_s": sum(plan_ms[plans_before:]) / 1e3,
        "wall_s": result.wall_time_s,
    }
    return figures, runner.model, home, log_ctrl


def run_bench(
    robot: str = "ypp",
    repeats: int = 3,
    parallel: bool = True,
    memory_trials: int = 30,
    study: bool = False,
    log: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Measure every figure (see the module docstring); ``log`` receives a progress line
    per stage (the CLI prints them on stderr)."""
    say = log or (lambda _line: None)
    gait = condition_params("baseline")
    keys = ("trial", "bare", "physics", "free", "steps_per_m", "planning_s", "wall_s")
    m: dict[str, list[float]] = {k: [] for k in keys}
    plan_ms: list[float] = []
    score_ms: list[float] = []
    for r in range(repeats):
        say(
            f"bench: repeat {r + 1}/{repeats}: a {BENCH_TRAVERSAL_M} m trial and its replays, twice"
        )
        # interleaved: trial, bare, physics, contact-free, then all again; each figure is
        # the better of its two (the same estimator for a ratio's both sides)
        runs: list[dict[str, float]] = []
        pairs: dict[str, list[float]] = {"bare": [], "physics": [], "free": []}
        ctrl: np.ndarray | None = None
        for _ in range(2):
            run, model, home, log_ctrl = _timed_trial(robot, r, gait, plan_ms, score_ms)
            runs.append(run)
            if ctrl is None:
                ctrl = np.array(log_ctrl)
            pairs["bare"].append(_replay(model, home, ctrl) * 1e6)
            pairs["physics"].append(_replay(model, home, ctrl, _SENSORS_OFF) * 1e6)
            pairs["free"].append(_replay(model, home, ctrl, _CONTACTS_OFF) * 1e6)
        best = min(runs, key=lambda run: run["trial"])
        for key in ("trial", "steps_per_m", "planning_s", "wall_s"):
            m[key].append(best[key])
        for key, values in pairs.items():
            m[key].append(min(values))
    ratio = {
        "overhead_ratio": [t / b for t, b in zip(m["trial"], m["bare"])],
        "floor_ratio": [t / p for t, p in zip(m["trial"], m["physics"])],
        "sensor_overhead_ratio": [b / p for b, p in zip(m["bare"], m["physics"])],
        "contact_ratio": [b / f for b, f in zip(m["bare"], m["free"])],
        "planning_share": [p / w for p, w in zip(m["planning_s"], m["wall_s"])],
    }
    out: dict[str, Any] = {
        "robot": robot,
        "step_loop": "compiled"
        if kernel.available()
        else f"python ({kernel.unavailable_reason()})",
        "bare_step_us": _stats(m["bare"]),
        "physics_step_us": _stats(m["physics"]),
        "contact_free_step_us": _stats(m["free"]),
        "trial_step_us": _stats(m["trial"]),
        **{key: _stats(values) for key, values in ratio.items()},
        "plan_stride_ms": _stats(plan_ms),
        "score_orders_ms": _stats(score_ms),
        "trials_per_core_hour": _stats(
            [3600.0 / (t * 1e-6 * s * TRAVERSAL_M) for t, s in zip(m["trial"], m["steps_per_m"])]
        ),
    }
    if parallel and (os.cpu_count() or 1) >= 2:
        say("bench: 2-worker efficiency (8 equal trials, 1 and 2 workers interleaved) ...")
        out["parallel_efficiency"] = _stats(_parallel_efficiency(robot))
    if study:
        out.update(_study_floor(robot, statistics.median(m["physics"]), say))
    env = _env_figures(say)
    if env:
        out["env_steps_per_s"] = env
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    if memory_trials >= 4:
        say(f"bench: memory growth over {memory_trials} trials ...")
        out["rss_growth_mb_per_100_trials"] = memory_growth(robot, memory_trials)[
            "growth_mb_per_100_trials"
        ]
    return out


def _env_figures(say: Callable[[str], None]) -> dict[str, Any] | None:
    """The Gymnasium environments' speed (None where gymnasium or the envs are missing)."""
    try:
        from microgait.envs.bench import env_steps_per_s
    except ImportError:
        return None
    say("bench: environment steps per second ...")
    figures: dict[str, Any] = env_steps_per_s()
    return figures


def format_bench(result: dict[str, Any]) -> str:
    lines = [f"microgait bench ({result['robot']}, medians [min, max])"]
    for key, value in result.items():
        if isinstance(value, dict) and "median" in value:
            lines.append(
                f"  {key:<22} {value['median']:10.3f}   [{value['min']:.3f}, {value['max']:.3f}]"
            )
        elif isinstance(value, dict):
            for sub, figure in value.items():
                if isinstance(figure, (int, float)):
                    lines.append(f"  {sub:<22} {figure:10.3f}")
        elif isinstance(value, float):
            lines.append(f"  {key:<22} {value:10.3f}")
        elif key == "step_loop":
            lines.append(f"  {key:<22} {value}")
    return "\n".join(lines)

"""Benchmark of the study executors: trials per minute of LocalExecutor and DaskExecutor.

Run ``python benchmarks/bench_executors.py [--trials N] [--seconds S] [--workers 1 2]``
(needs ``microgait[cluster]``); prints one JSON object.

Every trial is a deterministic busy loop of about ``--seconds`` of one core (the iteration
count is calibrated once in the driver, so every executor runs the same work). For each
executor and worker count it times ``submit_all`` over all trials end to end: starting
the process pool or the local Dask cluster, running, and shutting down. Parallel
efficiency at W workers = throughput(W) / (W x throughput(1)) of the same executor, and
``vs_ideal`` = (trials x trial seconds / W) / wall time (1.0: no overhead at all). Each
case runs ``--repeats`` times and keeps the fastest (other load only slows a run down).
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import platform
import time

#: Iterations of the calibration run of the busy loop.
_CALIBRATION_ITERATIONS = 2_000_000
#: Multiplier of the linear congruential generator of the busy loop (Knuth's MMIX).
_LCG_MULTIPLIER = 6364136223846793005
_LCG_INCREMENT = 1442695040888963407
_MASK_64 = (1 << 64) - 1


def burn(iterations: int, seed: int) -> int:
    """A deterministic busy loop: ``iterations`` steps of a 64-bit LCG (pure Python, GIL-bound)."""
    state = seed
    for _ in range(iterations):
        state = (state * _LCG_MULTIPLIER + _LCG_INCREMENT) & _MASK_64
    return state


def burn_trial(job: dict, iterations: int) -> dict:
    """A trial result whose only cost is :func:`burn` (module level: workers import it)."""
    state = burn(iterations, int(job["course_seed"]))
    return {
        "robot": job["robot_name"],
        "condition": job["condition"],
        "course_seed": job["course_seed"],
        "success": True,
        "failure_reason": None,
        "metrics": {"traversal_time": float(state % 1000)},
    }


def calibrate(seconds: float) -> int:
    """Iterations of :func:`burn` that take ``seconds`` on one core of this machine."""
    burn(_CALIBRATION_ITERATIONS // 10, 0)  # warm up
    started = time.perf_counter()
    burn(_CALIBRATION_ITERATIONS, 0)
    rate = _CALIBRATION_ITERATIONS / (time.perf_counter() - started)
    return int(rate * seconds)


def time_executor(make_executor, jobs: list[dict], trial_fn) -> tuple[float, list]:
    """Wall time [s] of running every job, executor start and shutdown included."""
    started = time.perf_counter()
    executor = make_executor()
    enter = getattr(executor, "__enter__", None)
    if enter is not None:
        enter()
    try:
        results = list(executor.submit_all(jobs, trial_fn))
    finally:
        if enter is not None:
            executor.__exit__(None, None, None)
    return time.perf_counter() - started, results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=16, help="Trials per run.")
    parser.add_argument("--seconds", type=float, default=1.0, help="CPU seconds per trial.")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--repeats", type=int, default=2, help="Runs per case (best kept).")
    args = parser.parse_args()

    from bench_executors import burn_trial as importable_burn_trial  # by reference, not __main__

    from microgait.study.config import apply_overrides, default_study
    from microgait.study.dask_executor import DaskExecutor
    from microgait.study.executors import LocalExecutor, guarded_call
    from microgait.study.jobs import expand_jobs

    load_before = os.getloadavg()[0]
    iterations = calibrate(args.seconds)
    trial_fn = functools.partial(importable_burn_trial, iterations=iterations)
    study = apply_overrides(
        default_study(), robots="ypp", conditions="baseline", courses=f"0:{args.trials}"
    )
    jobs = expand_jobs(study)
    trial_times = []
    expected = {}
    for job in jobs[:3]:
        started = time.perf_counter()
        expected[job["course_seed"]] = guarded_call(trial_fn, job)
        trial_times.append(time.perf_counter() - started)
    trial_s = min(trial_times)

    executors = {"local": LocalExecutor, "dask": lambda w: DaskExecutor(workers=w)}
    cases = [(name, workers) for name in executors for workers in args.workers]
    walls: dict[tuple[str, int], list[float]] = {case: [] for case in cases}
    for _ in range(args.repeats):  # interleaved: drifting load hits every case alike
        for name, workers in cases:
            factory = functools.partial(executors[name], workers)
            wall_s, results = time_executor(factory, jobs, trial_fn)
            walls[name, workers].append(wall_s)
            assert len(results) == len(jobs) and all(r["success"] for _, r in results)
            for job, result in results:  # every executor computes the same thing
                if job["course_seed"] in expected:
                    assert result == expected[job["course_seed"]]
    runs = []
    for (name, workers), times in walls.items():
        wall_s = min(times)  # other load on the machine only ever slows a run down
        runs.append(
            {
                "executor": name,
                "workers": workers,
                "wall_s": round(wall_s, 2),
                "trials_per_min": round(60.0 * len(jobs) / wall_s, 1),
                "vs_ideal": round(len(jobs) * trial_s / workers / wall_s, 3),
            }
        )
    for run in runs:
        one = next(
            r
            for r in runs
            if r["executor"] == run["executor"] and r["workers"] == min(args.workers)
        )
        scale = run["workers"] / one["workers"]
        run["parallel_efficiency"] = round(
            run["trials_per_min"] / (scale * one["trials_per_min"]), 3
        )
    print(
        json.dumps(
            {
                "machine": {
                    "cpus": os.cpu_count(),
                    "python": platform.python_version(),
                    # other jobs on the machine: 1-minute load average before and after
                    "load_before": round(load_before, 2),
                    "load_after": round(os.getloadavg()[0], 2),
                },
                "trials": len(jobs),
                "trial_s": round(trial_s, 3),
                "runs": runs,
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()

"""Planning time per stride on a fixed set of stances (CPU time, so that a loaded machine
disturbs it less than wall time).

    python benchmarks/bench_planning.py [--robot ypp] [--courses 0 1 2] [--repeats 3]

The stances are those the baseline trial plans from on the given courses (1.5 m each);
each repeat plans every one of them again with the same planner. Prints milliseconds per
stride (CPU and wall) of the last repeat and the share of the order scoring.
"""

from __future__ import annotations

import argparse
import time

from microgait.execution.trial import TrialOptions, TrialRunner
from microgait.planning.gait import condition_params
from microgait.robots import load_robot


def stances(robot: str, courses: list[int], condition: str = "baseline") -> list[tuple]:
    """(planner, stance) of every stride of short trials on ``courses``."""
    out: list[tuple] = []
    for seed in courses:
        runner = TrialRunner(
            load_robot(robot),
            seed,
            condition_params(condition),
            condition,
            TrialOptions(traversal_m=1.5),
        )
        planner = runner.planner
        plan = planner.plan

        def record(stance, deadline=None, _plan=plan, _planner=planner):
            out.append((_planner, stance))
            return _plan(stance, deadline)

        setattr(planner, "plan", record)
        runner.run()
        setattr(planner, "plan", plan)
    return out


def time_plans(cases: list[tuple]) -> tuple[float, float]:
    """CPU and wall milliseconds per stride over ``cases``."""
    cpu, wall = time.process_time(), time.perf_counter()
    for planner, stance in cases:
        planner.plan(stance)
    n = len(cases)
    return (time.process_time() - cpu) / n * 1e3, (time.perf_counter() - wall) / n * 1e3


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="ypp")
    parser.add_argument("--courses", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    cases = stances(args.robot, args.courses)
    for r in range(args.repeats):
        cpu_ms, wall_ms = time_plans(cases)
        print(
            f"repeat {r + 1}: {cpu_ms:.1f} ms CPU, {wall_ms:.1f} ms wall per stride "
            f"({len(cases)} strides)"
        )

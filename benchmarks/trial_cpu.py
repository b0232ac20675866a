"""CPU time per simulated step and planning per stride of short baseline trials.

    PYTHONPATH=<checkout>/src python benchmarks/trial_cpu.py [--traversal 1.2]

Prints one JSON line: per trial (robot, simulated steps, strides, CPU us per step with
planning, planning CPU ms per stride). Run it alternately in two checkouts to compare them
side by side (process time, so a loaded machine disturbs it less than wall time).
"""

from __future__ import annotations

import argparse
import json
import time

from microgait.execution.trial import TrialOptions, TrialRunner
from microgait.planning.gait import condition_params
from microgait.robots import load_robot

CASES = (("ypp", "baseline", 0), ("rpp", "baseline", 1))


def measure(traversal_m: float) -> list[tuple]:
    out = []
    for robot, condition, course in CASES:
        runner = TrialRunner(
            load_robot(robot),
            course,
            condition_params(condition),
            condition,
            TrialOptions(traversal_m=traversal_m),
        )
        planning = [0.0]
        plan = runner.planner.plan

        def timed(*args, _plan=plan, _planning=planning, **kwargs):
            t = time.process_time()
            try:
                return _plan(*args, **kwargs)
            finally:
                _planning[0] += time.process_time() - t

        runner.planner.plan = timed  # type: ignore[method-assign]
        c0 = time.process_time()
        result = runner.run()
        cpu = time.process_time() - c0
        out.append(
            (
                robot,
                result.sim_steps,
                result.strides,
                cpu / result.sim_steps * 1e6,
                planning[0] / max(result.strides, 1) * 1e3,
            )
        )
    return out


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--traversal", type=float, default=1.2)
    print(json.dumps(measure(parser.parse_args().traversal)))

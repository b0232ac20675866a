"""Where one trial's wall time goes: timers around each part of the trial loop.

    python benchmarks/bench_sections.py [--robot ypp] [--condition baseline] [--course 0]
                                        [--traversal 3.0] [--repeats 2] [--python-loop]

Prints microseconds per simulated step for the compiled 1 kHz loop, planning, the
per-chunk monitors, the swing feedback, the re-grasp rebasing, the metrics flush and the
rest. The timers wrap the methods of one TrialRunner (a few tenths of a microsecond each);
the first repeat includes warm-up, so read the last.
"""

from __future__ import annotations

import argparse
import collections
import time

from microgait.execution import chunk_check, kernel, stride_run
from microgait.execution import feedback as feedback_module
from microgait.execution.trial import TrialOptions, TrialRunner
from microgait.planning.gait import condition_params
from microgait.robots import load_robot

PARTS = [  # (object attribute path, method, label); nested labels are parts of a part
    ("planner", "plan", "planning"),
    ("@chunk_check", "check_chunk", "monitors per chunk"),
    ("@chunk_check", "check_wrench", "  wrench monitor"),
    ("grasp_monitor", "update_block", "  grasp monitor"),
    ("recorder", "filtered_wrench", "  filtered wrench"),
    ("feedback", "update", "swing feedback"),
    ("feedback", "schedule", "feedback schedule"),
    ("@stride_run", "apply_event", "gripper events"),
    ("@feedback", "rebase", "  re-grasp rebasing"),
    ("@stride_run", "joint_splines", "joint splines"),
    ("recorder", "flush", "metrics flush"),
    ("loop", "run_watched", "compiled 1 kHz loop"),
]


def _wrap(owner, name: str, label: str, acc: collections.Counter) -> None:
    fn = getattr(owner, name)

    def timed(*args, **kwargs):
        t = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            acc[label] += time.perf_counter() - t

    setattr(owner, name, timed)


#: the modules whose functions PARTS wraps by ``@name``
MODULES = {"@feedback": feedback_module, "@chunk_check": chunk_check, "@stride_run": stride_run}


def sections(robot: str, condition: str, course: int, traversal_m: float, compiled: bool):
    acc: collections.Counter = collections.Counter()
    runner = TrialRunner(
        load_robot(robot),
        course,
        condition_params(condition),
        condition,
        TrialOptions(traversal_m=traversal_m, compiled_loop=compiled),
    )
    originals: dict = {}
    for path, name, label in PARTS:
        owner = MODULES[path] if path in MODULES else getattr(runner, path) if path else runner
        if path in MODULES:
            originals.setdefault(owner, {}).setdefault(name, getattr(owner, name))
        if owner is not None:
            _wrap(owner, name, label, acc)
    t = time.perf_counter()
    try:
        result = runner.run()
    finally:
        for module, saved in originals.items():
            for name, fn in saved.items():
                setattr(module, name, fn)
    wall = time.perf_counter() - t
    top = sum(v for k, v in acc.items() if not k.startswith(" "))
    per_step = {label: acc[label] / result.sim_steps * 1e6 for _, _, label in PARTS if label in acc}
    per_step["rest (the loop's Python around the parts)"] = (wall - top) / result.sim_steps * 1e6
    return wall / result.sim_steps * 1e6, result.sim_steps, per_step


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--robot", default="ypp")
    parser.add_argument("--condition", default="baseline")
    parser.add_argument("--course", type=int, default=0)
    parser.add_argument("--traversal", type=float, default=3.0)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--python-loop", action="store_true", help="run the Python loop")
    args = parser.parse_args()
    compiled = not args.python_loop and kernel.available()
    for r in range(args.repeats):
        total, steps, parts = sections(
            args.robot, args.condition, args.course, args.traversal, compiled
        )
        loop = "compiled" if compiled else "python"
        print(f"repeat {r + 1}: {total:.1f} us per step over {steps} steps ({loop} loop)")
        for label, value in parts.items():
            print(f"  {label:44s} {value:6.2f}")

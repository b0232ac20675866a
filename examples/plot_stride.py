"""Plan the first stride of a trial and draw it (docs/img/stride.png).

    python examples/plot_stride.py --robot ypp --course-seed 0 --out docs/img/stride.png
"""

from __future__ import annotations

import argparse

from microgait.execution.trial import TrialRunner
from microgait.planning.figures import plot_stride
from microgait.planning.gait import condition_params
from microgait.robots import load_robot


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--robot", default="ypp")
    parser.add_argument("--course-seed", type=int, default=0)
    parser.add_argument("--condition", default="baseline")
    parser.add_argument("--out", default="stride.png")
    args = parser.parse_args()
    runner = TrialRunner(load_robot(args.robot), args.course_seed, condition_params(args.condition), args.condition)
    plan = runner.planner.plan(runner._initial_stance())
    path = plot_stride(plan, runner.course, args.out,
                       f"{args.robot}, course {args.course_seed}, {args.condition}: first stride")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()

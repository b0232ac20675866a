"""Plan the first stride of a trial and draw it (docs/img/stride.png).

python examples/plot_stride.py --robot ypp --course-seed 0 --out docs/img/stride.png
"""

from __future__ import annotations

import argparse

import microgait
from microgait.planning.figures import plot_stride


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--robot", default="ypp")
    parser.add_argument("--course-seed", type=int, default=0)
    parser.add_argument("--condition", default="baseline")
    parser.add_argument("--out", default="stride.png")
    args = parser.parse_args()
    # the stride from the trial's start stance (a later one: runner.stance of a trial_runner)
    plan = microgait.plan_stride(args.robot, args.course_seed, condition=args.condition)
    course = microgait.generate_course(args.course_seed)
    title = f"{args.robot}, course {args.course_seed}, {args.condition}: first stride"
    path = plot_stride(plan, course, args.out, title)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()

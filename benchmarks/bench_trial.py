"""Trial-level benchmark (same as `microgait bench --json`): step costs, planning, throughput.

python benchmarks/bench_trial.py [--robot ypp] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json

from microgait.bench import run_bench

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--robot", default="ypp")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    print(json.dumps(run_bench(args.robot, args.repeats), indent=2))

"""A small study, read with pandas (``pip install "microgait[data]"``).

    python examples/small_study_pandas.py --out runs/small --courses 0:2

Runs the quick study's 2 m traversals for one robot and two conditions (resumable: run it
again and only missing trials run), then reads the flat trial table (``trials.parquet``
with pyarrow, else ``trials.csv``) and compares the conditions.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

import microgait


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default="runs/small", help="study folder")
    parser.add_argument("--robots", default="ypp")
    parser.add_argument("--conditions", default="baseline,trot")
    parser.add_argument("--courses", default="0:2", help="course seeds A:B")
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()

    summary = microgait.run_study(
        "quick",
        args.out,
        robots=args.robots,
        conditions=args.conditions,
        courses=args.courses,
        workers=args.workers,
    )
    print(f"{summary.total} trials: {summary.succeeded} succeeded, {summary.failed} failed")

    out = Path(args.out)
    parquet = out / "trials.parquet"
    trials = pd.read_parquet(parquet) if parquet.exists() else pd.read_csv(out / "trials.csv")
    print(f"columns: {', '.join(trials.columns)}\n")
    table = trials.groupby(["robot", "condition"]).agg(
        trials=("success", "size"),
        success_rate=("success", "mean"),
        wb_force_rms_n=("wb_force_rms", "mean"),
        mechanical_work_j=("mechanical_work", "mean"),
        min_margin_n=("min_wrench_margin_n", "min"),
    )
    print(table.to_string(float_format=lambda v: f"{v:.3g}"))
    print(f"\nreport: {out / 'report.md'}")


if __name__ == "__main__":
    main()

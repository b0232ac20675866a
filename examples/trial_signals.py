"""One trial and its signals, with the public API only.

    python examples/trial_signals.py --robot ypp --course-seed 0 --strides 2 --out trial.csv

Runs a short trial, prints its outcome and metrics with their units, summarises a few of the
recorded signals (100 Hz numpy arrays) and writes the whole series (.csv, .npz, or .parquet
with the ``[data]`` extra).
"""

from __future__ import annotations

import argparse

import numpy as np

import microgait


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--robot", default="ypp", help="ypp, rpp or a robot TOML file")
    parser.add_argument("--course-seed", type=int, default=0)
    parser.add_argument("--condition", default="baseline", choices=list(microgait.conditions()))
    parser.add_argument("--strides", type=int, default=2)
    parser.add_argument("--out", default="trial.csv", help="series file: .csv, .npz or .parquet")
    args = parser.parse_args()

    result = microgait.run_trial(args.robot, args.course_seed, args.condition, strides=args.strides)
    print(f"{result.robot} / {result.condition} / course {result.course_seed}: {result.outcome}")
    if result.failure_reason:
        print(f"  failed: {result.failure_reason} ({result.failure_detail})")
    for name, value in result.metrics.items():
        print(f"  {name:<20} {value:10.4g} {result.units.get(name, '')}")

    series = result.series
    units = series.units
    print(
        f"\n{series.n_samples} samples over {series['time'][-1]:.2f} s; signals: {', '.join(series)}"
    )
    speed = series["speed"]
    print(f"  base speed: mean {speed.mean():.3f}, max {speed.max():.3f} {units['speed']}")
    force = np.linalg.norm(series["wholebody_wrench"][:, :3], axis=1)
    print(f"  whole-body force: max {np.nanmax(force):.1f} N")
    margin = series["margin"]
    print(f"  wrench margin: min {np.nanmin(margin):.1f} {units['margin']}")
    holding = series["holding"]  # (n, limbs): 1 while the limb holds its grasp
    for k, limb in enumerate(series.limb_names):
        print(f"  {limb} holds {100 * holding[:, k].mean():.0f} % of the time")
    print(f"wrote {series.save(args.out)}")


if __name__ == "__main__":
    main()

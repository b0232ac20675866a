"""Benchmark of microgait.wrench: support functions, margins and the Eq. (2) swing-order sweep.

Run ``PYTHONPATH=src python benchmarks/bench_wrench.py [--repeats N]``; prints one JSON
object with median wall times over the repeats.

The stance is the baseline of the paper: four contacts at about (+-0.45, +-0.9, -0.8) m in
the base frame with normals close to +z, and the same limbs' targets one 0.6 m stride ahead.
For each of the 24 swing orders the configurations are: all four initial contacts, then for
each swing the three stance contacts while it is in the air and the four contacts after it
lands (9 configurations per order, 216 in all), each with its own swing directions (U_s) and
the base-motion directions (U_b).
"""

from __future__ import annotations

import argparse
import itertools
import json
import statistics
import time
from collections.abc import Callable

import numpy as np

from microgait.wrench import (
    ContactModel,
    DisturbanceDirections,
    FeasibleWrenchSet,
    fibonacci_sphere,
    score_configurations,
)

STRIDE_M = 0.6
"""Stride length of the baseline gait [m]."""

HIP_OFFSETS_M = np.array(
    [[0.45, 0.9, -0.8], [-0.45, 0.9, -0.8], [0.45, -0.9, -0.8], [-0.45, -0.9, -0.8]]
)
"""Nominal contact positions of the four limbs in the base frame [m]."""

POSITION_NOISE_M = 0.05
NORMAL_TILT = 0.2
"""Anchor irregularity: position noise [m] and normal tilt (tangent components) [-]."""

N_LIMBS = 4
SEED = 7


def _median_time(function: Callable[[], object], repeats: int, number: int = 1) -> float:
    """Median over repeats of the mean time of ``number`` calls [s]."""
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(number):
            function()
        samples.append((time.perf_counter() - start) / number)
    return statistics.median(samples)


def build_pool(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(8, 3) positions and normals: limbs 0-3 at their current anchors, 4-7 at targets."""
    targets = HIP_OFFSETS_M + np.array([STRIDE_M, 0.0, 0.0])
    positions = np.concatenate([HIP_OFFSETS_M, targets])
    positions = positions + rng.normal(scale=POSITION_NOISE_M, size=positions.shape)
    normals = np.tile([0.0, 0.0, 1.0], (2 * N_LIMBS, 1))
    normals[:, :2] += rng.normal(scale=NORMAL_TILT, size=(2 * N_LIMBS, 2))
    return positions, normals


def swing_order_configurations(
    positions: np.ndarray,
) -> tuple[list[list[int]], list[DisturbanceDirections | None]]:
    """Subsets of the pool and their swing directions for all 24 swing orders."""
    subsets: list[list[int]] = []
    swings: list[DisturbanceDirections | None] = []
    for order in itertools.permutations(range(N_LIMBS)):
        placed = list(range(N_LIMBS))  # pool index of each limb's current contact
        subsets.append(list(placed))
        swings.append(None)
        for limb in order:
            stance = [placed[other] for other in range(N_LIMBS) if other != limb]
            subsets.append(stance)
            force = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
            lever = positions[limb]
            swings.append(DisturbanceDirections(force=force, torque=np.cross(lever, force)))
            placed[limb] = limb + N_LIMBS
            subsets.append(list(placed))
            swings.append(None)
    return subsets, swings


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=21)
    args = parser.parse_args()
    rng = np.random.default_rng(SEED)
    model = ContactModel()
    positions, normals = build_pool(rng)
    stance = FeasibleWrenchSet(positions[:N_LIMBS], normals[:N_LIMBS], model)
    u = fibonacci_sphere(200)
    directions6 = np.concatenate([u, rng.normal(size=(200, 3))], axis=1)
    wrench = np.array([40.0, -10.0, 25.0, 5.0, 30.0, -8.0])  # [N, N m]
    subsets, swings = swing_order_configurations(positions)
    base = DisturbanceDirections(
        force=np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]),
        torque=np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]]),
    )

    def fresh_query() -> tuple[bool, float]:
        wrench_set = FeasibleWrenchSet(positions[:N_LIMBS], normals[:N_LIMBS], model)
        return wrench_set.contains(wrench), wrench_set.margin(wrench)

    table = stance.margin_table()
    repeats = args.repeats
    result = {
        "repeats": repeats,
        "support_6d_200dirs_4contacts_us": 1e6
        * _median_time(lambda: stance.support(directions6), repeats, 50),
        "force_and_torque_support_200dirs_4contacts_us": 1e6
        * _median_time(lambda: (stance.force_support(u), stance.torque_support(u)), repeats, 50),
        "exact_contains_plus_margin_ms": 1e3 * _median_time(fresh_query, repeats),
        "exact_margin_value_n": stance.margin(wrench),
        "fast_margin_table_build_ms": 1e3 * _median_time(stance.margin_table, repeats),
        "fast_margin_query_us": 1e6 * _median_time(lambda: table.margin(wrench), repeats, 1000),
        "fast_margin_value_n": table.margin(wrench),
        "score_24_orders_ms": 1e3
        * _median_time(
            lambda: score_configurations(
                positions, normals, subsets, model=model, swing=swings, base=base
            ),
            repeats,
        ),
        "score_24_orders_configurations": len(subsets),
    }
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()

"""Interlimb coordination: Hildebrand rules of the overlap schedule, durations, orders."""

from __future__ import annotations

import numpy as np
import pytest

from microgait.planning.coordination import (
    QUINTIC_PEAK_RATIO,
    all_orders,
    build_schedule,
    canonical_order,
    optimal_overlap,
    swing_time,
)
from microgait.planning.gait import GaitParams
from microgait.robots import load_robot

ORDER = ("LF", "RF", "RH", "LH")
LENGTHS = {"LF": 0.70, "RF": 0.80, "RH": 0.75, "LH": 0.90}


def test_overlap_only_between_pairs_and_relative_to_shorter_swing() -> None:
    gait = GaitParams(overlap=0.3)
    s = build_schedule(ORDER, LENGTHS, gait, base_duration_s=1.0)
    d, start, end = s.durations_s, s.starts_s, s.ends_s
    # swings 1-2 and 3-4 overlap by 30 % of the shorter swing of the pair
    assert end[0] - start[1] == pytest.approx(0.3 * min(d[0], d[1]))
    assert end[2] - start[3] == pytest.approx(0.3 * min(d[2], d[3]))
    # 2-3 has zero overlap and no gap; the stride ends when swing 4 ends
    assert start[2] == pytest.approx(end[1])
    assert s.stride_duration_s == pytest.approx(end[3])
    assert start[0] == 0.0


def test_swing_durations_proportional_to_displacement() -> None:
    gait = GaitParams(overlap=0.0)
    s = build_schedule(ORDER, LENGTHS, gait, base_duration_s=30.0)  # base-limited: stretched
    moving = s.durations_s - gait.release_time_s - gait.grasp_time_s
    ratios = moving / np.array([LENGTHS[l] for l in ORDER])
    assert np.allclose(ratios, ratios[0])
    assert s.stride_duration_s == pytest.approx(30.0)
    assert not s.swing_limited


def test_swing_speed_limit_sets_the_shortest_stride() -> None:
    gait = GaitParams(overlap=0.3, swing_speed_limit_m_s=1.0)
    s = build_schedule(ORDER, LENGTHS, gait, base_duration_s=0.1)
    assert s.swing_limited
    assert s.k_s_per_m == pytest.approx(QUINTIC_PEAK_RATIO / 1.0)
    assert s.stride_duration_s == pytest.approx(
        swing_time(gait, np.array([LENGTHS[l] for l in ORDER]), s.k_s_per_m, 0.3)
    )


def test_opt_overlap_is_the_minimum_that_fits_the_base() -> None:
    gait = GaitParams(overlap="opt")
    lengths = np.array([LENGTHS[l] for l in ORDER])
    k = QUINTIC_PEAK_RATIO / gait.swing_speed_limit_m_s
    no_overlap = swing_time(gait, lengths, k, 0.0)
    # base needs longer than the swings: no overlap
    assert optimal_overlap(gait, lengths, no_overlap + 1.0) == 0.0
    # base faster: the smallest overlap that makes the swings fit exactly
    target = no_overlap - 0.5
    alpha = optimal_overlap(gait, lengths, target)
    assert 0.0 < alpha < gait.max_overlap
    assert swing_time(gait, lengths, k, alpha) == pytest.approx(target)
    # far too fast: capped at the maximum allowable overlap (50 %)
    assert optimal_overlap(gait, lengths, 0.1) == gait.max_overlap
    s = build_schedule(ORDER, LENGTHS, gait, target)
    assert s.overlap == pytest.approx(alpha) and s.stride_duration_s == pytest.approx(target)


def test_configurations_cover_the_stride_with_the_right_supports() -> None:
    s = build_schedule(ORDER, LENGTHS, GaitParams(overlap=0.3), base_duration_s=1.0)
    configs = s.configurations()
    assert configs[0][0] == 0.0 and configs[-1][1] == pytest.approx(s.stride_duration_s)
    counts = [4 - len(swinging) for _, _, swinging, _ in configs]
    assert counts == [3, 2, 3, 3, 2, 3]  # overlap phases are the two-contact phases
    _, _, swinging, done = configs[2]
    assert swinging == {"RF"} and done == {"LF"}


def test_canonical_orders_and_all_orders() -> None:
    robot = load_robot("ypp")
    assert canonical_order(robot, "amble") == ("LH", "LF", "RH", "RF")
    assert canonical_order(robot, "trot") == ("LF", "RH", "RF", "LH")
    orders = all_orders(robot.limb_names)
    assert len(orders) == 24 and len(set(orders)) == 24

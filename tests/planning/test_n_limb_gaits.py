"""Gaits for N limbs: the canonical hexapod orders, overlap groups, the beam search over
Eq. (2), conditions by limb count, and plan modification on six limbs."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from microgait.errors import ConfigError
from microgait.execution.trial import TrialRunner
from microgait.planning.coordination import (
    all_orders,
    build_schedule,
    canonical_gaits,
    canonical_order,
    optimal_overlap,
    overlap_group_size,
)
from microgait.planning.gait import (
    CONDITIONS,
    GaitParams,
    check_condition,
    condition_params,
    conditions_for,
)
from microgait.planning.orders import (
    BEAM_WIDTH,
    canonical_candidates,
    ranked,
    search_orders,
)
from microgait.robots import load_robot

HEX = ("L1", "L2", "L3", "R1", "R2", "R3")


def test_canonical_hexapod_orders() -> None:
    hex6 = load_robot("hex6")
    assert canonical_gaits(6) == ("tripod", "ripple", "wave")
    assert canonical_gaits(4) == ("amble", "trot")
    # limbs 1 front, 2 middle, 3 hind (by mount x)
    assert canonical_order(hex6, "tripod") == ("L1", "R2", "L3", "R1", "L2", "R3")
    assert canonical_order(hex6, "ripple") == ("L3", "R2", "L2", "R1", "L1", "R3")
    assert canonical_order(hex6, "wave") == ("L3", "L2", "L1", "R3", "R2", "R1")
    assert canonical_candidates(hex6) == [canonical_order(hex6, g) for g in canonical_gaits(6)]


def test_a_gait_for_another_limb_count_is_refused_naming_the_ones_that_apply() -> None:
    with pytest.raises(ConfigError, match=r"trot is a 4-limb gait.*has 6 limbs: use opt, tripod"):
        canonical_order(load_robot("hex6"), "trot")
    with pytest.raises(ConfigError, match=r"tripod is a 6-limb gait.*use opt, amble, trot"):
        canonical_order(load_robot("ypp"), "tripod")


@pytest.mark.parametrize("policy, group", [("tripod", 3), ("ripple", 2), ("wave", 1), ("opt", 2)])
def test_overlap_groups(policy: str, group: int) -> None:
    gait = GaitParams(swing_order=policy, overlap=0.4)
    assert overlap_group_size(policy) == group
    lengths = {name: 0.6 + 0.05 * i for i, name in enumerate(HEX)}
    s = build_schedule(HEX, lengths, gait, base_duration_s=1.0)
    d, start, end = s.durations_s, s.starts_s, s.ends_s
    for i in range(1, 6):
        if i % group:  # a group's later swing overlaps its predecessor
            assert end[i - 1] - start[i] == pytest.approx(0.4 * min(d[i - 1], d[i]))
        else:  # a group's first swing starts when the previous group ends
            assert start[i] == pytest.approx(end[i - 1])
    assert s.stride_duration_s == pytest.approx(end[-1])


def test_a_full_overlap_tripod_swings_three_limbs_together() -> None:
    gait = GaitParams(swing_order="tripod", overlap=1.0)
    s = build_schedule(HEX, dict.fromkeys(HEX, 0.7), gait, base_duration_s=1.0)
    assert np.allclose(s.starts_s[:3], 0.0) and np.allclose(s.starts_s[3:], s.ends_s[0])
    swinging = [len(sw) for _, _, sw, _ in s.configurations()]
    assert max(swinging) == 3


def test_wave_has_no_overlap_to_optimise() -> None:
    gait = GaitParams(swing_order="wave", overlap="opt")
    assert optimal_overlap(gait, np.full(6, 0.7), base_duration_s=0.1) == 0.0


def test_the_beam_search_finds_a_separable_optimum_and_scores_few_orders() -> None:
    # a score that rewards each limb's position in the order: the best order is known
    preferred = {"L1": 0, "R2": 1, "L3": 2, "R1": 3, "L2": 4, "R3": 5}
    calls: list[int] = []

    def score(orders):
        calls.append(len(orders))
        return [-sum((i - preferred[l]) ** 2 for i, l in enumerate(o)) for o in orders]

    scores = search_orders(HEX, score)
    best = ranked(scores)[0]
    assert best == ("L1", "R2", "L3", "R1", "L2", "R3") and scores[best] == 0
    assert len(scores) <= 6 + BEAM_WIDTH * (5 + 4 + 3 + 2 + 1)
    assert len(scores) == sum(calls) and len(calls) <= 6  # one batched call a level
    # the canonical orders join the candidates
    wave = ("L3", "L2", "L1", "R3", "R2", "R1")
    assert wave in search_orders(HEX, score, extra=[wave])


def test_four_limbs_are_scored_exhaustively_in_enumeration_order() -> None:
    limbs = ("LF", "RF", "LH", "RH")
    scores = search_orders(limbs, lambda orders: [float(len(o)) for o in orders])
    assert list(scores) == all_orders(limbs) == list(itertools.permutations(limbs))


def test_conditions_by_limb_count() -> None:
    four, six = conditions_for(4), conditions_for(6)
    assert {"amble", "trot"} <= set(four) and not {"tripod", "ripple", "wave"} & set(four)
    assert {"tripod", "ripple", "wave"} <= set(six) and not {"amble", "trot"} & set(six)
    assert set(CONDITIONS) - {"amble", "trot"} <= set(six)  # the rest apply to any robot
    assert condition_params("tripod").swing_order == "tripod"
    with pytest.raises(ConfigError, match=r"trot applies to 4-limb robots; hex6 has 6 limbs"):
        check_condition("trot", 6, "hex6")
    check_condition("wave", 6)
    with pytest.raises(ConfigError, match="unknown condition"):
        check_condition("gallop", 4)


def test_opt_plans_a_hexapod_stride_through_the_beam_search() -> None:
    runner = TrialRunner(load_robot("hex6"), 0, condition_params("baseline"), "baseline")
    plan = runner.planner.plan(runner.stance)
    scores = runner.planner.last_order_scores
    assert scores is not None and 24 < len(scores) <= 99
    assert tuple(plan.schedule.order) in scores
    assert plan.q.shape[1] == runner.robot.n_joints == 36

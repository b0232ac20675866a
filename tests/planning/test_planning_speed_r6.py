"""Planning round 6: each rewritten path against the computation it replaced.

* the swing schedule (plain-float start loop, sums once) and its configuration intervals
  against a numpy reference of the previous code: bitwise;
* the compiled rail gaps of :func:`rail_safe_lift` against the einsum / point-box
  reference: the same worst sample, gaps within 1e-15 m;
* the swing path points at another lift (:meth:`TransitCurve.with_lift`) against a
  freshly built curve, and the kept transit lengths against the quadrature: bitwise.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
import pytest

from microgait.kinematics.rotation import axis_rotation
from microgait.planning.coordination import QUINTIC_PEAK_RATIO, build_schedule
from microgait.planning.distances import point_box_distances
from microgait.planning.gait import GaitParams
from microgait.planning.rail_lift import rail_gap_minimum
from microgait.planning.swing_path import SwingPathPoints, swing_path_points
from microgait.planning.swing_transit import TransitCurve, _transit_quadrature


def _reference_schedule(
    order: tuple[str, ...], lengths_m: dict[str, float], gait: GaitParams, base_duration_s: float
) -> tuple[float, float, np.ndarray, np.ndarray, float, list[Any]]:
    """The previous build_schedule, numpy throughout (starts, durations, stride, alpha)."""
    group = {"tripod": 3, "wave": 1}.get(gait.swing_order, 2)
    lengths = np.array([lengths_m[l] for l in order], dtype=float)
    n = len(order)
    pairs = [i for i in range(n) if i % group != 0]
    pair_min = float(sum(min(lengths[i - 1], lengths[i]) for i in pairs))
    t_g = gait.release_time_s + gait.grasp_time_s
    k_min = QUINTIC_PEAK_RATIO / gait.swing_speed_limit_m_s

    def swing_time(k: float, alpha: float) -> float:
        return float(t_g * (n - alpha * len(pairs)) + k * (lengths.sum() - alpha * pair_min))

    if gait.overlap == "opt":
        need = swing_time(k_min, 0.0) - base_duration_s
        per_alpha = t_g * len(pairs) + k_min * pair_min
        alpha = (
            0.0 if need <= 0 or per_alpha <= 0 else float(min(gait.max_overlap, need / per_alpha))
        )
    else:
        alpha = float(gait.overlap)
    t_swing = swing_time(k_min, alpha)
    stride = max(base_duration_s, t_swing)
    k = (stride - t_g * (n - alpha * len(pairs))) / (lengths.sum() - alpha * pair_min)
    durations = t_g + k * lengths
    starts = np.zeros(n)
    t = 0.0
    for i in range(n):
        if i % group != 0:
            starts[i] = (
                starts[i - 1] + durations[i - 1] - alpha * min(durations[i - 1], durations[i])
            )
        else:
            starts[i] = t
        t = starts[i] + durations[i]
    ends = starts + durations
    events = sorted({0.0, float(t), *starts, *ends})
    configs = []
    for t0, t1 in zip(events[:-1], events[1:]):
        if t1 - t0 <= 1e-9:
            continue
        mid = 0.5 * (t0 + t1)
        swinging = frozenset(l for l, s, e in zip(order, starts, ends) if s <= mid < e)
        done = frozenset(l for l, e in zip(order, ends) if e <= mid)
        configs.append((t0, t1, swinging, done))
    return alpha, float(k), durations, starts, float(t), configs


@pytest.mark.parametrize(
    ("names", "policy", "overlap"),
    [
        (("LF", "RF", "RH", "LH"), "opt", "opt"),
        (("LF", "RF", "RH", "LH"), "opt", 0.4),
        (("L1", "L2", "L3", "R1", "R2", "R3"), "tripod", 1.0),
        (("L1", "L2", "L3", "R1", "R2", "R3"), "wave", 0.0),
        (("L1", "L2", "L3", "R1", "R2", "R3"), "ripple", "opt"),
    ],
)
def test_schedule_and_configurations_bitwise(
    names: tuple[str, ...], policy: str, overlap: float | str
) -> None:
    gait = GaitParams.model_validate({"swing_order": policy, "overlap": overlap})
    rng = np.random.default_rng(6)
    for trial in range(6):
        lengths = {n: float(v) for n, v in zip(names, rng.uniform(0.2, 1.2, len(names)))}
        if trial == 5:  # equal lengths: coinciding events
            lengths = dict.fromkeys(names, 0.5)
        for base_duration in (0.5, 3.0, 40.0):
            for order in itertools.islice(itertools.permutations(names), 30):
                s = build_schedule(order, lengths, gait, base_duration)
                alpha, k, durations, starts, stride, configs = _reference_schedule(
                    order, lengths, gait, base_duration
                )
                assert (s.overlap, s.k_s_per_m, s.stride_duration_s) == (alpha, k, stride)
                assert np.array_equal(s.durations_s, durations)
                assert np.array_equal(s.starts_s, starts)
                assert s.configurations() == configs


def _rail_case(seed: int) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    rails = 5
    rotations = np.array(
        [
            axis_rotation(v / np.linalg.norm(v), a)
            for v, a in zip(rng.normal(size=(rails, 3)), rng.uniform(0, 3, rails))
        ]
    )
    centres = rng.uniform(-0.5, 0.5, (rails, 3))
    half = np.array([0.6, 0.02, 0.02])
    points = rng.uniform(-0.7, 0.7, (160, 3))
    stage = np.repeat(np.array([2, 3, 4]), [20, 120, 20]).astype(np.int64)
    is_start = np.arange(rails) == seed % rails
    is_target = np.arange(rails) == (seed + 2) % rails
    return rotations, centres, half, points, stage, is_start, is_target


@pytest.mark.parametrize("seed", range(8))
def test_rail_gaps_match_the_einsum_reference(seed: int) -> None:
    rotations, centres, half, points, stage, is_start, is_target = _rail_case(seed)
    offset = 0.05
    local = np.einsum("rji,rnj->rni", rotations, points[None] - centres[:, None])
    gaps = point_box_distances(local, half) - offset
    gaps[np.ix_(is_start, stage <= 2)] = np.inf
    gaps[np.ix_(is_target, stage >= 4)] = np.inf
    worst = np.unravel_index(int(np.argmin(gaps)), gaps.shape)
    n, gap = rail_gap_minimum(rotations, centres, half, points, stage, is_start, is_target, offset)
    assert n == worst[1]
    assert gap == pytest.approx(float(gaps[worst]), abs=1e-15)


def _poses(seed: int) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    R_s = axis_rotation(np.array([0.0, 0.6, 0.8]), rng.uniform(-2, 2))
    R_t = axis_rotation(np.array([0.8, 0.0, 0.6]), rng.uniform(-2, 2))
    return rng.uniform(-0.3, 0.3, 3), R_s, rng.uniform(0.2, 0.6, 3), R_t


@pytest.mark.parametrize("seed", range(5))
def test_path_points_at_another_lift_bitwise(seed: int) -> None:
    p_s, R_s, p_t, R_t = _poses(seed)
    path = SwingPathPoints(p_s, R_s, p_t, R_t, 0.06, 0.01, 160)
    for lift in (0.0, 0.03, 0.17, 0.35):
        points, stage, u = swing_path_points(p_s, R_s, p_t, R_t, 0.06, lift, 0.01, 160)
        assert np.array_equal(path.points(lift), points)
        assert np.array_equal(path.stage, stage)
        assert np.array_equal(path.u_all, u, equal_nan=True)
        fresh = TransitCurve(p_s, R_s, p_t, R_t, 0.06, lift)
        other = TransitCurve(p_s, R_s, p_t, R_t, 0.06, 0.1).with_lift(lift)
        grid = np.linspace(0.0, 1.0, 33)
        for a, b in zip(fresh.evaluate(grid), other.evaluate(grid)):
            assert np.array_equal(a, b)


@pytest.mark.parametrize("seed", range(5))
def test_kept_transit_length_is_the_quadrature(seed: int) -> None:
    p_s, R_s, p_t, R_t = _poses(seed)
    u, w = _transit_quadrature()
    for lift in (0.0, 0.05 + 0.01 * seed):
        curve = TransitCurve(p_s, R_s, p_t, R_t, 0.06, lift)
        expected = float(w @ np.linalg.norm(curve.dp_du(u), axis=1))
        assert curve.length_m() == expected
        assert TransitCurve(p_s, R_s, p_t, R_t, 0.06, lift).length_m() == expected  # kept
    assert TransitCurve(p_s, R_s, p_t + 0.01, R_t, 0.06, 0.0).length_m() != expected

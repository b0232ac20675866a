"""Membership (Eq. (1)) and signed margins: closed forms, certificates, brute force."""

from __future__ import annotations

import numpy as np
import pytest
from wrench_cases import ACCURACY_N, random_configuration, random_unit

from microgait.errors import ConfigError
from microgait.wrench import FeasibleWrenchSet
from microgait.wrench.depth import objective_values, polish

REFERENCE_STARTS = 24
"""Random starts of the brute-force depth reference."""


def _brute_force_margin(wrench_set: FeasibleWrenchSet, wrench: np.ndarray, seed: int) -> float:
    """min over the sphere of h(d) - d.w by many random-start local searches plus samples."""
    rng = np.random.default_rng(seed)
    contacts = wrench_set._scaled
    target = wrench_set.normalize_wrench(wrench) / contacts.scale_n
    samples = random_unit(rng, 20000, 6)
    best = float(objective_values(contacts, target, samples).min())
    for start in random_unit(rng, REFERENCE_STARTS, 6):
        d = polish(contacts, target, start)
        best = min(best, float(objective_values(contacts, target, d[None, :])[0]))
    return best * contacts.scale_n


def test_ball_only_scaled_boundary_points(
    ball_only_stance: FeasibleWrenchSet, rng: np.random.Generator
) -> None:
    """0.99 / 1.01 times a boundary point of a 0-symmetric set: inside / outside, with
    closed-form margin bounds: depth(0.99 b) in [0.01 depth(0), 0.01 h(d)] by convexity, and
    dist(1.01 b) in [0.01 h(d), 0.01 |b|]."""
    wrench_set = ball_only_stance
    depth_at_origin = wrench_set.margin(np.zeros(6))
    assert depth_at_origin > 0.0
    for d in random_unit(rng, 4, 6):
        boundary = wrench_set.support_points(d[None, :])[0]
        h = float(wrench_set.support(d[None, :])[0])  # physical = normalized for L = 1 m
        inside, outside = 0.99 * boundary, 1.01 * boundary
        assert wrench_set.contains(inside)
        assert not wrench_set.contains(outside)
        margin_in = wrench_set.margin(inside)
        margin_out = wrench_set.margin(outside)
        assert 0.01 * depth_at_origin - 1e-6 <= margin_in <= 0.01 * h + 1e-6
        assert 0.01 * h - 1e-6 <= -margin_out <= 0.01 * np.linalg.norm(boundary) + 1e-6


def test_membership_agrees_with_the_separation_test(rng: np.random.Generator) -> None:
    for index in range(4):
        wrench_set = random_configuration(rng, 3 + index % 2, float(rng.choice([0.0, 260.0])))
        directions = random_unit(rng, 3000, 6)
        support = wrench_set.support(directions)
        for _ in range(6):
            wrench = rng.normal(size=6) * rng.uniform(50.0, 600.0)
            separated = bool(np.any(directions @ wrench > support))
            contained = wrench_set.contains(wrench)
            if separated:
                assert not contained
            details = wrench_set.margin_details(wrench)
            assert details.contains == contained
            assert (details.margin_n > 0.0) == contained or details.margin_n == 0.0


def test_support_points_are_contained(rng: np.random.Generator) -> None:
    wrench_set = random_configuration(rng, 4)
    for point in wrench_set.support_points(rng.normal(size=(6, 6))):
        assert wrench_set.contains(point)
        assert abs(wrench_set.margin(point)) < 1e-3


def test_inside_margin_matches_brute_force(rng: np.random.Generator) -> None:
    for index in range(6):
        wrench_set = random_configuration(rng, 3 + index % 2, 260.0 if index < 4 else 0.0)
        wrench = wrench_set.support_points(rng.normal(size=(1, 6)))[0] * rng.uniform(0.0, 0.6)
        details = wrench_set.margin_details(wrench)
        assert details.contains
        reference = _brute_force_margin(wrench_set, wrench, seed=index)
        # Ours is a certified upper bound; it must not miss the global minimum.
        assert details.margin_n <= reference + ACCURACY_N
        d = details.direction
        value = wrench_set.normalized_support(d[None, :])[0] - d @ wrench_set.normalize_wrench(
            wrench
        )
        assert value == pytest.approx(details.margin_n, abs=1e-6)


def test_inside_margin_certificates(stance: FeasibleWrenchSet, rng: np.random.Generator) -> None:
    """The nearest boundary point lies at the margin along its direction (just inside, just
    outside), and every wrench closer than margin - 2.6 N in any direction is contained."""
    wrench = np.array([60.0, -20.0, 40.0, 10.0, 35.0, -15.0])
    details = stance.margin_details(wrench)
    margin, d = details.margin_n, details.direction
    assert margin > 100.0
    assert stance.contains(wrench + (margin - 0.5) * d)
    assert not stance.contains(wrench + (margin + 0.5) * d)
    for e in random_unit(rng, 40, 6):
        assert stance.contains(wrench + (margin - ACCURACY_N) * e)


def test_outside_margin_is_a_certified_distance(rng: np.random.Generator) -> None:
    wrench_set = random_configuration(rng, 3)
    directions = random_unit(rng, 5000, 6)
    support = wrench_set.normalized_support(directions)
    for _ in range(5):
        wrench = wrench_set.support_points(rng.normal(size=(1, 6)))[0] * rng.uniform(1.05, 1.6)
        details = wrench_set.margin_details(wrench)
        assert not details.contains
        assert details.gap_n < 1e-3
        distance = -details.margin_n
        # Weak duality: every direction bounds the distance from below.
        lower = np.max(directions @ wrench_set.normalize_wrench(wrench) - support)
        assert distance >= lower - 1e-6
        nearest = wrench - distance * details.direction  # L = 1 m: normalized = physical
        assert wrench_set.contains(nearest)
        assert not wrench_set.contains(wrench - (distance - 0.5) * details.direction)


def test_two_contacts_cannot_resist_torque_about_their_axis(stance: FeasibleWrenchSet) -> None:
    pair = FeasibleWrenchSet(stance.positions[:2], stance.normals[:2], stance.model)
    axis = stance.positions[0] - stance.positions[1]
    axis /= np.linalg.norm(axis)
    # Every feasible wrench satisfies u.tau = c.f with u the axis and c = u x p_0, so a pure
    # torque about the axis is infeasible however small.
    wrench = np.concatenate([np.zeros(3), 10.0 * axis])
    assert not pair.contains(wrench)
    assert pair.margin(wrench) < 0.0
    force = np.array([0.0, 0.0, 25.0])  # each contact pushes 25 N along its normal
    torque = np.cross(stance.positions[0], force) + np.cross(stance.positions[1], force)
    feasible = np.concatenate([2.0 * force, torque])
    assert pair.contains(feasible)
    assert pair.margin(feasible) == 0.0  # no interior in 6-D
    assert pair.fast_margin(feasible) == pytest.approx(0.0, abs=1e-9)


def test_fast_margin_is_an_upper_bound(rng: np.random.Generator) -> None:
    for index in range(3):
        wrench_set = random_configuration(rng, 4 - index % 2)
        wrenches = np.concatenate(
            [
                wrench_set.support_points(rng.normal(size=(4, 6))) * rng.uniform(0, 1.3, (4, 1)),
                rng.normal(size=(2, 6)) * 100.0,
            ]
        )
        fast = wrench_set.fast_margin(wrenches)
        for wrench, bound in zip(wrenches, fast, strict=True):
            assert bound >= wrench_set.margin(wrench) - 1e-6
            assert wrench_set.fast_margin(wrench) == pytest.approx(bound, rel=1e-12)
            if bound < 0.0:
                assert not wrench_set.contains(wrench)


def test_fast_margin_is_tight_on_the_baseline_stance(stance: FeasibleWrenchSet) -> None:
    # The nearest boundary of the symmetric stance is a contact-pair facet, in the table.
    for wrench in (np.zeros(6), np.array([40.0, -10.0, 25.0, 5.0, 30.0, -8.0])):
        assert stance.fast_margin(wrench) == pytest.approx(stance.margin(wrench), abs=1e-6)


def test_custom_margin_table_and_length_scale(
    stance: FeasibleWrenchSet, rng: np.random.Generator
) -> None:
    directions = random_unit(rng, 500, 6)
    table = stance.margin_table(directions)
    wrench = np.array([10.0, 0.0, 0.0, 0.0, 20.0, 0.0])
    expected = np.min(stance.normalized_support(directions) - directions @ wrench)
    assert table.margin(wrench) == pytest.approx(expected)
    assert stance.fast_margin(wrench, directions) == pytest.approx(expected)
    long = FeasibleWrenchSet(stance.positions, stance.normals, characteristic_length_m=2.0)
    torque_only = np.array([0.0, 0.0, 0.0, 0.0, 400.0, 0.0])
    # A 400 N m torque counts as 200 N with L = 2 m: less of the margin is used up.
    assert long.margin(np.zeros(6)) - long.margin(torque_only) <= 200.0 + 1e-6
    with pytest.raises(ConfigError) as info:
        stance.margin(np.zeros(5))
    assert info.value.field == "wrench"

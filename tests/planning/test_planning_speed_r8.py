"""Planning round 8: the compiled base-trajectory states and the scorer's U_b rows.

The compiled ``BaseTrajectory.sample`` / ``TrapezoidProfile.evaluate`` are compared with a
numpy reference of the code they replaced (within 1e-14: the kernel sums ``R0 E`` in a
fixed order where numpy's ``@`` may not); ``OrderScorer._base_directions`` with the
validating :class:`DisturbanceDirections` constructor it bypasses, bitwise.
"""

from __future__ import annotations

import numpy as np
import pytest

from microgait.kinematics.rotation import axis_rotation, rotvec_exp
from microgait.planning.base_trajectory import BaseTrajectory, TrapezoidProfile
from microgait.planning.order_score import OrderScorer
from microgait.wrench import DisturbanceDirections


def _reference_profile(profile: TrapezoidProfile, t: np.ndarray) -> tuple:
    """The numpy trapezoid profile of round 7."""
    duration = profile.duration_s
    times = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, duration)
    mirrored = times > 0.5 * duration
    tau = np.where(mirrored, duration - times, times)
    blend = profile.blend_duration_s
    rate = profile.peak_sdot
    in_blend = tau < blend
    x = np.minimum(tau / blend, 1.0)
    s_near = np.where(
        in_blend, rate * blend * x**3 * (1.0 - 0.5 * x), rate * (0.5 * blend + (tau - blend))
    )
    sdot = np.where(in_blend, rate * x * x * (3.0 - 2.0 * x), rate)
    sddot_near = np.where(in_blend, 6.0 * rate / blend * x * (1.0 - x), 0.0)
    return (
        np.where(mirrored, 1.0 - s_near, s_near),
        sdot,
        np.where(mirrored, -sddot_near, sddot_near),
    )


def _reference_sample(base: BaseTrajectory, t: np.ndarray) -> list[np.ndarray]:
    """The numpy ``BaseTrajectory.sample`` of round 7."""
    s, sdot, sddot = _reference_profile(base.profile, t)
    delta = base.p1 - base.p0
    rotations = base.R0 @ rotvec_exp(base._rotvec_body, s)
    rotations[s <= 0.0] = base.R0
    rotations[s >= 1.0] = base.R1
    w = base.rotvec_world
    return [
        (1.0 - s)[:, None] * base.p0 + s[:, None] * base.p1,
        rotations,
        sdot[:, None] * delta,
        sdot[:, None] * w,
        sddot[:, None] * delta,
        sddot[:, None] * w,
    ]


def _random_base(rng: np.random.Generator, angle: float | None = None) -> BaseTrajectory:
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    R0 = axis_rotation(axis, rng.uniform(-np.pi, np.pi))
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    turn = rng.uniform(0.0, 1.0) if angle is None else angle
    return BaseTrajectory(
        rng.normal(size=3),
        R0,
        rng.normal(size=3) * 0.3,
        R0 @ axis_rotation(axis, turn),
        rng.uniform(0.5, 6.0),
        rng.uniform(0.05, 0.5),
    )


@pytest.mark.parametrize("angle", [None, 0.0, 1e-7, 3.0])
def test_compiled_base_states_match_numpy(angle: float | None) -> None:
    rng = np.random.default_rng(8)
    for _ in range(50):
        base = _random_base(rng, angle)
        T = base.duration_s
        t = np.concatenate([[-1.0, 0.0, 0.5 * T, T, T + 1.0], rng.uniform(0.0, T, 40)])
        got = base.sample(t)
        fields = [
            got.positions,
            got.rotations,
            got.linear_velocity,
            got.angular_velocity,
            got.linear_acceleration,
            got.angular_acceleration,
        ]
        for value, expected in zip(fields, _reference_sample(base, t)):
            assert value.shape == expected.shape
            np.testing.assert_allclose(value, expected, rtol=0.0, atol=1e-14)
        # the end poses exactly
        assert np.array_equal(got.rotations[:2], [base.R0, base.R0])
        assert np.array_equal(got.rotations[3:5], [base.R1, base.R1])
        assert np.array_equal(got.positions[1], base.p0)
        for value, expected in zip(base.profile.evaluate(t), _reference_profile(base.profile, t)):
            np.testing.assert_allclose(value, expected, rtol=1e-15, atol=1e-15)


def test_scalar_time_is_one_sample() -> None:
    base = _random_base(np.random.default_rng(1))
    assert base.sample(0.3).rotations.shape == (1, 3, 3)
    assert base.profile.s(0.3).shape == (1,)


@pytest.mark.parametrize(
    "translate, rotate", [(True, True), (True, False), (False, True), (False, False)]
)
def test_base_directions_as_the_validating_constructor(translate: bool, rotate: bool) -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        base = _random_base(rng, None if rotate else 0.0)
        if not translate:
            base = BaseTrajectory(base.p0, base.R0, base.p0, base.R1, base.duration_s, 0.3)
        R_mid = base.sample(0.5 * base.duration_s).rotations[0]
        got = OrderScorer._base_directions(R_mid, base)
        d = (base.p1 - base.p0) @ R_mid
        axis = base.rotvec_world @ R_mid
        expected = DisturbanceDirections(
            force=np.array([d, -d]) if np.linalg.norm(d) > 1e-9 else None,
            torque=np.array([axis, -axis]) if np.linalg.norm(axis) > 1e-6 else None,
        )
        assert got.force is not None and got.torque is not None
        assert expected.force is not None and expected.torque is not None
        assert np.array_equal(got.force, expected.force)
        assert np.array_equal(got.torque, expected.torque)
        assert got.force.shape == expected.force.shape
        assert got.torque.shape == expected.torque.shape

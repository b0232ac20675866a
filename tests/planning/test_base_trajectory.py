"""Base trajectory: the blended trapezoid against its closed forms and finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from microgait.errors import ConfigError
from microgait.planning.base_trajectory import BaseTrajectory, TrapezoidProfile

BLEND_FRACTIONS = (0.1, 0.3, 0.5)

P0 = np.array([0.1, -0.05, 0.8])
P1 = np.array([0.7, 0.02, 0.83])
R0 = Rotation.from_euler("xyz", [2.0, -3.0, 5.0], degrees=True).as_matrix()
R1 = Rotation.from_euler("xyz", [-4.0, 6.0, 25.0], degrees=True).as_matrix()


def _trajectory(duration_s: float = 4.0, blend_fraction: float = 0.3) -> BaseTrajectory:
    return BaseTrajectory(P0, R0, P1, R1, duration_s, blend_fraction)


@pytest.mark.parametrize("beta", BLEND_FRACTIONS)
def test_profile_closed_forms(beta: float) -> None:
    profile = TrapezoidProfile(2.0, beta)
    blend = beta * 2.0
    cruise = 1.0 / ((1.0 - beta) * 2.0)
    s, sdot, sddot = profile.evaluate(np.array([0.0, blend, 1.0, 2.0 - blend, 2.0]))
    np.testing.assert_allclose(s, [0.0, cruise * blend / 2, 0.5, 1 - cruise * blend / 2, 1.0])
    np.testing.assert_allclose(sdot, [0.0, cruise, cruise, cruise, 0.0], atol=1e-15)
    np.testing.assert_allclose(sddot, 0.0, atol=1e-12)
    assert s[0] == 0.0 and s[-1] == 1.0
    assert profile.peak_sdot == pytest.approx(cruise)


@pytest.mark.parametrize("beta", BLEND_FRACTIONS)
def test_profile_is_c2_by_finite_differences(beta: float) -> None:
    profile = TrapezoidProfile(3.0, beta)
    dt = 1e-4
    t = np.arange(0.0, 3.0 + dt / 2, dt)
    s, sdot, sddot = profile.evaluate(t)
    # Derivatives agree with central differences: O(dt^2) where smooth; next to a blend
    # boundary the jerk steps (C2, not C3) and the difference of sdot errs by <= jerk * dt / 4.
    blend = profile.blend_duration_s
    max_jerk = 6.0 * profile.peak_sdot / blend**2
    edges = np.array([blend, 3.0 - blend])
    near_edge = np.min(np.abs(t[:, None] - edges[None, :]), axis=1) < 1.5 * dt
    interior = slice(1, -1)
    np.testing.assert_allclose(np.gradient(s, dt)[interior], sdot[interior], atol=1e-7)
    sddot_fd = np.gradient(sdot, dt)
    smooth = ~near_edge
    smooth[[0, -1]] = False
    np.testing.assert_allclose(sddot_fd[smooth], sddot[smooth], atol=1e-6)
    assert np.all(np.abs(sddot_fd[near_edge] - sddot[near_edge]) <= max_jerk * dt / 4 * 1.01)
    # No jumps anywhere, blend boundaries included: steps bounded by max |jerk| * dt.
    for signal, bound in ((s, profile.peak_sdot), (sdot, profile.peak_sddot), (sddot, max_jerk)):
        assert np.max(np.abs(np.diff(signal))) <= bound * dt * (1 + 1e-9)
    # Both sides of each blend boundary: s̈ -> 0, ṡ -> cruise.
    eps = 1e-9
    edges = np.array([blend - eps, blend + eps, 3.0 - blend - eps, 3.0 - blend + eps])
    _, sdot_edges, sddot_edges = profile.evaluate(edges)
    np.testing.assert_allclose(sddot_edges, 0.0, atol=1e-6)
    np.testing.assert_allclose(sdot_edges, profile.peak_sdot, rtol=1e-9)


def test_profile_integrates_its_rate() -> None:
    profile = TrapezoidProfile(2.5, 0.2)
    t = np.linspace(0.0, 2.5, 20001)
    s, sdot, _ = profile.evaluate(t)
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (sdot[1:] + sdot[:-1]) * np.diff(t))])
    np.testing.assert_allclose(integral, s, atol=1e-8)


def test_profile_clips_and_accepts_scalars() -> None:
    profile = TrapezoidProfile(1.0, 0.25)
    s, sdot, sddot = profile.evaluate(np.array([-1.0, 2.0]))
    np.testing.assert_array_equal(s, [0.0, 1.0])
    np.testing.assert_array_equal(sdot, [0.0, 0.0])
    np.testing.assert_array_equal(sddot, [0.0, 0.0])
    assert profile.s(0.5).shape == (1,)
    assert profile.sdot(0.5)[0] == pytest.approx(profile.peak_sdot)
    assert profile.sddot(0.5)[0] == 0.0


@pytest.mark.parametrize("beta", BLEND_FRACTIONS)
def test_duration_for_gives_the_requested_peak_speed(beta: float) -> None:
    max_speed = 0.15
    distance = float(np.linalg.norm(P1 - P0))
    duration = TrapezoidProfile.duration_for(distance, max_speed, beta)
    trajectory = BaseTrajectory(P0, R0, P1, R1, duration, beta)
    assert trajectory.peak_speed_m_s == pytest.approx(max_speed, rel=1e-12)
    samples = trajectory.sample(np.linspace(0.0, duration, 4001))
    assert np.max(np.linalg.norm(samples.linear_velocity, axis=1)) == pytest.approx(
        max_speed, rel=1e-12
    )
    assert TrapezoidProfile.duration_for(0.0, max_speed, beta) == 0.0


def test_distance_and_boundary_states_are_exact() -> None:
    trajectory = _trajectory()
    samples = trajectory.sample(np.array([-0.5, 0.0, 4.0, 9.0]))
    np.testing.assert_array_equal(samples.positions[:2], [P0, P0])
    np.testing.assert_array_equal(samples.positions[2:], [P1, P1])
    np.testing.assert_array_equal(samples.rotations[:2], [R0, R0])
    np.testing.assert_array_equal(samples.rotations[2:], [R1, R1])
    for name in (
        "linear_velocity",
        "angular_velocity",
        "linear_acceleration",
        "angular_acceleration",
    ):
        np.testing.assert_array_equal(getattr(samples, name), 0.0, err_msg=name)


def test_motion_is_a_straight_line_with_slerped_orientation() -> None:
    trajectory = _trajectory()
    t = np.linspace(0.0, 4.0, 41)
    samples = trajectory.sample(t)
    s = trajectory.profile.s(t)
    np.testing.assert_allclose(samples.positions, P0 + s[:, None] * (P1 - P0), atol=1e-15)
    expected = Rotation.from_matrix(R0) * Rotation.from_rotvec(
        s[:, None] * (Rotation.from_matrix(R0).inv() * Rotation.from_matrix(R1)).as_rotvec()
    )
    np.testing.assert_allclose(samples.rotations, expected.as_matrix(), atol=1e-14)
    gram = np.einsum("nji,njk->nik", samples.rotations, samples.rotations)
    np.testing.assert_allclose(gram, np.broadcast_to(np.eye(3), gram.shape), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(samples.rotations), 1.0, atol=1e-14)


def test_velocities_match_finite_differences() -> None:
    trajectory = _trajectory(duration_s=3.0, blend_fraction=0.4)
    h = 1e-5
    t = np.linspace(0.01, 2.99, 301)
    now, ahead, behind = (trajectory.sample(t + d) for d in (0.0, h, -h))
    np.testing.assert_allclose(
        (ahead.positions - behind.positions) / (2 * h), now.linear_velocity, atol=1e-9
    )
    np.testing.assert_allclose(
        (ahead.linear_velocity - behind.linear_velocity) / (2 * h),
        now.linear_acceleration,
        atol=1e-7,
    )
    # World-frame angular velocity: log(R(t+h) R(t-h)^T) / 2h.
    relative = Rotation.from_matrix(np.einsum("nij,nkj->nik", ahead.rotations, behind.rotations))
    np.testing.assert_allclose(relative.as_rotvec() / (2 * h), now.angular_velocity, atol=1e-9)
    np.testing.assert_allclose(
        (ahead.angular_velocity - behind.angular_velocity) / (2 * h),
        now.angular_acceleration,
        atol=1e-7,
    )
    expected_rotvec = Rotation.from_matrix(R1 @ R0.T).as_rotvec()
    np.testing.assert_allclose(trajectory.rotvec_world, expected_rotvec, atol=1e-15)
    assert trajectory.peak_angular_speed_rad_s == pytest.approx(
        np.max(np.linalg.norm(now.angular_velocity, axis=1)), rel=1e-12
    )


def test_vectorized_sample_equals_scalar_samples() -> None:
    trajectory = _trajectory()
    t = np.array([0.3, 1.1, 2.0, 3.7])
    batch = trajectory.sample(t)
    for i, ti in enumerate(t):
        one = trajectory.sample(ti)
        np.testing.assert_array_equal(one.positions[0], batch.positions[i])
        np.testing.assert_array_equal(one.rotations[0], batch.rotations[i])
        np.testing.assert_array_equal(one.angular_velocity[0], batch.angular_velocity[i])


def test_pure_rotation_and_pure_translation() -> None:
    spin = BaseTrajectory(P0, R0, P0, R1, 2.0, 0.5)
    assert spin.peak_speed_m_s == 0.0
    np.testing.assert_allclose(
        spin.sample(np.linspace(0, 2, 11)).positions, np.broadcast_to(P0, (11, 3)), atol=1e-15
    )
    slide = BaseTrajectory(P0, R0, P1, R0, 2.0, 0.5)
    samples = slide.sample(np.linspace(0, 2, 11))
    np.testing.assert_allclose(samples.rotations, np.broadcast_to(R0, (11, 3, 3)), atol=1e-15)
    np.testing.assert_array_equal(samples.angular_velocity, 0.0)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"duration_s": 0.0}, "duration_s"),
        ({"duration_s": float("nan")}, "duration_s"),
        ({"blend_fraction": 0.0}, "blend_fraction"),
        ({"blend_fraction": 0.6}, "blend_fraction"),
        ({"p1": np.zeros(2)}, "p1"),
        ({"R1": 2.0 * np.eye(3)}, "R1"),
        ({"R1": np.diag([1.0, 1.0, -1.0])}, "R1"),
    ],
)
def test_invalid_inputs_raise_config_error(kwargs: dict, field: str) -> None:
    arguments = {
        "p0": P0,
        "R0": R0,
        "p1": P1,
        "R1": R1,
        "duration_s": 2.0,
        "blend_fraction": 0.3,
    }
    arguments.update(kwargs)
    with pytest.raises(ConfigError) as error:
        BaseTrajectory(**arguments)
    assert error.value.field == field


def test_duration_for_rejects_bad_limits() -> None:
    with pytest.raises(ConfigError):
        TrapezoidProfile.duration_for(0.5, 0.0, 0.3)
    with pytest.raises(ConfigError):
        TrapezoidProfile.duration_for(-0.1, 0.1, 0.3)
    with pytest.raises(ConfigError):
        TrapezoidProfile.duration_for(0.5, 0.1, 0.51)

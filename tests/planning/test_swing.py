"""Swing plan: stage geometry, quintic timing, derivatives and the speed-limit sizing."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from microgait.errors import ConfigError
from microgait.planning.swing import (
    APPROACH,
    GRASP,
    RELEASE,
    RETREAT,
    TRANSIT,
    SwingPlan,
    plan_swing,
    quintic_rest_to_rest,
    swing_path_length,
)

P_START = np.array([0.05, 0.32, 0.01])
P_TARGET = np.array([0.62, 0.35, 0.05])
R_START = Rotation.from_euler("xyz", [6.0, -9.0, 12.0], degrees=True).as_matrix()
R_TARGET = Rotation.from_euler("xyz", [-12.0, 7.0, 40.0], degrees=True).as_matrix()
CLEARANCE = 0.05
LIFT = 0.05
PRELOAD = 0.003
RELEASE_S = 0.2
GRASP_S = 0.25


def _plan(
    duration_s: float = 2.5,
    lift_m: float = LIFT,
    r_target: np.ndarray = R_TARGET,
    p_target: np.ndarray = P_TARGET,
    preload_m: float = PRELOAD,
) -> SwingPlan:
    return plan_swing(
        P_START,
        R_START,
        p_target,
        r_target,
        clearance_m=CLEARANCE,
        lift_m=lift_m,
        preload_m=preload_m,
        release_time_s=RELEASE_S,
        grasp_time_s=GRASP_S,
        swing_duration_s=duration_s,
    )


def _stage_midpoints(plan: SwingPlan) -> np.ndarray:
    return 0.5 * (plan.stage_times[:-1] + plan.stage_times[1:])


def test_quintic_closed_form() -> None:
    u, du, d2u = quintic_rest_to_rest(np.array([0.0, 0.5, 1.0]))
    np.testing.assert_array_equal(u, [0.0, 0.5, 1.0])
    np.testing.assert_array_equal(du, [0.0, 1.875, 0.0])
    np.testing.assert_array_equal(d2u, [0.0, 0.0, 0.0])


def test_stage_boundary_positions_are_exact() -> None:
    plan = _plan()
    z_start, z_target = R_START[:, 2], R_TARGET[:, 2]
    expected = np.array(
        [
            P_START,
            P_START,
            P_START + CLEARANCE * z_start,
            P_TARGET + CLEARANCE * z_target,
            P_TARGET - PRELOAD * z_target,
            P_TARGET - PRELOAD * z_target,
        ]
    )
    times = plan.stage_times
    np.testing.assert_allclose(plan.sample(times).positions, expected, atol=1e-15)
    # Approaching each boundary from the stage that ends there gives the same points.
    before = np.nextafter(times[1:], -np.inf)
    np.testing.assert_allclose(plan.sample(before).positions, expected[1:], atol=1e-14)
    np.testing.assert_allclose(plan.retreat_end_position, expected[2], atol=1e-15)
    np.testing.assert_allclose(plan.approach_start_position, expected[3], atol=1e-15)
    np.testing.assert_array_equal(plan.final_position, expected[5])
    np.testing.assert_array_equal(plan.sample(times[-1]).rotations[0], R_TARGET)


def test_orientation_follows_the_contact_frames() -> None:
    plan = _plan()
    t = np.linspace(0.0, plan.swing_duration_s, 2001)
    samples = plan.sample(t)
    stage = plan.stage_at(t)
    current = np.isin(stage, (RELEASE, RETREAT))
    target = np.isin(stage, (APPROACH, GRASP))
    assert current.sum() > 100 and target.sum() > 100
    np.testing.assert_array_equal(
        samples.rotations[current], np.broadcast_to(R_START, (current.sum(), 3, 3))
    )
    np.testing.assert_array_equal(
        samples.rotations[target], np.broadcast_to(R_TARGET, (target.sum(), 3, 3))
    )
    np.testing.assert_array_equal(samples.angular_velocity[current | target], 0.0)
    # Retreat strictly along +z_start, approach strictly along -z_target.
    retreat = stage == RETREAT
    along = (samples.positions[retreat] - P_START) @ R_START[:, 2]
    np.testing.assert_allclose(
        samples.positions[retreat], P_START + along[:, None] * R_START[:, 2], atol=1e-15
    )
    approach = np.flatnonzero(stage == APPROACH)
    assert np.all(np.diff(samples.positions[approach] @ R_TARGET[:, 2]) < 0.0)


def test_rotations_are_proper() -> None:
    samples = _plan().sample(np.linspace(0.0, 2.5, 1001))
    gram = np.einsum("nji,njk->nik", samples.rotations, samples.rotations)
    np.testing.assert_allclose(gram, np.broadcast_to(np.eye(3), gram.shape), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(samples.rotations), 1.0, atol=1e-14)


def test_rest_at_every_stage_boundary() -> None:
    plan = _plan()
    times = plan.stage_times
    for t in (times, np.nextafter(times, -np.inf), np.nextafter(times, np.inf)):
        samples = plan.sample(t)
        for name in ("velocities", "accelerations", "angular_velocity", "angular_acceleration"):
            np.testing.assert_allclose(getattr(samples, name), 0.0, atol=1e-12, err_msg=name)


def test_stage_times_are_proportional_to_distances() -> None:
    plan = _plan()
    durations = plan.stage_durations
    assert plan.stage_times[0] == 0.0 and plan.stage_times[-1] == plan.swing_duration_s
    assert durations[0] == pytest.approx(RELEASE_S, rel=1e-12)
    assert durations[4] == pytest.approx(GRASP_S, rel=1e-12)
    moving = slice(RETREAT - 1, APPROACH)
    rates = durations[moving] / plan.stage_distances[moving]
    np.testing.assert_allclose(rates, rates[0], rtol=1e-9)
    assert durations[moving].sum() == pytest.approx(2.5 - RELEASE_S - GRASP_S, rel=1e-12)
    np.testing.assert_allclose(
        plan.stage_distances[[0, 1, 3, 4]], [0.0, CLEARANCE, CLEARANCE + PRELOAD, 0.0]
    )


def test_path_length_matches_a_dense_polyline() -> None:
    plan = _plan()
    # Dense samples of the transit curve via the plan itself (time is a reparameterization).
    t = np.linspace(plan.stage_times[RETREAT], plan.stage_times[TRANSIT], 100001)
    points = plan.sample(t).positions
    polyline = np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1))
    assert plan.stage_distances[TRANSIT - 1] == pytest.approx(polyline, rel=1e-8)
    length = swing_path_length(P_START, R_START, P_TARGET, R_TARGET, CLEARANCE, LIFT, PRELOAD)
    assert length == pytest.approx(plan.path_length_m, rel=1e-14)


def test_derivatives_match_finite_differences() -> None:
    plan = _plan()
    h = 1e-6
    t = np.linspace(0.0, plan.swing_duration_s, 1201)[1:-1]
    now, ahead, behind = (plan.sample(t + d) for d in (0.0, h, -h))
    np.testing.assert_allclose(
        (ahead.positions - behind.positions) / (2 * h), now.velocities, atol=1e-8
    )
    relative = Rotation.from_matrix(np.einsum("nij,nkj->nik", ahead.rotations, behind.rotations))
    np.testing.assert_allclose(relative.as_rotvec() / (2 * h), now.angular_velocity, atol=1e-8)
    # The jerk steps at the stage joints (the quintics are C2 there, not C3): differences of
    # velocities straddling a joint err by O(jerk * h), so compare them away from the joints.
    smooth = np.min(np.abs(t[:, None] - plan.stage_times[None, :]), axis=1) > 2 * h
    np.testing.assert_allclose(
        ((ahead.velocities - behind.velocities) / (2 * h))[smooth],
        now.accelerations[smooth],
        atol=1e-6,
    )
    np.testing.assert_allclose(
        ((ahead.angular_velocity - behind.angular_velocity) / (2 * h))[smooth],
        now.angular_acceleration[smooth],
        atol=1e-6,
    )
    # Across the joints the accelerations themselves are continuous (zero on both sides).
    joints = plan.stage_times[1:-1]
    for side in (np.nextafter(joints, -np.inf), np.nextafter(joints, np.inf)):
        np.testing.assert_allclose(plan.sample(side).accelerations, 0.0, atol=1e-12)


@pytest.mark.parametrize("lift_m", [0.0, LIFT])
def test_peak_speed_meets_the_limit_at_min_duration(lift_m: float) -> None:
    limit = 0.5
    length = swing_path_length(P_START, R_START, P_TARGET, R_TARGET, CLEARANCE, lift_m, PRELOAD)
    duration = SwingPlan.min_duration(length, limit, RELEASE_S, GRASP_S)
    assert duration == pytest.approx(RELEASE_S + GRASP_S + 1.875 * length / limit, rel=1e-15)
    plan = _plan(duration_s=duration, lift_m=lift_m)
    t = np.linspace(0.0, duration, 200001)
    speeds = np.linalg.norm(plan.sample(t).velocities, axis=1)
    assert plan.peak_speed_m_s == pytest.approx(speeds.max(), rel=1e-6)
    assert plan.peak_speed_m_s == pytest.approx(limit, rel=0.02)
    # The curved transit alone: its speed along the curve is not uniform in u.
    assert speeds[plan.stage_at(t) == TRANSIT].max() == pytest.approx(limit, rel=0.02)
    # The straight stages peak exactly at the limit, at their midpoints.
    mid = plan.sample(_stage_midpoints(plan)[[RETREAT - 1, APPROACH - 1]])
    np.testing.assert_allclose(np.linalg.norm(mid.velocities, axis=1), limit, rtol=1e-12)


def test_peak_speed_scales_inversely_with_move_time() -> None:
    fast, slow = _plan(duration_s=2.0), _plan(duration_s=3.0)
    ratio = (3.0 - RELEASE_S - GRASP_S) / (2.0 - RELEASE_S - GRASP_S)
    assert fast.peak_speed_m_s == pytest.approx(ratio * slow.peak_speed_m_s, rel=1e-9)


def test_transit_equals_the_formula() -> None:
    for lift_m in (0.0, LIFT):
        plan = _plan(lift_m=lift_m)
        start, end = plan.stage_times[RETREAT], plan.stage_times[TRANSIT]
        tau = np.linspace(0.0, 1.0, 51)[1:-1]
        samples = plan.sample(start + tau * (end - start))
        u = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
        slerp = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([R_START, R_TARGET])))
        rotations = slerp(u).as_matrix()
        offset = CLEARANCE + lift_m * 4 * u * (1 - u)
        expected = (
            P_START + u[:, None] * (P_TARGET - P_START) + offset[:, None] * rotations[:, :, 2]
        )
        np.testing.assert_allclose(samples.positions, expected, atol=1e-12)
        np.testing.assert_allclose(samples.rotations, rotations, atol=1e-12)


def test_transit_with_equal_frames_and_no_lift_is_straight() -> None:
    plan = _plan(lift_m=0.0, r_target=R_START)
    t = np.linspace(plan.stage_times[RETREAT], plan.stage_times[TRANSIT], 101)
    samples = plan.sample(t)
    direction = (P_TARGET - P_START) / np.linalg.norm(P_TARGET - P_START)
    offsets = samples.positions - plan.retreat_end_position
    np.testing.assert_allclose(np.cross(offsets, direction), 0.0, atol=1e-14)
    assert plan.stage_distances[TRANSIT - 1] == pytest.approx(
        np.linalg.norm(P_TARGET - P_START), rel=1e-12
    )
    # Uniform speed along the curve: the transit peaks exactly like the straight stages.
    assert plan.peak_speed_m_s == pytest.approx(1.875 * plan.path_length_m / 2.05, rel=1e-9)


def test_stage_at_and_clipping() -> None:
    plan = _plan()
    np.testing.assert_array_equal(plan.stage_at(_stage_midpoints(plan)), [1, 2, 3, 4, 5])
    np.testing.assert_array_equal(plan.stage_at(plan.stage_times), [1, 2, 3, 4, 5, 5])
    np.testing.assert_array_equal(plan.stage_at([-1.0, 99.0]), [1, 5])
    samples = plan.sample(np.array([-1.0, 99.0]))
    np.testing.assert_array_equal(samples.positions, [P_START, plan.final_position])
    np.testing.assert_array_equal(samples.velocities, 0.0)


def test_vectorized_sample_equals_scalar_samples() -> None:
    plan = _plan()
    t = np.concatenate([_stage_midpoints(plan), [0.61, 1.37]])
    batch = plan.sample(t)
    for i, ti in enumerate(t):
        one = plan.sample(float(ti))
        np.testing.assert_array_equal(one.positions[0], batch.positions[i])
        np.testing.assert_array_equal(one.rotations[0], batch.rotations[i])
        np.testing.assert_array_equal(one.accelerations[0], batch.accelerations[i])


def test_zero_length_transit_and_zero_gripper_times() -> None:
    plan = plan_swing(
        P_START,
        R_START,
        P_START,
        R_START,
        clearance_m=CLEARANCE,
        lift_m=0.0,
        preload_m=0.0,
        release_time_s=0.0,
        grasp_time_s=0.0,
        swing_duration_s=1.0,
    )
    assert plan.stage_distances[TRANSIT - 1] == 0.0
    np.testing.assert_allclose(plan.stage_durations, [0.0, 0.5, 0.0, 0.5, 0.0], atol=1e-15)
    samples = plan.sample(np.linspace(0.0, 1.0, 101))
    assert np.all(np.isfinite(samples.positions)) and np.all(np.isfinite(samples.accelerations))
    np.testing.assert_allclose(
        samples.positions[[0, 50, 100]],
        [P_START, P_START + CLEARANCE * R_START[:, 2], P_START],
        atol=1e-15,
    )
    np.testing.assert_array_equal(plan.stage_at([0.0, 0.5, 1.0]), [2, 4, 5])


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"swing_duration_s": 0.45}, "swing_duration_s"),
        ({"clearance_m": 0.0}, "clearance_m"),
        ({"lift_m": -0.01}, "lift_m"),
        ({"preload_m": float("inf")}, "preload_m"),
        ({"release_time_s": -0.1}, "release_time_s"),
        ({"p_target": np.zeros(4)}, "p_target"),
        ({"R_start": np.ones((3, 3))}, "R_start"),
        # Same position, twisted about the normal: zero transit length, non-zero rotation.
        (
            {
                "p_target": P_START,
                "R_target": R_START @ Rotation.from_euler("z", 0.5).as_matrix(),
                "lift_m": 0.0,
            },
            "R_target",
        ),
    ],
)
def test_invalid_inputs_raise_config_error(kwargs: dict, field: str) -> None:
    arguments = {
        "p_start": P_START,
        "R_start": R_START,
        "p_target": P_TARGET,
        "R_target": R_TARGET,
        "clearance_m": CLEARANCE,
        "lift_m": LIFT,
        "preload_m": PRELOAD,
        "release_time_s": RELEASE_S,
        "grasp_time_s": GRASP_S,
        "swing_duration_s": 2.5,
    }
    arguments.update(kwargs)
    with pytest.raises(ConfigError) as error:
        plan_swing(**arguments)
    assert error.value.field == field


def test_min_duration_rejects_a_zero_speed_limit() -> None:
    with pytest.raises(ConfigError):
        SwingPlan.min_duration(0.7, 0.0, RELEASE_S, GRASP_S)


def test_fast_transit_derivative_equals_the_rotation_matrix_form() -> None:
    from microgait.planning.swing import _TransitCurve

    rng = np.random.default_rng(7)
    u = np.linspace(0.0, 1.0, 41)
    for i in range(40):
        R_s = Rotation.random(random_state=i).as_matrix()
        R_t = R_s if i % 4 == 0 else Rotation.random(random_state=100 + i).as_matrix()
        curve = _TransitCurve(
            rng.normal(size=3), R_s, rng.normal(size=3), R_t, 0.05, rng.uniform(0.0, 0.3)
        )
        np.testing.assert_allclose(curve.dp_du(u), curve.evaluate(u)[2], rtol=0.0, atol=1e-12)

"""The one kinematics module: rotations, FK, Jacobian, IK, and their fast paths.

The reference paths are :func:`axis_rotation`, :meth:`LimbKinematics.frames` and
:meth:`LimbKinematics.jacobian`; every fast path (batched, plain-float, all limbs at once)
is checked against them, the Jacobian against finite differences of FK, and the IK
against FK to 1e-9.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from microgait.kinematics.ik import LimbIK
from microgait.kinematics.limb import (
    EE,
    KNEE,
    WRIST,
    LimbKinematics,
    conditionings,
    jacobians,
    limb_points,
)
from microgait.kinematics.rotation import (
    axis_rotation,
    axis_rotation_lists,
    axis_rotations,
    skew,
)
from microgait.robots import BUILTIN_ROBOTS, load_robot


def _rotation_error(R1: np.ndarray, R2: np.ndarray) -> float:
    return float(Rotation.from_matrix(R1.T @ R2).magnitude())


def test_the_three_rodrigues_forms_agree_with_scipy() -> None:
    rng = np.random.default_rng(0)
    for _ in range(50):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = float(rng.uniform(-7.0, 7.0))
        expected = Rotation.from_rotvec(axis * angle).as_matrix()
        np.testing.assert_allclose(axis_rotation(axis, angle), expected, atol=1e-14)
        np.testing.assert_allclose(axis_rotations(axis, np.array([angle]))[0], expected, atol=1e-14)
        np.testing.assert_allclose(
            np.array(axis_rotation_lists(axis.tolist(), angle)), expected, atol=1e-14
        )
    v, w = rng.normal(size=3), rng.normal(size=3)
    np.testing.assert_allclose(skew(v) @ w, np.cross(v, w), atol=1e-15)


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_jacobian_matches_finite_differences_of_fk(name: str) -> None:
    rng = np.random.default_rng(1)
    h = 1e-6
    for limb in load_robot(name).limbs:
        kin = LimbKinematics(limb)
        for _ in range(10):
            q = rng.uniform(kin.lower, kin.upper)
            J = kin.jacobian(q)
            fd = np.empty((6, 6))
            for i in range(6):
                dq = np.zeros(6)
                dq[i] = h
                p1, R1 = kin.forward(q + dq)
                pm, Rm = kin.forward(q - dq)
                fd[:3, i] = (p1 - pm) / (2 * h)
                # angular: the rotation vector of R(q+h) R(q-h)^T over 2h (world axes)
                fd[3:, i] = Rotation.from_matrix(R1 @ Rm.T).as_rotvec() / (2 * h)
            np.testing.assert_allclose(J, fd, atol=1e-7)


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_batched_jacobians_and_conditionings_equal_the_reference(name: str) -> None:
    rng = np.random.default_rng(2)
    kin = LimbKinematics(load_robot(name).limbs[1])
    q = rng.uniform(kin.lower, kin.upper, size=(25, 6))
    batched = jacobians(kin, q)
    for i in range(len(q)):
        np.testing.assert_allclose(batched[i], kin.jacobian(q[i]), atol=1e-14)
    np.testing.assert_allclose(conditionings(kin, q), [kin.conditioning(x) for x in q], rtol=1e-12)


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_chain_points_of_every_limb_equal_the_reference_frames(name: str) -> None:
    rng = np.random.default_rng(3)
    robot = load_robot(name)
    kins = [LimbKinematics(l) for l in robot.limbs]
    q = np.stack([rng.uniform(k.lower, k.upper, size=(8, 6)) for k in kins], axis=1)
    points = limb_points(robot, q)
    for n in range(len(q)):
        for k, kin in enumerate(kins):
            f = kin.frames(q[n, k])
            np.testing.assert_allclose(points[n, k, KNEE], f.knee, atol=1e-14)
            np.testing.assert_allclose(points[n, k, WRIST], f.wrist, atol=1e-14)
            np.testing.assert_allclose(points[n, k, EE], f.ee_position, atol=1e-14)


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_ik_inverts_fk_to_1e_9(name: str) -> None:
    """FK(IK(pose)) == pose on every path: with a reference (the planner's), the
    home-posture rule (no reference), and the plain-float single-target path."""
    rng = np.random.default_rng(4)
    worst_p = worst_r = 0.0
    for limb in load_robot(name).limbs:
        ik = LimbIK(limb)
        kin = ik.kin
        for _ in range(60):
            q = rng.uniform(kin.lower, kin.upper)
            if kin.conditioning(q) < 0.05:  # the inverse is ill-conditioned there
                continue
            p, R = kin.forward(q)
            guess = q + rng.normal(scale=0.2, size=6)
            for solution in (
                ik.solve(p, R, q_ref=guess).q,
                ik.solve(p, R).q,
                ik.solve_one(p, R, guess),
            ):
                assert solution is not None and np.all(np.isfinite(solution))
                assert kin.within_limits(solution)
                p2, R2 = kin.forward(solution)
                worst_p = max(worst_p, float(np.linalg.norm(p2 - p)))
                worst_r = max(worst_r, _rotation_error(R, R2))
    assert worst_p <= 1e-9 and worst_r <= 1e-9, (worst_p, worst_r)


def test_home_posture_puts_the_knee_farthest_out() -> None:
    ik = LimbIK(load_robot("ypp").limbs[0])
    q = np.radians([10.0, -60.0, 100.0, 0.0, -40.0, 0.0])
    p, R = ik.kin.forward(q)
    home = ik.solve(p, R)
    assert home.ok
    knee = np.linalg.norm(ik.kin.frames(home.q).knee)
    branches, _ = ik._branches(p[None], R[None])
    fitted, valid = ik._fit(branches, np.zeros(6))
    knees = [np.linalg.norm(ik.kin.frames(b).knee) for b in fitted[0][valid[0]]]
    assert knee == pytest.approx(max(knees), abs=1e-12)


def _numpy_fit(branches, ref, lo, hi):
    """The branch fitting as numpy array code (the compiled kernel's reference)."""
    ref = ref[:, None, :]
    base = ref + ((branches - ref + np.pi) % (2.0 * np.pi) - np.pi)
    minus, plus = base - 2.0 * np.pi, base + 2.0 * np.pi
    in_base = (base >= lo) & (base <= hi)
    in_minus = (minus >= lo) & (minus <= hi)
    in_plus = (plus >= lo) & (plus <= hi)
    take_minus = in_minus & ~(in_plus & (np.abs(plus - ref) < np.abs(minus - ref)))
    fitted = np.where(in_base, base, np.where(take_minus, minus, plus))
    valid = np.all(in_base | in_minus | in_plus, axis=-1)
    cost = np.where(valid, np.sum((fitted - ref) ** 2, axis=-1), np.inf)
    return fitted, cost


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_compiled_branch_fitting_equals_the_array_code_bitwise(name: str) -> None:
    rng = np.random.default_rng(5)
    ik = LimbIK(load_robot(name).limbs[2])
    kin = ik.kin
    q = rng.uniform(kin.lower - 1.0, kin.upper + 1.0, size=(300, 6))
    P, R = zip(*(kin.forward(x) for x in q))
    branches, _ = ik._branches(np.array(P), np.array(R))
    ref = rng.uniform(-4.0, 4.0, size=(300, 6))
    fitted, cost = ik._fit_cost(branches, ref)
    expected_fitted, expected_cost = _numpy_fit(branches, ref, ik._lo, ik._hi)
    assert np.array_equal(fitted, expected_fitted, equal_nan=True)
    assert np.array_equal(cost, expected_cost)
    assert np.isinf(cost).any() and np.isfinite(cost).any()  # both cases occur

"""Analytic limb IK: FK(IK(pose)) == pose, and failures are reported, never clipped."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from microgait.kinematics.ik import LimbIK
from microgait.robots import BUILTIN_ROBOTS, load_robot


def _rotation_error(R1: np.ndarray, R2: np.ndarray) -> float:
    return float(Rotation.from_matrix(R1.T @ R2).magnitude())


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_fk_of_ik_round_trip(name: str) -> None:
    rng = np.random.default_rng(123)
    robot = load_robot(name)
    checked = 0
    for limb in robot.limbs:
        ik = LimbIK(limb)
        for _ in range(60):
            q = rng.uniform(ik.kin.lower, ik.kin.upper)
            p, R = ik.kin.forward(q)
            guess = q + rng.normal(scale=0.2, size=6)
            result = ik.solve(p, R, q_ref=guess)
            assert result.ok, result.reason
            p2, R2 = ik.kin.forward(result.q)
            assert np.linalg.norm(p2 - p) < 1e-9
            assert _rotation_error(R, R2) < 1e-9
            assert ik.kin.within_limits(result.q)
            checked += 1
    assert checked == 240


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_unreachable_targets_fail(name: str) -> None:
    limb = load_robot(name).limbs[0]
    ik = LimbIK(limb)
    hip = np.array(limb.mount_position_m)
    far = hip + np.array([0.0, 0.0, -(limb.reach_m + limb.link_lengths_m[2] + 0.05)])
    result = ik.solve(far, np.eye(3))
    assert not result.ok and result.reason == "unreachable"
    assert np.all(np.isnan(result.q))


def test_joint_limits_are_honoured_not_clipped() -> None:
    limb = load_robot("ypp").limbs[0]
    ik = LimbIK(limb)
    q = np.array([0.0, -1.0, 1.5, 0.0, 0.3, 0.0])
    p, R = ik.kin.forward(q)
    # the knee range is [5, 175] deg: the mirrored (negative-knee) branch must never be chosen
    result = ik.solve(p, R, q_ref=np.array([0.0, 1.0, -1.5, 0.0, 0.3, 0.0]))
    assert result.ok and result.q[2] > 0
    # a target that needs the knee straighter than 5 deg is out of the limits
    q_straight = np.array([0.0, -0.5, np.radians(2.0), 0.0, 0.0, 0.0])
    p, R = ik.kin.forward(q_straight)
    result = ik.solve(p, R)
    assert not result.ok and result.reason == "joint_limits"


def test_near_singularity_is_flagged() -> None:
    limb = load_robot("ypp").limbs[0]
    ik = LimbIK(limb)
    q = np.array(
        [0.0, -0.5, np.radians(6.0), 0.0, np.radians(89.5), 0.0]
    )  # wrist gimbal + straight knee
    p, R = ik.kin.forward(q)
    result = ik.solve(p, R, q_ref=q)
    assert result.ok and result.near_singular
    assert result.conditioning < 0.02
    nominal = ik.solve(*ik.kin.forward(np.array([0.0, -2.0, 2.0, 0.0, 0.3, 0.0])))
    assert not nominal.near_singular


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_single_target_path_equals_the_vectorized_one(name: str) -> None:
    rng = np.random.default_rng(11)
    for limb in load_robot(name).limbs:
        ik = LimbIK(limb)
        qs = rng.uniform(ik.kin.lower, ik.kin.upper, size=(150, 6))
        poses = [ik.kin.forward(q) for q in qs]
        refs = qs + rng.normal(scale=0.5, size=qs.shape)
        solved = 0
        for (p, R), ref, far in zip(poses, refs, rng.random(len(qs)) < 0.3):
            target = p + (rng.normal(scale=0.5, size=3) if far else 0.0)
            q_many, ok, _ = ik.solve_many(target, R, ref)
            q_one = ik.solve_one(target, R, ref)
            assert ok[0] == (q_one is not None)
            if ok[0]:
                solved += 1
                np.testing.assert_allclose(q_one, q_many[0], rtol=0.0, atol=1e-9)
        assert solved > 50

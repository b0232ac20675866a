"""Numerical limb IK: it agrees with the closed form where both apply, inverts FK for 4- to
7-joint limbs, respects the limits, resolves redundancy by its posture, and the factory
picks the path."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from microgait.kinematics import LimbIK, NumericalLimbIK, limb_ik
from microgait.robots import load_robot, robot_from_dict
from microgait.robots.spec import LimbSpec, load_robot_toml

YPP5 = Path(__file__).parents[1] / "robots" / "ypp5.toml"


def _angle(R1: np.ndarray, R2: np.ndarray) -> float:
    return float(Rotation.from_matrix(R1.T @ R2).magnitude())


def _ypp7_limb() -> LimbSpec:
    return load_robot("ypp7").limbs[0]


def _four_joint_limb() -> LimbSpec:
    limb = load_robot("ypp").limbs[0].model_dump()
    limb["joints"] = limb["joints"][:4]
    limb["joints"][3]["axis"] = "pitch"
    limb["joints"][3]["range_deg"] = (-150.0, 150.0)
    limb["link_joints"] = (2, 3, 4)
    return LimbSpec.model_validate(limb)


@pytest.mark.parametrize("name", ["ypp", "rpp"])
def test_both_paths_agree_on_a_spherical_wrist_limb(name: str) -> None:
    """The numerical path started near the closed form's branch lands on it: joint angles
    to 1e-6 rad, the gripper pose to 1e-6 m and 1e-6 rad."""
    rng = np.random.default_rng(5)
    compared = 0
    for limb in load_robot(name).limbs:
        analytic, numerical = LimbIK(limb), NumericalLimbIK(limb)
        kin = analytic.kin
        for _ in range(40):
            q = rng.uniform(kin.lower, kin.upper)
            p, R = kin.forward(q)
            if kin.conditioning(q) < 0.05:
                continue  # near a singularity the branches touch
            q_a, ok_a, cond_a = analytic.solve_many(p, R, q + 0.02, with_conditioning=True)
            q_n, ok_n, cond_n = numerical.solve_many(
                p, R, q_a[0] + rng.normal(scale=0.05, size=6), with_conditioning=True
            )
            assert ok_a[0] and ok_n[0]
            np.testing.assert_allclose(q_n[0], q_a[0], rtol=0.0, atol=1e-6)
            (p_a, R_a), (p_n, R_n) = kin.forward(q_a[0]), kin.forward(q_n[0])
            assert np.linalg.norm(p_n - p_a) < 1e-6 and _angle(R_n, R_a) < 1e-6
            assert cond_a is not None and cond_n is not None
            assert cond_n[0] == pytest.approx(cond_a[0], abs=1e-6)
            compared += 1
    assert compared > 50


def test_the_home_posture_is_the_closed_forms() -> None:
    """Without a reference both paths apply the same knee-out rule."""
    limb = load_robot("ypp").limbs[0]
    analytic, numerical = LimbIK(limb), NumericalLimbIK(limb)
    for q in ([0.3, -2.0, 2.0, 0.2, 0.4, -0.3], [-0.4, -1.6, 1.2, -0.5, 0.2, 0.6]):
        p, R = analytic.kin.forward(np.array(q))
        a, n = analytic.solve(p, R), numerical.solve(p, R)
        assert a.ok and n.ok
        np.testing.assert_allclose(n.q, a.q, rtol=0.0, atol=1e-6)


@pytest.mark.parametrize("path", [LimbIK, NumericalLimbIK])
def test_the_near_singularity_measure_works_for_both(path: type) -> None:
    limb = load_robot("ypp").limbs[0]
    ik = path(limb)
    singular = np.array([0.0, -0.5, np.radians(6.0), 0.0, np.radians(89.5), 0.0])
    p, R = ik.kin.forward(singular)
    result = ik.solve(p, R, q_ref=singular + 0.01)
    assert result.ok and result.near_singular and result.conditioning < 0.02
    _, _, cond = ik.solve_continuous(p[None], R[None], singular + 0.01, 2, True)
    assert cond is not None and cond[0] < 0.02
    nominal = ik.solve(*ik.kin.forward(np.array([0.0, -2.0, 2.0, 0.0, 0.3, 0.0])))
    assert nominal.ok and not nominal.near_singular


def test_a_redundant_limb_inverts_fk_and_settles_at_its_posture() -> None:
    """ypp7's posture keeps its elbow roll at 0: from any start the solution is ypp's own
    (the closed form with the elbow roll inserted), inside the limits."""
    limb7 = _ypp7_limb()
    ik7 = limb_ik(limb7)
    assert isinstance(ik7, NumericalLimbIK)
    ypp = LimbIK(load_robot("ypp").limbs[0])
    rng = np.random.default_rng(2)
    checked = 0
    for _ in range(30):
        q6 = rng.uniform(ypp.kin.lower, ypp.kin.upper)
        if ypp.kin.conditioning(q6) < 0.05:
            continue
        p, R = ypp.kin.forward(q6)
        start = np.insert(q6, 2, 0.0) + rng.normal(scale=0.2, size=7)
        result = ik7.solve(p, R, q_ref=start)
        assert result.ok, result.reason
        p7, R7 = ik7.kin.forward(result.q)
        assert np.linalg.norm(p7 - p) < 1e-9 and _angle(R7, R) < 1e-9
        assert ik7.kin.within_limits(result.q)
        if abs(result.q[2]) < 1e-6:  # the posture's optimum where the swivel can reach it
            branch = ypp.solve(p, R, q_ref=np.delete(result.q, 2))
            np.testing.assert_allclose(np.delete(result.q, 2), branch.q, atol=1e-6)
        checked += 1
    assert checked >= 10


def test_five_and_four_joint_limbs_solve_their_tasks() -> None:
    """5 joints: gripper centre and normal (the turn about it free); 4: the centre."""
    rng = np.random.default_rng(8)
    for limb, needs_normal in ((load_robot_toml(YPP5).limbs[0], True), (_four_joint_limb(), False)):
        ik = limb_ik(limb)
        n = len(limb.joints)
        solved = 0
        for _ in range(30):
            q = rng.uniform(ik.kin.lower, ik.kin.upper)
            p, R = ik.kin.forward(q)
            spun = R @ Rotation.from_rotvec([0.0, 0.0, 0.7]).as_matrix()  # any turn about z
            q_s = ik.solve_one(p, spun, q + rng.normal(scale=0.05, size=n))
            if q_s is None:
                continue
            p_s, R_s = ik.kin.forward(q_s)
            assert np.linalg.norm(p_s - p) < 1e-9
            if needs_normal:
                assert np.linalg.norm(np.cross(R_s[:, 2], R[:, 2])) < 1e-9  # the normal
            solved += 1
        assert solved >= 25


def test_limits_are_respected_and_failures_say_why() -> None:
    limb = _ypp7_limb()
    ik = limb_ik(limb)
    hip = np.array(limb.mount_position_m)
    far = hip + np.array([0.0, 0.0, -(sum(limb.link_lengths_m) + 0.05)])
    result = ik.solve(far, np.eye(3))
    assert not result.ok and result.reason == "unreachable" and np.all(np.isnan(result.q))
    # a knee straighter than its 5 deg limit: reachable only outside the limits
    straight = np.array([0.0, -0.5, 0.0, np.radians(1.0), 0.0, 0.0, 0.0])
    result = ik.solve(*ik.kin.forward(straight))
    assert not result.ok and result.reason == "joint_limits"


def test_a_continuous_path_stays_on_one_branch() -> None:
    ik = limb_ik(_ypp7_limb())
    q0 = np.array([0.0, -2.0, 0.0, 2.0, 0.0, 0.3, 0.0])
    p0, R0 = ik.kin.forward(q0)
    t = np.linspace(0.0, 1.0, 60)[:, None]
    positions = p0 + t * np.array([0.25, 0.15, 0.1])
    rotations = np.array(
        [R0 @ Rotation.from_rotvec([0.3 * s, 0.0, 0.2 * s]).as_matrix() for s in t[:, 0]]
    )
    q, ok, _ = ik.solve_continuous(positions, rotations, q0, passes=2)
    assert ok.all()
    assert np.abs(np.diff(q, axis=0)).max() < 0.1
    one = [
        ik.solve_one(p, R, ref) for p, R, ref in zip(positions, rotations, np.vstack([q0, q[:-1]]))
    ]
    np.testing.assert_allclose(np.array(one), q, atol=1e-9)


def test_the_factory_picks_the_closed_form_only_for_the_papers_geometry() -> None:
    assert isinstance(limb_ik(load_robot("ypp").limbs[0]), LimbIK)
    assert isinstance(limb_ik(load_robot("rpp").limbs[2]), LimbIK)
    assert isinstance(limb_ik(_ypp7_limb()), NumericalLimbIK)
    assert isinstance(limb_ik(load_robot_toml(YPP5).limbs[0]), NumericalLimbIK)
    # six joints in the paper's layout but a wrist the closed form does not decompose
    data = load_robot("ypp").to_dict()
    for limb in data["limbs"]:
        limb["joints"][3]["axis"], limb["joints"][5]["axis"] = "pitch", "pitch"
        limb["joints"][4]["axis"] = "roll"
    robot = robot_from_dict(data)
    assert not robot.limbs[0].has_closed_form_ik
    assert isinstance(limb_ik(robot.limbs[0]), NumericalLimbIK)

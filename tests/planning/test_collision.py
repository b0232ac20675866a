"""Capsule self-collision model: exact distances against brute force, the vectorized FK
against LimbKinematics, the checker against a plain-loop reference and constructed
colliding / collision-free postures of both built-in robots."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from microgait.kinematics.ik import LimbIK
from microgait.kinematics.limb import EE, HIP, KNEE, WRIST, LimbKinematics, limb_points
from microgait.planning.collision import (
    BASE_NAME,
    LINK1_BASE_EXEMPT_FRACTION,
    LINK3_RADIUS_FACTOR,
    MOTOR_BALL_FACTOR,
    SelfCollisionChecker,
    point_box_distances,
    point_segment_distances,
    robot_capsules,
    segment_box_distance,
    segment_distances,
)
from microgait.robots import BUILTIN_ROBOTS, load_robot, robot_from_dict

_GRID = 301  # samples per segment parameter in the brute-force references


@functools.cache
def _robot(name: str):
    return load_robot(name)


def _stance(robot) -> np.ndarray:
    """(n_limbs, 6) nominal stance: grippers at (+-0.45, +-0.9, -0.765) in the base frame,
    tool z = base z, tool x = horizontal direction from the hip to the contact."""
    q = []
    for limb in robot.limbs:
        hip = np.array(limb.mount_position_m)
        contact = np.array([0.45 * np.sign(hip[0]), 0.9 * np.sign(hip[1]), -0.765])
        x = contact - hip
        x[2] = 0.0
        x /= np.linalg.norm(x)
        z = np.array([0.0, 0.0, 1.0])
        result = LimbIK(limb).solve(contact, np.column_stack([x, np.cross(z, x), z]))
        assert result.ok, (limb.name, result.reason)
        q.append(result.q)
    return np.array(q)


def _brute_segments(p0, p1, q0, q1) -> np.ndarray:
    """Minimum over a _GRID x _GRID grid of point pairs, per segment pair (k, 3) inputs."""
    s = np.linspace(0.0, 1.0, _GRID)
    a = p0[:, None] + s[None, :, None] * (p1 - p0)[:, None]  # (k, G, 3)
    b = q0[:, None] + s[None, :, None] * (q1 - q0)[:, None]
    return np.linalg.norm(a[:, :, None] - b[:, None, :], axis=-1).min(axis=(1, 2))


def _random_segment_pairs(rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    k = 60
    p0, p1, q0, q1 = (rng.uniform(-1.0, 1.0, (k, 3)) for _ in range(4))
    # Special cases in the first rows.
    d = rng.normal(size=3)
    p1[0] = p0[0] + d
    q0[0], q1[0] = p0[0] + [0.3, 0.0, 0.2], p0[0] + [0.3, 0.0, 0.2] + 0.7 * d  # parallel
    q0[1], q1[1] = p1[1] + 0.1 * (p1[1] - p0[1]), p1[1] + 0.8 * (p1[1] - p0[1])  # collinear gap
    q0[2], q1[2] = p1[2], p0[2]  # identical, reversed
    q1[3] = q0[3]  # one degenerate
    p1[4], q1[4] = p0[4], q0[4]  # both degenerate
    mid = 0.5 * (p0[5] + p1[5])
    q0[5], q1[5] = mid - [0.2, 0.5, -0.1], mid + [0.2, 0.5, -0.1]  # crossing at the middle
    q0[6] = p0[6] + [0.0, 0.1, 0.0]
    q1[6] = p1[6] + [0.0, 0.1, 0.0] + 1e-9 * rng.normal(size=3)  # nearly parallel
    p0[7] = p1[7] = q0[7] = q1[7] = [0.2, 0.3, 0.4]  # all four points equal
    return p0, p1, q0, q1


def test_segment_distances_match_dense_sampling():
    rng = np.random.default_rng(0)
    p0, p1, q0, q1 = _random_segment_pairs(rng)
    exact = segment_distances(p0, p1, q0, q1)
    brute = _brute_segments(p0, p1, q0, q1)
    # The grid holds a pair within half a step (in each parameter) of the true minimizer.
    step = (np.linalg.norm(p1 - p0, axis=1) + np.linalg.norm(q1 - q0, axis=1)) / (2 * (_GRID - 1))
    assert np.all(exact <= brute + 1e-12)
    assert np.all(exact >= brute - step - 1e-12)
    assert exact.shape == (len(p0),)


def test_segment_distances_closed_forms():
    z = np.zeros(3)
    ex, ey, ez = np.eye(3)
    cases = [
        ((z, ex, ey, ey + ex), 1.0),  # parallel, overlapping
        ((z, ex, 3 * ex, 4 * ex), 2.0),  # collinear, 2 m gap
        ((z, ex, 4 * ex, 3 * ex), 2.0),  # collinear, reversed
        ((z, 2 * ex, ex - ey, ex + ey), 0.0),  # crossing
        ((z, ex, 0.5 * ex + ez - ey, 0.5 * ex + ez + ey), 1.0),  # skew, above the middle
        ((z, z, 3 * ey, 3 * ey), 3.0),  # two points
        ((ey, ey, -ex, ex), 1.0),  # point above a segment
        ((z, ex, 2 * ex + ey, 3 * ex + ey), np.sqrt(2.0)),  # parallel, end to end
    ]
    for (a, b, c, d), expected in cases:
        assert segment_distances(a, b, c, d) == pytest.approx(expected, abs=1e-12)
        assert segment_distances(c, d, a, b) == pytest.approx(expected, abs=1e-12)  # symmetric


def test_segment_distances_broadcast_like_a_loop():
    rng = np.random.default_rng(1)
    p0, p1 = rng.normal(size=(5, 1, 3)), rng.normal(size=(5, 1, 3))
    q0, q1 = rng.normal(size=(1, 7, 3)), rng.normal(size=(1, 7, 3))
    out = segment_distances(p0, p1, q0, q1)
    assert out.shape == (5, 7)
    for i in range(5):
        for j in range(7):
            assert out[i, j] == segment_distances(p0[i, 0], p1[i, 0], q0[0, j], q1[0, j])
    x = rng.normal(size=(9, 3))
    assert np.allclose(
        point_segment_distances(x, p0[0, 0], p1[0, 0]),
        segment_distances(x, x, p0[0, 0], p1[0, 0]),
        atol=1e-15,
    )


def test_segment_box_distance_matches_dense_sampling():
    rng = np.random.default_rng(2)
    half = np.array([0.35, 0.3, 0.0625])
    k = 200
    p0, p1 = rng.uniform(-1.0, 1.0, (k, 3)), rng.uniform(-1.0, 1.0, (k, 3))
    p1[:10] = p0[:10]  # points
    p1[10:20, 1:] = p0[10:20, 1:]  # segments along x (two coordinates never move)
    exact = segment_box_distance(p0, p1, half)
    u = np.linspace(0.0, 1.0, 20001)
    samples = p0[:, None] + u[None, :, None] * (p1 - p0)[:, None]
    brute = point_box_distances(samples, half).min(axis=1)
    step = np.linalg.norm(p1 - p0, axis=1) / (2 * (len(u) - 1))
    assert np.all(exact <= brute + 1e-12)
    assert np.all(exact >= brute - step - 1e-12)
    assert np.any(exact == 0.0) and np.any(exact > 0.5)  # both regimes are exercised


def test_segment_box_distance_closed_forms():
    half = np.array([1.0, 1.0, 1.0])
    cases = [
        (([-5, 0, 0], [5, 0, 0]), 0.0),  # through the box
        (([0.1, 0.2, 0.3], [-0.2, 0.1, 0.0]), 0.0),  # inside
        (([-5, 0, 1.1], [5, 0, 1.1]), 0.1),  # parallel to a face
        (([1.2, -5, 1.2], [1.2, 5, 1.2]), 0.2 * np.sqrt(2.0)),  # parallel to an edge
        (([3, 0, 0], [3, 0, 0]), 2.0),  # a point
        (([2, 2, 2], [3, 3, 3]), np.sqrt(3.0)),  # corner, pointing away
        (([3, 0, -3], [0, 0, 3]), 0.0),  # touches an edge
        (([3, 0, -3], [1, 0, 3]), 2.0 / np.sqrt(10.0)),  # passes an edge diagonally
    ]
    for (a, b), expected in cases:
        assert segment_box_distance(a, b, half) == pytest.approx(expected, abs=1e-12)
    # Per-segment boxes broadcast.
    sizes = np.array([[1.0, 1.0, 1.0], [2.0, 2.0, 2.0]])
    out = segment_box_distance([[0, 0, 3], [0, 0, 3]], [[0, 0, 5], [0, 0, 5]], sizes)
    assert out == pytest.approx([2.0, 1.0])


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_limb_points_equal_limb_kinematics(name):
    robot = _robot(name)
    rng = np.random.default_rng(3)
    q = rng.uniform(-np.pi, np.pi, (20, len(robot.limbs), 6))
    points = limb_points(robot, q)
    assert points.shape == (20, len(robot.limbs), 4, 3)
    for l, limb in enumerate(robot.limbs):
        kin = LimbKinematics(limb)
        for n in range(len(q)):
            f = kin.frames(q[n, l])
            expected = np.array([limb.mount_position_m, f.knee, f.wrist, f.ee_position])
            np.testing.assert_allclose(points[n, l], expected, atol=1e-12)


def _reference_clearances(robot, q: np.ndarray) -> dict[tuple[str, str], float]:
    """Plain-loop reference: capsules built from LimbKinematics, scalar distance calls."""
    half = 0.5 * np.array(robot.base.size_m)
    capsules = []  # (name, limb, a, b, radius, base_from or None)
    for l, limb in enumerate(robot.limbs):
        f = LimbKinematics(limb).frames(q[l])
        hip = np.array(limb.mount_position_m)
        motor = [MOTOR_BALL_FACTOR * j.motor_radius_m for j in limb.joints]
        r = limb.link_radius_m
        parts = [
            ("hip", hip, hip, max(motor[:2]), None),
            ("link1", hip, f.knee, r, LINK1_BASE_EXEMPT_FRACTION),
            ("knee", f.knee, f.knee, motor[2], 0.0),
            ("link2", f.knee, f.wrist, r, 0.0),
            ("wrist", f.wrist, f.wrist, max(motor[3:]), 0.0),
            ("link3", f.wrist, f.ee_position, LINK3_RADIUS_FACTOR * r, 0.0),
            ("gripper", f.ee_position, f.ee_position, robot.gripper.sphere_radius_m, 0.0),
        ]
        capsules += [(f"{limb.name}.{p[0]}", l, *p[1:]) for p in parts]
    out = {}
    for i, (ni, li, ai, bi, ri, base_from) in enumerate(capsules):
        if base_from is not None:
            start = ai + base_from * (bi - ai)
            out[(ni, BASE_NAME)] = float(segment_box_distance(start, bi, half)) - ri
        for nj, lj, aj, bj, rj, _ in capsules[i + 1 :]:
            if li != lj:
                out[(ni, nj)] = float(segment_distances(ai, bi, aj, bj)) - ri - rj
    return out


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_checker_matches_plain_loop_reference(name):
    robot = _robot(name)
    checker = SelfCollisionChecker(robot)
    rng = np.random.default_rng(4)
    q = _stance(robot) + rng.normal(scale=0.6, size=(3, len(robot.limbs), 6))
    clearances = checker.clearances(q)
    assert clearances.shape == (3, len(checker.pair_names))
    for n in range(len(q)):
        reference = _reference_clearances(robot, q[n])
        got = {frozenset(pair): c for pair, c in zip(checker.pair_names, clearances[n])}
        assert set(got) == {frozenset(pair) for pair in reference}
        for pair, value in reference.items():
            assert got[frozenset(pair)] == pytest.approx(value, abs=1e-9), pair


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_nominal_stance_is_collision_free(name):
    robot = _robot(name)
    report = SelfCollisionChecker(robot, margin_m=0.01).check(_stance(robot))
    assert report.ok
    assert report.min_clearance_m > 0.05
    assert report.sample_clearance_m.shape == (1,)


def test_gripper_driven_through_another_wrist_is_reported():
    robot = _robot("ypp")
    q = _stance(robot)
    lf, lh = robot.limb_names.index("LF"), robot.limb_names.index("LH")
    wrist_lh = limb_points(robot, q[None])[0, lh, WRIST]
    hip_lf = np.array(robot.limbs[lf].mount_position_m)
    z = (hip_lf - wrist_lh) / np.linalg.norm(hip_lf - wrist_lh)  # link 3 toward the hip
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    result = LimbIK(robot.limbs[lf]).solve(wrist_lh, np.column_stack([x, np.cross(z, x), z]))
    assert result.ok
    motion = np.repeat(q[None], 5, axis=0)
    motion[3, lf] = result.q  # only sample 3 collides
    report = SelfCollisionChecker(robot).check(motion)
    assert not report.ok
    assert report.worst_sample == 3
    assert report.worst_pair == ("LF.gripper", "LH.wrist")
    wrist_ball = MOTOR_BALL_FACTOR * max(j.motor_radius_m for j in robot.limbs[lh].joints[3:])
    assert report.min_clearance_m == pytest.approx(-(robot.gripper.sphere_radius_m + wrist_ball))
    assert report.sample_clearance_m[3] == report.min_clearance_m
    assert np.all(np.delete(report.sample_clearance_m, 3) > 0.05)


def test_crossing_thighs_are_reported():
    # ypp LF and LH yawed toward each other, thighs pitched 60 deg: their link-1 axes
    # cross under the base's left edge.
    robot = _robot("ypp")
    q = _stance(robot)
    lf, lh = robot.limb_names.index("LF"), robot.limb_names.index("LH")
    q[lf, :3] = np.radians([-90.0, 60.0, 30.0])
    q[lh, :3] = np.radians([90.0, 60.0, 30.0])
    points = limb_points(robot, q[None])[0]
    assert points[lf, KNEE, 0] < 0.0 < points[lh, KNEE, 0]  # the knees swapped sides
    report = SelfCollisionChecker(robot).check(q)
    assert not report.ok
    assert report.worst_pair == ("LF.link1", "LH.link1")
    assert report.min_clearance_m == pytest.approx(-2.0 * robot.limbs[lf].link_radius_m, abs=1e-9)


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_limb_folded_into_the_base_is_reported(name):
    robot = _robot(name)
    q = _stance(robot)
    lf = robot.limb_names.index("LF")
    inside = np.array([0.2, 0.1, 0.0])  # within the base box
    result = LimbIK(robot.limbs[lf]).solve(inside, np.diag([1.0, -1.0, -1.0]))  # tool z down
    assert result.ok
    q[lf] = result.q
    report = SelfCollisionChecker(robot).check(q)
    assert not report.ok
    assert report.worst_pair == ("LF.gripper", BASE_NAME)
    # The box distance saturates at 0 inside: the clearance is minus the ball radius.
    assert report.min_clearance_m == pytest.approx(-robot.gripper.sphere_radius_m)


def test_thigh_along_the_base_underside_hits_the_base():
    # Link 1 lies along the base's bottom face, pointing inward (the knee just past the
    # far edge, link 2 straight up beside the base): its distal half touches the base.
    robot = _robot("ypp")
    q = _stance(robot)
    lf = robot.limb_names.index("LF")
    q[lf, :3] = np.radians([-5.0, 90.0, 90.0])
    points = limb_points(robot, q[None])[0, lf]
    assert points[KNEE, 2] == pytest.approx(robot.limbs[lf].mount_position_m[2])
    mid = 0.5 * (points[HIP] + points[KNEE])
    assert np.all(np.abs(mid[:2]) < 0.5 * np.array(robot.base.size_m[:2]))  # under the base
    report = SelfCollisionChecker(robot, include_motor_balls=False).check(q)
    assert report.worst_pair == ("LF.link1", BASE_NAME)
    assert report.min_clearance_m == pytest.approx(-robot.limbs[lf].link_radius_m)


def test_margin_threshold_and_worst_pair():
    robot = _robot("rpp")
    q = _stance(robot)
    rng = np.random.default_rng(5)
    motion = q + rng.normal(scale=0.05, size=(150, len(robot.limbs), 6))
    checker = SelfCollisionChecker(robot)
    clearance = checker.clearances(motion)
    worst = float(clearance.min())
    assert SelfCollisionChecker(robot, margin_m=worst - 1e-9).check(motion).ok
    assert not SelfCollisionChecker(robot, margin_m=worst + 1e-9).check(motion).ok
    report = checker.check(motion)
    assert report.min_clearance_m == worst
    assert clearance[report.worst_sample, checker.pair_names.index(report.worst_pair)] == worst


def test_single_configuration_and_bad_input():
    robot = _robot("ypp")
    checker = SelfCollisionChecker(robot)
    q = _stance(robot)
    assert checker.check(q).min_clearance_m == checker.check(q[None]).min_clearance_m
    with pytest.raises(ValueError):
        checker.check(np.zeros((3, len(robot.limbs) + 1, 6)))
    with pytest.raises(ValueError):
        checker.check(np.full((2, len(robot.limbs), 6), np.nan))
    with pytest.raises(ValueError):
        checker.check(np.zeros((0, len(robot.limbs), 6)))


def test_motor_balls_inside_the_links_are_left_out():
    robot = _robot("ypp")
    names = {c.name.split(".")[1] for c in robot_capsules(robot)}
    assert names == {"hip", "link1", "knee", "link2", "wrist", "link3", "gripper"}
    bare = {c.name.split(".")[1] for c in robot_capsules(robot, include_motor_balls=False)}
    assert bare == {"link1", "link2", "link3", "gripper"}
    data = robot.to_dict()
    for limb in data["limbs"]:
        limb["link_radius_m"] = 0.05  # thicker than every motor ball (0.032 m)
    thick = robot_from_dict(data)
    assert {c.name.split(".")[1] for c in robot_capsules(thick)} == bare
    assert len(robot_capsules(robot)) == 7 * len(robot.limbs)
    assert [c.radius_m for c in robot_capsules(robot) if c.name == "LF.link3"] == [
        pytest.approx(LINK3_RADIUS_FACTOR * robot.limbs[0].link_radius_m)
    ]
    assert EE == 3

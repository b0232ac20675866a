"""High-level stride goal: best-fit plane, yaw bisector, centre and clearance."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from microgait.planning.stride_goal import base_pose_from_contacts, fit_plane, side_heading

SIDES = ["left", "right", "left", "right"]


def _rectangle(length=0.9, width=1.8):
    return np.array(
        [
            [length / 2, width / 2, 0.0],
            [length / 2, -width / 2, 0.0],
            [-length / 2, width / 2, 0.0],
            [-length / 2, -width / 2, 0.0],
        ]
    )


def test_flat_rectangle_gives_level_base_above_centre() -> None:
    p, R = base_pose_from_contacts(_rectangle() + [1.0, 2.0, 3.0], SIDES, 0.8)
    assert np.allclose(p, [1.0, 2.0, 3.8])
    assert np.allclose(R, np.eye(3))


@pytest.mark.parametrize("seed", range(5))
def test_rotated_and_shifted_plane(seed: int) -> None:
    rng = np.random.default_rng(seed)
    tilt = Rotation.from_euler("xy", rng.uniform(-0.4, 0.4, size=2)).as_matrix()
    yaw = Rotation.from_euler("z", rng.uniform(-0.5, 0.5)).as_matrix()
    R_true = tilt @ yaw
    shift = rng.normal(size=3)
    points = _rectangle() @ R_true.T + shift
    p, R = base_pose_from_contacts(points, SIDES, 0.6)
    assert np.allclose(R, R_true, atol=1e-9)
    assert np.allclose(p, shift + 0.6 * R_true[:, 2])


def test_yaw_is_midway_between_side_headings() -> None:
    # left rail set heads +10 deg, right rail set heads -30 deg: base heading -10 deg
    def side(angle, y):
        d = np.array([np.cos(np.radians(angle)), np.sin(np.radians(angle)), 0.0])
        return np.array([[0.0, y, 0.0], [0.0, y, 0.0] + 0.9 * d])

    left, right = side(10.0, 0.9), side(-30.0, -0.9)
    points = np.array([left[1], right[1], left[0], right[0]])
    _, R = base_pose_from_contacts(points, SIDES, 0.8)
    heading = np.degrees(np.arctan2(R[1, 0], R[0, 0]))
    assert heading == pytest.approx(-10.0, abs=1e-9)
    assert side_heading(left) @ np.array([1.0, 0, 0]) > 0


def test_plane_normal_points_toward_the_robot() -> None:
    points = _rectangle()
    points[:, 2] = [0.0, 0.1, 0.0, 0.1]
    _, n = fit_plane(points)
    assert n[2] > 0
    _, n2 = fit_plane(points[::-1])
    assert np.allclose(n, n2)

"""Randomized handrail courses follow the paper's distributions and are reproducible."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from microgait.courses import CourseParams, generate_course
from microgait.errors import ConfigError


def _pairs(course):
    left = np.array([a.position for a in course.side("left")])
    right = np.array([a.position for a in course.side("right")])
    return left, right


@pytest.mark.parametrize("seed", [0, 1, 17, 99, 12345])
def test_offsets_and_rotations_in_paper_ranges(seed: int) -> None:
    course = generate_course(seed)
    left, right = _pairs(course)
    mid = 0.5 * (left + right)
    assert np.allclose(mid[0], 0.0)
    step = np.diff(mid, axis=0)
    assert np.all((step[:, 0] >= 0.275) & (step[:, 0] <= 0.325))
    assert np.all(np.abs(step[:, 1]) <= 0.15) and np.all(np.abs(step[:, 2]) <= 0.1)
    rel = left - right
    assert np.all((rel[:, 1] >= 1.6) & (rel[:, 1] <= 2.0))
    assert np.all(np.abs(rel[:, 0]) <= 0.15) and np.all(np.abs(rel[:, 2]) <= 0.15)
    for anchor in course.anchors:
        w, x, y, z = anchor.quaternion
        yaw, pitch, roll = Rotation.from_quat([x, y, z, w]).as_euler("ZYX", degrees=True)
        assert max(abs(yaw), abs(pitch), abs(roll)) <= 22.5 + 1e-9
        assert anchor.normal @ np.array([0, 0, 1.0]) > np.cos(np.radians(33))
    # sides and numbering
    assert [a.side for a in course.anchors[:4]] == ["left", "right", "left", "right"]
    assert np.all(left[:, 1] > right[:, 1])


def test_course_covers_start_stance_and_ten_metres() -> None:
    for seed in range(20):
        course = generate_course(seed)
        assert course.side("left")[-1].position[0] > 10.0 + 0.9 + 1.5


def test_same_seed_same_course_and_different_seeds_differ() -> None:
    a, b, c = generate_course(5), generate_course(5), generate_course(6)
    assert a.to_dict() == b.to_dict()
    assert a.to_dict() != c.to_dict()
    pa = np.array([x.position for x in a.anchors])
    pc = np.array([x.position for x in c.anchors])
    assert np.abs(pa - pc).max() > 0.01


def test_statistics_use_the_whole_range() -> None:
    steps = []
    for seed in range(30):
        left, right = _pairs(generate_course(seed))
        steps.append(np.diff(0.5 * (left + right), axis=0))
    steps = np.concatenate(steps)
    assert steps[:, 0].min() < 0.28 and steps[:, 0].max() > 0.32
    assert abs(steps[:, 1].mean()) < 0.01


@pytest.mark.parametrize("seed", [-1, 1.5, "3", True])
def test_bad_seeds(seed) -> None:
    with pytest.raises(ConfigError):
        generate_course(seed)


def test_bad_params() -> None:
    with pytest.raises(ConfigError, match="pair_dx_m"):
        CourseParams(pair_dx_m=(0.3, 0.2))

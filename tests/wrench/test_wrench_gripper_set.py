"""The monitor's gripper set: patch moments, released contacts, derating (closed forms)."""

from __future__ import annotations

import numpy as np
import pytest

from microgait.errors import ConfigError
from microgait.wrench import ContactModel, FeasibleWrenchSet
from microgait.wrench.gripper_set import GripperWrenchSet

GRASP_N = 260.0
UP = np.array([0.0, 0.0, 1.0])


def _two_grasps() -> tuple[np.ndarray, np.ndarray]:
    points = np.array([[0.0, -0.9, 0.0], [0.0, 0.9, 0.0]])
    return points, np.tile(UP, (2, 1))


def test_without_patch_or_derating_it_is_the_point_contact_set() -> None:
    points, normals = _two_grasps()
    rng = np.random.default_rng(3)
    d = rng.normal(size=(50, 6))
    point = FeasibleWrenchSet(points, normals, ContactModel(), reference=np.array([0, 0, 0.8]))
    grip = GripperWrenchSet(points, normals, ContactModel(), reference=np.array([0, 0, 0.8]))
    np.testing.assert_allclose(grip.support(d), point.support(d), rtol=1e-12)


def test_patch_moment_is_the_moment_capacity_about_the_contact_line() -> None:
    """Two point contacts on the y-axis resist no moment about it; each patch adds M."""
    points, normals = _two_grasps()
    about_line = np.array([[0.0, 0.0, 0.0, 0.0, 1.0, 0.0]])
    point = GripperWrenchSet(points, normals, ContactModel())
    patched = GripperWrenchSet(points, normals, ContactModel(), patch_moment_nm=30.0)
    assert point.support(about_line)[0] == pytest.approx(0.0, abs=1e-9)
    assert patched.support(about_line)[0] == pytest.approx(60.0, rel=1e-12)
    assert patched.capacity_along(np.array([0, 0, 0, 0, 1.0, 0])) == pytest.approx(60.0, rel=1e-6)


def test_derating_scales_the_set() -> None:
    points, normals = _two_grasps()
    d = np.random.default_rng(5).normal(size=(40, 6))
    full = GripperWrenchSet(points, normals, ContactModel(), patch_moment_nm=10.0)
    half = GripperWrenchSet(points, normals, ContactModel(), patch_moment_nm=10.0, derating=0.5)
    np.testing.assert_allclose(half.support(d), 0.5 * full.support(d), rtol=1e-12)


def test_a_released_gripper_pushes_but_cannot_pull() -> None:
    """Friction cone only: no support away from the rail, 260 N into it (cone bound)."""
    one = np.zeros((1, 3))
    released = GripperWrenchSet(one, UP[None], ContactModel(), engaged=[False], patch_moment_nm=50.0)
    pull = np.array([[0.0, 0.0, -1.0, 0.0, 0.0, 0.0]])  # force on the robot toward the rail
    away = np.array([[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]])
    twist = np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]])
    assert released.support(pull)[0] == pytest.approx(0.0, abs=1e-9)
    assert released.support(away)[0] == pytest.approx(GRASP_N, rel=1e-9)
    assert released.support(twist)[0] == pytest.approx(0.0, abs=1e-9)  # no patch moment
    engaged = GripperWrenchSet(one, UP[None], ContactModel(), engaged=[True])
    assert engaged.support(pull)[0] == pytest.approx(GRASP_N, rel=1e-9)  # the 260 N ball


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"patch_moment_nm": -1.0}, "patch_moment_nm"), ({"derating": 0.0}, "derating"),
     ({"derating": 1.5}, "derating"), ({"engaged": [True]}, "engaged")],
)
def test_bad_fields_are_named(kwargs: dict, field: str) -> None:
    points, normals = _two_grasps()
    with pytest.raises(ConfigError) as info:
        GripperWrenchSet(points, normals, ContactModel(), **kwargs)
    assert info.value.field == field

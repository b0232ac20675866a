"""The monitor's gripper sets (closed forms): patch moments, released contacts, derating;
compliant load sharing with per-gripper capacities."""

from __future__ import annotations

import numpy as np
import pytest

from microgait.errors import ConfigError
from microgait.wrench import ContactModel, FeasibleWrenchSet
from microgait.wrench.compliant_set import (
    POLYGON_SIDES,
    CompliantStanceSet,
    GripperCapacity,
    LoadSharing,
    required_capacity,
)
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
    released = GripperWrenchSet(
        one, UP[None], ContactModel(), engaged=[False], patch_moment_nm=50.0
    )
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
    [
        ({"patch_moment_nm": -1.0}, "patch_moment_nm"),
        ({"derating": 0.0}, "derating"),
        ({"derating": 1.5}, "derating"),
        ({"engaged": [True]}, "engaged"),
    ],
)
def test_bad_fields_are_named(kwargs: dict, field: str) -> None:
    points, normals = _two_grasps()
    with pytest.raises(ConfigError) as info:
        GripperWrenchSet(points, normals, ContactModel(), **kwargs)
    assert info.value.field == field


# -- the compliant stance set (wrench/compliant_set.py) ----------------------------------

APOTHEM = float(np.cos(np.pi / POLYGON_SIDES))
CAPACITY = GripperCapacity(GRASP_N, friction=0.5, tipping_moment_nm=40.0, torsion_arm_m=0.05)
SHARING = LoadSharing(moment_stiffness_m2=0.02, normal_stiffness_ratio=5.0)


def _four_tilted(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    corners = np.array([[0.4, 0.3, 0.0], [0.4, -0.3, 0.0], [-0.4, 0.3, 0.0], [-0.4, -0.3, 0.0]])
    normals = UP + 0.2 * rng.normal(size=(4, 3))
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    return corners + 0.02 * rng.normal(size=(4, 3)), normals


def test_one_gripper_holds_its_capacity_in_closed_form() -> None:
    """One gripper carries the whole load: pull F_a, shear mu F_a, torsion rho_n F_a, tipping
    M_t (along facet normals of the inscribed polygons: the tangents t1 = x, t2 = y)."""
    one = CompliantStanceSet(np.zeros((1, 3)), UP[None], CAPACITY, SHARING)
    assert one.capacity_along(np.array([0, 0, -1.0, 0, 0, 0])) == pytest.approx(GRASP_N)
    shear = one.capacity_along(np.array([1.0, 0, 0, 0, 0, 0]))
    assert shear == pytest.approx(APOTHEM * 0.5 * GRASP_N)
    assert one.capacity_along(np.array([0, 0, 0, 0, 0, 1.0])) == pytest.approx(0.05 * GRASP_N)
    assert one.capacity_along(np.array([0, 0, 0, 0, 1.0, 0])) == pytest.approx(APOTHEM * 40.0)
    # pushing raises the normal force and with it friction and torsion; the push is unbounded
    assert one.capacity_along(np.array([0, 0, 1.0, 0, 0, 0])) == float("inf")
    push = np.array([0.0, 0.0, 100.0, 0.0, 0.0, 0.0])
    assert one.contains(push + [APOTHEM * 0.5 * (GRASP_N + 100.0) - 1e-6, 0, 0, 0, 0, 0])
    assert not one.contains(push + [APOTHEM * 0.5 * (GRASP_N + 100.0) + 1e-6, 0, 0, 0, 0, 0])


def test_two_grasps_share_a_pull_and_hold_a_moment_about_their_line_with_their_patches() -> None:
    points, normals = _two_grasps()
    two = CompliantStanceSet(points, normals, CAPACITY, SHARING)
    assert two.capacity_along(np.array([0, 0, -1.0, 0, 0, 0])) == pytest.approx(2 * GRASP_N)
    about_line = np.array([0.0, 0.0, 0.0, 0.0, 1.0, 0.0])
    assert two.capacity_along(about_line) == pytest.approx(2 * APOTHEM * 40.0)


def test_the_distribution_is_the_least_compliance_energy_balance() -> None:
    """Reference path: the weighted least-squares solution through a pseudo-inverse."""
    points, normals = _four_tilted()
    stance = CompliantStanceSet(points, normals, CAPACITY, SHARING, reference=np.array([0, 0, 0.8]))
    grasp = np.zeros((6, 24))
    sqrt_k = np.zeros((24, 24))
    for i, (p, n) in enumerate(zip(stance.offsets, normals, strict=True)):
        grasp[:3, 6 * i : 6 * i + 3] = np.eye(3)
        grasp[3:, 6 * i : 6 * i + 3] = np.cross(np.eye(3), p)  # rows e_j x p: the matrix [p]x
        grasp[3:, 6 * i + 3 : 6 * i + 6] = np.eye(3)
        k_force = np.eye(3) + (SHARING.normal_stiffness_ratio - 1.0) * np.outer(n, n)
        w, v = np.linalg.eigh(k_force)
        sqrt_k[6 * i : 6 * i + 3, 6 * i : 6 * i + 3] = v @ np.diag(np.sqrt(w)) @ v.T
        moment = slice(6 * i + 3, 6 * i + 6)
        sqrt_k[moment, moment] = np.sqrt(SHARING.moment_stiffness_m2) * np.eye(3)
    reference = sqrt_k @ np.linalg.pinv(grasp @ sqrt_k)
    np.testing.assert_allclose(stance.distribution, reference, atol=1e-10)
    np.testing.assert_allclose(grasp @ stance.distribution, np.eye(6), atol=1e-10)  # balance


def test_table_verdicts_are_the_capacity_each_share_needs() -> None:
    """The polytope's rows (monitor) and the monotone needs (calibration) agree."""
    points, normals = _four_tilted(1)
    stance = CompliantStanceSet(points, normals, CAPACITY, SHARING, reference=np.array([0, 0, 0.5]))
    rng = np.random.default_rng(2)
    wrenches = rng.normal(size=(400, 6)) * rng.choice([30.0, 300.0, 1000.0], size=(400, 1))
    need = required_capacity(stance.gripper_loads(wrenches), GRASP_N).max(axis=1)
    by_need = np.all(need <= [1.0, 0.5, 40.0, 0.05], axis=1)
    margins = stance.fast_margin(wrenches)
    decided = np.abs(margins) > 1e-9
    assert 50 < by_need.sum() < 350  # both verdicts occur
    np.testing.assert_array_equal((margins >= 0.0)[decided], by_need[decided])


def test_the_margin_inside_is_the_distance_to_the_boundary() -> None:
    points, normals = _four_tilted(3)
    stance = CompliantStanceSet(points, normals, CAPACITY, SHARING, reference=np.array([0, 0, 0.5]))
    table = stance.table
    wrench = np.array([40.0, -20.0, 60.0, 10.0, -5.0, 3.0])
    margin = stance.margin(wrench)
    assert margin > 0.0 and stance.contains(wrench)
    nearest = table.directions[np.argmin(table.support - table.directions @ wrench)]
    assert stance.margin(wrench + margin * nearest) == pytest.approx(0.0, abs=1e-9)
    assert stance.margin(wrench + 1.01 * margin * nearest) < 0.0


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: GripperCapacity(0.0, 0.5, 10.0, 0.05), "grasp_force_n"),
        (lambda: GripperCapacity(GRASP_N, -0.1, 10.0, 0.05), "friction"),
        (lambda: GripperCapacity(GRASP_N, 0.5, float("nan"), 0.05), "tipping_moment_nm"),
        (lambda: LoadSharing(0.0, 5.0), "moment_stiffness_m2"),
        (lambda: LoadSharing(0.02, -1.0), "normal_stiffness_ratio"),
        (
            lambda: CompliantStanceSet(np.zeros((0, 3)), np.zeros((0, 3)), CAPACITY, SHARING),
            "positions",
        ),
    ],
)
def test_bad_compliant_fields_are_named(make, field: str) -> None:
    with pytest.raises(ConfigError) as info:
        make()
    assert info.value.field == field

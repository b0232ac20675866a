"""Support functions of the feasible wrench set: closed forms, reference loop, properties."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from wrench_cases import GRASP_N, STANCE_POSITIONS_M, UP, random_configuration, random_unit

from microgait.errors import ConfigError
from microgait.wrench import ContactModel, FeasibleWrenchSet, fibonacci_sphere


def _slow_support(wrench_set: FeasibleWrenchSet, directions: np.ndarray) -> np.ndarray:
    """Per-direction, per-contact Python loop of h(d) = sum_i h_Ci(d_f + d_tau x q_i)."""
    values = []
    for direction in directions:
        total = 0.0
        for i in range(wrench_set.n_contacts):
            lever = wrench_set.positions[i] - wrench_set.reference
            v = direction[:3] + np.cross(direction[3:], lever)
            cone = max([0.0] + [float(vertex @ v) for vertex in wrench_set.vertices[i]])
            total += cone + wrench_set.model.grasp_force_n * float(np.linalg.norm(v))
        values.append(total)
    return np.array(values)


def test_ball_only_force_support_is_n_times_grasp(ball_only_stance: FeasibleWrenchSet) -> None:
    u = fibonacci_sphere(200)
    np.testing.assert_allclose(ball_only_stance.force_support(u), 4 * GRASP_N, rtol=1e-12)


def test_ball_only_torque_support_closed_form(ball_only_stance: FeasibleWrenchSet) -> None:
    u = fibonacci_sphere(200)
    expected = GRASP_N * np.linalg.norm(
        np.cross(u[:, None, :], STANCE_POSITIONS_M[None, :, :]), axis=2
    ).sum(axis=1)
    np.testing.assert_allclose(ball_only_stance.torque_support(u), expected, rtol=1e-12)


def test_cone_adds_push_capacity_along_the_normal(stance: FeasibleWrenchSet) -> None:
    # Along +z every cone contributes its full push force, along -z nothing.
    np.testing.assert_allclose(stance.force_support(np.array([[0, 0, 1.0]])), 4 * (260 + 260))
    np.testing.assert_allclose(stance.force_support(np.array([[0, 0, -1.0]])), 4 * 260)


@pytest.mark.parametrize("push_force_n", [0.0, 260.0])
def test_vectorized_support_equals_reference_loop(
    rng: np.random.Generator, push_force_n: float
) -> None:
    wrench_set = random_configuration(rng, 4, push_force_n)
    directions = rng.normal(size=(60, 6))
    np.testing.assert_allclose(
        wrench_set.support(directions), _slow_support(wrench_set, directions), rtol=1e-12
    )
    u = random_unit(rng, 30, 3)
    zeros = np.zeros_like(u)
    np.testing.assert_allclose(
        wrench_set.force_support(u), _slow_support(wrench_set, np.hstack([u, zeros]))
    )
    np.testing.assert_allclose(
        wrench_set.torque_support(u), _slow_support(wrench_set, np.hstack([zeros, u]))
    )


def test_support_points_attain_the_support(rng: np.random.Generator) -> None:
    wrench_set = random_configuration(rng, 3)
    directions = rng.normal(size=(50, 6))
    points = wrench_set.support_points(directions)
    np.testing.assert_allclose(
        np.sum(points * directions, axis=1), wrench_set.support(directions), rtol=1e-12
    )
    # No support point exceeds the support function in any other direction.
    others = rng.normal(size=(300, 6))
    assert np.all(points @ others.T <= wrench_set.support(others)[None, :] + 1e-9)


def test_adding_a_contact_never_decreases_support(rng: np.random.Generator) -> None:
    for _ in range(5):
        bigger = random_configuration(rng, 4, float(rng.choice([0.0, 260.0])))
        smaller = FeasibleWrenchSet(bigger.positions[:3], bigger.normals[:3], bigger.model)
        directions = rng.normal(size=(400, 6))
        assert np.all(bigger.support(directions) >= smaller.support(directions))
        u = random_unit(rng, 100, 3)
        assert np.all(bigger.force_support(u) >= smaller.force_support(u))
        assert np.all(bigger.torque_support(u) >= smaller.torque_support(u))


def test_support_is_invariant_under_a_rigid_motion_of_everything(
    rng: np.random.Generator,
) -> None:
    """Rotate positions, normals, polygon tangents and the reference, then translate all:
    h(R d) of the moved set equals h(d) of the original, exactly up to round-off."""
    positions = STANCE_POSITIONS_M + rng.normal(scale=0.1, size=(4, 3))
    normals = UP + rng.normal(scale=0.3, size=(4, 3))
    tangents = np.cross(normals, rng.normal(size=(4, 3)))
    reference = rng.normal(size=3)
    model = ContactModel(friction_coefficient=0.6)
    original = FeasibleWrenchSet(positions, normals, model, reference, tangents=tangents)
    rotation = Rotation.random(random_state=3).as_matrix()
    shift = np.array([3.0, -2.0, 0.5])
    moved = FeasibleWrenchSet(
        positions @ rotation.T + shift,
        normals @ rotation.T,
        model,
        reference @ rotation.T + shift,
        tangents=tangents @ rotation.T,
    )
    directions = rng.normal(size=(100, 6))
    rotated = np.hstack([directions[:, :3] @ rotation.T, directions[:, 3:] @ rotation.T])
    np.testing.assert_allclose(moved.support(rotated), original.support(directions), rtol=1e-10)


def test_reference_point_shifts_torques_only(rng: np.random.Generator) -> None:
    wrench_set = random_configuration(rng, 3)
    shifted = FeasibleWrenchSet(
        wrench_set.positions, wrench_set.normals, wrench_set.model, reference=[0.2, -0.1, 0.3]
    )
    u = random_unit(rng, 20, 3)
    np.testing.assert_allclose(shifted.force_support(u), wrench_set.force_support(u))
    assert not np.allclose(shifted.torque_support(u), wrench_set.torque_support(u))


def test_normalized_support_divides_torque_directions_by_length(
    rng: np.random.Generator,
) -> None:
    wrench_set = random_configuration(rng, 3)
    scaled = FeasibleWrenchSet(
        wrench_set.positions, wrench_set.normals, wrench_set.model, characteristic_length_m=2.0
    )
    d = rng.normal(size=(10, 6))
    expected = wrench_set.support(np.hstack([d[:, :3], d[:, 3:] / 2.0]))
    np.testing.assert_allclose(scaled.normalized_support(d), expected)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"positions": np.zeros((0, 3)), "normals": np.zeros((0, 3))}, "positions"),
        ({"positions": np.zeros((2, 2)), "normals": np.ones((2, 3))}, "positions"),
        ({"positions": [[0, 0, np.nan]], "normals": [[0, 0, 1]]}, "positions"),
        ({"positions": np.zeros((2, 3)), "normals": [[0, 0, 1], [0, 0, 0]]}, "normals.1"),
        ({"positions": np.zeros((2, 3)), "normals": [[0, 0, 1]]}, "normals"),
        ({"positions": np.zeros((1, 3)), "normals": [[0, 0, 1]], "reference": [0, 0]}, "reference"),
        (
            {"positions": np.zeros((1, 3)), "normals": [[0, 0, 1]], "characteristic_length_m": 0},
            "characteristic_length_m",
        ),
        (
            {"positions": np.zeros((1, 3)), "normals": [[0, 0, 1]], "tangents": [[0, 0, 2]]},
            "tangents.0",
        ),
    ],
)
def test_feasible_set_rejects_bad_input(kwargs: dict, field: str) -> None:
    with pytest.raises(ConfigError) as info:
        FeasibleWrenchSet(**kwargs)
    assert info.value.field == field


def test_rank_of_one_and_two_contacts(stance: FeasibleWrenchSet) -> None:
    two = FeasibleWrenchSet(stance.positions[:2], stance.normals[:2])
    three = FeasibleWrenchSet(stance.positions[:3], stance.normals[:3])
    one = FeasibleWrenchSet(stance.positions[:1], stance.normals[:1])
    assert not one.is_full_dimensional
    assert not two.is_full_dimensional
    assert three.is_full_dimensional
    assert stance.is_full_dimensional

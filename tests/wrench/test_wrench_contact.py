"""Contact model: validation, cone geometry, per-contact support against an LP."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linprog
from wrench_cases import GRASP_N, random_unit

from microgait.errors import ConfigError
from microgait.wrench import ContactModel
from microgait.wrench.contact import (
    cone_vertices,
    contact_support,
    contact_support_points,
    tangent_basis,
)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"friction_coefficient": -0.1}, "friction_coefficient"),
        ({"friction_coefficient": math.nan}, "friction_coefficient"),
        ({"max_push_force_n": -1.0}, "max_push_force_n"),
        ({"max_push_force_n": math.inf}, "max_push_force_n"),
        ({"grasp_force_n": -260.0}, "grasp_force_n"),
        ({"grasp_force_n": True}, "grasp_force_n"),
        ({"cone_facets": 2}, "cone_facets"),
        ({"cone_facets": 8.0}, "cone_facets"),
        ({"max_push_force_n": 0.0, "grasp_force_n": 0.0}, "grasp_force_n"),
    ],
)
def test_contact_model_rejects_bad_fields(kwargs: dict, field: str) -> None:
    with pytest.raises(ConfigError) as info:
        ContactModel(**kwargs)
    assert info.value.field == field


def test_defaults_follow_the_paper() -> None:
    model = ContactModel()
    assert model.grasp_force_n == GRASP_N
    assert model.has_cone
    assert not ContactModel(max_push_force_n=0.0).has_cone


def test_tangent_basis_is_orthonormal(rng: np.random.Generator) -> None:
    normals = np.concatenate([random_unit(rng, 50, 3), np.eye(3), -np.eye(3)])
    basis = tangent_basis(normals)
    frames = np.concatenate([basis, normals[:, None, :]], axis=1)  # rows t1, t2, n
    np.testing.assert_allclose(
        frames @ frames.transpose(0, 2, 1), np.tile(np.eye(3), (56, 1, 1)), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(frames), 1.0, atol=1e-12)


def test_cone_vertices_lie_on_the_bounded_cone(rng: np.random.Generator) -> None:
    model = ContactModel(friction_coefficient=0.7, cone_facets=6, max_push_force_n=200.0)
    normals = random_unit(rng, 5, 3)
    vertices = cone_vertices(normals, model)
    assert vertices.shape == (5, 6, 3)
    normal_part = np.einsum("nmi,ni->nm", vertices, normals)
    tangential = vertices - normal_part[:, :, None] * normals[:, None, :]
    np.testing.assert_allclose(normal_part, 200.0)
    np.testing.assert_allclose(np.linalg.norm(tangential, axis=2), 0.7 * 200.0)
    # Regular hexagon: consecutive tangential vertices are 60 degrees apart.
    cosines = np.einsum("nmi,nmi->nm", tangential, np.roll(tangential, -1, axis=1))
    np.testing.assert_allclose(cosines / (0.7 * 200.0) ** 2, 0.5, atol=1e-12)


def _lp_cone_support(vertices: np.ndarray, direction: np.ndarray) -> float:
    """max v.f over f = sum_j lam_j g_j, sum lam <= 1, lam >= 0 (the bounded cone)."""
    result = linprog(
        -(vertices @ direction),
        A_ub=np.ones((1, vertices.shape[0])),
        b_ub=[1.0],
        bounds=(0.0, None),
        method="highs",
    )
    assert result.status == 0
    return -float(result.fun)


def test_single_cone_support_matches_lp(rng: np.random.Generator) -> None:
    model = ContactModel(
        friction_coefficient=0.8, cone_facets=8, max_push_force_n=260.0, grasp_force_n=0.0
    )
    normals = random_unit(rng, 1, 3)
    vertices = cone_vertices(normals, model)
    directions = random_unit(rng, 40, 3) * rng.uniform(0.1, 3.0, size=(40, 1))
    fast = contact_support(directions[:, None, :], vertices, 0.0)[:, 0]
    reference = [_lp_cone_support(vertices[0], d) for d in directions]
    np.testing.assert_allclose(fast, reference, atol=1e-6)


def test_grasp_ball_adds_its_radius_times_the_norm(rng: np.random.Generator) -> None:
    model = ContactModel()
    normals = random_unit(rng, 3, 3)
    vertices = cone_vertices(normals, model)
    vectors = rng.normal(size=(20, 3, 3))
    with_ball = contact_support(vectors, vertices, GRASP_N)
    cone_only = contact_support(vectors, vertices, 0.0)
    np.testing.assert_allclose(with_ball - cone_only, GRASP_N * np.linalg.norm(vectors, axis=2))
    ball_only = contact_support(vectors, np.zeros((3, 0, 3)), GRASP_N)
    np.testing.assert_allclose(ball_only, GRASP_N * np.linalg.norm(vectors, axis=2))


def test_support_points_attain_the_support(rng: np.random.Generator) -> None:
    model = ContactModel(friction_coefficient=0.5)
    normals = random_unit(rng, 4, 3)
    vertices = cone_vertices(normals, model)
    vectors = rng.normal(size=(30, 4, 3))
    points = contact_support_points(vectors, vertices, GRASP_N)
    np.testing.assert_allclose(
        np.einsum("kni,kni->kn", points, vectors), contact_support(vectors, vertices, GRASP_N)
    )
    # Each point is a cone element (or the apex) plus a grasp force of norm 260 N.
    cone_part = points - GRASP_N * vectors / np.linalg.norm(vectors, axis=2, keepdims=True)
    normal_part = np.einsum("kni,ni->kn", cone_part, normals)
    assert np.all(normal_part > -1e-9)
    assert np.all(normal_part < model.max_push_force_n + 1e-9)


def test_tangent_basis_second_tangent_is_n_cross_t1_to_the_bit():
    rng = np.random.default_rng(21)
    normals = rng.normal(size=(500, 3))
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    normals[:5] = np.eye(3)[[0, 1, 2, 0, 1]] * [[1], [1], [1], [-1], [-1]]  # axis normals
    basis = tangent_basis(normals)
    assert np.array_equal(basis[:, 1], np.cross(normals, basis[:, 0]))
    frames = np.concatenate([normals[:, None], basis], axis=1)
    np.testing.assert_allclose(
        frames @ frames.transpose(0, 2, 1), np.broadcast_to(np.eye(3), (500, 3, 3)), atol=1e-12
    )

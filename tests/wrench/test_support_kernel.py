"""The compiled shared-direction support against the array expression it replaced."""

from __future__ import annotations

import numpy as np
import pytest

from microgait.wrench.contact import ContactModel, cone_vertices, shared_direction_support


def _array_support(directions, vertices, grasp, offsets=None):
    """The support as a (k, m, n) array expression: the reference."""
    if offsets is None:
        ball = grasp * np.linalg.norm(directions, axis=1)[:, None] * np.ones(len(vertices))
        edges = vertices
    else:
        ball = grasp * np.linalg.norm(np.cross(directions[:, None, :], offsets[None]), axis=2)
        edges = np.cross(offsets[:, None, :], vertices)
    cone = np.einsum("ki,nmi->knm", directions, edges).max(axis=2)
    return np.maximum(cone, 0.0) + ball


@pytest.mark.parametrize("with_offsets", [False, True])
def test_compiled_support_equals_the_array_expression(with_offsets: bool) -> None:
    rng = np.random.default_rng(0)
    normals = rng.normal(size=(40, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    vertices = cone_vertices(normals, ContactModel())
    directions = rng.normal(size=(200, 3))
    offsets = rng.normal(size=(40, 3)) if with_offsets else None
    got = shared_direction_support(directions, vertices, 260.0, offsets)
    want = _array_support(directions, vertices, 260.0, offsets)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)
    assert got.shape == (200, 40)


def test_ball_only_contacts_support_is_the_grasp_force_in_every_direction() -> None:
    normals = np.tile([0.0, 0.0, 1.0], (3, 1))
    no_cone = cone_vertices(normals, ContactModel(max_push_force_n=0.0))
    u = np.random.default_rng(1).normal(size=(50, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    np.testing.assert_allclose(shared_direction_support(u, no_cone, 260.0), 260.0, rtol=1e-15)

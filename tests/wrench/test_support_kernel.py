"""The compiled per-subset support minima against the array expression they replaced."""

from __future__ import annotations

import numpy as np
import pytest

from microgait.wrench.contact import ContactModel, cone_vertices, subset_min_support


def _array_support(directions, vertices, grasp, offsets=None):
    """The (k, n) support of every contact in every direction as an array expression."""
    if offsets is None:
        ball = grasp * np.linalg.norm(directions, axis=1)[:, None] * np.ones(len(vertices))
        edges = vertices
    else:
        ball = grasp * np.linalg.norm(np.cross(directions[:, None, :], offsets[None]), axis=2)
        edges = np.cross(offsets[:, None, :], vertices)
    cone = np.einsum("ki,nmi->knm", directions, edges).max(axis=2)
    return np.maximum(cone, 0.0) + ball


def _reference_minima(directions, first, count, subsets, vertices, grasp, offsets=None):
    """Per subset: the support matrix of its own directions, summed over its contacts, min."""
    out = []
    for s, subset in enumerate(subsets):
        rows = directions[first[s] : first[s] + count[s]]
        values = _array_support(rows, vertices, grasp, offsets)[:, subset]
        out.append(values.sum(axis=1).min())
    return np.array(out)


@pytest.mark.parametrize("with_offsets", [False, True])
@pytest.mark.parametrize("shared", [False, True])
def test_subset_minima_equal_the_array_expression(with_offsets: bool, shared: bool) -> None:
    rng = np.random.default_rng(0)
    normals = rng.normal(size=(40, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    vertices = cone_vertices(normals, ContactModel())
    offsets = rng.normal(size=(40, 3)) if with_offsets else None
    subsets = [sorted(rng.choice(40, size=rng.integers(1, 5), replace=False)) for _ in range(12)]
    if shared:  # one set for all subsets, as U_a
        directions = rng.normal(size=(200, 3))
        first, count = np.zeros(12, dtype=np.intp), np.full(12, 200, dtype=np.intp)
    else:  # each subset its own rows, as U_s / U_b
        count = rng.integers(1, 30, size=12).astype(np.intp)
        first = np.cumsum(count) - count
        directions = rng.normal(size=(int(count.sum()), 3))
    sizes = np.array([len(s) for s in subsets], dtype=np.intp)
    got = subset_min_support(
        directions,
        first,
        count,
        np.concatenate(subsets).astype(np.intp),
        np.cumsum(sizes) - sizes,
        sizes,
        vertices,
        260.0,
        offsets,
    )
    want = _reference_minima(directions, first, count, subsets, vertices, 260.0, offsets)
    np.testing.assert_allclose(got, want, rtol=1e-13, atol=0.0)
    assert got.shape == (12,)


def test_ball_only_contacts_support_is_the_grasp_force_in_every_direction() -> None:
    normals = np.tile([0.0, 0.0, 1.0], (3, 1))
    no_cone = cone_vertices(normals, ContactModel(max_push_force_n=0.0))
    u = np.random.default_rng(1).normal(size=(50, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    one = np.array([1], dtype=np.intp)
    got = subset_min_support(
        u,
        np.zeros(3, np.intp),
        np.full(3, 50),
        np.arange(3),
        np.arange(3),
        one.repeat(3),
        no_cone,
        260.0,
    )
    np.testing.assert_allclose(got, 260.0, rtol=1e-15)

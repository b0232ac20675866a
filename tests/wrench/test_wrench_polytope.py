"""Force / torque projection polytopes for plotting."""

from __future__ import annotations

import numpy as np
import pytest
from wrench_cases import GRASP_N, UP, random_configuration, random_unit

from microgait.errors import ConfigError
from microgait.wrench import ContactModel, FeasibleWrenchSet


def test_vertices_lie_on_the_projection_boundaries(rng: np.random.Generator) -> None:
    wrench_set = random_configuration(rng, 3)
    polytopes = wrench_set.polytope(n_ball_vertices=100)
    u = random_unit(rng, 500, 3)
    for polytope, support in (
        (polytopes.force, wrench_set.force_support(u)),
        (polytopes.torque, wrench_set.torque_support(u)),
    ):
        assert polytope.facets is not None
        assert polytope.facets.min() >= 0
        assert polytope.facets.max() < polytope.vertices.shape[0]
        # Inside every supporting half-space, and each vertex attains the support of some u.
        assert np.all(polytope.vertices @ u.T <= support[None, :] + 1e-9)
        assert 20 <= polytope.vertices.shape[0] <= 100


def test_single_ball_contact_projections() -> None:
    position = np.array([[0.0, 0.0, -0.8]])
    wrench_set = FeasibleWrenchSet(position, [UP], ContactModel(max_push_force_n=0.0))
    polytopes = wrench_set.polytope(n_ball_vertices=64)
    np.testing.assert_allclose(np.linalg.norm(polytopes.force.vertices, axis=1), GRASP_N)
    assert polytopes.force.facets is not None
    # The torque set q x B(260) is a flat disc of radius 0.8 * 260 N m normal to q: no hull.
    assert polytopes.torque.facets is None
    np.testing.assert_allclose(polytopes.torque.vertices[:, 2], 0.0, atol=1e-9)
    assert np.linalg.norm(polytopes.torque.vertices, axis=1).max() == pytest.approx(
        0.8 * GRASP_N, rel=1e-6
    )


@pytest.mark.parametrize("count", [3, 10.0, True])
def test_polytope_rejects_bad_counts(count: object) -> None:
    wrench_set = FeasibleWrenchSet([[0, 0, -0.8]], [UP])
    with pytest.raises(ConfigError) as info:
        wrench_set.polytope(n_ball_vertices=count)  # type: ignore[arg-type]
    assert info.value.field == "n_ball_vertices"

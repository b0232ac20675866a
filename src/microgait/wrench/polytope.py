"""Force and torque projections W_f, W_tau of the feasible wrench set as 3-D polytopes.

For plotting only. Boundary points are the exact support points of the projection at
``n_ball_vertices`` Fibonacci directions (the count plays the role of the vertex count of a
polyhedral grasp ball); their convex hull is an inner approximation whose vertices lie on the
true boundary. Facets come from :class:`scipy.spatial.ConvexHull` (Qhull); a flat projection
(e.g. the torque set of one contact, a disc orthogonal to its lever arm) has none.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import ConvexHull, QhullError

from microgait.errors import ConfigError
from microgait.wrench.directions import fibonacci_sphere

if TYPE_CHECKING:
    from microgait.wrench.feasible_set import FeasibleWrenchSet

FloatArray = NDArray[np.float64]

DEFAULT_BALL_VERTICES = 162
"""Boundary samples per projection (the vertex count of a twice-subdivided icosphere)."""

MIN_BALL_VERTICES = 4
"""Fewest samples that can span a 3-D hull."""

_DUPLICATE_DECIMALS = 9
"""Rounding [N or N m] under which two boundary points count as one vertex."""


@dataclass(frozen=True, eq=False)
class ProjectionPolytope:
    """A 3-D convex polytope given by vertices and (optionally) triangular facets.

    Attributes:
        vertices: (k, 3) boundary points [N for W_f, N m for W_tau].
        facets: (f, 3) vertex indices of the hull triangles, or None when the hull is flat.
    """

    vertices: FloatArray
    facets: NDArray[np.int64] | None


@dataclass(frozen=True, eq=False)
class WrenchPolytopes:
    """Both projections of one configuration.

    Attributes:
        force: W_f [N].
        torque: W_tau [N m], about the set's reference point.
    """

    force: ProjectionPolytope
    torque: ProjectionPolytope


def _hull(points: FloatArray) -> ProjectionPolytope:
    vertices = np.unique(np.round(points, _DUPLICATE_DECIMALS), axis=0)
    try:
        hull = ConvexHull(vertices)
    except (QhullError, ValueError):
        return ProjectionPolytope(vertices, None)
    used = np.unique(hull.simplices)
    remap = np.full(vertices.shape[0], -1, dtype=np.int64)
    remap[used] = np.arange(used.size)
    return ProjectionPolytope(vertices[used], remap[hull.simplices])


def projection_polytopes(
    wrench_set: FeasibleWrenchSet, n_ball_vertices: int = DEFAULT_BALL_VERTICES
) -> WrenchPolytopes:
    """Polytopes of W_f and W_tau for plotting.

    Args:
        wrench_set: the configuration.
        n_ball_vertices: boundary samples per projection, >= 4.

    Returns:
        The force and torque polytopes.
    """
    if isinstance(n_ball_vertices, bool) or not isinstance(n_ball_vertices, int):
        raise ConfigError("n_ball_vertices", "must be an integer")
    if n_ball_vertices < MIN_BALL_VERTICES:
        raise ConfigError("n_ball_vertices", f"must be >= {MIN_BALL_VERTICES}")
    u = fibonacci_sphere(n_ball_vertices)
    zeros = np.zeros_like(u)
    force_points = wrench_set.support_points(np.concatenate([u, zeros], axis=1))[:, :3]
    torque_points = wrench_set.support_points(np.concatenate([zeros, u], axis=1))[:, 3:]
    return WrenchPolytopes(_hull(force_points), _hull(torque_points))

"""Contact model: a bounded polyhedral friction cone plus an omnidirectional grasp ball.

The end-effector is a sphere touching (and grasping) an anchor at one point. The set of
forces that one contact can exert ON THE ROBOT is the Minkowski sum

.. math::

    C = K \\oplus B(R), \\qquad
    K = \\{ f_n \\mathbf{n} + \\mathbf{t} : 0 \\le f_n \\le F_{max},\\;
           \\mathbf{t} \\in f_n\\,\\mu\\,P_m \\}

where :math:`\\mathbf{n}` is the unit contact normal (from the anchor toward the robot),
:math:`P_m` is the regular ``m``-gon inscribed in the unit circle of the tangent plane
(``m = cone_facets``), and :math:`B(R)` is the ball of radius ``R = grasp_force_n`` (the
grasp can pull or push in any direction). ``K`` is the pyramid
``conv{0, F_max (n + mu g_j)}`` whose apex is the contact point, so its support function is
a maximum over ``m + 1`` points and the contact's support function is, in closed form,

.. math::

    h_C(\\mathbf{v}) = F_{max} \\max(0, \\max_j (\\mathbf{n} + \\mu \\mathbf{g}_j)^\\top
    \\mathbf{v}) + R \\lVert \\mathbf{v} \\rVert .

Paper: "Robot Models", last paragraph ("the contact model combines a polyhedral friction cone
with a spherical, omnidirectional grasp model"); 260 N is the max grasping force of Table I.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from microgait.errors import ConfigError

FloatArray = NDArray[np.float64]

DEFAULT_FRICTION_COEFFICIENT = 1.0
"""Friction coefficient mu [-]; microspine grasping is modelled by raised friction."""

DEFAULT_CONE_FACETS = 8
"""Sides of the inscribed friction polygon; an octagon keeps cos(pi/8) = 92 % of the cone."""

DEFAULT_MAX_PUSH_FORCE_N = 260.0
"""Bound of the normal (compressive) force of the friction cone [N]."""

DEFAULT_GRASP_FORCE_N = 260.0
"""Omnidirectional grasp capacity [N] ("max grasping force", Table I of the paper)."""

MIN_CONE_FACETS = 3
"""A polygon needs at least three sides."""

_HELPER_SWITCH = 0.9
"""|n_x| above which the tangent basis is built from e_y instead of e_x."""


def _check_finite_nonnegative(field: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(field, f"must be a number, got {type(value).__name__}")
    if not math.isfinite(value):
        raise ConfigError(field, f"must be finite, got {value}")
    if value < 0.0:
        raise ConfigError(field, f"must be >= 0, got {value}")
    return float(value)


@dataclass(frozen=True)
class ContactModel:
    """Force capacity of one sphere end-effector contact (identical for every limb).

    Attributes:
        friction_coefficient: Coulomb friction coefficient mu [-], >= 0.
        cone_facets: sides of the polygon inscribed in the friction cone, >= 3.
        max_push_force_n: upper bound of the normal push force [N], >= 0; 0 disables the
            friction cone (ball-only grasp).
        grasp_force_n: radius of the omnidirectional grasp force ball [N], >= 0.
    """

    friction_coefficient: float = DEFAULT_FRICTION_COEFFICIENT
    cone_facets: int = DEFAULT_CONE_FACETS
    max_push_force_n: float = DEFAULT_MAX_PUSH_FORCE_N
    grasp_force_n: float = DEFAULT_GRASP_FORCE_N

    def __post_init__(self) -> None:
        _check_finite_nonnegative("friction_coefficient", self.friction_coefficient)
        _check_finite_nonnegative("max_push_force_n", self.max_push_force_n)
        _check_finite_nonnegative("grasp_force_n", self.grasp_force_n)
        if isinstance(self.cone_facets, bool) or not isinstance(self.cone_facets, int):
            raise ConfigError("cone_facets", "must be an integer")
        if self.cone_facets < MIN_CONE_FACETS:
            raise ConfigError(
                "cone_facets", f"must be >= {MIN_CONE_FACETS}, got {self.cone_facets}"
            )
        if self.max_push_force_n == 0.0 and self.grasp_force_n == 0.0:
            raise ConfigError("grasp_force_n", "contact can exert no force (push and grasp are 0)")

    @property
    def has_cone(self) -> bool:
        """Whether the friction cone contributes (``max_push_force_n > 0``)."""
        return self.max_push_force_n > 0.0


def as_unit_vectors(vectors: FloatArray, field: str) -> FloatArray:
    """Validate an (n, 3) array of non-zero finite vectors and scale its rows to unit length.

    Args:
        vectors: (n, 3) array-like.
        field: name used in the ConfigError.

    Returns:
        (n, 3) unit vectors.

    Raises:
        ConfigError: wrong shape, non-finite entry or zero row.
    """
    array = as_points(vectors, field)
    norms = np.linalg.norm(array, axis=1)
    bad = np.flatnonzero(norms <= 0.0)
    if bad.size:
        raise ConfigError(f"{field}.{bad[0]}", "must be a non-zero 3-vector")
    return array / norms[:, None]


def as_points(points: FloatArray, field: str) -> FloatArray:
    """Validate an (n, 3) array of finite numbers.

    Raises:
        ConfigError: wrong shape or non-finite entry.
    """
    try:
        array = np.array(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ConfigError(field, f"must be an (n, 3) array of numbers ({exc})") from exc
    if array.ndim != 2 or array.shape[1] != 3:
        raise ConfigError(field, f"must have shape (n, 3), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ConfigError(field, "must be finite")
    return array


def tangent_basis(normals: FloatArray, tangents: FloatArray | None = None) -> FloatArray:
    """Orthonormal tangent pairs (t1, t2) of each contact plane.

    Args:
        normals: (n, 3) unit normals.
        tangents: optional (n, 3) first tangent hints; projected onto the contact plane. When
            absent, t1 is built from e_x (or e_y for normals close to e_x). Pass tangents that
            rotate with the configuration when exact rotation invariance matters.

    Returns:
        (n, 2, 3) with ``[:, 0]`` = t1, ``[:, 1]`` = t2 = n x t1.
    """
    normals = np.asarray(normals, dtype=np.float64)
    if tangents is None:
        helper = np.zeros_like(normals)
        use_y = np.abs(normals[:, 0]) > _HELPER_SWITCH
        helper[~use_y, 0] = 1.0
        helper[use_y, 1] = 1.0
    else:
        helper = as_points(tangents, "tangents")
        if helper.shape != normals.shape:
            raise ConfigError("tangents", f"must have shape {normals.shape}, got {helper.shape}")
    t1 = helper - np.sum(helper * normals, axis=1, keepdims=True) * normals
    norms = np.linalg.norm(t1, axis=1)
    bad = np.flatnonzero(norms < 1e-9)
    if bad.size:
        raise ConfigError(f"tangents.{bad[0]}", "must not be parallel to the normal")
    t1 /= norms[:, None]
    t2 = np.cross(normals, t1)
    return np.stack([t1, t2], axis=1)


def cone_vertices(
    normals: FloatArray, model: ContactModel, tangents: FloatArray | None = None
) -> FloatArray:
    """Vertices ``F_max (n + mu g_j)`` of the bounded polyhedral friction cones.

    The apex (the zero force) is the remaining vertex of each pyramid.

    Args:
        normals: (n, 3) unit contact normals.
        model: contact model.
        tangents: optional (n, 3) tangent hints, see :func:`tangent_basis`.

    Returns:
        (n, m, 3) forces [N], ``m = model.cone_facets``.
    """
    basis = tangent_basis(normals, tangents)
    angles = 2.0 * np.pi * np.arange(model.cone_facets) / model.cone_facets
    ring = np.cos(angles)[None, :, None] * basis[:, None, 0] + (
        np.sin(angles)[None, :, None] * basis[:, None, 1]
    )
    edges = normals[:, None, :] + model.friction_coefficient * ring
    return model.max_push_force_n * edges


def contact_support(vectors: FloatArray, vertices: FloatArray, grasp_force_n: float) -> FloatArray:
    """Support function of each contact's force set in its own direction.

    Args:
        vectors: (..., n, 3) one direction v per contact (need not be unit).
        vertices: (n, m, 3) cone vertices from :func:`cone_vertices` [N].
        grasp_force_n: grasp ball radius R [N].

    Returns:
        (..., n) values ``max(0, max_j vertex_j . v) + R ||v||`` [N x |v|].
    """
    ball = grasp_force_n * np.linalg.norm(vectors, axis=-1)
    if vertices.shape[1] == 0 or not np.any(vertices):
        return ball
    cone = np.einsum("...ni,nmi->...nm", vectors, vertices).max(axis=-1)
    return np.maximum(cone, 0.0) + ball


def shared_direction_support(
    directions: FloatArray,
    vertices: FloatArray,
    grasp_force_n: float,
    offsets: FloatArray | None = None,
) -> FloatArray:
    """:func:`contact_support` of every contact in each of k directions they all share.

    Without ``offsets`` this is the force support ``h_{C_i}(u_k)``; with them, the support
    ``h_{C_i}(u_k x q_i)`` that gives contact i's torque support in direction ``u_k`` about
    the point it is offset from by ``q_i``. The cone part is one matrix product over all
    pairs: ``(u x q) . f = u . (q x f)``, so the vertices are replaced by their moments.

    Args:
        directions: (k, 3) directions u (need not be unit).
        vertices: (n, m, 3) cone vertices from :func:`cone_vertices` [N].
        grasp_force_n: grasp ball radius R [N].
        offsets: optional (n, 3) contact offsets q_i [m].

    Returns:
        (k, n) support values [N x |u|, or N m x |u| with offsets].
    """
    n, m = vertices.shape[:2]
    directions = np.ascontiguousarray(directions, dtype=float)
    if offsets is None:
        ball = np.repeat(grasp_force_n * np.linalg.norm(directions, axis=1)[:, None], n, axis=1)
        edges = vertices
    else:
        u, q = directions.T[:, :, None], offsets.T[:, None, :]  # (3, k, 1), (3, 1, n)
        cross_x = u[1] * q[2] - u[2] * q[1]
        cross_y = u[2] * q[0] - u[0] * q[2]
        cross_z = u[0] * q[1] - u[1] * q[0]
        ball = grasp_force_n * np.sqrt(cross_x * cross_x + cross_y * cross_y + cross_z * cross_z)
        edges = np.cross(offsets[:, None, :], vertices)
    if m == 0 or not np.any(vertices):
        return ball
    out: FloatArray = _cone_support(directions, np.ascontiguousarray(edges, dtype=float), ball)
    return out


@numba.njit(cache=True, nogil=True)
def _cone_support(directions: FloatArray, edges: FloatArray, ball: FloatArray) -> FloatArray:
    """``max(0, max_j u_k . e_ij) + ball_ki`` for every direction k and contact i, without
    the (k, m n) product matrix: the polygon's maximum is taken as the dot products are
    formed (compiled; a dot product is three multiply-adds in a fixed order)."""
    k, n, m = directions.shape[0], edges.shape[0], edges.shape[1]
    out = np.empty((k, n))
    for a in range(k):
        d0, d1, d2 = directions[a, 0], directions[a, 1], directions[a, 2]
        for i in range(n):
            best = 0.0
            for j in range(m):
                v = d0 * edges[i, j, 0] + d1 * edges[i, j, 1] + d2 * edges[i, j, 2]
                if v > best:
                    best = v
            out[a, i] = best + ball[a, i]
    return out


def contact_support_points(
    vectors: FloatArray, vertices: FloatArray, grasp_force_n: float
) -> FloatArray:
    """Maximizers of :func:`contact_support`: one boundary force per contact.

    Args:
        vectors: (..., n, 3) per-contact directions.
        vertices: (n, m, 3) cone vertices [N].
        grasp_force_n: grasp ball radius R [N].

    Returns:
        (..., n, 3) forces [N]; for v = 0 the apex (zero force) is returned.
    """
    norms = np.linalg.norm(vectors, axis=-1, keepdims=True)
    ball = grasp_force_n * np.divide(vectors, norms, out=np.zeros_like(vectors), where=norms > 0.0)
    if vertices.shape[1] == 0 or not np.any(vertices):
        return ball
    values = np.einsum("...ni,nmi->...nm", vectors, vertices)
    best = values.argmax(axis=-1)
    n_index = np.arange(vertices.shape[0])
    chosen = vertices[n_index, best]  # (..., n, 3)
    positive = np.take_along_axis(values, best[..., None], axis=-1) > 0.0
    return np.where(positive, chosen, 0.0) + ball

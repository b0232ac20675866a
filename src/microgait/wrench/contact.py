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
    out = np.empty((len(normals), 2, 3))
    out[:, 0] = t1
    # t2 = n x t1, component by component as np.cross computes it (the same bits)
    (n0, n1, n2), (a0, a1, a2) = normals.T, t1.T
    out[:, 1, 0] = n1 * a2 - n2 * a1
    out[:, 1, 1] = n2 * a0 - n0 * a2
    out[:, 1, 2] = n0 * a1 - n1 * a0
    return out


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


def subset_min_support(
    directions: FloatArray,
    first: NDArray[np.intp],
    count: NDArray[np.intp],
    contacts: NDArray[np.intp],
    starts: NDArray[np.intp],
    sizes: NDArray[np.intp],
    vertices: FloatArray,
    grasp_force_n: float,
    offsets: FloatArray | None = None,
) -> FloatArray:
    """Per subset of contacts, ``min_u sum_{i in subset} h_{C_i}(u)`` over its own directions.

    Support functions of Minkowski sums add, so a subset's support is the sum of its
    contacts' :func:`contact_support`. Without ``offsets`` this is the force support
    ``h_{C_i}(u)``; with them, the support ``h_{C_i}(u x q_i)`` that gives contact i's torque
    support in direction ``u`` about the point it is offset from by ``q_i``. The cone part
    uses ``(u x q) . f = u . (q x f)``: the vertices are replaced by their moments once.

    One compiled pass over subsets x directions x contacts: no (directions, contacts)
    matrix is formed; a subset's sum runs over its contacts in the given order.

    Args:
        directions: (K, 3) directions u (need not be unit).
        first, count: (S,) each subset's rows ``directions[first:first + count]`` (count >= 1).
        contacts: (L,) contact indices, subset after subset.
        starts, sizes: (S,) each subset's ``contacts[starts:starts + sizes]`` (sizes >= 1).
        vertices: (n, m, 3) cone vertices from :func:`cone_vertices` [N].
        grasp_force_n: grasp ball radius R [N].
        offsets: optional (n, 3) contact offsets q_i [m].

    Returns:
        (S,) minima [N x |u|, or N m x |u| with offsets].
    """
    torque = offsets is not None
    q = np.zeros((0, 3)) if offsets is None else np.ascontiguousarray(offsets, dtype=float)
    spans = np.stack([first, count, starts, sizes], axis=1).astype(np.intp)
    out: FloatArray = _subset_min_support(
        np.ascontiguousarray(directions, dtype=float),
        spans,
        np.ascontiguousarray(contacts, dtype=np.intp),
        np.ascontiguousarray(vertices, dtype=float),
        q,
        float(grasp_force_n),
        torque,
    )
    return out


@numba.njit(cache=True, nogil=True)
def _subset_min_support(
    directions: FloatArray,
    spans: NDArray[np.intp],
    contacts: NDArray[np.intp],
    vertices: FloatArray,
    offsets: FloatArray,
    grasp: float,
    torque: bool,
) -> FloatArray:
    """The loop of :func:`subset_min_support` (compiled; each dot and cross product is
    multiply-adds in a fixed order, the polygon's maximum taken as they are formed).

    ``spans`` is (S, 4): each subset's first direction row, its count, its first position
    in ``contacts`` and its size."""
    m = vertices.shape[1]
    edges = vertices
    if torque:  # the vertices' moments q x f, in np.cross's order of operations
        edges = np.empty_like(vertices)
        for i in range(vertices.shape[0]):
            q0, q1, q2 = offsets[i, 0], offsets[i, 1], offsets[i, 2]
            for j in range(m):
                f0, f1, f2 = vertices[i, j, 0], vertices[i, j, 1], vertices[i, j, 2]
                edges[i, j, 0] = q1 * f2 - q2 * f1
                edges[i, j, 1] = q2 * f0 - q0 * f2
                edges[i, j, 2] = q0 * f1 - q1 * f0
    out = np.empty(spans.shape[0])
    for s in range(spans.shape[0]):
        first, count, start, size = spans[s, 0], spans[s, 1], spans[s, 2], spans[s, 3]
        lowest = np.inf
        for a in range(first, first + count):
            d0, d1, d2 = directions[a, 0], directions[a, 1], directions[a, 2]
            ball = grasp * math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            total = 0.0
            for c in range(start, start + size):
                i = contacts[c]
                if torque:
                    q0, q1, q2 = offsets[i, 0], offsets[i, 1], offsets[i, 2]
                    cx = d1 * q2 - d2 * q1
                    cy = d2 * q0 - d0 * q2
                    cz = d0 * q1 - d1 * q0
                    ball = grasp * math.sqrt(cx * cx + cy * cy + cz * cz)
                best = 0.0
                for j in range(m):
                    v = d0 * edges[i, j, 0] + d1 * edges[i, j, 1] + d2 * edges[i, j, 2]
                    if v > best:
                        best = v
                total = best + ball if c == start else total + (best + ball)
            if total < lowest or a == first:
                lowest = total
        out[s] = lowest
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

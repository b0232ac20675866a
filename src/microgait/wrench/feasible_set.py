"""Feasible net contact wrench set W_feasible of one contact configuration (Eq. (1)).

A contact at ``p_i`` exerting ``f_i`` on the robot contributes the wrench
``(f_i, (p_i - r) x f_i)`` about the reference point ``r``. ``W`` is the Minkowski sum of the
contacts' wrench sets, so its support function is a sum of per-contact support functions,
each evaluated at the contact's own direction:

.. math::

    h(\\mathbf{d}) = \\sum_i h_{C_i}(\\mathbf{v}_i), \\qquad
    \\mathbf{v}_i = \\mathbf{d}_f + \\mathbf{d}_\\tau \\times (\\mathbf{p}_i - \\mathbf{r}).

Reference point: the paper's score uses "resultant support force and torque about the base
frame", so the project passes contact positions in the base frame and ``r = 0`` (the
default). Membership and margins use the normalized wrench ``(f, tau / L)`` with the
characteristic length ``L`` (default 1 m), so a margin is in newtons.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from microgait.errors import ConfigError
from microgait.wrench.contact import (
    ContactModel,
    as_points,
    as_unit_vectors,
    cone_vertices,
    contact_support,
    contact_support_points,
)
from microgait.wrench.directions import (
    DEFAULT_WRENCH_DIRECTIONS,
    structural_directions,
    wrench_directions,
)
from microgait.wrench.fast_margin import FastMarginTable
from microgait.wrench.margin import MarginResult, contains_scaled, signed_margin
from microgait.wrench.polytope import DEFAULT_BALL_VERTICES, WrenchPolytopes, projection_polytopes
from microgait.wrench.scaled import ScaledContacts

FloatArray = NDArray[np.float64]

DEFAULT_CHARACTERISTIC_LENGTH_M = 1.0
"""Torque-to-force length [m] of the normalized wrench space (the robot is about 1 m wide)."""


def _as_vector(value: FloatArray, field: str, size: int) -> FloatArray:
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ConfigError(field, f"must be a {size}-vector of numbers ({exc})") from exc
    if array.shape != (size,):
        raise ConfigError(field, f"must have shape ({size},), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ConfigError(field, "must be finite")
    return array


def _as_directions(directions: FloatArray, size: int) -> FloatArray:
    array = np.asarray(directions, dtype=np.float64)
    if array.ndim == 1:
        array = array[None, :]
    if array.ndim != 2 or array.shape[1] != size:
        raise ConfigError("directions", f"must have shape (k, {size}), got {array.shape}")
    return array


@dataclass(frozen=True)
class StanceContacts:
    """A stance's validated contacts: points, unit normals, the torque reference, the
    points' offsets from it and the characteristic length (what every stance set checks
    and keeps; :meth:`of` validates)."""

    positions: FloatArray
    normals: FloatArray
    reference: FloatArray
    offsets: FloatArray
    characteristic_length_m: float

    @classmethod
    def of(
        cls,
        positions: FloatArray,
        normals: FloatArray,
        reference: FloatArray | None = None,
        characteristic_length_m: float = DEFAULT_CHARACTERISTIC_LENGTH_M,
    ) -> StanceContacts:
        """Validate (n, 3) ``positions`` and ``normals`` (normalized here), the (3,)
        ``reference`` (default the origin) and L > 0.

        Raises:
            ConfigError: bad shapes, non-finite values, zero normals, no contacts, L <= 0.
        """
        points = as_points(positions, "positions")
        if points.shape[0] == 0:
            raise ConfigError("positions", "at least one contact is required")
        units = as_unit_vectors(normals, "normals")
        if units.shape != points.shape:
            raise ConfigError("normals", f"must have shape {points.shape}")
        ref = np.zeros(3) if reference is None else _as_vector(reference, "reference", 3)
        length = float(characteristic_length_m)
        if not math.isfinite(length) or length <= 0.0:
            raise ConfigError("characteristic_length_m", f"must be > 0, got {length}")
        return cls(points, units, ref, points - ref, length)


class FeasibleWrenchSet:
    """Feasible wrench set of point contacts with the model of :class:`ContactModel`.

    Args:
        positions: (n, 3) contact points [m], in the frame of ``reference`` (base frame).
        normals: (n, 3) contact normals, anchor toward robot (normalized here).
        model: contact model shared by all contacts.
        reference: (3,) point about which torques are taken [m]; default the origin.
        characteristic_length_m: L [m]; torques are divided by L in margins.
        tangents: optional (n, 3) first tangent of each friction polygon (see
            :func:`~microgait.wrench.contact.tangent_basis`).

    Raises:
        ConfigError: bad shapes, non-finite values, zero normals, no contacts, L <= 0.
    """

    def __init__(
        self,
        positions: FloatArray,
        normals: FloatArray,
        model: ContactModel | None = None,
        reference: FloatArray | None = None,
        characteristic_length_m: float = DEFAULT_CHARACTERISTIC_LENGTH_M,
        tangents: FloatArray | None = None,
    ) -> None:
        self.model = model if model is not None else ContactModel()
        contacts = StanceContacts.of(positions, normals, reference, characteristic_length_m)
        self.positions, self.normals = contacts.positions, contacts.normals
        self.reference, self.offsets = contacts.reference, contacts.offsets
        self.characteristic_length_m = contacts.characteristic_length_m
        self.tangents = None if tangents is None else as_points(tangents, "tangents")
        if self.model.has_cone:
            self.vertices = cone_vertices(self.normals, self.model, self.tangents)
        else:
            self.vertices = np.zeros((self.positions.shape[0], 0, 3))

    @property
    def n_contacts(self) -> int:
        """Number of contacts n."""
        return int(self.positions.shape[0])

    def contact_directions(self, directions: FloatArray) -> FloatArray:
        """Per-contact force directions ``v_i = d_f + d_tau x (p_i - r)``, (k, 6) -> (k, n, 3)."""
        d = _as_directions(directions, 6)
        return d[:, None, :3] + np.cross(d[:, None, 3:], self.offsets[None, :, :])

    def support(self, directions: FloatArray) -> FloatArray:
        """Exact support function ``h(d) = max_{w in W} d . w``.

        Args:
            directions: (k, 6) wrench-space directions ``(d_f, d_tau)`` (need not be unit).

        Returns:
            (k,) support values [N x |d_f| + N m x |d_tau|].
        """
        d = _as_directions(directions, 6)
        ball, cone = self._contact_terms(d)
        if cone is not None:
            ball *= self.model.grasp_force_n
            ball += cone
            return ball.sum(axis=1)
        return self.model.grasp_force_n * ball.sum(axis=1)

    def _contact_terms(self, d: FloatArray) -> tuple[FloatArray, FloatArray | None]:
        """Per contact, for (k, 6) directions: ``|v_i|`` (k, n) and the cone's support
        ``max(0, max_j d . (f_ij, p_i x f_ij))`` (k, n), None without a cone."""
        n, m = self.n_contacts, self.vertices.shape[1]
        # per contact v_i = d_f + d_tau x p_i = [I, -[p_i]x] d: one product for all
        # contacts; columns component-major, so |v_i| needs no reduction over a short axis
        v = d @ self._direction_maps
        v *= v
        ball = np.sqrt(v[:, :n] + v[:, n : 2 * n] + v[:, 2 * n :])
        if not (m and np.any(self.vertices)):
            return ball, None
        # the cone: max_j d . (f_ij, p_i x f_ij), columns vertex-major
        values = d @ self._vertex_wrenches
        cone = values[:, :n].copy()
        for j in range(1, m):
            np.maximum(cone, values[:, j * n : (j + 1) * n], out=cone)
        np.maximum(cone, 0.0, out=cone)
        return ball, cone

    @cached_property
    def _direction_maps(self) -> FloatArray:
        """(6, 3n): wrench direction d -> the contacts' force directions v_i, columns
        ordered (component, contact)."""
        n = self.n_contacts
        maps = np.zeros((3, n, 6))
        for axis in range(3):
            maps[axis, :, axis] = 1.0
        x, y, z = self.offsets.T
        # d_tau x p = -[p]x d_tau
        maps[0, :, 4], maps[0, :, 5] = z, -y
        maps[1, :, 3], maps[1, :, 5] = -z, x
        maps[2, :, 3], maps[2, :, 4] = y, -x
        return np.ascontiguousarray(maps.reshape(3 * n, 6).T)

    @cached_property
    def _vertex_wrenches(self) -> FloatArray:
        """(6, m n): the wrench (f, p_i x f) of cone vertex j of contact i, columns
        ordered (vertex, contact)."""
        f = self.vertices
        wrenches = np.concatenate([f, np.cross(self.offsets[:, None, :], f)], axis=2)
        return np.ascontiguousarray(wrenches.transpose(1, 0, 2).reshape(-1, 6).T)

    def support_points(self, directions: FloatArray) -> FloatArray:
        """Wrenches of W attaining the support: (k, 6) directions -> (k, 6) [N, N m]."""
        forces = contact_support_points(
            self.contact_directions(directions), self.vertices, self.model.grasp_force_n
        )
        torques = np.cross(self.offsets[None, :, :], forces)
        return np.concatenate([forces.sum(axis=1), torques.sum(axis=1)], axis=1)

    def contact_force_support(self, directions: FloatArray) -> FloatArray:
        """Per-contact force support ``h_{C_i}(u)``, (k, 3) -> (k, n) [N]."""
        u = _as_directions(directions, 3)
        vectors = np.broadcast_to(u[:, None, :], (u.shape[0], self.n_contacts, 3))
        return contact_support(vectors, self.vertices, self.model.grasp_force_n)

    def contact_torque_support(self, directions: FloatArray) -> FloatArray:
        """Per-contact torque support ``h_{C_i}(u x (p_i - r))``, (k, 3) -> (k, n) [N m]."""
        u = _as_directions(directions, 3)
        vectors = np.cross(u[:, None, :], self.offsets[None, :, :])
        return contact_support(vectors, self.vertices, self.model.grasp_force_n)

    def force_support(self, directions: FloatArray) -> FloatArray:
        """Support of the force projection W_f, ``h((u, 0))``: (k, 3) -> (k,) [N]."""
        return self.contact_force_support(directions).sum(axis=1)

    def torque_support(self, directions: FloatArray) -> FloatArray:
        """Support of the torque projection W_tau, ``h((0, u))``: (k, 3) -> (k,) [N m]."""
        return self.contact_torque_support(directions).sum(axis=1)

    # -- normalized wrench space -------------------------------------------------------------

    def normalize_wrench(self, wrench: FloatArray) -> FloatArray:
        """(6,) or (t, 6) physical wrench -> normalized ``(f, tau / L)`` [N]."""
        w = np.array(wrench, dtype=np.float64)
        w[..., 3:] /= self.characteristic_length_m
        return w

    def normalized_support(self, directions: FloatArray) -> FloatArray:
        """Support of the normalized set: ``h(d_f, d_tau / L)``, (k, 6) -> (k,) [N]."""
        d = np.array(_as_directions(directions, 6), dtype=np.float64)
        d[:, 3:] /= self.characteristic_length_m
        return self.support(d)

    @cached_property
    def _scaled(self) -> ScaledContacts:
        return ScaledContacts.build(
            self.offsets / self.characteristic_length_m, self.vertices, self.model.grasp_force_n
        )

    @property
    def is_full_dimensional(self) -> bool:
        """False when the contact wrenches span < 6 dimensions (1 or 2 point contacts)."""
        return self._scaled.full_dimensional

    @cached_property
    def search_directions(self) -> FloatArray:
        """(k, 6) normalized-space directions: the 4096 isotropic S^5 samples plus the
        configuration's :func:`~microgait.wrench.directions.structural_directions`."""
        structural = structural_directions(self.offsets / self.characteristic_length_m)
        return np.concatenate([wrench_directions(DEFAULT_WRENCH_DIRECTIONS), structural])

    def margin_table(self, directions: FloatArray | None = None) -> FastMarginTable:
        """Precompute a :class:`FastMarginTable` (default: :attr:`search_directions`).

        Args:
            directions: optional (k, 6) directions in the normalized space (normalized here).
        """
        if directions is None:
            d = self.search_directions
        else:
            d = _as_directions(directions, 6)
            norms = np.linalg.norm(d, axis=1)
            if np.any(~np.isfinite(norms)) or np.any(norms <= 0.0):
                raise ConfigError("directions", "must be finite non-zero 6-vectors")
            d = d / norms[:, None]
        return FastMarginTable(d, self.normalized_support(d), self.characteristic_length_m)

    @cached_property
    def _default_table(self) -> FastMarginTable:
        return self.margin_table()

    def fast_margin(
        self, wrench: FloatArray, directions: FloatArray | None = None
    ) -> FloatArray | float:
        """Cheap upper bound of :meth:`margin` [N]: ``min_k h(d_k) - d_k . w``.

        With the default directions (:attr:`search_directions`, about 5000) the table is
        computed once per configuration (a few ms) and a query costs one mat-vec (about
        10 us). For repeated custom sets, keep a :meth:`margin_table` instead. Accuracy: see
        :mod:`.fast_margin`.

        Args:
            wrench: (6,) or (t, 6) physical wrenches ``(f [N], tau [N m])``.
            directions: optional (k, 6) normalized-space directions.
        """
        table = self._default_table if directions is None else self.margin_table(directions)
        return table.margin(wrench)

    def margin_details(self, wrench: FloatArray) -> MarginResult:
        """Exact signed margin with its direction and certificate, see :mod:`.margin`."""
        w = self.normalize_wrench(_as_vector(wrench, "wrench", 6))
        return signed_margin(self._scaled, w, self.search_directions)

    def margin(self, wrench: FloatArray) -> float:
        """Exact signed margin [N] of a (6,) wrench ``(f [N], tau [N m])``.

        Positive inside (distance to the boundary), negative outside (minus the distance to
        the set), in the normalized space ``(f, tau / L)``. Accuracy: outside distances are
        certified to ``MarginResult.gap_n`` (< 2e-5 N in tests); inside depths are certified
        upper bounds within 0.2 N of a brute-force multistart in tests (required: 2.6 N).
        Cost: about 10 ms outside, 25-40 ms inside (4 contacts).
        """
        return self.margin_details(wrench).margin_n

    def contains(self, wrench: FloatArray) -> bool:
        """Exact membership of a (6,) wrench in the full 6-D set (Eq. (1)).

        Decided by the projection distance, contained when it is below
        ``CONTAINMENT_TOLERANCE`` times the force scale (2.6 mN for 260 N contacts).
        """
        w = self.normalize_wrench(_as_vector(wrench, "wrench", 6))
        return contains_scaled(self._scaled, w, self.search_directions)

    def polytope(self, n_ball_vertices: int = DEFAULT_BALL_VERTICES) -> WrenchPolytopes:
        """Vertices and facets of the force and torque projections, for plotting.

        See :func:`~microgait.wrench.polytope.projection_polytopes`.
        """
        return projection_polytopes(self, n_ball_vertices)

"""Contact data of one configuration in normalized, force-scaled units (solver internals).

The solvers of :mod:`.margin` work in the normalized wrench space ``(f, tau / L)`` with all
forces divided by a force scale (the larger of the grasp radius and the largest cone vertex),
so that every number they see is O(1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

RANK_TOLERANCE = 1e-9
"""Relative singular value below which the contact wrench span loses a dimension."""

NORM_FLOOR = 1e-12
"""Guard of ``v / |v|`` at ``v = 0``."""


def skew_matrices(vectors: FloatArray) -> FloatArray:
    """(n, 3) vectors q -> (n, 3, 3) matrices [q]x with ``[q]x f = q x f``."""
    skew = np.zeros((vectors.shape[0], 3, 3))
    x, y, z = vectors.T
    skew[:, 0, 1], skew[:, 0, 2] = -z, y
    skew[:, 1, 0], skew[:, 1, 2] = z, -x
    skew[:, 2, 0], skew[:, 2, 1] = -y, x
    return skew


@dataclass(frozen=True)
class ScaledContacts:
    """Contact data of one configuration in normalized, force-scaled units.

    Attributes:
        jacobians: (n, 6, 3) maps ``J_i`` from a contact force to its normalized wrench
            ``(f, q_i x f / L)``.
        cone_wrenches: (n, m, 6) normalized wrenches of the scaled cone vertices (m may be 0).
        ball_radius: grasp ball radius divided by ``scale_n``.
        scale_n: force scale [N].
        full_dimensional: whether the wrench span has rank 6.
    """

    jacobians: FloatArray
    cone_wrenches: FloatArray
    ball_radius: float
    scale_n: float
    full_dimensional: bool

    @classmethod
    def build(
        cls, offsets_normalized: FloatArray, vertices: FloatArray, grasp_force_n: float
    ) -> ScaledContacts:
        """Assemble from offsets and cone vertices.

        Args:
            offsets_normalized: (n, 3) contact offsets ``(p_i - r) / L`` [-].
            vertices: (n, m, 3) cone vertices [N] (m may be 0).
            grasp_force_n: grasp ball radius [N].
        """
        n = offsets_normalized.shape[0]
        identity = np.broadcast_to(np.eye(3), (n, 3, 3))
        jacobians = np.concatenate([identity, skew_matrices(offsets_normalized)], axis=1)
        scale = max(grasp_force_n, float(np.abs(vertices).max(initial=0.0)))
        cone = np.einsum("nij,nmj->nmi", jacobians, vertices) / scale
        columns = [cone.reshape(-1, 6).T]
        if grasp_force_n > 0.0:
            columns.append(jacobians.transpose(1, 0, 2).reshape(6, 3 * n))
        singular = np.linalg.svd(np.concatenate(columns, axis=1), compute_uv=False)
        full = singular.size >= 6 and singular[5] > RANK_TOLERANCE * singular[0]
        return cls(jacobians, cone, grasp_force_n / scale, scale, bool(full))

    def support(self, directions: FloatArray) -> FloatArray:
        """Scaled support function: (k, 6) directions -> (k,) values."""
        return self.support_and_point(directions)[0]

    def support_and_point(self, directions: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Support values (k,) and support points (k, 6) (a subgradient) at (k, 6) d."""
        per_contact = np.einsum("nij,ki->knj", self.jacobians, directions)  # (k, n, 3)
        norms = np.linalg.norm(per_contact, axis=2)
        value = self.ball_radius * norms.sum(axis=1)
        forces = self.ball_radius * per_contact / np.maximum(norms, NORM_FLOOR)[:, :, None]
        point = np.einsum("nij,knj->ki", self.jacobians, forces)
        if self.cone_wrenches.shape[1]:
            cone = np.einsum("nmi,ki->knm", self.cone_wrenches, directions)
            best = cone.argmax(axis=2)
            best_value = np.take_along_axis(cone, best[:, :, None], axis=2)[:, :, 0]
            active = best_value > 0.0
            value += np.where(active, best_value, 0.0).sum(axis=1)
            contact_index = np.arange(best.shape[1])[None, :]
            vertex = self.cone_wrenches[contact_index, best]  # (k, n, 6)
            point += np.einsum("kn,kni->ki", active.astype(np.float64), vertex)
        return value, point

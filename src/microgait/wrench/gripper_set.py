"""The monitor's feasible wrench set: gripper patches, released contacts, load sharing.

The paper's point-contact set (:class:`~microgait.wrench.FeasibleWrenchSet`: friction cone
plus a 260 N grasp ball at each contact point) stays the score's model (Eq. (2)). Checked
against simulated detachment (``microgait probe-monitor``, docs/wrench.md) it misses two
things, and this set adds both:

* **Patch moments.** The gripper touches its rail with five points (a sphere and four
  peripheral points), so each engaged gripper also carries a moment ``m_i`` with
  ``|m_i| <= M`` (``patch_moment_nm``). Without it two grasps have no moment capacity
  about the line through their contacts, and yet the simulated pair holds loads.
* **Load sharing.** The set of point contacts assumes the contact forces are distributed
  optimally; the compliant stance limbs share a load by their stiffness, and one gripper
  reaches its capacity while the others still have reserve. The probe measured letting go
  well inside the optimal set. The set is therefore derated, separately in force and in
  torque: ``A W`` with ``A = diag(kappa_f I, kappa_tau I)`` (a linear map, so the set stays
  convex and holds the zero wrench; ``w`` is inside iff ``A^-1 w`` is in ``W``).

Contacts that touch without adhesion (a gripper released in sigma_1 or not yet engaged)
push and rub only: they get the friction cone, no grasp ball and no patch moment.

Support function (per contact ``i``, ``v_i = d_f + d_tau x (p_i - r)``)::

    h(d) = h_0(kappa_f d_f, kappa_tau d_tau),
    h_0(d) = sum_i [ h_K(v_i) + R_i |v_i| + M_i |d_tau| ]

with ``R_i = 260 N`` and ``M_i = M`` for engaged grippers, ``0`` for released ones.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from microgait.errors import ConfigError
from microgait.wrench.contact import ContactModel, FloatArray
from microgait.wrench.feasible_set import FeasibleWrenchSet, _as_directions


class GripperWrenchSet(FeasibleWrenchSet):
    """Feasible wrench set of gripper contacts with patch moments and load sharing.

    Args:
        positions: (n, 3) contact points [m] (gripper centre less its radius along the
            normal), in the frame of ``reference``.
        normals: (n, 3) contact normals, anchor toward robot.
        model: contact model (friction cone, grasp force).
        engaged: (n,) bool, True where the adhesion holds (grasp ball and patch moment),
            False where the gripper only touches (friction cone).
        patch_moment_nm: moment capacity of an engaged gripper's patch [N m], >= 0.
        derating: load-sharing factor in (0, 1] of the forces (and of the torques unless
            ``torque_derating`` is given).
        torque_derating: load-sharing factor in (0, 1] of the torques.
        reference: (3,) point about which torques are taken [m].

    Raises:
        ConfigError: bad shapes, a negative moment, a derating outside (0, 1].
    """

    def __init__(
        self,
        positions: FloatArray,
        normals: FloatArray,
        model: ContactModel | None = None,
        engaged: np.ndarray | None = None,
        patch_moment_nm: float = 0.0,
        derating: float = 1.0,
        reference: FloatArray | None = None,
        torque_derating: float | None = None,
    ) -> None:
        super().__init__(positions, normals, model, reference=reference)
        n = self.n_contacts
        mask = np.ones(n, dtype=bool) if engaged is None else np.asarray(engaged, dtype=bool)
        if mask.shape != (n,):
            raise ConfigError("engaged", f"must have shape ({n},)")
        if not np.isfinite(patch_moment_nm) or patch_moment_nm < 0.0:
            raise ConfigError("patch_moment_nm", f"must be >= 0, got {patch_moment_nm}")
        torque = derating if torque_derating is None else torque_derating
        for field, value in (("derating", derating), ("torque_derating", torque)):
            if not np.isfinite(value) or not 0.0 < value <= 1.0:
                raise ConfigError(field, f"must be in (0, 1], got {value}")
        self.engaged = mask
        self.patch_moment_nm = float(patch_moment_nm)
        self.derating = float(derating)
        self.torque_derating = float(torque)
        self._ball = np.where(mask, self.model.grasp_force_n, 0.0)

    def support(self, directions: FloatArray) -> FloatArray:
        """Support function ``h(d)`` of the derated set, (k, 6) -> (k,)."""
        d = np.array(_as_directions(directions, 6), dtype=np.float64)
        d[:, :3] *= self.derating
        d[:, 3:] *= self.torque_derating
        norms, cone = self._contact_terms(d)
        total = norms @ self._ball
        if cone is not None:
            total += cone.sum(axis=1)
        if self.patch_moment_nm:
            total += (
                self.patch_moment_nm * int(self.engaged.sum()) * np.linalg.norm(d[:, 3:], axis=1)
            )
        return total

    @cached_property
    def search_directions(self) -> FloatArray:
        """The point-contact set's table directions mapped to the derated set: a facet
        normal ``n`` of ``W`` is the facet normal ``A^-1 n`` of ``A W`` (``A`` diagonal)."""
        d = np.array(super().search_directions, dtype=np.float64)
        d[:, :3] /= self.derating
        d[:, 3:] /= self.torque_derating
        return d / np.linalg.norm(d, axis=1, keepdims=True)

    @property
    def is_full_dimensional(self) -> bool:
        """Patch moments make one engaged gripper's set full-dimensional."""
        return (
            bool(self.patch_moment_nm > 0.0 and self.engaged.any()) or super().is_full_dimensional
        )

    def margin(self, wrench: FloatArray) -> float:
        """Signed margin [N]: the support-table margin (:meth:`fast_margin`); the exact
        projection of the point-contact set does not model patches or derating."""
        return float(self.fast_margin(np.asarray(wrench, dtype=float)))

    def capacity_along(self, direction: FloatArray) -> float:
        """Largest ``s`` with ``s * direction`` in the set (the gauge's inverse) [N],
        for a (6,) normalized-space direction (torques over L); inf if unbounded in the
        table's directions."""
        u = np.asarray(direction, dtype=float)
        table = self._default_table
        proj = table.directions @ u
        positive = proj > 1e-12
        if not positive.any():
            return float("inf")
        return float(np.min(table.support[positive] / proj[positive]))

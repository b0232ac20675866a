"""The monitor's stance set under compliant load sharing (Eq. (1) with per-gripper capacities).

A stance of ``n`` engaged grippers is statically indeterminate: ``6 n`` contact wrench
components carry one 6-D load. The point-contact set (:class:`~microgait.wrench.
FeasibleWrenchSet`) assumes the contacts share a load optimally; the simulated stance does
not: its limbs are springs (the computed-torque law makes a limb as stiff as ``K_P`` times
its operational-space inertia at the gripper), so the load follows their stiffness and the
stance lets go when its first gripper reaches its own capacity.

**Load sharing.** The grippers' wrenches ``x = (f_1, m_1, ..., f_n, m_n)`` (world frame, at
the contact points) are those of least compliance energy that balance the load ``W``
(torque about ``reference``)::

    x = K G^T (G K G^T)^-1 W,        G = [[I, 0], [[p_i - r]x, I]] per gripper,
    K_i = blockdiag(I + (kappa_n - 1) n_i n_i^T, l^2 I)

(the stiffness-weighted pseudo-inverse ``G^+_K``; :class:`LoadSharing` holds the normal over
tangential stiffness ``kappa_n`` and the rotational over tangential stiffness ``l^2``).

**Capacity of one gripper** (:class:`GripperCapacity`; contact frame, normal ``n`` from the
rail toward the robot, ``f_n = n . f_i`` positive when the gripper pushes):

* pull: ``-f_n <= F_a`` (the adhesion);
* friction: ``|f_t| <= mu N`` with the normal force ``N = F_a + f_n`` (adhesion preloads it);
* tipping: ``|m_t| <= M_t`` (moment about the tangent axes);
* torsion: ``|n . m_i| <= rho_n N`` (friction over the patch, so it grows with ``N``).

The circles are polygons of :data:`POLYGON_SIDES` sides inscribed in them. Each condition
is a row ``a . y_i <= b`` of the gripper's local load ``y_i = (f_n, f_t, m_n, m_t)``, linear
in ``W``, so the set ``{W : every gripper's share lies in its capacity}`` is a convex
polytope that holds ``W = 0``: Eq. (1) keeps its form. Its rows, scaled to unit normals in
the normalized wrench space ``(f, tau / L)``, are a :class:`~microgait.wrench.fast_margin.
FastMarginTable`: ``min_k h_k - d_k . w`` is the exact distance to the boundary inside the
set and a certified "outside" below zero, a few dozen rows per gripper (a query costs a
mat-vec of ``35 n`` rows instead of the 5000 of the support table).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from microgait.errors import ConfigError
from microgait.wrench.contact import FloatArray, tangent_basis
from microgait.wrench.fast_margin import FastMarginTable
from microgait.wrench.feasible_set import (
    DEFAULT_CHARACTERISTIC_LENGTH_M,
    StanceContacts,
    _as_vector,
)

POLYGON_SIDES = 16
"""Sides of the polygons inscribed in the friction and tipping circles (cos(pi/16): 98 %)."""

_ROW_TOLERANCE = 1e-12
"""Rows whose normal is below this are constant (the gripper's share does not depend on
that combination of ``W``) and always hold: they are left out."""


_I3, _I6 = np.eye(3), np.eye(6)
_I3.flags.writeable = _I6.flags.writeable = False


@functools.cache
def _polygon() -> tuple[FloatArray, float]:
    """(POLYGON_SIDES, 2) facet normals of the inscribed polygon and its apothem (unit circle)."""
    angles = 2.0 * np.pi * np.arange(POLYGON_SIDES) / POLYGON_SIDES
    ring = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    ring.flags.writeable = False
    return ring, math.cos(math.pi / POLYGON_SIDES)


def _nonnegative(field: str, value: float) -> None:
    if not math.isfinite(value) or value < 0.0:
        raise ConfigError(field, f"must be finite and >= 0, got {value}")


@dataclass(frozen=True)
class GripperCapacity:
    """What one engaged gripper holds, in its contact frame.

    Attributes:
        grasp_force_n: adhesion ``F_a`` [N], > 0: the pull limit and the normal preload.
        friction: effective friction coefficient ``mu`` [-], >= 0.
        tipping_moment_nm: moment capacity about the contact's tangent axes ``M_t`` [N m].
        torsion_arm_m: moment capacity about the contact normal per newton of normal
            force ``rho_n`` [m] (``|n . m| <= rho_n N``, a friction patch's torsion).
    """

    grasp_force_n: float
    friction: float
    tipping_moment_nm: float
    torsion_arm_m: float

    def __post_init__(self) -> None:
        if not math.isfinite(self.grasp_force_n) or self.grasp_force_n <= 0.0:
            raise ConfigError("grasp_force_n", f"must be > 0, got {self.grasp_force_n}")
        _nonnegative("friction", self.friction)
        _nonnegative("tipping_moment_nm", self.tipping_moment_nm)
        _nonnegative("torsion_arm_m", self.torsion_arm_m)

    def rows(self) -> tuple[FloatArray, FloatArray]:
        """The capacity as rows ``a . y <= b`` of the local load
        ``y = (f_n, f_t1, f_t2, m_n, m_t1, m_t2)``: (R, 6) and (R,) (read only: one pair
        per capacity, built once)."""
        return _capacity_rows(self)

    def _build_rows(self) -> tuple[FloatArray, FloatArray]:
        ring, apothem = _polygon()
        zeros, flat = np.zeros((POLYGON_SIDES, 1)), np.zeros((POLYGON_SIDES, 2))
        mu, rho, fa = self.friction, self.torsion_arm_m, self.grasp_force_n
        friction = np.hstack([np.full((POLYGON_SIDES, 1), -apothem * mu), ring, zeros, flat])
        tipping = np.hstack([zeros, flat, zeros, ring])
        pull = [-1.0, 0, 0, 0, 0, 0]
        torsion = [[-rho, 0, 0, 1.0, 0, 0], [-rho, 0, 0, -1.0, 0, 0]]
        a = np.vstack([pull, friction, tipping, torsion])
        b = np.concatenate(
            [
                [fa],
                np.full(POLYGON_SIDES, apothem * mu * fa),
                np.full(POLYGON_SIDES, apothem * self.tipping_moment_nm),
                [rho * fa, rho * fa],
            ]
        )
        return a, b


@functools.lru_cache(maxsize=64)
def _capacity_rows(capacity: GripperCapacity) -> tuple[FloatArray, FloatArray]:
    a, b = capacity._build_rows()
    a.flags.writeable = b.flags.writeable = False
    return a, b


def required_capacity(loads: FloatArray, grasp_force_n: float) -> FloatArray:
    """The least capacities (friction, tipping moment, torsion arm) under which grippers
    hold their local loads, and whether the pull holds: (..., 6) loads -> (..., 4).

    The rows of :meth:`GripperCapacity.rows` solved for the capacity each needs: a gripper
    holds its load iff column 0 is ``<= 1`` (pull over ``F_a``) and ``mu``, ``M_t``,
    ``rho_n`` are at least columns 1-3 (inf where the contact's normal force is not
    positive). The monotone form lets a calibration decide a whole grid at once.
    """
    y = np.asarray(loads, dtype=np.float64)
    ring, apothem = _polygon()
    shear = np.maximum((y[..., 1:3] @ ring.T).max(axis=-1), 0.0) / apothem
    normal_force = grasp_force_n + y[..., 0]
    tipping = np.maximum((y[..., 4:6] @ ring.T).max(axis=-1), 0.0) / apothem
    return np.stack(
        [
            -y[..., 0] / grasp_force_n,
            _per_newton(shear, normal_force),
            tipping,
            _per_newton(np.abs(y[..., 3]), normal_force),
        ],
        axis=-1,
    )


def _per_newton(load: FloatArray, normal_force: FloatArray) -> FloatArray:
    """``load / N``: 0 for no load, inf for a load on a contact without normal force."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(normal_force > 0.0, load / normal_force, np.inf)
    return np.where(load == 0.0, 0.0, ratio)


@dataclass(frozen=True)
class LoadSharing:
    """Relative stiffness of the stance limbs at their grippers, the weights of the load
    distribution (only ratios matter).

    Attributes:
        moment_stiffness_m2: rotational over tangential translational stiffness
            ``l^2 = k_rot / k_t`` [m^2], > 0.
        normal_stiffness_ratio: normal over tangential translational stiffness
            ``kappa_n = k_n / k_t`` [-], > 0.
    """

    moment_stiffness_m2: float
    normal_stiffness_ratio: float

    def __post_init__(self) -> None:
        for field in ("moment_stiffness_m2", "normal_stiffness_ratio"):
            value = getattr(self, field)
            if not math.isfinite(value) or value <= 0.0:
                raise ConfigError(field, f"must be > 0, got {value}")


class CompliantStanceSet:
    """Wrenches a stance of engaged grippers holds when the load follows the limbs' stiffness.

    Args:
        positions: (n, 3) contact points [m] (gripper centre less its radius along the
            normal), in the frame of ``reference`` (the monitor: world frame).
        normals: (n, 3) contact normals, anchor toward robot.
        capacity: what each gripper holds.
        sharing: the limbs' relative stiffness.
        reference: (3,) point about which torques are taken [m] (the monitor: the COM).
        characteristic_length_m: L [m]; torques are divided by L in margins.

    Raises:
        ConfigError: bad shapes, no contacts, L <= 0.
    """

    def __init__(
        self,
        positions: FloatArray,
        normals: FloatArray,
        capacity: GripperCapacity,
        sharing: LoadSharing,
        reference: FloatArray | None = None,
        characteristic_length_m: float = DEFAULT_CHARACTERISTIC_LENGTH_M,
    ) -> None:
        # the same contacts as a point-contact set: validated (and normalized) the same way
        points = StanceContacts.of(positions, normals, reference, characteristic_length_m)
        self.positions, self.normals = points.positions, points.normals
        self.reference, self.offsets = points.reference, points.offsets
        self.characteristic_length_m = points.characteristic_length_m
        self.capacity = capacity
        self.sharing = sharing

    @property
    def n_contacts(self) -> int:
        """Number of grippers n."""
        return int(self.positions.shape[0])

    @property
    def is_full_dimensional(self) -> bool:
        """Every gripper holds a little of every wrench: the set has an interior."""
        return True

    @cached_property
    def distribution(self) -> FloatArray:
        """(6n, 6) the map ``G^+_K`` from the load ``W`` (f [N], tau [N m] about the
        reference) to the grippers' wrenches ``(f_i, m_i)`` (world frame, at the contacts)."""
        n = self.n_contacts
        grasp = np.zeros((6, 6 * n))
        weights = np.zeros((6 * n, 6 * n))
        kappa, l2 = self.sharing.normal_stiffness_ratio, self.sharing.moment_stiffness_m2
        for i, ((x, y, z), normal) in enumerate(zip(self.offsets, self.normals, strict=True)):
            f, m = 6 * i, 6 * i + 3
            for axis in range(3):
                grasp[axis, f + axis] = grasp[3 + axis, m + axis] = 1.0
                weights[m + axis, m + axis] = l2
            grasp[3:, f : f + 3] = ((0.0, -z, y), (z, 0.0, -x), (-y, x, 0.0))
            weights[f : f + 3, f : f + 3] = _I3 + (kappa - 1.0) * (normal[:, None] * normal)
        spread = weights @ grasp.T
        return spread @ np.linalg.solve(grasp @ spread, _I6)

    @cached_property
    def _local_map(self) -> FloatArray:
        """(n, 6, 6) load ``W`` -> each gripper's local load ``(f_n, f_t1, f_t2, m_n, m_t1,
        m_t2)`` (tangents of :func:`~microgait.wrench.contact.tangent_basis`)."""
        basis = tangent_basis(self.normals)  # (n, 2, 3)
        frames = np.concatenate([self.normals[:, None, :], basis], axis=1)  # rows n, t1, t2
        per_gripper = self.distribution.reshape(self.n_contacts, 2, 3, 6)
        forces = np.einsum("nij,njk->nik", frames, per_gripper[:, 0])
        moments = np.einsum("nij,njk->nik", frames, per_gripper[:, 1])
        return np.concatenate([forces, moments], axis=1)

    def gripper_loads(self, wrench: FloatArray) -> FloatArray:
        """Each gripper's local load under the wrench ``W`` it must supply.

        Args:
            wrench: (6,) or (t, 6) physical wrenches ``(f [N], tau [N m])``.

        Returns:
            (n, 6) or (t, n, 6): ``(f_n, f_t1, f_t2 [N], m_n, m_t1, m_t2 [N m])``.
        """
        w = np.asarray(wrench, dtype=np.float64)
        return np.einsum("nij,...j->...ni", self._local_map, w)

    @cached_property
    def table(self) -> FastMarginTable:
        """The polytope's rows as unit normalized-space directions and support values."""
        a, b = self.capacity.rows()
        rows = np.einsum("ri,nij->nrj", a, self._local_map).reshape(-1, 6)
        rows[:, 3:] *= self.characteristic_length_m  # acts on (f, tau / L)
        bounds = np.tile(b, self.n_contacts)
        norms = np.linalg.norm(rows, axis=1)
        keep = norms > _ROW_TOLERANCE * max(1.0, float(norms.max()))
        return FastMarginTable(
            rows[keep] / norms[keep, None], bounds[keep] / norms[keep], self.characteristic_length_m
        )

    def fast_margin(self, wrench: FloatArray) -> FloatArray | float:
        """Signed margin [N] in ``(f, tau / L)``: the exact distance to the boundary inside
        the set; outside, minus the largest row violation (at most the distance).

        Args:
            wrench: (6,) or (t, 6) physical wrenches ``(f [N], tau [N m])``.
        """
        return self.table.margin(wrench)

    def margin(self, wrench: FloatArray) -> float:
        """:meth:`fast_margin` of one (6,) wrench (exact inside the polytope)."""
        return float(self.table.margin(_as_vector(wrench, "wrench", 6)))

    def contains(self, wrench: FloatArray) -> bool:
        """Eq. (1): every gripper's share of the (6,) wrench lies in its capacity."""
        return self.margin(wrench) >= 0.0

    def capacity_along(self, direction: FloatArray) -> float:
        """Largest ``s`` with ``s * direction`` in the set [N], for a (6,) normalized-space
        direction (torques over L); inf if no row bounds it."""
        u = np.asarray(direction, dtype=float)
        proj = self.table.directions @ u
        positive = proj > 1e-12
        if not positive.any():
            return float("inf")
        return float(np.min(self.table.support[positive] / proj[positive]))

"""Analytic inverse kinematics of a 6-DOF limb with a spherical wrist.

The limb's geometry (axes 1-2 intersect at the hip, joints 2-3 parallel, axes 4-6
intersect at the wrist centre) decouples position and orientation (Pieper):

1. the wrist centre follows from the target pose: ``w = p + L3 * z_tool``;
2. joint 1 turns the plane of joints 2-3 to contain ``w`` (two solutions);
3. joints 2-3 solve a planar two-link problem (elbow up / down);
4. joints 4-6 are the Euler angles of the remaining rotation (two solutions).

All eight branches are computed in closed form; the one inside the joint limits that
is closest to a reference configuration (the current one, for continuity) wins. A
target out of reach or outside every branch's limits is reported as a failure and
never clipped. Closed form was chosen over an iterative solver (e.g. mink) because it
is exact, needs no initial guess, and costs microseconds, so key-stage checks of every
candidate swing order are cheap.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from microgait.constants import DEFAULT_SINGULARITY_THRESHOLD
from microgait.kinematics.ik_kernels import (
    branches_many,
    fit_branches,
    select_branches,
    solve_one_target,
)
from microgait.kinematics.limb import LimbKinematics, conditionings
from microgait.robots.spec import LimbSpec

_AXIS_INDEX = {"roll": 0, "pitch": 1, "yaw": 2}
_Z = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class IKResult:
    """Outcome of one IK request.

    Attributes:
        ok: a solution inside the joint limits exists.
        q: (6,) joint angles [rad] (the chosen branch; NaN when not ok).
        reason: None when ok, else ``"unreachable"`` or ``"joint_limits"``.
        conditioning: inverse condition number of the scaled Jacobian at ``q``.
        near_singular: ``conditioning`` is below the solver's threshold.
    """

    ok: bool
    q: np.ndarray
    reason: str | None
    conditioning: float
    near_singular: bool


class LimbIK:
    """Closed-form IK of one limb, in the base frame.

    Args:
        limb: the limb's spec.
        singularity_threshold: inverse condition number below which a solution is
            flagged ``near_singular`` (it is still returned).
    """

    def __init__(
        self, limb: LimbSpec, singularity_threshold: float = DEFAULT_SINGULARITY_THRESHOLD
    ):
        self.kin = LimbKinematics(limb)
        self.threshold = singularity_threshold
        self._lo = self.kin.lower - 1e-9  # the limits with the fitting tolerance
        self._hi = self.kin.upper + 1e-9
        axes = [j.axis for j in limb.joints]
        self._a1 = self.kin.axes_local[0]
        self._a2 = self.kin.axes_local[1]
        self._plane_u = np.cross(self._a2, _Z)  # in-plane direction of a link at angle 90 deg
        self._a1xa2 = np.cross(self._a1, self._a2)
        wrist = [_AXIS_INDEX[a] for a in axes[3:]]
        self._wrist_idx = tuple(wrist)
        # +1 for cyclic sequences (XYZ, YZX, ZXY), -1 otherwise (Tait-Bryan decomposition)
        self._wrist_parity = 1.0 if tuple(wrist) in ((0, 1, 2), (1, 2, 0), (2, 0, 1)) else -1.0

    def solve(
        self,
        position: np.ndarray,
        rotation: np.ndarray,
        q_ref: np.ndarray | None = None,
    ) -> IKResult:
        """Joint angles placing the end-effector at a pose given in the base frame.

        Args:
            position: (3,) end-effector centre in the base frame [m].
            rotation: (3, 3) tool frame in the base frame (its z = contact normal).
            q_ref: (6,) reference configuration [rad] for branch selection. Without
                one, the "knee out" rule picks the branch whose knee lies farthest
                from the base origin (away from the body and the other limbs), with
                the wrist angles nearest to zero: this defines the home posture.

        Returns:
            The branch inside the limits nearest to ``q_ref``; failures say why.
        """
        if q_ref is not None:
            q, ok, cond = self.solve_many(position, rotation, q_ref, with_conditioning=True)
            assert cond is not None
            if ok[0]:
                return IKResult(True, q[0], None, float(cond[0]), bool(cond[0] < self.threshold))
            reachable = self._branches(
                np.asarray(position, float).reshape(1, 3),
                np.asarray(rotation, float).reshape(1, 3, 3),
            )[1][0]
            reason = "joint_limits" if reachable else "unreachable"
            return IKResult(False, np.full(6, np.nan), reason, 0.0, True)
        # the home posture: every branch fitted into the limits nearest to zero, the
        # one whose knee lies farthest from the base origin, wrist angles nearest zero
        branches, reachable = self._branches(
            np.asarray(position, float).reshape(1, 3), np.asarray(rotation, float).reshape(1, 3, 3)
        )
        nan = np.full(6, np.nan)
        if not reachable[0]:
            return IKResult(False, nan, "unreachable", 0.0, True)
        fitted, valid = self._fit(branches, np.zeros(6))
        if not valid[0].any():
            return IKResult(False, nan, "joint_limits", 0.0, True)
        best: np.ndarray | None = None
        best_cost = np.inf
        for q in fitted[0][valid[0]]:
            knee = self.kin.frames(q).knee
            cost = -float(knee @ knee) + 1e-3 * float(q[3:] @ q[3:])
            if cost < best_cost:
                best, best_cost = q, cost
        assert best is not None
        conditioning = self.kin.conditioning(best)
        return IKResult(True, best, None, conditioning, bool(conditioning < self.threshold))

    # -- vectorized -------------------------------------------------------------------
    def _branches(self, P: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """All 8 closed-form branches for many targets: (n, 8, 6) angles, (n,) reachable
        (compiled, :func:`branch_row`)."""
        return branches_many(
            np.ascontiguousarray(P, dtype=float),
            np.ascontiguousarray(R, dtype=float),
            self.constants,
            self.wrist_axes,
        )

    def solve_many(
        self,
        positions: np.ndarray,
        rotations: np.ndarray,
        q_ref: np.ndarray,
        with_conditioning: bool = False,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Vectorized :meth:`solve` for many targets (base frame), one reference.

        Args:
            positions: (n, 3) end-effector centres [m]; rotations: (n, 3, 3) tool frames.
            q_ref: (6,) or (n, 6) reference configuration(s) for branch selection and
                2-pi unwrapping.
            with_conditioning: also return the inverse condition numbers.

        Returns:
            q (n, 6) [rad] (NaN where not ok), ok (n,), conditioning (n,) or None.
        """
        positions = np.asarray(positions, dtype=float).reshape(-1, 3)
        rotations = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
        branches, reachable = self._branches(positions, rotations)
        q, ok = self._select(branches, reachable, q_ref, np.zeros(6), 0)
        return q, ok, self._conditioning(q, ok) if with_conditioning else None

    def solve_one(
        self, position: np.ndarray, rotation: np.ndarray, q_ref: np.ndarray
    ) -> np.ndarray | None:
        """:meth:`solve_many` for one target, in plain floats: the 1 kHz loop's swing
        feedback calls it for single targets, where numpy's per-call overhead on tiny
        arrays costs several times the arithmetic. Same branches, same selection.

        Returns:
            q (6,) [rad], or None when no branch is reachable inside the limits.
        """
        ok, q = solve_one_target(
            np.asarray(position, dtype=float),
            np.asarray(rotation, dtype=float),
            np.asarray(q_ref, dtype=float),
            self.constants,
            self.wrist_axes,
        )
        return q if ok else None

    @cached_property
    def constants(self) -> np.ndarray:
        """The limb's constants in one array for :func:`solve_one_target`: lengths (3), hip
        (3), mount rotation (9, row-major), a1, a2, a1 x a2, the plane direction (3
        each), lower and upper limits with the fitting tolerance (6 each), the wrist
        parity."""
        kin = self.kin
        return np.concatenate(
            [
                kin.lengths,
                kin.hip,
                kin.rotation_mount.ravel(),
                self._a1,
                self._a2,
                self._a1xa2,
                self._plane_u,
                kin.lower - 1e-9,
                kin.upper + 1e-9,
                [self._wrist_parity],
            ]
        ).astype(float)

    @cached_property
    def wrist_axes(self) -> np.ndarray:
        """(3,) int64: the wrist joints' axes (0 roll, 1 pitch, 2 yaw), for the compiled kernels
        (:func:`~microgait.kinematics.ik_kernels.solve_one_target`'s ``wrist``)."""
        return np.array(self._wrist_idx, dtype=np.int64)

    def solve_continuous(
        self,
        positions: np.ndarray,
        rotations: np.ndarray,
        q_start: np.ndarray,
        passes: int,
        with_conditioning: bool = False,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """:meth:`solve_many` along a sampled path, each sample's branch chosen near its
        predecessor's solution.

        The first pass takes ``q_start`` as every sample's reference; each of ``passes``
        further passes takes the previous pass's solution at the preceding sample
        (``q_start`` for the first sample and where that solution failed). The closed-form
        branches are computed once and only the selection is repeated.
        """
        positions = np.asarray(positions, dtype=float).reshape(-1, 3)
        rotations = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
        q_start = np.asarray(q_start, dtype=float)
        branches, reachable = self._branches(positions, rotations)
        q, ok = self._select(branches, reachable, q_start, q_start, passes)
        return q, ok, self._conditioning(q, ok) if with_conditioning else None

    def _fit(self, branches: np.ndarray, q_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every branch 2-pi unwrapped per joint into the limits, nearest to ``q_ref``
        (:func:`fit_branches`).

        Returns:
            fitted (n, 8, 6) [rad] and valid (n, 8): every joint fits.
        """
        fitted, cost = self._fit_cost(branches, q_ref)
        return fitted, np.isfinite(cost)

    def _fit_cost(self, branches: np.ndarray, q_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = len(branches)
        ref = np.ascontiguousarray(np.broadcast_to(np.asarray(q_ref, dtype=float), (n, 6)))
        out: tuple[np.ndarray, np.ndarray] = fit_branches(
            np.ascontiguousarray(branches, dtype=float), ref, self._lo, self._hi
        )
        return out

    def _select(
        self,
        branches: np.ndarray,
        reachable: np.ndarray,
        q_ref: np.ndarray,
        q_start: np.ndarray,
        passes: int,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The fitted branch nearest ``q_ref`` (6,) or (n, 6), then ``passes`` passes each
        near the previous pass's solution at the preceding sample (:func:`select_branches`):
        q (n, 6) (NaN where none), ok (n,). Ties go to the first branch."""
        n = len(branches)
        ref = np.ascontiguousarray(np.broadcast_to(np.asarray(q_ref, dtype=float), (n, 6)))
        out: tuple[np.ndarray, np.ndarray] = select_branches(
            np.ascontiguousarray(branches, dtype=float),
            np.ascontiguousarray(reachable, dtype=np.bool_),
            ref,
            np.ascontiguousarray(q_start, dtype=float),
            self._lo,
            self._hi,
            passes,
        )
        return out

    def _conditioning(self, q: np.ndarray, ok: np.ndarray) -> np.ndarray:
        cond = np.zeros(len(q))
        if ok.any():
            cond[ok] = conditionings(self.kin, q[ok])
        return cond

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

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numba
import numpy as np

from microgait.constants import DEFAULT_SINGULARITY_THRESHOLD
from microgait.kinematics.limb import LimbKinematics, conditionings
from microgait.kinematics.rotation import axis_rotation_lists, axis_rotations, skew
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


_TWO_PI = 2.0 * math.pi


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
        # w -> a1 x w as a matrix product (np.cross is slow on small arrays)
        self._a1_cross_T = skew(self._a1).T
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
        """All 8 closed-form branches for many targets: (n, 8, 6) angles, (n,) reachable."""
        kin = self.kin
        L1, L2, L3 = kin.lengths
        Rm = kin.rotation_mount
        p = (P - kin.hip) @ Rm
        Rl = np.einsum("ji,njk->nik", Rm, R)
        w = p + L3 * Rl[:, :, 2]
        a1, a2 = self._a1, self._a2
        A = w @ a2
        B = w @ self._a1xa2
        q1 = np.stack([np.arctan2(-A, B), np.arctan2(A, -B)], axis=1)  # (n, 2)
        c, s = np.cos(q1), np.sin(q1)
        a1w = w @ a1
        cross = w @ self._a1_cross_T  # (n, 3): a1 x w
        # w1 = Rot(a1, q1)^T w (Rodrigues with -q1)
        w1 = (
            w[:, None, :] * c[..., None]
            - cross[:, None, :] * s[..., None]
            + (a1w[:, None] * (1.0 - c))[..., None] * a1
        )
        X = w1 @ self._plane_u
        Z = w1[..., 2]
        c3 = (X * X + Z * Z - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)
        reachable = np.all(np.abs(c3) <= 1.0, axis=1)
        c3 = np.clip(c3, -1.0, 1.0)
        phi = np.arctan2(-X, -Z)
        q3 = np.stack([np.arccos(c3), -np.arccos(c3)], axis=2)  # (n, 2, 2)
        beta = np.arctan2(L2 * np.sin(q3), L1 + L2 * np.cos(q3))
        q2 = phi[..., None] - beta
        q1b = np.broadcast_to(q1[..., None], q2.shape)
        R3 = axis_rotations(a1, q1b) @ axis_rotations(a2, q2 + q3)  # (n, 2, 2, 3, 3)
        M = np.swapaxes(R3, -1, -2) @ Rl[:, None, None]
        i, j, k = self._wrist_idx
        eps = self._wrist_parity
        wa = np.arctan2(-eps * M[..., j, k], M[..., k, k])
        wb = np.arcsin(np.clip(eps * M[..., i, k], -1.0, 1.0))
        wc = np.arctan2(-eps * M[..., i, j], M[..., i, i])
        n = len(P)
        out = np.empty((n, 2, 2, 2, 6))
        out[..., 0] = q1b[..., None]
        out[..., 1] = q2[..., None]
        out[..., 2] = q3[..., None]
        out[:, :, :, 0, 3], out[:, :, :, 0, 4], out[:, :, :, 0, 5] = wa, wb, wc
        out[:, :, :, 1, 3], out[:, :, :, 1, 4], out[:, :, :, 1, 5] = (
            wa + np.pi,
            np.pi - wb,
            wc + np.pi,
        )
        return out.reshape(n, 8, 6), reachable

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
        q, ok = self._select(branches, reachable, q_ref)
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
        kin = self._scalar
        L1, L2, L3 = kin["lengths"]
        hip, Rm = kin["hip"], kin["Rm"]
        a1, a2, a1xa2, plane_u = kin["a1"], kin["a2"], kin["a1xa2"], kin["plane_u"]
        P = [float(position[0]) - hip[0], float(position[1]) - hip[1], float(position[2]) - hip[2]]
        Rt = [[float(rotation[r][c]) for c in range(3)] for r in range(3)]
        p = [P[0] * Rm[0][j] + P[1] * Rm[1][j] + P[2] * Rm[2][j] for j in range(3)]
        Rl = [
            [Rm[0][r] * Rt[0][c] + Rm[1][r] * Rt[1][c] + Rm[2][r] * Rt[2][c] for c in range(3)]
            for r in range(3)
        ]
        w = [p[0] + L3 * Rl[0][2], p[1] + L3 * Rl[1][2], p[2] + L3 * Rl[2][2]]
        A = w[0] * a2[0] + w[1] * a2[1] + w[2] * a2[2]
        B = w[0] * a1xa2[0] + w[1] * a1xa2[1] + w[2] * a1xa2[2]
        a1w = w[0] * a1[0] + w[1] * a1[1] + w[2] * a1[2]
        cross = [
            a1[1] * w[2] - a1[2] * w[1],
            a1[2] * w[0] - a1[0] * w[2],
            a1[0] * w[1] - a1[1] * w[0],
        ]
        i, j, k = self._wrist_idx
        eps = self._wrist_parity
        branches = []
        for q1 in (math.atan2(-A, B), math.atan2(A, -B)):
            c, s = math.cos(q1), math.sin(q1)
            w1 = [w[m] * c - cross[m] * s + a1w * (1.0 - c) * a1[m] for m in range(3)]
            X = w1[0] * plane_u[0] + w1[1] * plane_u[1] + w1[2] * plane_u[2]
            Z = w1[2]
            c3 = (X * X + Z * Z - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)
            if abs(c3) > 1.0:
                return None  # the wrist centre is out of reach
            phi = math.atan2(-X, -Z)
            R1 = axis_rotation_lists(a1, q1)
            for q3 in (math.acos(c3), -math.acos(c3)):
                q2 = phi - math.atan2(L2 * math.sin(q3), L1 + L2 * math.cos(q3))
                R2 = axis_rotation_lists(a2, q2 + q3)
                R3 = [
                    [
                        R1[r][0] * R2[0][c] + R1[r][1] * R2[1][c] + R1[r][2] * R2[2][c]
                        for c in range(3)
                    ]
                    for r in range(3)
                ]
                M = [
                    [
                        R3[0][r] * Rl[0][c] + R3[1][r] * Rl[1][c] + R3[2][r] * Rl[2][c]
                        for c in range(3)
                    ]
                    for r in range(3)
                ]
                wa = math.atan2(-eps * M[j][k], M[k][k])
                wb = math.asin(min(1.0, max(-1.0, eps * M[i][k])))
                wc = math.atan2(-eps * M[i][j], M[i][i])
                branches.append((q1, q2, q3, wa, wb, wc))
                branches.append((q1, q2, q3, wa + math.pi, math.pi - wb, wc + math.pi))
        lo, hi = kin["lower"], kin["upper"]
        ref = [float(v) for v in q_ref]
        best, best_cost = None, math.inf
        for branch in branches:
            fitted, cost = [], 0.0
            for m in range(6):
                base = ref[m] + ((branch[m] - ref[m] + math.pi) % _TWO_PI - math.pi)
                minus, plus = base - _TWO_PI, base + _TWO_PI
                if lo[m] <= base <= hi[m]:
                    angle = base
                elif lo[m] <= minus <= hi[m] and not (
                    lo[m] <= plus <= hi[m] and abs(plus - ref[m]) < abs(minus - ref[m])
                ):
                    angle = minus
                elif lo[m] <= plus <= hi[m]:
                    angle = plus
                else:
                    break
                fitted.append(angle)
                cost += (angle - ref[m]) ** 2
            else:
                if cost < best_cost:
                    best, best_cost = fitted, cost
        return None if best is None else np.array(best)

    @cached_property
    def _scalar(self) -> dict[str, Any]:
        """The limb's constants as plain floats for :meth:`solve_one`."""
        kin = self.kin
        return {
            "lengths": tuple(float(v) for v in kin.lengths),
            "hip": tuple(float(v) for v in kin.hip),
            "Rm": kin.rotation_mount.tolist(),
            "a1": self._a1.tolist(),
            "a2": self._a2.tolist(),
            "a1xa2": self._a1xa2.tolist(),
            "plane_u": self._plane_u.tolist(),
            "lower": (kin.lower - 1e-9).tolist(),
            "upper": (kin.upper + 1e-9).tolist(),
        }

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
        q, ok = self._select(branches, reachable, q_start)
        for _ in range(passes):
            ref = np.vstack([q_start, np.where(np.isfinite(q[:-1]), q[:-1], q_start)])
            q, ok = self._select(branches, reachable, ref)
        return q, ok, self._conditioning(q, ok) if with_conditioning else None

    def _fit(self, branches: np.ndarray, q_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every branch 2-pi unwrapped per joint into the limits, nearest to ``q_ref``
        (:func:`_fit_branches`).

        Returns:
            fitted (n, 8, 6) [rad] and valid (n, 8): every joint fits.
        """
        fitted, cost = self._fit_cost(branches, q_ref)
        return fitted, np.isfinite(cost)

    def _fit_cost(self, branches: np.ndarray, q_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = len(branches)
        ref = np.ascontiguousarray(np.broadcast_to(np.asarray(q_ref, dtype=float), (n, 6)))
        out: tuple[np.ndarray, np.ndarray] = _fit_branches(
            np.ascontiguousarray(branches, dtype=float), ref, self._lo, self._hi
        )
        return out

    def _select(
        self, branches: np.ndarray, reachable: np.ndarray, q_ref: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The fitted branch nearest ``q_ref`` (:meth:`_fit`): q (n, 6) (NaN where none),
        ok (n,). Ties go to the first branch."""
        n = len(branches)
        fitted, cost = self._fit_cost(branches, q_ref)
        best = np.argmin(cost, axis=1)
        rows = np.arange(n)
        q = fitted[rows, best]
        ok = reachable & np.isfinite(cost[rows, best])
        q[~ok] = np.nan
        return q, ok

    def _conditioning(self, q: np.ndarray, ok: np.ndarray) -> np.ndarray:
        cond = np.zeros(len(q))
        if ok.any():
            cond[ok] = conditionings(self.kin, q[ok])
        return cond


_TWO_PI_F = 2.0 * np.pi


@numba.njit(cache=True, nogil=True)
def _fit_branches(
    branches: np.ndarray, ref: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Every branch fitted into the joint limits nearest to its row's reference.

    Per joint: the angle unwrapped to within pi of the reference (``base``) if it is
    inside the limits (it is then the nearest), else ``base - 2 pi`` or ``base + 2 pi``,
    whichever is inside and nearer (``base - 2 pi`` on a tie). The cost of a branch is its
    squared distance to the reference, inf when some joint fits nowhere.

    Args:
        branches: (n, b, j) angles [rad]; ref: (n, j) references [rad]; lo, hi: (j,)
            limits with their tolerance [rad].

    Returns:
        fitted (n, b, j) [rad] and cost (n, b) [rad^2].
    """
    n, nb, nj = branches.shape
    fitted = np.empty((n, nb, nj))
    cost = np.empty((n, nb))
    for r in range(n):
        for b in range(nb):
            total = 0.0
            valid = True
            for j in range(nj):
                q0 = ref[r, j]
                base = q0 + ((branches[r, b, j] - q0 + np.pi) % _TWO_PI_F - np.pi)
                minus = base - _TWO_PI_F
                plus = base + _TWO_PI_F
                in_base = base >= lo[j] and base <= hi[j]
                in_minus = minus >= lo[j] and minus <= hi[j]
                in_plus = plus >= lo[j] and plus <= hi[j]
                if in_base:
                    angle = base
                elif in_minus and not (in_plus and abs(plus - q0) < abs(minus - q0)):
                    angle = minus
                else:
                    angle = plus
                    valid = valid and in_plus
                fitted[r, b, j] = angle
                d = angle - q0
                total += d * d
            cost[r, b] = total if valid else np.inf
    return fitted, cost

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

import numpy as np
from scipy.spatial.transform import Rotation

from microgait.robots.kinematics import LimbKinematics, axis_rotation
from microgait.robots.spec import LimbSpec

#: Default inverse condition number below which a configuration counts as near-singular.
DEFAULT_SINGULARITY_THRESHOLD = 0.02

_AXIS_LETTER = {"roll": "X", "pitch": "Y", "yaw": "Z"}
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


def _wrap(angle: np.ndarray | float) -> np.ndarray:
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


class LimbIK:
    """Closed-form IK of one limb, in the base frame.

    Args:
        limb: the limb's spec.
        singularity_threshold: inverse condition number below which a solution is
            flagged ``near_singular`` (it is still returned).
    """

    def __init__(self, limb: LimbSpec, singularity_threshold: float = DEFAULT_SINGULARITY_THRESHOLD):
        self.kin = LimbKinematics(limb)
        self.threshold = singularity_threshold
        axes = [j.axis for j in limb.joints]
        self._a1 = self.kin.axes_local[0]
        self._a2 = self.kin.axes_local[1]
        self._wrist_seq = "".join(_AXIS_LETTER[a] for a in axes[3:])
        self._plane_u = np.cross(self._a2, _Z)  # in-plane direction of a link at angle 90 deg

    def _proximal(self, w: np.ndarray) -> list[np.ndarray]:
        """Branches (q1, q2, q3) placing the wrist centre at ``w`` (limb frame)."""
        L1, L2, _ = self.kin.lengths
        A = float(self._a2 @ w)
        B = float(np.cross(self._a1, self._a2) @ w)
        q1_options = [np.arctan2(-A, B), np.arctan2(A, -B)]
        if abs(A) < 1e-12 and abs(B) < 1e-12:  # wrist on axis 1: any q1 works
            q1_options = [0.0, np.pi]
        out = []
        for q1 in q1_options:
            w1 = axis_rotation(self._a1, q1).T @ w
            X = float(w1 @ self._plane_u)
            Z = float(w1 @ _Z)
            D2 = X * X + Z * Z
            c3 = (D2 - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)
            if c3 > 1.0 or c3 < -1.0:
                return []
            phi = np.arctan2(-X, -Z)
            for sign in (1.0, -1.0):
                q3 = sign * np.arccos(c3)
                beta = np.arctan2(L2 * np.sin(q3), L1 + L2 * np.cos(q3))
                out.append(np.array([q1, phi - beta, q3]))
        return out

    def _wrist(self, q123: np.ndarray, R_limb: np.ndarray) -> list[np.ndarray]:
        axes = self.kin.axes_local
        R3 = axis_rotation(axes[0], q123[0]) @ axis_rotation(axes[1], q123[1]) @ axis_rotation(
            axes[2], q123[2]
        )
        a, b, c = Rotation.from_matrix(R3.T @ R_limb).as_euler(self._wrist_seq)
        return [np.array([a, b, c]), np.array([a + np.pi, np.pi - b, c + np.pi])]

    def _fit_limits(self, q: np.ndarray, q_ref: np.ndarray) -> np.ndarray | None:
        """Shift each angle by multiples of 2 pi into the limits, nearest to q_ref."""
        lo, hi = self.kin.lower, self.kin.upper
        out = np.empty(6)
        for i in range(6):
            base = q_ref[i] + _wrap(q[i] - q_ref[i])
            candidates = [base + k * 2.0 * np.pi for k in (-1, 0, 1)]
            inside = [x for x in candidates if lo[i] - 1e-9 <= x <= hi[i] + 1e-9]
            if not inside:
                return None
            out[i] = min(inside, key=lambda x: abs(x - q_ref[i]))
        return out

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
        knee_out = q_ref is None
        q_ref = np.zeros(6) if q_ref is None else np.asarray(q_ref, dtype=float)
        Rm = self.kin.rotation_mount
        p_limb = Rm.T @ (np.asarray(position, dtype=float) - self.kin.hip)
        R_limb = Rm.T @ np.asarray(rotation, dtype=float)
        wrist = p_limb + self.kin.lengths[2] * R_limb[:, 2]
        proximal = self._proximal(wrist)
        nan = np.full(6, np.nan)
        if not proximal:
            return IKResult(False, nan, "unreachable", 0.0, True)
        best: np.ndarray | None = None
        best_cost = np.inf
        for q123 in proximal:
            for q456 in self._wrist(q123, R_limb):
                q = self._fit_limits(np.concatenate([q123, q456]), q_ref)
                if q is None:
                    continue
                if knee_out:
                    knee = self.kin.frames(q).knee
                    cost = -float(knee @ knee) + 1e-3 * float(q[3:] @ q[3:])
                else:
                    cost = float(np.sum((q - q_ref) ** 2))
                if cost < best_cost:
                    best, best_cost = q, cost
        if best is None:
            return IKResult(False, nan, "joint_limits", 0.0, True)
        cond = self.kin.conditioning(best)
        return IKResult(True, best, None, cond, cond < self.threshold)

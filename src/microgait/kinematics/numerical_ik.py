"""Numerical inverse kinematics of any serial limb (4 to 8 joints, any axis layout).

Damped least squares (Levenberg-Marquardt) on the closed-form FK and Jacobian of
:mod:`microgait.kinematics.limb`, with error-dependent damping, a null-space posture task
for redundant limbs (7+ joints) and an active set at the joint limits: the iteration and
its math are :mod:`microgait.kinematics.dls_iteration`, its compiled building blocks
:mod:`microgait.kinematics.dls_kernels`. The task is the limb's
(:func:`~microgait.kinematics.limb.task_jacobian`):

* 6+ joints: the 6D pose;
* 5 joints: the gripper centre and the tilt of the tool z-axis onto the target normal
  (the turn about the normal is free);
* 4 joints: the gripper centre first, the tilt second, in the null space of the first.

A target counts as reached when the gripper centre is within
:data:`SUCCESS_TOLERANCE_M` and the task's orientation within
:data:`SUCCESS_TOLERANCE_RAD`; a target outside every reachable configuration is
reported as a failure, never clipped.

The iteration is one numba-compiled kernel (plain Python where numba is missing): the
1 kHz swing feedback calls :meth:`NumericalLimbIK.solve_one` for single targets, and
whole-body IK along a stride solves each sample from its predecessor's solution
(continuity by warm start).
"""

from __future__ import annotations

import numpy as np

from microgait.constants import DEFAULT_SINGULARITY_THRESHOLD
from microgait.kinematics.dls_iteration import (
    SUCCESS_TOLERANCE_M,
    SUCCESS_TOLERANCE_RAD,
    TASK_POSE,
    Limb,
    solve_targets,
)
from microgait.kinematics.ik import IKResult
from microgait.kinematics.limb import LimbKinematics, conditionings
from microgait.robots.limb_spec import LimbSpec

__all__ = [
    "COLD_ITERATIONS",
    "SUCCESS_TOLERANCE_M",
    "SUCCESS_TOLERANCE_RAD",
    "WARM_ITERATIONS",
    "NumericalLimbIK",
]

#: Iterations of a warm-started solve (a path sample, a feedback call) and of a cold one.
WARM_ITERATIONS = 100
COLD_ITERATIONS = 300
#: Seeds of a solve without a reference configuration (the posture and seeded samples
#: inside the joint ranges).
_COLD_SEEDS = 24


class NumericalLimbIK:
    """Numerical IK of one limb of any layout, in the base frame (:class:`LimbIK`'s
    interface).

    Args:
        limb: the limb's spec.
        singularity_threshold: inverse condition number of the scaled task Jacobian
            below which a solution is flagged ``near_singular`` (it is still returned).
    """

    def __init__(
        self, limb: LimbSpec, singularity_threshold: float = DEFAULT_SINGULARITY_THRESHOLD
    ) -> None:
        self.kin = kin = LimbKinematics(limb)
        self.threshold = singularity_threshold
        self.n_joints = n = kin.n_joints
        self._axes = np.ascontiguousarray(kin.axes_local, dtype=float)
        self._link = np.array([float(kin.link_after.get(i, 0.0)) for i in range(n)])
        self._hip = np.ascontiguousarray(kin.hip, dtype=float)
        self._mount = np.ascontiguousarray(kin.rotation_mount, dtype=float)
        self._lower = np.ascontiguousarray(kin.lower, dtype=float)
        self._upper = np.ascontiguousarray(kin.upper, dtype=float)
        self.posture = np.ascontiguousarray(
            np.radians(limb.posture_deg)
            if limb.posture_deg is not None
            else 0.5 * (self._lower + self._upper),
            dtype=float,
        )
        if limb.posture_weights is not None:
            weights = np.array(limb.posture_weights, dtype=float)
        else:
            weights = 1.0 / (self._upper - self._lower) ** 2
        #: per joint, its weight in the posture task (largest 1)
        self.posture_weights = np.ascontiguousarray(weights / weights.max())
        self._limb: Limb = (
            self._axes,
            self._link,
            self._hip,
            self._mount,
            self._lower,
            self._upper,
            self.posture,
            self.posture_weights,
        )
        self._scale = float(kin.lengths.sum())
        self._task = min(n, TASK_POSE)

    # -- kernel calls -------------------------------------------------------------------
    def _run(
        self,
        positions: np.ndarray,
        rotations: np.ndarray,
        q_ref: np.ndarray,
        chain: bool,
        use_limits: bool = True,
        max_iter: int = WARM_ITERATIONS,
    ) -> tuple[np.ndarray, np.ndarray]:
        positions = np.ascontiguousarray(positions, dtype=float).reshape(-1, 3)
        rotations = np.ascontiguousarray(rotations, dtype=float).reshape(-1, 3, 3)
        count = len(positions)
        ref = np.ascontiguousarray(
            np.broadcast_to(np.asarray(q_ref, dtype=float), (count, self.n_joints)), dtype=float
        )
        q = np.empty((count, self.n_joints))
        ok = np.zeros(count, dtype=bool)
        solve_targets(
            self._limb,
            self._scale,
            self._task,
            positions,
            rotations,
            ref,
            chain,
            use_limits,
            max_iter,
            q,
            ok,
        )
        q[~ok] = np.nan
        return q, ok

    def _conditioning(self, q: np.ndarray, ok: np.ndarray) -> np.ndarray:
        cond = np.zeros(len(q))
        if ok.any():
            cond[ok] = conditionings(self.kin, q[ok])
        return cond

    # -- the interface ------------------------------------------------------------------
    def solve(
        self, position: np.ndarray, rotation: np.ndarray, q_ref: np.ndarray | None = None
    ) -> IKResult:
        """Joint angles placing the end-effector at a pose given in the base frame.

        Args:
            position: (3,) end-effector centre in the base frame [m].
            rotation: (3, 3) tool frame in the base frame (its z = contact normal).
            q_ref: (n_joints,) configuration to start from (the solution is the one the
                iteration reaches from it: continuity). Without one, every seed (the
                posture and seeded samples of the joint ranges) is solved and, as the
                analytic path's home rule, the solution whose knee lies farthest from the
                base origin wins, nearest the posture among equals.

        Returns:
            The solution; failures say ``"unreachable"`` or ``"joint_limits"``.
        """
        position = np.asarray(position, dtype=float)
        rotation = np.asarray(rotation, dtype=float)
        nan = np.full(self.n_joints, np.nan)
        if q_ref is not None:
            seeds = np.asarray(q_ref, dtype=float).reshape(1, -1)
        else:
            rng = np.random.default_rng(0)
            seeds = np.vstack(
                [self.posture, rng.uniform(self._lower, self._upper, (_COLD_SEEDS, self.n_joints))]
            )
        count = len(seeds)
        q, ok = self._run(
            np.broadcast_to(position, (count, 3)),
            np.broadcast_to(rotation, (count, 3, 3)),
            seeds,
            chain=False,
            max_iter=COLD_ITERATIONS,
        )
        if not ok.any():
            _, free_ok = self._run(
                np.broadcast_to(position, (count, 3)),
                np.broadcast_to(rotation, (count, 3, 3)),
                seeds,
                chain=False,
                use_limits=False,
                max_iter=COLD_ITERATIONS,
            )
            reason = "joint_limits" if free_ok.any() else "unreachable"
            return IKResult(False, nan, reason, 0.0, True)
        best = q[0] if q_ref is not None else self._home(q[ok])
        conditioning = self.kin.conditioning(best)
        return IKResult(True, best, None, conditioning, bool(conditioning < self.threshold))

    def _home(self, candidates: np.ndarray) -> np.ndarray:
        """The home posture among solutions (k, n_joints) of one target.

        Non-redundant limbs: the closed form's rule, the knee farthest from the base
        origin, nearest the posture among equals. Redundant limbs: the posture decides
        first (the weighted distance within 1e-6 of the least), the knee rule among the
        solutions that tie (the swivel would otherwise push the knee out).
        """
        offsets = candidates - self.posture
        knees = np.array([self.kin.frames(c).knee for c in candidates])
        knee_out = -np.einsum("ij,ij->i", knees, knees)
        if self.n_joints > 6:
            posture_cost = np.einsum("ij,j,ij->i", offsets, self.posture_weights, offsets)
            keep = posture_cost <= posture_cost.min() + 1e-6
            cost = np.where(keep, knee_out, np.inf)
        else:
            cost = knee_out + 1e-3 * np.einsum("ij,ij->i", offsets, offsets)
        best = 0
        for i in range(1, len(candidates)):  # the first of equals (seed order)
            if cost[i] < cost[best] - 1e-12:
                best = i
        out: np.ndarray = candidates[best]
        return out

    def solve_many(
        self,
        positions: np.ndarray,
        rotations: np.ndarray,
        q_ref: np.ndarray,
        with_conditioning: bool = False,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Many targets (base frame), each solved from ``q_ref`` ((n_joints,) or
        (n, n_joints)).

        Returns:
            q (n, n_joints) [rad] (NaN where not ok), ok (n,), conditioning (n,) or None.
        """
        q, ok = self._run(positions, rotations, q_ref, chain=False)
        return q, ok, self._conditioning(q, ok) if with_conditioning else None

    def solve_one(
        self, position: np.ndarray, rotation: np.ndarray, q_ref: np.ndarray
    ) -> np.ndarray | None:
        """One target from ``q_ref`` (the 1 kHz feedback's call); None when not reached."""
        q, ok = self._run(position, rotation, q_ref, chain=False)
        return q[0] if ok[0] else None

    def solve_continuous(
        self,
        positions: np.ndarray,
        rotations: np.ndarray,
        q_start: np.ndarray,
        passes: int,
        with_conditioning: bool = False,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """A sampled path: each sample solved from its predecessor's solution (the first,
        and any after a failed one, from ``q_start``). ``passes`` is the analytic path's
        knob; warm starting is continuous by construction, so it is not used here."""
        q, ok = self._run(positions, rotations, q_start, chain=True)
        return q, ok, self._conditioning(q, ok) if with_conditioning else None

"""Numerical inverse kinematics of any serial limb (4 to 8 joints, any axis layout).

Damped least squares (Levenberg-Marquardt) on the closed-form FK and Jacobian of
:mod:`microgait.kinematics.limb` (the same kinematics the analytic path and the MuJoCo
model are tested against). Per iteration, with the task Jacobian ``J`` (angular rows
scaled by the limb's length, so every row carries metres) and the task error ``e``:

.. math::

    \\Delta q = (J^T J + \\lambda I)^{-1} J^T e, \\qquad
    \\lambda = \\lambda_0 + \\tfrac12 \\lVert e \\rVert^2

(the error-dependent damping of Sugihara's LM: gradient-like steps far from the target,
Newton steps near it, so a reachable target converges to machine precision). The task is
the limb's (:func:`~microgait.kinematics.limb.task_jacobian`):

* 6+ joints: the 6D pose, the orientation error the rotation vector of
  ``R_target R^T``;
* 5 joints: the gripper centre and the tilt of the tool z-axis onto the target normal
  (the turn about the normal is free);
* 4 joints: the gripper centre first, the tilt second, in the null space of the first
  (a 4-joint limb reaches the centre exactly and tilts as far as it can).

Redundancy (7+ joints): a **null-space posture** task moves toward ``posture_deg`` with
``posture_weights`` ``W``, each iteration adding the minimum of the weighted posture
distance within the task's null space, ``dq += N y`` with ``N = I - J^+ J`` and
``(N^T W N) y = N^T W (q_posture - q)`` (by
default every joint's range centre, weighted by the inverse square of its range width:
joint-limit avoidance). The redundant motion (e.g. the elbow's swivel) settles where the
weighted distance to the posture is least, so a walk does not drift stride by stride;
the last iterations of every solve polish the task alone.

Joint limits: every step is clipped to the limits, and a joint at a limit whose step
points outward is held there (its column dropped, an active set), so the others carry
the task. A target counts as reached when the gripper centre is within
:data:`SUCCESS_TOLERANCE_M` and the task's orientation within
:data:`SUCCESS_TOLERANCE_RAD`; a target outside every reachable configuration is
reported as a failure, never clipped.

The iteration is one numba-compiled kernel (plain Python where numba is missing): the
1 kHz swing feedback calls :meth:`NumericalLimbIK.solve_one` for single targets, and
whole-body IK along a stride solves each sample from its predecessor's solution
(continuity by warm start).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numpy as np

from microgait.constants import DEFAULT_SINGULARITY_THRESHOLD
from microgait.kinematics.ik import IKResult
from microgait.kinematics.limb import LimbKinematics, conditionings
from microgait.robots.spec import LimbSpec

#: Position and orientation error below which a target counts as reached [m], [rad].
SUCCESS_TOLERANCE_M = 1e-9
SUCCESS_TOLERANCE_RAD = 1e-9
#: Scaled task error at which the iteration stops [m] (near machine precision).
_CONVERGED_M = 1e-13
#: Damping floor lambda_0 [m^2].
_DAMPING_FLOOR = 1e-12
#: Largest change of one joint in one iteration [rad].
_MAX_STEP_RAD = 0.3
#: Regularization of the posture step's normal equations [-] and the posture step at
#: which a redundant limb's iteration stops [rad].
_POSTURE_REGULARIZATION = 1e-9
_POSTURE_CONVERGED_RAD = 1e-7
#: Task-only iterations that end every solve of a redundant limb.
_POLISH_ITERATIONS = 20
#: Iterations of a warm-started solve (a path sample, a feedback call) and of a cold one.
WARM_ITERATIONS = 100
COLD_ITERATIONS = 300
#: Seeds of a solve without a reference configuration (the posture and seeded samples
#: inside the joint ranges).
_COLD_SEEDS = 24
#: Tasks: the 6D pose; the centre and the tilt together; the centre, then the tilt.
_TASK_POSE, _TASK_CENTRE_TILT, _TASK_CENTRE_THEN_TILT = 6, 5, 4

F = TypeVar("F", bound=Callable[..., Any])
#: A limb's constants for the kernel: joint axes (n, 3) in their frames, the link each
#: joint carries (n,) [m] (0: none), hip (3,) [m], mount rotation (3, 3), lower and upper
#: limits (n,) [rad], posture (n,) [rad] and its weights (n,).
Limb = tuple[
    np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray
]


def _jit(fn: F) -> F:
    """numba's ``njit`` (cached on disk) where numba is installed, else ``fn`` itself."""
    try:
        import numba
    except ImportError:  # pragma: no cover - numba is a dependency
        return fn
    compiled: Any = numba.njit(cache=True, nogil=True)(fn)
    return cast(F, compiled)


# ----------------------------------------------------------------------------- kernel
@_jit
def _rodrigues(axis: np.ndarray, angle: float, out: np.ndarray) -> None:
    """``out`` (3, 3) = rotation by ``angle`` about the unit ``axis``."""
    x, y, z = axis[0], axis[1], axis[2]
    c, s = math.cos(angle), math.sin(angle)
    t = 1.0 - c
    out[0, 0], out[0, 1], out[0, 2] = c + x * x * t, x * y * t - z * s, x * z * t + y * s
    out[1, 0], out[1, 1], out[1, 2] = y * x * t + z * s, c + y * y * t, y * z * t - x * s
    out[2, 0], out[2, 1], out[2, 2] = z * x * t - y * s, z * y * t + x * s, c + z * z * t


@_jit
def _forward(
    axes: np.ndarray,
    link: np.ndarray,
    hip: np.ndarray,
    mount: np.ndarray,
    q: np.ndarray,
    R: np.ndarray,
    p: np.ndarray,
    J: np.ndarray,
) -> None:
    """Tool rotation ``R`` (3, 3), end-effector centre ``p`` (3,) and the geometric
    Jacobian ``J`` (6, n) [linear; angular] at ``q``, in the base frame."""
    n = len(q)
    rot = np.empty((3, 3))
    tmp = np.empty((3, 3))
    origins = np.empty((n, 3))
    R[:, :] = mount
    p[:] = hip
    for i in range(n):
        for r in range(3):
            J[3 + r, i] = R[r, 0] * axes[i, 0] + R[r, 1] * axes[i, 1] + R[r, 2] * axes[i, 2]
            origins[i, r] = p[r]
        _rodrigues(axes[i], q[i], rot)
        for r in range(3):
            for c in range(3):
                tmp[r, c] = R[r, 0] * rot[0, c] + R[r, 1] * rot[1, c] + R[r, 2] * rot[2, c]
        R[:, :] = tmp
        if link[i] > 0.0:
            for r in range(3):
                p[r] -= link[i] * R[r, 2]
    for i in range(n):
        dx, dy, dz = p[0] - origins[i, 0], p[1] - origins[i, 1], p[2] - origins[i, 2]
        ax, ay, az = J[3, i], J[4, i], J[5, i]
        J[0, i] = ay * dz - az * dy
        J[1, i] = az * dx - ax * dz
        J[2, i] = ax * dy - ay * dx


@_jit
def _rotation_error(R: np.ndarray, R_target: np.ndarray, out: np.ndarray) -> float:
    """``out`` (3,) = rotation vector of ``R_target R^T`` (base frame); returns its angle."""
    E = R_target @ R.T
    v0, v1, v2 = 0.5 * (E[2, 1] - E[1, 2]), 0.5 * (E[0, 2] - E[2, 0]), 0.5 * (E[1, 0] - E[0, 1])
    s = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    c = 0.5 * (E[0, 0] + E[1, 1] + E[2, 2] - 1.0)
    angle = math.atan2(s, c)
    if s > 1e-12:
        f = angle / s
        out[0], out[1], out[2] = v0 * f, v1 * f, v2 * f
    elif c > 0.0:
        out[0], out[1], out[2] = v0, v1, v2
    else:  # a half turn: the axis is the column of (E + I) / 2 with the largest diagonal
        k = 0
        for m in range(1, 3):
            if E[m, m] > E[k, k]:
                k = m
        d = math.sqrt(max(0.5 * (E[k, k] + 1.0), 1e-300))
        for m in range(3):
            out[m] = math.pi * (0.5 * (E[m, k] + (1.0 if m == k else 0.0))) / d
    return angle


@_jit
def _tilt_error(R: np.ndarray, R_target: np.ndarray, out: np.ndarray) -> float:
    """``out`` (3,) = rotation vector turning the tool z-axis onto the target's; returns
    the tilt angle."""
    z, zt = R[:, 2], R_target[:, 2]
    w0, w1, w2 = (
        z[1] * zt[2] - z[2] * zt[1],
        z[2] * zt[0] - z[0] * zt[2],
        z[0] * zt[1] - z[1] * zt[0],
    )
    s = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    c = z[0] * zt[0] + z[1] * zt[1] + z[2] * zt[2]
    angle = math.atan2(s, c)
    if s > 1e-12:
        f = angle / s
        out[0], out[1], out[2] = w0 * f, w1 * f, w2 * f
    elif c > 0.0:
        out[0], out[1], out[2] = w0, w1, w2
    else:  # upside down: tilt about the tool x-axis
        out[0], out[1], out[2] = math.pi * R[0, 0], math.pi * R[1, 0], math.pi * R[2, 0]
    return angle


@_jit
def _damped_step(J: np.ndarray, e: np.ndarray, free: np.ndarray, damping: float) -> np.ndarray:
    """``(J^T J + damping I)^{-1} J^T e`` over the free joints (held ones: 0)."""
    step: np.ndarray = _pseudo_inverse(J, free, damping) @ e
    return step


@_jit
def _pseudo_inverse(J: np.ndarray, free: np.ndarray, damping: float) -> np.ndarray:
    """Damped ``J^+`` (n, m) over the free joints (rows of held joints: 0)."""
    n = J.shape[1]
    A = J.T @ J
    B = J.T.copy()
    for i in range(n):
        A[i, i] += damping
        if not free[i]:
            for j in range(n):
                A[i, j] = 0.0
                A[j, i] = 0.0
            A[i, i] = 1.0
            B[i, :] = 0.0
    return np.linalg.solve(A, B)


@_jit
def _iterate(
    limb: Limb,
    scale: float,
    task: int,
    p_target: np.ndarray,
    R_target: np.ndarray,
    q: np.ndarray,
    use_limits: bool,
    max_iter: int,
) -> tuple[float, float]:
    """Solve one target from ``q`` (updated in place); returns the final position and
    orientation errors [m], [rad] (the orientation: the task's, 0 for a 4-joint limb)."""
    axes, link, hip, mount, lower, upper, posture, weights = limb
    n = len(q)
    R = np.empty((3, 3))
    p = np.empty(3)
    J = np.empty((6, n))
    rot_err = np.empty(3)
    free = np.ones(n, dtype=np.bool_)
    redundant = n > 6
    m = 6 if task == _TASK_POSE else 5
    Jt = np.empty((m, n))
    et = np.empty(m)
    pos_err, ang_err = np.inf, np.inf
    for iteration in range(max_iter + _POLISH_ITERATIONS + 1):
        # the last iterations polish the task alone (a posture step leaves a
        # second-order task error behind)
        posture_on = redundant and iteration < max_iter
        _forward(axes, link, hip, mount, q, R, p, J)
        for r in range(3):
            et[r] = p_target[r] - p[r]
            for i in range(n):
                Jt[r, i] = J[r, i]
        pos_err = math.sqrt(et[0] * et[0] + et[1] * et[1] + et[2] * et[2])
        if task == _TASK_POSE:
            ang_err = _rotation_error(R, R_target, rot_err)
            for r in range(3):
                et[3 + r] = scale * rot_err[r]
                for i in range(n):
                    Jt[3 + r, i] = scale * J[3 + r, i]
        else:
            ang_err = _tilt_error(R, R_target, rot_err)
            for a in range(2):  # the angular rows along the tool's x and y axes
                et[3 + a] = scale * (
                    R[0, a] * rot_err[0] + R[1, a] * rot_err[1] + R[2, a] * rot_err[2]
                )
                for i in range(n):
                    Jt[3 + a, i] = scale * (
                        R[0, a] * J[3, i] + R[1, a] * J[4, i] + R[2, a] * J[5, i]
                    )
        if task == _TASK_CENTRE_THEN_TILT:
            task_err = pos_err
        else:
            task_err = math.sqrt(pos_err * pos_err + (scale * ang_err) ** 2)
        converged = task_err <= _CONVERGED_M
        if converged and not posture_on and task != _TASK_CENTRE_THEN_TILT:
            break
        if iteration == max_iter + _POLISH_ITERATIONS:
            break
        damping = _DAMPING_FLOOR + 0.5 * task_err * task_err
        for _hold in range(2):  # once with every joint, once with the held ones out
            if task == _TASK_CENTRE_THEN_TILT:
                Jp = Jt[:3].copy()
                Pp = _pseudo_inverse(Jp, free, damping)
                dq = Pp @ et[:3]
                N = np.eye(n) - Pp @ Jp
                Js = Jt[3:] @ N
                resid = et[3:] - Jt[3:] @ dq
                dq += N @ _damped_step(Js, resid, free, _DAMPING_FLOOR + 1e-6 * scale * scale)
            elif posture_on:
                Pt = _pseudo_inverse(Jt, free, damping)
                dq = Pt @ et
                N = np.eye(n) - Pt @ Jt
                pull = weights * (posture - q)
                for i in range(n):
                    if not free[i]:
                        pull[i] = 0.0
                        N[i, :] = 0.0
                        N[:, i] = 0.0
                # the weighted posture's minimum within the null space (a Newton step):
                # (N^T W N) y = N^T W (q_posture - q), dq += N y
                M = N.T @ (weights.reshape(-1, 1) * N)
                for i in range(n):
                    M[i, i] += _POSTURE_REGULARIZATION
                dq += N @ np.linalg.solve(M, N.T @ pull)
            else:
                dq = _damped_step(Jt, et, free, damping)
            held = False
            if use_limits:
                for i in range(n):
                    if free[i] and (
                        (q[i] <= lower[i] and dq[i] < 0.0) or (q[i] >= upper[i] and dq[i] > 0.0)
                    ):
                        free[i] = False
                        held = True
            if not held:
                break
        step = 0.0
        for i in range(n):
            step = max(step, abs(dq[i]))
        if converged and step <= _POSTURE_CONVERGED_RAD:
            break
        f = _MAX_STEP_RAD / step if step > _MAX_STEP_RAD else 1.0
        for i in range(n):
            q[i] += f * dq[i]
            if use_limits:
                q[i] = min(max(q[i], lower[i]), upper[i])
                free[i] = True  # released; held again next step if it still pushes out
    if task == _TASK_CENTRE_THEN_TILT:
        ang_err = 0.0
    return pos_err, ang_err


@_jit
def _solve_all(
    limb: Limb,
    scale: float,
    task: int,
    positions: np.ndarray,
    rotations: np.ndarray,
    q_ref: np.ndarray,
    chain: bool,
    use_limits: bool,
    max_iter: int,
    q_out: np.ndarray,
    ok: np.ndarray,
) -> None:
    """Solve every target: from its reference row, or (``chain``) from the previous
    target's solution where that one succeeded; a start that fails is followed by the
    reference row and then the posture (a sample that only those reach may lie on
    another branch: the planner's branch-switch check sees the jump)."""
    posture = limb[6]
    previous_ok = False
    for k in range(len(positions)):
        for attempt in range(3):
            if attempt == 0:
                q = q_out[k - 1].copy() if chain and previous_ok else q_ref[k].copy()
            elif attempt == 1:
                if not (chain and previous_ok):
                    continue  # the first attempt started from the reference
                q = q_ref[k].copy()
            else:
                q = posture.copy()
            pos_err, ang_err = _iterate(
                limb, scale, task, positions[k], rotations[k], q, use_limits, max_iter
            )
            ok[k] = pos_err <= SUCCESS_TOLERANCE_M and ang_err <= SUCCESS_TOLERANCE_RAD
            if ok[k]:
                break
        q_out[k] = q
        previous_ok = ok[k]


# ------------------------------------------------------------------------------ solver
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
        self._task = min(n, _TASK_POSE)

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
        _solve_all(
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

"""The damped least-squares iteration of the numerical IK (one target, and a batch).

Levenberg-Marquardt on the closed-form FK and Jacobian of :mod:`microgait.kinematics.limb`
(the same kinematics the analytic path and the MuJoCo model are tested against; compiled
in :mod:`microgait.kinematics.dls_kernels`). Per iteration, with the task Jacobian ``J`` (angular rows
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
"""

from __future__ import annotations

import math

import numpy as np

from microgait.kinematics.dls_kernels import (
    damped_pseudo_inverse,
    damped_step,
    forward_pose_jacobian,
    jit,
    rotation_error,
    tilt_error,
)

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
#: Tasks: the 6D pose; the centre and the tilt together; the centre, then the tilt.
TASK_POSE, TASK_CENTRE_TILT, TASK_CENTRE_THEN_TILT = 6, 5, 4

#: A limb's constants for the kernel: joint axes (n, 3) in their frames, the link each
#: joint carries (n,) [m] (0: none), hip (3,) [m], mount rotation (3, 3), lower and upper
#: limits (n,) [rad], posture (n,) [rad] and its weights (n,).
Limb = tuple[
    np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray
]


@jit
def solve_target(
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
    m = 6 if task == TASK_POSE else 5
    Jt = np.empty((m, n))
    et = np.empty(m)
    pos_err, ang_err = np.inf, np.inf
    for iteration in range(max_iter + _POLISH_ITERATIONS + 1):
        # the last iterations polish the task alone (a posture step leaves a
        # second-order task error behind)
        posture_on = redundant and iteration < max_iter
        forward_pose_jacobian(axes, link, hip, mount, q, R, p, J)
        for r in range(3):
            et[r] = p_target[r] - p[r]
            for i in range(n):
                Jt[r, i] = J[r, i]
        pos_err = math.sqrt(et[0] * et[0] + et[1] * et[1] + et[2] * et[2])
        if task == TASK_POSE:
            ang_err = rotation_error(R, R_target, rot_err)
            for r in range(3):
                et[3 + r] = scale * rot_err[r]
                for i in range(n):
                    Jt[3 + r, i] = scale * J[3 + r, i]
        else:
            ang_err = tilt_error(R, R_target, rot_err)
            for a in range(2):  # the angular rows along the tool's x and y axes
                et[3 + a] = scale * (
                    R[0, a] * rot_err[0] + R[1, a] * rot_err[1] + R[2, a] * rot_err[2]
                )
                for i in range(n):
                    Jt[3 + a, i] = scale * (
                        R[0, a] * J[3, i] + R[1, a] * J[4, i] + R[2, a] * J[5, i]
                    )
        if task == TASK_CENTRE_THEN_TILT:
            task_err = pos_err
        else:
            task_err = math.sqrt(pos_err * pos_err + (scale * ang_err) ** 2)
        converged = task_err <= _CONVERGED_M
        if converged and not posture_on and task != TASK_CENTRE_THEN_TILT:
            break
        if iteration == max_iter + _POLISH_ITERATIONS:
            break
        damping = _DAMPING_FLOOR + 0.5 * task_err * task_err
        for _hold in range(2):  # once with every joint, once with the held ones out
            if task == TASK_CENTRE_THEN_TILT:
                Jp = Jt[:3].copy()
                Pp = damped_pseudo_inverse(Jp, free, damping)
                dq = Pp @ et[:3]
                N = np.eye(n) - Pp @ Jp
                Js = Jt[3:] @ N
                resid = et[3:] - Jt[3:] @ dq
                dq += N @ damped_step(Js, resid, free, _DAMPING_FLOOR + 1e-6 * scale * scale)
            elif posture_on:
                Pt = damped_pseudo_inverse(Jt, free, damping)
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
                dq = damped_step(Jt, et, free, damping)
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
    if task == TASK_CENTRE_THEN_TILT:
        ang_err = 0.0
    return pos_err, ang_err


@jit
def solve_targets(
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
            pos_err, ang_err = solve_target(
                limb, scale, task, positions[k], rotations[k], q, use_limits, max_iter
            )
            ok[k] = pos_err <= SUCCESS_TOLERANCE_M and ang_err <= SUCCESS_TOLERANCE_RAD
            if ok[k]:
                break
        q_out[k] = q
        previous_ok = ok[k]

"""The compiled building blocks of the numerical IK: forward kinematics with the
geometric Jacobian, the task errors, and the damped pseudo-inverse.

Each function is a plain loop over a few dozen numbers, compiled by numba (:func:`jit`,
cached on disk; plain Python where numba is missing), and writes into arrays its caller
owns, so the iteration of :mod:`microgait.kinematics.dls_iteration` allocates little.
They compute what :mod:`microgait.kinematics.limb` computes (the reference the tests
hold them to), in the base frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numpy as np

F = TypeVar("F", bound=Callable[..., Any])


def jit(fn: F) -> F:
    """numba's ``njit`` (cached on disk) where numba is installed, else ``fn`` itself."""
    try:
        import numba
    except ImportError:  # pragma: no cover - numba is a dependency
        return fn
    compiled: Any = numba.njit(cache=True, nogil=True)(fn)
    return cast(F, compiled)


@jit
def rodrigues_into(axis: np.ndarray, angle: float, out: np.ndarray) -> None:
    """``out`` (3, 3) = rotation by ``angle`` about the unit ``axis`` (the formula of
    :func:`~microgait.kinematics.rotation.axis_rotation`, compiled)."""
    x, y, z = axis[0], axis[1], axis[2]
    c, s = math.cos(angle), math.sin(angle)
    t = 1.0 - c
    out[0, 0], out[0, 1], out[0, 2] = c + x * x * t, x * y * t - z * s, x * z * t + y * s
    out[1, 0], out[1, 1], out[1, 2] = y * x * t + z * s, c + y * y * t, y * z * t - x * s
    out[2, 0], out[2, 1], out[2, 2] = z * x * t - y * s, z * y * t + x * s, c + z * z * t


@jit
def forward_pose_jacobian(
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
        rodrigues_into(axes[i], q[i], rot)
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


@jit
def rotation_error(R: np.ndarray, R_target: np.ndarray, out: np.ndarray) -> float:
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


@jit
def tilt_error(R: np.ndarray, R_target: np.ndarray, out: np.ndarray) -> float:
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


@jit
def damped_step(J: np.ndarray, e: np.ndarray, free: np.ndarray, damping: float) -> np.ndarray:
    """``(J^T J + damping I)^{-1} J^T e`` over the free joints (held ones: 0)."""
    step: np.ndarray = damped_pseudo_inverse(J, free, damping) @ e
    return step


@jit
def damped_pseudo_inverse(J: np.ndarray, free: np.ndarray, damping: float) -> np.ndarray:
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

"""Rotations about a unit axis (Rodrigues), in the three forms the kinematics needs, and
the rotation vector between two frames (the slerps' axis).

All three compute ``R = I cos(q) + K sin(q) + k k^T (1 - cos(q))`` with ``K`` the
cross-product matrix of the axis ``k``: :func:`axis_rotation` for one angle (the
reference; :data:`axis_rotation_compiled` is the same source compiled, for numba kernels), :func:`axis_rotations` for arrays of angles (the planner's vectorized paths)
and :func:`axis_rotation_lists` in plain floats (the 1 kHz loop's single IK calls, where
numpy's per-call overhead costs more than the arithmetic). ``tests/kinematics`` checks
them against each other and against scipy's rotation vectors. :func:`relative_rotvec` is
the inverse map (scipy's ``(Rotation(R_a).inv() * Rotation(R_b)).as_rotvec()`` in plain
floats, tested against it).
"""

from __future__ import annotations

import math

import numba
import numpy as np


def skew(k: np.ndarray) -> np.ndarray:
    """(..., 3, 3) cross-product matrices of the vectors ``k`` (..., 3): ``skew(k) @ v = k x v``."""
    x, y, z = k[..., 0], k[..., 1], k[..., 2]
    zero = np.zeros_like(x)
    rows = [np.stack(r, axis=-1) for r in ([zero, -z, y], [z, zero, -x], [-y, x, zero])]
    return np.stack(rows, axis=-2)


def axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` [rad] about the unit ``axis``."""
    x, y, z = axis
    c, s = np.cos(angle), np.sin(angle)
    C = 1.0 - c
    return np.array(
        [
            [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
        ]
    )


axis_rotation_compiled = numba.njit(cache=True, nogil=True)(axis_rotation)
""":func:`axis_rotation` compiled by numba (the same source), for compiled kernels."""


def axis_rotations(axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations by ``angles`` (...) [rad] about one unit ``axis``."""
    x, y, z = (float(v) for v in axis)
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])  # skew(axis), built directly
    return rotations_from(np.cos(angles), np.sin(angles), K, np.outer(axis, axis))


def rotations_from(c: np.ndarray, s: np.ndarray, K: np.ndarray, kk: np.ndarray) -> np.ndarray:
    """Rodrigues from precomputed cosines and sines (...) and the axes' ``K`` and
    ``k k^T`` (broadcast against them): (..., 3, 3)."""
    c, s = np.asarray(c)[..., None, None], np.asarray(s)[..., None, None]
    out: np.ndarray = c * np.eye(3) + s * K + (1.0 - c) * kk
    return out


def axis_rotation_lists(axis: list[float], angle: float) -> list[list[float]]:
    """:func:`axis_rotation` in plain floats, as nested lists."""
    c, s = math.cos(angle), math.sin(angle)
    x, y, z = axis
    t = 1.0 - c
    return [
        [c + t * x * x, t * x * y - s * z, t * x * z + s * y],
        [t * x * y + s * z, c + t * y * y, t * y * z - s * x],
        [t * x * z - s * y, t * y * z + s * x, c + t * z * z],
    ]


def rotvec_exp(rotvec: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(n, 3, 3) ``exp(u_i [v]x)``: the rotations by ``u_i |v|`` about ``v / |v|`` (the
    path of a slerp from the identity to ``exp([v]x)``; identity where ``v = 0``)."""
    u = np.asarray(u, dtype=float)
    angle = float(np.linalg.norm(rotvec))
    if angle == 0.0:
        return np.broadcast_to(np.eye(3), (*u.shape, 3, 3)).copy()
    return axis_rotations(np.asarray(rotvec, dtype=float) / angle, u * angle)


def relative_rotvec(R_a: np.ndarray, R_b: np.ndarray) -> np.ndarray:
    """(3,) rotation vector ``v = log(R_aᵀ R_b)`` of two rotation matrices (body frame of
    ``R_a``): ``R_b = R_a exp([v]x)``, angle in [0, π].

    Shepperd's quaternion of ``M = R_aᵀ R_b`` (from its largest diagonal or trace term,
    well conditioned for every angle), then ``2 atan2(|q_v|, q_w)`` with a series for
    small angles, in plain floats: the planner calls it for every swing and base motion,
    where scipy's ``Rotation`` costs tens of microseconds per call.
    """
    m = (np.asarray(R_a, dtype=float).T @ np.asarray(R_b, dtype=float)).tolist()
    trace = m[0][0] + m[1][1] + m[2][2]
    decision = (m[0][0], m[1][1], m[2][2], trace)
    choice = max(range(4), key=decision.__getitem__)
    q = [0.0, 0.0, 0.0, 0.0]  # x, y, z, w
    if choice == 3:
        q = [m[2][1] - m[1][2], m[0][2] - m[2][0], m[1][0] - m[0][1], 1.0 + trace]
    else:
        i = choice
        j, k = (i + 1) % 3, (i + 2) % 3
        q[i] = 1.0 - trace + 2.0 * m[i][i]
        q[j] = m[j][i] + m[i][j]
        q[k] = m[k][i] + m[i][k]
        q[3] = m[k][j] - m[j][k]
    if q[3] < 0.0:
        q = [-x for x in q]
    norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    x, y, z, w = (value / norm for value in q)
    angle = 2.0 * math.atan2(math.sqrt(x * x + y * y + z * z), w)
    if angle <= 1e-3:  # angle / sin(angle / 2), by its series
        angle2 = angle * angle
        scale = 2.0 + angle2 / 12.0 + 7.0 * angle2 * angle2 / 2880.0
    else:
        scale = angle / math.sin(0.5 * angle)
    return np.array([scale * x, scale * y, scale * z])

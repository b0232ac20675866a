"""Rotations about a unit axis (Rodrigues), in the three forms the kinematics needs.

All three compute ``R = I cos(q) + K sin(q) + k k^T (1 - cos(q))`` with ``K`` the
cross-product matrix of the axis ``k``: :func:`axis_rotation` for one angle (the
reference), :func:`axis_rotations` for arrays of angles (the planner's vectorized paths)
and :func:`axis_rotation_lists` in plain floats (the 1 kHz loop's single IK calls, where
numpy's per-call overhead costs more than the arithmetic). ``tests/kinematics`` checks
them against each other and against scipy's rotation vectors.
"""

from __future__ import annotations

import math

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

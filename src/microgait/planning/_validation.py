"""Input checks shared by the trajectory modules (one-line ConfigErrors naming the field)."""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from microgait.errors import ConfigError

FloatArray = NDArray[np.float64]

ROTATION_TOLERANCE = 1e-6
"""Largest entry of |RᵀR − I| accepted for an input rotation matrix [-]."""


def as_times(t: ArrayLike) -> FloatArray:
    """Times as a 1-D float array (a scalar becomes one sample)."""
    times = np.atleast_1d(np.asarray(t, dtype=np.float64))
    if times.ndim != 1:
        raise ConfigError("t", f"must be a scalar or a 1-D array of times, got {times.shape}")
    return times


def as_position(value: ArrayLike, name: str) -> FloatArray:
    """A finite (3,) position [m], read-only."""
    array = np.array(value, dtype=np.float64)
    if array.shape != (3,):
        raise ConfigError(name, f"must have shape (3,), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ConfigError(name, "must be finite")
    array.setflags(write=False)
    return array


def as_rotation(value: ArrayLike, name: str) -> FloatArray:
    """A proper (3, 3) rotation matrix, read-only."""
    array = np.array(value, dtype=np.float64)
    if array.shape != (3, 3):
        raise ConfigError(name, f"must have shape (3, 3), got {array.shape}")
    finite, deviation, det = _rotation_checks(array)
    if not finite:
        raise ConfigError(name, "must be finite")
    if deviation > ROTATION_TOLERANCE:
        raise ConfigError(name, "must be orthonormal")
    if det <= 0.0:
        raise ConfigError(name, "must be a proper rotation (det = +1)")
    array.setflags(write=False)
    return array


@numba.njit(cache=True, nogil=True)
def _rotation_checks(R: FloatArray) -> tuple[bool, float, float]:
    """Whether the (3, 3) ``R`` is finite, the largest entry of |RᵀR − I| and det R, in one
    compiled call (the planner validates a few hundred poses per stride; numpy's per-call
    overhead on 3 x 3 arrays cost more than the arithmetic)."""
    for i in range(3):
        for j in range(3):
            if not np.isfinite(R[i, j]):
                return False, np.inf, 0.0
    deviation = 0.0
    for i in range(3):
        for j in range(3):
            g = R[0, i] * R[0, j] + R[1, i] * R[1, j] + R[2, i] * R[2, j]
            d = abs(g - (1.0 if i == j else 0.0))
            if d > deviation:
                deviation = d
    det = (
        R[0, 0] * (R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1])
        - R[0, 1] * (R[1, 0] * R[2, 2] - R[1, 2] * R[2, 0])
        + R[0, 2] * (R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0])
    )
    return True, deviation, det

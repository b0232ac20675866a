"""Input checks shared by the trajectory modules (one-line ConfigErrors naming the field)."""

from __future__ import annotations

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
    if not np.all(np.isfinite(array)):
        raise ConfigError(name, "must be finite")
    if np.max(np.abs(array.T @ array - np.eye(3))) > ROTATION_TOLERANCE:
        raise ConfigError(name, "must be orthonormal")
    if np.linalg.det(array) <= 0.0:
        raise ConfigError(name, "must be a proper rotation (det = +1)")
    array.setflags(write=False)
    return array

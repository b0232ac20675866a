"""Deterministic direction sets on S^2 (score, plots) and S^5 (wrench margin search)."""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.special import ndtri

from microgait.errors import ConfigError

FloatArray = NDArray[np.float64]

DEFAULT_SCORE_DIRECTIONS = 200
"""Size of the Fibonacci set U_a; its covering radius is about 8 degrees."""

DEFAULT_WRENCH_DIRECTIONS = 4096
"""Size of the S^5 set used by fast_margin and to seed the exact margin search."""

DEFAULT_NULL_DIRECTIONS = 256
"""Directions sampled per contact on the 2-sphere of wrench directions it cannot resist."""

_GOLDEN_ANGLE = np.pi * (3.0 - np.sqrt(5.0))
_HALTON_PRIMES = (2, 3, 5, 7, 11, 13)
_HALTON_SKIP = 1
"""Skip the all-zero first Halton point (it maps to -inf under the normal quantile)."""


def fibonacci_sphere(count: int) -> FloatArray:
    """Well-spread unit vectors on S^2 (Fibonacci lattice, deterministic).

    Args:
        count: number of directions, >= 1.

    Returns:
        (count, 3) unit vectors.
    """
    if count < 1:
        raise ConfigError("n_directions", f"must be >= 1, got {count}")
    return _fibonacci_sphere_cached(int(count)).copy()


@lru_cache(maxsize=16)
def _fibonacci_sphere_cached(count: int) -> FloatArray:
    index = np.arange(count, dtype=np.float64) + 0.5
    z = 1.0 - 2.0 * index / count
    radius = np.sqrt(np.clip(1.0 - z * z, 0.0, None))
    azimuth = _GOLDEN_ANGLE * index
    points = np.stack([radius * np.cos(azimuth), radius * np.sin(azimuth), z], axis=1)
    points.setflags(write=False)
    return points


def _radical_inverse(index: NDArray[np.int64], base: int) -> FloatArray:
    result = np.zeros(index.shape, dtype=np.float64)
    scale = 1.0 / base
    remaining = index.copy()
    while np.any(remaining):
        result += (remaining % base) * scale
        remaining //= base
        scale /= base
    return result


def wrench_directions(count: int = DEFAULT_WRENCH_DIRECTIONS) -> FloatArray:
    """Well-spread unit vectors on S^5 (deterministic, read-only, cached).

    The 12 signed coordinate axes (pure force and pure torque directions) come first; the rest
    are a Halton sequence mapped through the normal quantile and normalized (a quasi-random
    isotropic sample).

    Args:
        count: number of directions, >= 12.

    Returns:
        (count, 6) unit vectors.
    """
    if count < 12:
        raise ConfigError("directions", f"S^5 direction count must be >= 12, got {count}")
    return _wrench_directions_cached(int(count))


@lru_cache(maxsize=8)
def _wrench_directions_cached(count: int) -> FloatArray:
    axes = np.concatenate([np.eye(6), -np.eye(6)])
    index = np.arange(_HALTON_SKIP, _HALTON_SKIP + count - axes.shape[0], dtype=np.int64)
    uniform = np.stack([_radical_inverse(index, base) for base in _HALTON_PRIMES], axis=1)
    gaussian = ndtri(uniform)
    gaussian /= np.linalg.norm(gaussian, axis=1, keepdims=True)
    points = np.concatenate([axes, gaussian])
    points.setflags(write=False)
    return points


def structural_directions(
    offsets: FloatArray, null_count: int = DEFAULT_NULL_DIRECTIONS
) -> FloatArray:
    """Configuration-specific S^5 directions at which the support function has kinks.

    A contact at offset ``q`` contributes nothing to ``h(d)`` when ``v = d_f + d_tau x q = 0``,
    i.e. for ``d = (-u x q, u)``. For a pair of contacts both vanish when ``u`` is along
    ``q_i - q_j``: that direction is the normal of a flat 5-D facet of ``W`` (torque about the
    line through the two contacts). Such V-shaped minima of ``h(d) - d.w`` are missed by any
    isotropic sample, so these directions are added to the fast-margin table and to the seeds
    of the exact depth search.

    Args:
        offsets: (n, 3) contact offsets ``(p_i - r) / L`` in the normalized space [-].
        null_count: Fibonacci samples of ``u`` per contact.

    Returns:
        (2 n (n - 1) / 2 + n null_count, 6) unit directions (coincident contacts skipped).
    """
    rows = []
    n = offsets.shape[0]
    first, second = np.triu_indices(n, k=1)
    axis = offsets[first] - offsets[second]
    length = np.linalg.norm(axis, axis=1)
    keep = length > 0.0
    torque = axis[keep] / length[keep, None]
    pair = np.concatenate([-np.cross(torque, offsets[first[keep]]), torque], axis=1)
    rows.extend([pair, -pair])
    u = fibonacci_sphere(null_count)
    for offset in offsets:
        rows.append(np.concatenate([-np.cross(u, offset), u], axis=1))
    stacked = np.concatenate(rows)
    return stacked / np.linalg.norm(stacked, axis=1, keepdims=True)


def unit_rows(directions: FloatArray | None, field: str, dim: int = 3) -> FloatArray:
    """Validate direction rows, drop zero-norm rows and normalize the rest.

    Args:
        directions: (m, dim) array-like or None.
        field: name used in the ConfigError.
        dim: row length.

    Returns:
        (m', dim) unit vectors, m' <= m (empty when None or all rows are zero).

    Raises:
        ConfigError: wrong shape or non-finite entry.
    """
    if directions is None:
        return np.zeros((0, dim))
    array = np.asarray(directions, dtype=np.float64)
    if array.size == 0:
        return np.zeros((0, dim))
    if array.ndim == 1 and array.shape[0] == dim:
        array = array[None, :]
    if array.ndim != 2 or array.shape[1] != dim:
        raise ConfigError(field, f"must have shape (m, {dim}), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ConfigError(field, "must be finite")
    return unit_row_groups(array, (array.shape[0],))[0]


def unit_row_groups(rows: FloatArray, sizes: Sequence[int]) -> list[FloatArray]:
    """:func:`unit_rows` of consecutive groups of rows that need no validation (finite,
    (m, dim), e.g. computed by the planner), normalized in one pass.

    Args:
        rows: (sum(sizes), dim) finite rows.
        sizes: rows per group, in order.

    Returns:
        per group, its (m', dim) unit rows (zero-norm rows dropped; views of one array
        where a group has none).
    """
    unit, keep = unit_rows_kept(rows)
    zero = np.flatnonzero(~keep)
    out = []
    first = 0
    for size in sizes:
        block = slice(first, first + size)
        if zero.size and np.any((zero >= first) & (zero < first + size)):
            out.append(unit[block][keep[block]])
        else:
            out.append(unit[block])
        first += size
    return out


def unit_rows_kept(rows: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Every row of ``rows`` (finite, (m, dim)) divided by its norm, and which rows have a
    non-zero norm (the others are left as they are): ``unit[keep]`` are the unit rows of
    :func:`unit_rows`.

    Returns:
        (m, dim) rows and (m,) keep.
    """
    norms = np.linalg.norm(rows, axis=1)
    keep = norms > 0.0
    unit: FloatArray = rows / np.where(keep, norms, 1.0)[:, None]
    return unit, keep

"""Exact distances between points, segments and an axis-aligned box.

The capsule clearances of :mod:`microgait.planning.collision` are these distances minus
the radii. Each distance is one compiled scalar kernel on 3-vectors
(:func:`point_segment_sq`, :func:`segment_segment_sq`, :func:`point_box_sq`,
:func:`segment_box_sq`, squared); the checker calls them from its own compiled loop over
samples and pairs, and the public functions (:func:`point_segment_distances`,
:func:`segment_distances`, :func:`point_box_distances`, :func:`segment_box_distance`)
take the usual (..., 3) arrays, broadcast them over the leading axes and loop over the
rows.
"""

from __future__ import annotations

import numba
import numpy as np

Vector = np.ndarray | tuple[float, float, float]
"""A 3-vector: an array row or a tuple of its components (inside the kernels)."""

_PARALLEL_SIN2 = 1e-14  # relative floor of a e - b^2 in segment_distances
_TINY = 1e-300  # floor of denominators that may vanish (their numerators then vanish too)

#: Compiled kernels: IEEE division (a coordinate that never moves gives 0/0 = NaN in the
#: box crossings, dropped as in the rule below), no Python exceptions.
_kernel = numba.njit(cache=True, nogil=True, error_model="numpy")


@_kernel
def _clip01(x: float) -> float:
    return min(max(x, 0.0), 1.0)


@_kernel
def point_segment_sq(x: np.ndarray, a: np.ndarray, d: Vector, dd: float) -> float:
    """Squared distance of the point ``x`` to the segment ``a + u d``, u in [0, 1];
    ``dd = d.d``."""
    w0, w1, w2 = x[0] - a[0], x[1] - a[1], x[2] - a[2]
    u = _clip01((w0 * d[0] + w1 * d[1] + w2 * d[2]) / max(dd, _TINY))  # dd == 0: w.d == 0
    r0, r1, r2 = w0 - u * d[0], w1 - u * d[1], w2 - u * d[2]
    return r0 * r0 + r1 * r1 + r2 * r2


@_kernel
def segment_segment_sq(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> float:
    """Squared distance of the segments [p0, p1] and [q0, q1] (see segment_distances)."""
    d1 = (p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2])
    d2 = (q1[0] - q0[0], q1[1] - q0[1], q1[2] - q0[2])
    r = (p0[0] - q0[0], p0[1] - q0[1], p0[2] - q0[2])
    a = d1[0] * d1[0] + d1[1] * d1[1] + d1[2] * d1[2]
    e = d2[0] * d2[0] + d2[1] * d2[1] + d2[2] * d2[2]
    b = d1[0] * d2[0] + d1[1] * d2[1] + d1[2] * d2[2]
    c = d1[0] * r[0] + d1[1] * r[1] + d1[2] * r[2]
    f = d2[0] * r[0] + d2[1] * r[1] + d2[2] * r[2]
    # For (near-)parallel segments (sin^2 of the angle below _PARALLEL_SIN2) the
    # stationary pair is arbitrary but still a pair of points on the segments, hence an
    # upper bound; the endpoint terms then give the minimum.
    denom = max(a * e - b * b, _PARALLEL_SIN2 * a * e + _TINY)
    s = _clip01((b * f - c * e) / denom)
    t = _clip01((a * f - b * c) / denom)
    w0 = r[0] + s * d1[0] - t * d2[0]
    w1 = r[1] + s * d1[1] - t * d2[1]
    w2 = r[2] + s * d1[2] - t * d2[2]
    best = w0 * w0 + w1 * w1 + w2 * w2
    best = min(best, point_segment_sq(p0, q0, d2, e))
    best = min(best, point_segment_sq(p1, q0, d2, e))
    best = min(best, point_segment_sq(q0, p0, d1, a))
    return min(best, point_segment_sq(q1, p0, d1, a))


@_kernel
def point_box_sq(x: Vector, half: np.ndarray) -> float:
    """Squared distance of the point ``x`` to the box of half extents ``half`` (centred at
    the origin, 0 inside)."""
    total = 0.0
    for i in range(3):
        outside = max(abs(x[i]) - half[i], 0.0)
        total += outside * outside
    return total


@_kernel
def _box_slope(p0: Vector, d: Vector, half: np.ndarray, u: float) -> float:
    """``g'(u) / 2`` of :func:`segment_box_sq`."""
    total = 0.0
    for i in range(3):
        x = p0[i] + u * d[i]
        total += (x - min(max(x, -half[i]), half[i])) * d[i]
    return total


@_kernel
def _box_knot(face: float, start: float, inv_d: float) -> float:
    """Where a coordinate from ``start`` at rate ``1 / inv_d`` crosses ``face``, in [0, 1];
    NaN (0/0: a coordinate that never moves) gives 0, as fmax/fmin drop it."""
    raw = (face - start) * inv_d
    return 0.0 if raw != raw else min(max(raw, 0.0), 1.0)


@_kernel
def segment_box_sq(p0: Vector, p1: np.ndarray, half: np.ndarray) -> float:
    """Squared distance of the segment [p0, p1] to the box (see segment_box_distance).
    Scalars and tuples only: no array is allocated per call."""
    d = (p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2])
    inv = (1.0 / d[0], 1.0 / d[1], 1.0 / d[2])
    knots = (
        0.0,
        1.0,
        _box_knot(half[0], p0[0], inv[0]),
        _box_knot(-half[0], p0[0], inv[0]),
        _box_knot(half[1], p0[1], inv[1]),
        _box_knot(-half[1], p0[1], inv[1]),
        _box_knot(half[2], p0[2], inv[2]),
        _box_knot(-half[2], p0[2], inv[2]),
    )
    # g' is continuous, non-decreasing and linear between consecutive knots: the
    # minimizer lies between the last knot with g' <= 0 and the first with g' > 0.
    lo, hi = 0.0, 1.0
    for knot in knots:
        if _box_slope(p0, d, half, knot) > 0.0:
            hi = min(hi, knot)
        else:
            lo = max(lo, knot)
    g_lo, g_hi = _box_slope(p0, d, half, lo), _box_slope(p0, d, half, hi)
    step = -g_lo / max(g_hi - g_lo, _TINY)
    u = min(max(lo + step * (hi - lo), lo), hi)
    return point_box_sq((p0[0] + u * d[0], p0[1] + u * d[1], p0[2] + u * d[2]), half)


@_kernel
def _rows_sq(kind: int, a: np.ndarray, b: np.ndarray, c: np.ndarray, e: np.ndarray) -> np.ndarray:
    """One squared distance per row of (k, 3) inputs: 0 point-segment (x, start, end), 1
    segment-segment, 2 point-box (x, half), 3 segment-box (p0, p1, half)."""
    out = np.empty(a.shape[0])
    for i in range(a.shape[0]):
        if kind == 0:
            d = c[i] - b[i]
            out[i] = point_segment_sq(a[i], b[i], d, d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        elif kind == 1:
            out[i] = segment_segment_sq(a[i], b[i], c[i], e[i])
        elif kind == 2:
            out[i] = point_box_sq(a[i], b[i])
        else:
            out[i] = segment_box_sq(a[i], b[i], c[i])
    return out


def _broadcast_distances(kind: int, *arrays: np.ndarray) -> np.ndarray:
    """Distances of broadcast (..., 3) inputs by the kernel ``kind`` of :func:`_rows_sq`."""
    arrays = tuple(np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in arrays)))
    if arrays[0].shape[-1:] != (3,):
        raise ValueError(
            f"points and half extents must have a last axis of length 3, got {arrays[0].shape}"
        )
    lead = arrays[0].shape[:-1]
    rows = [np.ascontiguousarray(a.reshape(-1, 3)) for a in arrays]
    rows += [rows[0]] * (4 - len(rows))
    return np.sqrt(_rows_sq(kind, *rows)).reshape(lead)


def point_segment_distances(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of points to segments, broadcast over leading axes.

    Args:
        x: (..., 3) points [m].
        a: (..., 3) segment starts [m].
        b: (..., 3) segment ends [m] (``b == a`` is a point).

    Returns:
        (...) distances [m].
    """
    return _broadcast_distances(0, x, a, b)


def segment_distances(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Exact minimum distance between segments [p0, p1] and [q0, q1], vectorized.

    With ``d1 = p1 - p0``, ``d2 = q1 - q0``, ``r = p0 - q0`` the squared distance
    ``|r + s d1 - t d2|^2`` is a convex quadratic on the unit square. Its minimum is
    either the unconstrained stationary point (both parameters interior, non-parallel
    segments)

    .. math:: s = (b f - c e) / (a e - b^2), \\quad t = (a f - b c) / (a e - b^2)

    (``a = d1.d1, b = d1.d2, c = d1.r, e = d2.d2, f = d2.r``) or lies on an edge of the
    square, i.e. is an endpoint-to-segment distance. The result is the minimum over the
    clamped stationary pair and the four endpoint-to-segment distances. Every candidate
    is a real pair of points, so parallel, collinear and zero-length segments need no
    special case.

    Args:
        p0: (..., 3) first segments' starts [m].
        p1: (..., 3) first segments' ends [m].
        q0: (..., 3) second segments' starts [m].
        q1: (..., 3) second segments' ends [m]. All four broadcast together.

    Returns:
        (...) minimum distances [m].
    """
    return _broadcast_distances(1, p0, p1, q0, q1)


def point_box_distances(x: np.ndarray, half_extents: np.ndarray) -> np.ndarray:
    """Distance of points to an axis-aligned box centred at the origin (0 inside).

    Args:
        x: (..., 3) points in box coordinates [m].
        half_extents: (3,) or (..., 3) half sizes of the box [m].

    Returns:
        (...) distances [m].
    """
    return _broadcast_distances(2, x, half_extents)


def segment_box_distance(p0: np.ndarray, p1: np.ndarray, half_extents: np.ndarray) -> np.ndarray:
    """Exact distance of segments to an axis-aligned box centred at the origin.

    Along the segment, ``g(u) = dist(p0 + u (p1 - p0), box)^2`` is convex and C^1, and
    piecewise quadratic: the pieces are separated by the (at most six) knots where a
    coordinate crosses a face plane ``+-h_i``. Its slope

    .. math:: g'(u) / 2 = \\sum_i (x_i(u) - \\mathrm{clip}(x_i(u), -h_i, h_i)) d_i

    is therefore non-decreasing and linear between consecutive knots. The minimizer
    lies between the last knot (0 and 1 included) where the slope is <= 0 and the first
    where it is > 0, at the zero of the linear slope there (clamped): no sorting and no
    iteration. The result is 0 when the segment meets the box.

    Args:
        p0: (..., 3) segment starts in box coordinates [m].
        p1: (..., 3) segment ends in box coordinates [m].
        half_extents: (3,) or (..., 3) half sizes of the box [m].

    Returns:
        (...) distances [m].
    """
    return _broadcast_distances(3, p0, p1, half_extents)

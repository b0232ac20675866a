"""Exact distances between points, segments and an axis-aligned box, vectorized.

The capsule clearances of :mod:`microgait.planning.collision` are these distances minus
the radii. The public functions take the usual (..., 3) arrays and broadcast over the
leading axes. The squared kernels (:func:`point_segment_sq`, :func:`segment_segment_sq`,
:func:`point_box_sq`, :func:`segment_box_sq`) take "component-first" arrays, (3, ...):
a dot product is then three contiguous multiply-adds, several times faster than a
reduction over a last axis of length 3; the checker calls them on its own
component-first chain points.
"""

from __future__ import annotations

import numpy as np

_PARALLEL_SIN2 = 1e-14  # relative floor of a e - b^2 in segment_distances
_TINY = 1e-300  # floor of denominators that may vanish (their numerators then vanish too)


def component_dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Dot products of component-first vectors (3, ...) -> (...)."""
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def _component_first(*arrays: np.ndarray) -> list[np.ndarray]:
    """Broadcast (..., 3) arrays together and move the component axis to the front."""
    arrays = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in arrays))
    if arrays[0].shape[-1:] != (3,):
        raise ValueError(f"points must have a last axis of length 3, got {arrays[0].shape}")
    return [np.moveaxis(a, -1, 0) for a in arrays]


def _unit_clip(x: np.ndarray) -> np.ndarray:
    return np.minimum(np.maximum(x, 0.0), 1.0)


def point_segment_sq(x: np.ndarray, a: np.ndarray, d: np.ndarray, dd: np.ndarray) -> np.ndarray:
    """Squared distance of points ``x`` to segments ``a + u d``, u in [0, 1]; dd = d.d."""
    w = x - a
    u = _unit_clip(component_dot(w, d) / np.maximum(dd, _TINY))  # dd == 0 implies w.d == 0
    r = w - u * d
    return component_dot(r, r)


def segment_segment_sq(
    p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray
) -> np.ndarray:
    """Squared segment distances, component-first inputs (see segment_distances)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, b = component_dot(d1, d1), component_dot(d2, d2), component_dot(d1, d2)
    c, f = component_dot(d1, r), component_dot(d2, r)
    # For (near-)parallel segments (sin^2 of the angle below _PARALLEL_SIN2) the
    # stationary pair is arbitrary but still a pair of points on the segments, hence an
    # upper bound; the endpoint terms then give the minimum.
    denom = np.maximum(a * e - b * b, _PARALLEL_SIN2 * a * e + _TINY)
    s = _unit_clip((b * f - c * e) / denom)
    t = _unit_clip((a * f - b * c) / denom)
    w = r + s * d1 - t * d2
    best = component_dot(w, w)
    for candidate in (
        point_segment_sq(p0, q0, d2, e),
        point_segment_sq(p1, q0, d2, e),
        point_segment_sq(q0, p0, d1, a),
        point_segment_sq(q1, p0, d1, a),
    ):
        best = np.minimum(best, candidate)
    return best


def point_box_sq(x: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Squared distance of points x (3, ...) to the box of half extents half (3, 1...)."""
    outside = np.maximum(np.abs(x) - half, 0.0)
    return component_dot(outside, outside)


def segment_box_sq(p0: np.ndarray, p1: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Squared segment-box distances, component-first (see segment_box_distance).

    ``p0``, ``p1``: (3, ...) of one shape; ``half``: (3, ...) broadcastable to it.
    """
    d = p1 - p0
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_d = 1.0 / d
        raw = np.concatenate([(half - p0) * inv_d, (-half - p0) * inv_d])  # (6, ...)
    # fmax/fmin drop the NaN of 0/0 (a coordinate that never moves): those knots are 0.
    crossings = np.fmin(np.fmax(raw, 0.0), 1.0)
    ends = np.zeros((2,) + crossings.shape[1:])
    ends[1] = 1.0
    knots = np.concatenate([ends, crossings])  # (8, ...), unsorted
    p0e, de, he = p0[:, None], d[:, None], half[:, None]  # (3, 1, ...)

    def slope(u: np.ndarray) -> np.ndarray:  # g'(u) / 2, u: (k, ...)
        x = p0e + u * de
        return component_dot(x - np.minimum(np.maximum(x, -he), he), de)

    # g' is continuous, non-decreasing and linear between consecutive knots: the
    # minimizer lies between the last knot with g' <= 0 and the first with g' > 0.
    rising = slope(knots) > 0.0
    lo = np.max(np.where(rising, 0.0, knots), axis=0)
    hi = np.min(np.where(rising, knots, 1.0), axis=0)
    g_lo, g_hi = slope(np.stack([lo, hi]))
    step = -g_lo / np.maximum(g_hi - g_lo, _TINY)
    u = np.minimum(np.maximum(lo + step * (hi - lo), lo), hi)
    return point_box_sq(p0 + u * d, half)


def _box_component_first(
    p0: np.ndarray, p1: np.ndarray | None, half_extents: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Component-first points (broadcast to a common shape) and small half extents."""
    p0 = np.asarray(p0, dtype=float)
    p1 = p0 if p1 is None else np.asarray(p1, dtype=float)
    half = np.asarray(half_extents, dtype=float)
    if p0.shape[-1:] != (3,) or p1.shape[-1:] != (3,) or half.shape[-1:] != (3,):
        raise ValueError("points and half extents must have a last axis of length 3")
    lead = np.broadcast_shapes(p0.shape[:-1], p1.shape[:-1], half.shape[:-1])
    p0t = np.moveaxis(np.broadcast_to(p0, lead + (3,)), -1, 0)
    p1t = np.moveaxis(np.broadcast_to(p1, lead + (3,)), -1, 0)
    half_t = np.moveaxis(half, -1, 0)
    half_t = half_t.reshape((3,) + (1,) * (len(lead) - half.ndim + 1) + half_t.shape[1:])
    return p0t, p1t, half_t


def point_segment_distances(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of points to segments, broadcast over leading axes.

    Args:
        x: (..., 3) points [m].
        a: (..., 3) segment starts [m].
        b: (..., 3) segment ends [m] (``b == a`` is a point).

    Returns:
        (...) distances [m].
    """
    x, a, b = _component_first(x, a, b)
    d = b - a
    return np.sqrt(point_segment_sq(x, a, d, component_dot(d, d)))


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
    return np.sqrt(segment_segment_sq(*_component_first(p0, p1, q0, q1)))


def point_box_distances(x: np.ndarray, half_extents: np.ndarray) -> np.ndarray:
    """Distance of points to an axis-aligned box centred at the origin (0 inside).

    Args:
        x: (..., 3) points in box coordinates [m].
        half_extents: (3,) or (..., 3) half sizes of the box [m].

    Returns:
        (...) distances [m].
    """
    x, _, half = _box_component_first(x, None, half_extents)
    return np.sqrt(point_box_sq(x, half))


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
    p0, p1, half = _box_component_first(p0, p1, half_extents)
    return np.sqrt(segment_box_sq(p0, p1, half))

"""The 1 kHz joint targets of a stride: cubic splines sampled at every step, in place.

A stride's targets ``q_des``, ``qd_des`` and ``qdd_des`` (n_steps, n_joints) are a
clamped cubic spline through the plan's joint samples (:func:`stride_targets`), and the
re-grasp rebase (:func:`~microgait.execution.feedback.rebase`) rewrites a stance limb's
columns from a re-solved spline blended in over a short window (:func:`write_blended`).
scipy's :class:`~scipy.interpolate.CubicSpline` fits the splines; one compiled kernel
(:func:`_sample`) evaluates the fitted piecewise polynomial and its first two
derivatives at the steps and writes them into the buffers in one pass, instead of
``spline(t)``, ``spline(t, 1)``, ``spline(t, 2)`` and the slice assignments
(docs/performance.md, round 5). The kernel evaluates each piece
as scipy's ``PPoly`` does (the interval search, then the power sum in ascending order),
so the targets are bitwise those of ``spline(t, nu)``
(tests/execution/test_joint_targets.py).
"""

from __future__ import annotations

import numba
import numpy as np
from scipy.interpolate import CubicSpline


@numba.njit(cache=True, nogil=True)
def _interval(x: np.ndarray, value: float, start: int) -> int:
    """The piece of breakpoints ``x`` holding ``value``: ``x[i] <= value < x[i + 1]``,
    the last piece at the right end, the end pieces beyond them (extrapolation), as
    scipy's ``PPoly`` finds it; the search starts at piece ``start`` (values ascend)."""
    n = x.shape[0]
    if value <= x[0]:
        return 0
    if value >= x[n - 1]:
        return n - 2
    i = start
    while i < n - 2 and value >= x[i + 1]:
        i += 1
    return i


@numba.njit(cache=True, nogil=True)
def _cubic(c: np.ndarray, i: int, j: int, s: float) -> tuple[float, float, float]:
    """Piece ``i``, column ``j`` of a cubic at local coordinate ``s``: the value and its
    first two derivatives, each summed as scipy's ``evaluate_poly1`` sums it (from the
    lowest power up, ``coefficient * s**k * prefactor``), so the results are its bits."""
    c0, c1, c2, c3 = c[0, i, j], c[1, i, j], c[2, i, j], c[3, i, j]
    z2 = s * s
    z3 = z2 * s
    value = (((0.0 + c3) + c2 * s) + c1 * z2) + c0 * z3
    rate = ((0.0 + c2) + (c1 * s) * 2.0) + (c0 * z2) * 3.0
    accel = (0.0 + c1 * 2.0) + (c0 * s) * 6.0
    return value, rate, accel


@numba.njit(cache=True, nogil=True)
def _sample(
    x: np.ndarray,
    c: np.ndarray,
    first_step: int,
    dt: float,
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    row0: int,
    n_rows: int,
    col0: int,
    w: np.ndarray,
    wd: np.ndarray,
    wdd: np.ndarray,
    blend: bool,
) -> None:
    """Rows ``row0 .. row0 + n_rows`` and columns ``col0 ..`` of ``q``, ``qd``, ``qdd``:
    the spline (breakpoints ``x``, coefficients ``c`` (4, pieces, columns)) and its first
    two derivatives at ``t = (first_step + i) dt``. With ``blend``, the offset of the
    first row's old value from the spline's is added with weights ``w``, ``wd``,
    ``wdd`` (per row; 1 to 0, the re-solved targets blending in)."""
    n_cols = c.shape[2]
    offset = np.zeros(n_cols)
    if blend:
        i0 = _interval(x, first_step * dt, 0)
        s0 = first_step * dt - x[i0]
        for j in range(n_cols):
            offset[j] = q[row0, col0 + j] - _cubic(c, i0, j, s0)[0]
    piece = 0
    for r in range(n_rows):
        t = (first_step + r) * dt
        piece = _interval(x, t, piece)
        s = t - x[piece]
        for j in range(n_cols):
            v0, v1, v2 = _cubic(c, piece, j, s)
            if blend:
                v0 = v0 + w[r] * offset[j]
                v1 = v1 + wd[r] * offset[j]
                v2 = v2 + wdd[r] * offset[j]
            q[row0 + r, col0 + j] = v0
            qd[row0 + r, col0 + j] = v1
            qdd[row0 + r, col0 + j] = v2


_NO_WEIGHTS = np.zeros(0)


def _coefficients(spline: CubicSpline) -> tuple[np.ndarray, np.ndarray]:
    c = np.ascontiguousarray(spline.c, dtype=float)
    if c.shape[0] != 4:
        raise ValueError(f"a cubic has 4 coefficients per piece, not {c.shape[0]}")
    return np.ascontiguousarray(spline.x, dtype=float), c.reshape(c.shape[0], c.shape[1], -1)


def stride_targets(
    times: np.ndarray, q: np.ndarray, n_steps: int, dt: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The clamped cubic spline through the joint samples ``q`` (len(times), n_joints) at
    ``times`` [s], and its first two derivatives, at steps ``0 .. n_steps - 1`` of ``dt``."""
    spline = CubicSpline(times, q, axis=0, bc_type="clamped")
    x, c = _coefficients(spline)
    q, qd, qdd = (np.empty((n_steps, c.shape[2])) for _ in range(3))
    _sample(x, c, 0, dt, q, qd, qdd, 0, n_steps, 0, _NO_WEIGHTS, _NO_WEIGHTS, _NO_WEIGHTS, False)
    return q, qd, qdd


def write_blended(
    spline: CubicSpline,
    first_step: int,
    dt: float,
    targets: tuple[np.ndarray, np.ndarray, np.ndarray],
    n_rows: int,
    cols: slice,
    weights: tuple[np.ndarray, np.ndarray, np.ndarray],
    spline_cols: slice | None = None,
) -> None:
    """Rewrite rows ``first_step .. first_step + n_rows`` of ``targets`` (q, qd, qdd), in
    columns ``cols``, with ``spline`` (its columns ``spline_cols``, default all, in
    absolute time) plus the first row's old offset from it, faded by ``weights`` (w,
    dw/dt, d2w/dt2 per row)."""
    x, c = _coefficients(spline)
    if spline_cols is not None:
        c = np.ascontiguousarray(c[:, :, spline_cols])
    if c.shape[2] != cols.stop - cols.start:
        raise ValueError(f"spline of {c.shape[2]} columns for columns {cols}")
    q, qd, qdd = targets
    w, wd, wdd = (np.ascontiguousarray(a[:n_rows], dtype=float) for a in weights)
    _sample(x, c, first_step, dt, q, qd, qdd, first_step, n_rows, cols.start, w, wd, wdd, True)

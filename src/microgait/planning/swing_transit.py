"""The σ3 pure-transit curve of a swing, its u-derivatives, arc length and peak rate.

In its path parameter ``u ∈ [0, 1]``:

.. math::

    R(u) = \\mathrm{slerp}(R_s, R_t, u) = R_s \\exp(u [v]_\\times), \\quad
    v = \\log(R_s^\\top R_t)

    p(u) = p_s + u (p_t - p_s) + R(u)\\, o(u), \\quad
    o(u) = (0, 0, c + 4 h u (1 - u))

the straight line ``T_naive`` composed with the reference transform ``T_ref`` that
interpolates the current to the target contact pose with the clearance offset (plus a
lift ``h``, zero at both ends) along its own z-axis. It starts exactly at the retreat end
and ends exactly at the approach start.

``c`` is the clearance, ``h`` the lift; ``p_s``, ``R_s`` and ``p_t``, ``R_t`` are the
current and target grasp poses.
"""

from __future__ import annotations

import copy
import math
from functools import lru_cache

import numba
import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize_scalar

from microgait.kinematics.rotation import axis_rotation_compiled, relative_rotvec
from microgait.planning.swing_stages import quintic_rest_to_rest

FloatArray = NDArray[np.float64]

LIFT_PROFILE_PEAK = 4.0
"""The lift is h · 4u(1 − u): its peak, at u = 1/2, is exactly h [-]."""

_TRANSIT_QUADRATURE_PANELS = 16
"""Panels of the composite Gauss–Legendre rule for the transit arc length."""
_TRANSIT_QUADRATURE_NODES = 5
"""Gauss–Legendre nodes per panel (exact for degree-9 polynomials)."""
_PEAK_SEARCH_SAMPLES = 257
"""Grid of τ on which the transit's fastest instant is bracketed before refinement."""
_PEAK_SEARCH_XATOL = 1e-10
"""Absolute τ tolerance of the bounded refinement of the transit peak speed [-]."""


_LENGTH_CACHE_SIZE = 512
"""Transit lengths kept by :meth:`TransitCurve.length_m` (cleared when full)."""
_LENGTHS: dict[tuple[object, ...], float] = {}


@lru_cache(maxsize=1)
def _transit_quadrature() -> tuple[FloatArray, FloatArray]:
    """Nodes in u and weights of the composite Gauss–Legendre rule on [0, 1] (constants,
    computed once)."""
    nodes, weights = np.polynomial.legendre.leggauss(_TRANSIT_QUADRATURE_NODES)
    width = 1.0 / _TRANSIT_QUADRATURE_PANELS
    left = np.arange(_TRANSIT_QUADRATURE_PANELS) * width
    u = (left[:, None] + 0.5 * width * (nodes[None, :] + 1.0)).ravel()
    w = np.tile(0.5 * width * weights, _TRANSIT_QUADRATURE_PANELS)
    u.setflags(write=False)
    w.setflags(write=False)
    return u, w


class TransitCurve:
    """The σ3 curve ``p(u)``, ``R(u)`` and its u-derivatives (see the module docstring)."""

    def __init__(
        self,
        p_start: FloatArray,
        R_start: FloatArray,
        p_target: FloatArray,
        R_target: FloatArray,
        clearance_m: float,
        lift_m: float,
    ) -> None:
        self.p_start = p_start
        self.R_start = R_start
        self.delta = np.array(p_target - p_start, dtype=np.float64)
        self.clearance_m = clearance_m
        self.lift_m = lift_m
        # the slerp R(u) = R_s exp(u [v]x), evaluated by Rodrigues' formula
        self.rotvec_body = relative_rotvec(R_start, R_target)
        self.rotvec_world = R_start @ self.rotvec_body
        #: the curve as :func:`transit_state` takes it (writable contiguous copies: one
        #: compiled signature whatever the flags of the arrays passed in)
        self.kernel_args = (
            np.array(p_start, dtype=np.float64),
            np.array(R_start, dtype=np.float64),
            self.delta,
            self.rotvec_body,
            float(clearance_m),
            float(lift_m),
        )

    def with_lift(self, lift_m: float) -> TransitCurve:
        """The same curve with another lift ``h`` (the slerp axis is not found again)."""
        curve = copy.copy(self)
        curve.lift_m = lift_m
        curve.kernel_args = (*self.kernel_args[:5], float(lift_m))
        return curve

    def evaluate(self, u: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Curve at path parameters ``u`` (n,).

        .. math::

            p' = \\Delta + R (v \\times o + o'), \\quad
            p'' = R \\left(v \\times (v \\times o) + 2 v \\times o' + o''\\right)

        Returns:
            positions (n, 3) [m], rotations (n, 3, 3), dp/du (n, 3) [m] and
            d²p/du² (n, 3) [m].
        """
        u = np.ascontiguousarray(u, dtype=np.float64)
        n = u.shape[0]
        out = (np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3)))
        _transit_states(self.kernel_args, u, out)
        return out

    def dp_du(self, u: FloatArray) -> FloatArray:
        """dp/du (n, 3) [m] at path parameters ``u`` (n,), as in :meth:`evaluate` but
        rotating vectors by Rodrigues' formula instead of building rotation matrices:
        the length and peak-rate searches call it dozens of times per swing."""
        v = self.rotvec_body
        lift = LIFT_PROFILE_PEAK * self.lift_m
        oz = self.clearance_m + lift * u * (1.0 - u)
        # body-frame v x o + o' with o = (0, 0, oz), o' = (0, 0, doz/du)
        w = np.empty((u.shape[0], 3))
        w[:, 0] = v[1] * oz
        w[:, 1] = -v[0] * oz
        w[:, 2] = lift * (1.0 - 2.0 * u)
        angle = float(np.linalg.norm(v))
        if angle > 0.0:
            k = v / angle
            theta = u * angle
            c, s_ = np.cos(theta), np.sin(theta)
            k_dot_w = w @ k
            k_cross_w = np.empty_like(w)
            k_cross_w[:, 0] = k[1] * w[:, 2] - k[2] * w[:, 1]
            k_cross_w[:, 1] = k[2] * w[:, 0] - k[0] * w[:, 2]
            k_cross_w[:, 2] = k[0] * w[:, 1] - k[1] * w[:, 0]
            w = w * c[:, None] + k_cross_w * s_[:, None] + np.outer(k_dot_w * (1.0 - c), k)
        return self.delta + w @ self.R_start.T

    def length_m(self) -> float:
        """Arc length ``∫₀¹ |p'(u)| du`` by composite Gauss–Legendre quadrature [m].

        A swing's transit is measured several times while it is planned (its path length
        to size the durations, then each plan of the swing): the lengths of recent curves
        are kept, keyed by every input of :meth:`dp_du`, so a repeat returns the same float.
        """
        R = np.asarray(self.R_start)
        key = (
            self.delta.tobytes(),
            R.dtype.str,
            R.tobytes(),
            self.rotvec_body.tobytes(),
            self.clearance_m,
            self.lift_m,
        )
        length = _LENGTHS.get(key)
        if length is None:
            u, w = _transit_quadrature()
            length = float(w @ np.linalg.norm(self.dp_du(u), axis=1))
            if len(_LENGTHS) >= _LENGTH_CACHE_SIZE:
                _LENGTHS.clear()
            _LENGTHS[key] = length
        return length

    def peak_rate(self) -> float:
        """``max_τ |p'(u(τ))| du/dτ`` [m]: the peak speed times the transit duration."""

        def rate(tau: FloatArray) -> FloatArray:
            u, du, _ = quintic_rest_to_rest(tau)
            return np.linalg.norm(self.dp_du(u), axis=1) * du

        grid = np.linspace(0.0, 1.0, _PEAK_SEARCH_SAMPLES)
        values = rate(grid)
        best = int(np.argmax(values))
        lower = grid[max(best - 1, 0)]
        upper = grid[min(best + 1, grid.size - 1)]
        refined = minimize_scalar(
            lambda tau: -float(rate(np.array([tau]))[0]),
            bounds=(lower, upper),
            method="bounded",
            options={"xatol": _PEAK_SEARCH_XATOL},
        )
        return max(float(values[best]), -float(refined.fun))


@numba.njit(cache=True, nogil=True)
def transit_state(
    curve: tuple[FloatArray, FloatArray, FloatArray, FloatArray, float, float],
    u: float,
    row: int,
    out: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
) -> None:
    """:meth:`TransitCurve.evaluate` at one ``u``, written into ``row`` of its four
    outputs (compiled: the swing sampling calls it for every transit sample).

    ``R(u) = R_s exp(u [v]x)`` by Rodrigues' formula (:func:`axis_rotation`); with
    ``o = (0, 0, o_z)`` the body vectors are ``v x o + o' = (v_y o_z, -v_x o_z, o_z')`` and
    ``v x (v x o) + 2 v x o' + o''`` written out the same way.
    """
    p_start, R_start, delta, v, clearance, lift = curve
    positions, rotations, dp_du, d2p_du2 = out
    angle = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    E = axis_rotation_compiled(v / angle, u * angle) if angle > 0.0 else np.eye(3)
    bump = LIFT_PROFILE_PEAK * lift
    oz = clearance + bump * u * (1.0 - u)
    doz = bump * (1.0 - 2.0 * u)
    d2oz = -2.0 * bump
    first = (v[1] * oz, -(v[0] * oz), doz)
    second = (
        v[2] * (v[0] * oz) + 2.0 * (v[1] * doz),
        v[2] * (v[1] * oz) + 2.0 * -(v[0] * doz),
        (v[0] * -(v[0] * oz) - v[1] * (v[1] * oz)) + d2oz,
    )
    for i in range(3):
        for j in range(3):
            rotations[row, i, j] = (
                R_start[i, 0] * E[0, j] + R_start[i, 1] * E[1, j] + R_start[i, 2] * E[2, j]
            )
    for i in range(3):
        R0, R1, R2 = rotations[row, i, 0], rotations[row, i, 1], rotations[row, i, 2]
        positions[row, i] = p_start[i] + u * delta[i] + R2 * oz
        dp_du[row, i] = delta[i] + (R0 * first[0] + R1 * first[1] + R2 * first[2])
        d2p_du2[row, i] = R0 * second[0] + R1 * second[1] + R2 * second[2]


@numba.njit(cache=True, nogil=True)
def _transit_states(
    curve: tuple[FloatArray, FloatArray, FloatArray, FloatArray, float, float],
    u: FloatArray,
    out: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
) -> None:
    for row in range(u.shape[0]):
        transit_state(curve, u[row], row, out)

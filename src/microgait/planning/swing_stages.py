"""The five swing stages: their indices, and the quintic rest-to-rest law each follows.

σ1 release, σ2 normal retreat, σ3 pure transit, σ4 normal approach, σ5 grasp (the
table of :mod:`microgait.planning.swing`). Every moving stage is a quintic in its own
normalized time ``τ``, so velocity and acceleration vanish at every stage joint; its
peak rate :data:`QUINTIC_PEAK_RATE` sizes the swing's duration. :func:`as_length` checks
the lengths and durations that size a swing (one-line ConfigErrors naming the field).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from microgait.errors import ConfigError

FloatArray = NDArray[np.float64]

N_STAGES = 5
"""σ1 release, σ2 retreat, σ3 transit, σ4 approach, σ5 grasp."""
RELEASE, RETREAT, TRANSIT, APPROACH, GRASP = 1, 2, 3, 4, 5
"""Stage indices as in the paper (1-based)."""

QUINTIC_PEAK_RATE = 15.0 / 8.0
"""Peak of du/dτ = 30 τ² (1 − τ)² of the quintic rest-to-rest, at τ = 1/2 [-]."""


def as_length(value: float, name: str, *, positive: bool) -> float:
    """``value`` as a float, finite and > 0 (``positive``) or >= 0 [m or s].

    Raises:
        ConfigError: naming ``name``.
    """
    number = float(value)
    ok = number > 0.0 if positive else number >= 0.0
    if not (np.isfinite(number) and ok):
        raise ConfigError(name, f"must be finite and {'>' if positive else '>='} 0, got {number}")
    return number


def quintic_rest_to_rest(tau: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Quintic blend ``u = 10τ³ − 15τ⁴ + 6τ⁵`` and its derivatives in ``τ``.

    Args:
        tau: (n,) normalized times in [0, 1] [-].

    Returns:
        u (n,), du/dτ (n,) and d²u/dτ² (n,) [-]; ``u(0) = 0``, ``u(1) = 1`` exactly, both
        derivatives zero at both ends.
    """
    tau = np.asarray(tau, dtype=np.float64)
    u, du, d2u = _quintic_many(np.ascontiguousarray(tau).ravel())
    return u.reshape(tau.shape), du.reshape(tau.shape), d2u.reshape(tau.shape)


@numba.njit(cache=True, nogil=True)
def quintic_point(tau: float) -> tuple[float, float, float]:
    """:func:`quintic_rest_to_rest` at one ``τ`` (compiled; the sampling kernels call it)."""
    # u is monotone on [0, 1]; the clip only removes rounding past 1 next to τ = 1.
    u = min(max(tau**3.0 * (10.0 + tau * (-15.0 + 6.0 * tau)), 0.0), 1.0)
    rest = 1.0 - tau
    du = 30.0 * (tau * tau) * (rest * rest)
    d2u = 60.0 * tau * rest * (1.0 - 2.0 * tau)
    return u, du, d2u


@numba.njit(cache=True, nogil=True)
def _quintic_many(tau: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    n = tau.shape[0]
    u, du, d2u = np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        u[i], du[i], d2u[i] = quintic_point(tau[i])
    return u, du, d2u

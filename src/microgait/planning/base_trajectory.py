"""Base frame trajectory of one stride: a C² rest-to-rest 6D motion.

Paper, "Base Frame Trajectory Planning": "the base's 6D trajectory is generated via a
polynomial blended trapezoidal velocity profile to ensure C² continuity to regulate
momentum variations."

One scalar path parameter ``s(t) ∈ [0, 1]`` drives both the position (a straight line)
and the orientation (slerp), so the base translates and rotates in lockstep and its
linear and angular momentum change only during the two blends:

.. math::

    p(t) = (1 - s)\\,p_0 + s\\,p_1, \\qquad R(t) = \\mathrm{slerp}(R_0, R_1, s)

    \\omega = \\dot s\\,\\theta\\,\\hat a, \\qquad \\dot\\omega = \\ddot s\\,\\theta\\,\\hat a

with ``θ â`` the rotation vector of ``R_1 R_0ᵀ`` in the world frame.

Profile (``T`` duration, ``T_b = β T`` blend duration, ``x = t / T_b``, ``v_c`` cruise
rate of ``s``), accelerating blend:

.. math::

    \\dot s = v_c (3x^2 - 2x^3), \\quad
    \\ddot s = \\frac{6 v_c}{T_b} x (1 - x), \\quad
    s = v_c T_b \\left(x^3 - \\tfrac{1}{2} x^4\\right)

then a cruise at ``ṡ = v_c`` and the mirror image ``s(t) = 1 - s(T - t)`` to decelerate.
The cubic smoothstep speed makes ``s̈`` continuous and zero at both blend ends (C²
position; the jerk is bounded but steps at the blend ends). Each blend covers
``v_c T_b / 2``, so ``s(T) = v_c (T - T_b) = 1`` gives ``v_c = 1 / ((1 - β) T)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from microgait.errors import ConfigError
from microgait.kinematics.rotation import relative_rotvec
from microgait.planning._validation import as_position, as_rotation, as_times

FloatArray = NDArray[np.float64]

MAX_BLEND_FRACTION = 0.5
"""Largest blend fraction β: the two blends fill the whole stride, no cruise [-]."""

SMOOTHSTEP_PEAK_SLOPE = 1.5
"""Peak of d/dx (3x² − 2x³) = 6x(1 − x) on [0, 1], at x = 1/2 [-]: s̈_max = 1.5 v_c / T_b."""


def _check_blend_fraction(blend_fraction: float) -> float:
    value = float(blend_fraction)
    if not 0.0 < value <= MAX_BLEND_FRACTION:
        raise ConfigError("blend_fraction", f"must be in (0, {MAX_BLEND_FRACTION}], got {value}")
    return value


@dataclass(frozen=True)
class TrapezoidProfile:
    """Normalized rest-to-rest path parameter ``s(t)``: smoothstep blends around a cruise.

    ``s(0) = 0``, ``s(T) = 1``; ``ṡ`` and ``s̈`` vanish at both ends. Times outside
    ``[0, T]`` are clipped (rest before and after).

    Args:
        duration_s: ``T``, total duration [s], > 0.
        blend_fraction: ``β = T_b / T``, duration share of each blend, ``0 < β ≤ 0.5`` [-].

    Raises:
        ConfigError: non-positive or non-finite duration, blend fraction out of range.
    """

    duration_s: float
    blend_fraction: float

    def __post_init__(self) -> None:
        duration = float(self.duration_s)
        if not (np.isfinite(duration) and duration > 0.0):
            raise ConfigError("duration_s", f"must be finite and > 0, got {duration}")
        object.__setattr__(self, "duration_s", duration)
        object.__setattr__(self, "blend_fraction", _check_blend_fraction(self.blend_fraction))

    @property
    def blend_duration_s(self) -> float:
        """``T_b = β T``, duration of each blend [s]."""
        return self.blend_fraction * self.duration_s

    @property
    def peak_sdot(self) -> float:
        """Cruise rate ``v_c = 1 / ((1 − β) T)`` of ``s``, its maximum [1/s]."""
        return 1.0 / ((1.0 - self.blend_fraction) * self.duration_s)

    @property
    def peak_sddot(self) -> float:
        """Largest ``|s̈| = 1.5 v_c / T_b``, at the middle of each blend [1/s²]."""
        return SMOOTHSTEP_PEAK_SLOPE * self.peak_sdot / self.blend_duration_s

    @staticmethod
    def duration_for(distance_m: float, max_speed_m_s: float, blend_fraction: float) -> float:
        """Shortest duration whose cruise speed ``v_c · distance`` stays ≤ ``max_speed_m_s``.

        .. math:: T = \\frac{D}{v_{max} (1 - \\beta)}

        Args:
            distance_m: ``D``, length of the straight path [m], ≥ 0.
            max_speed_m_s: ``v_max``, speed cap [m/s], > 0.
            blend_fraction: ``β``, as in the constructor [-].

        Returns:
            ``T`` [s]; 0.0 for a zero distance (the caller picks a duration from other limits).

        Raises:
            ConfigError: negative distance, non-positive speed, blend fraction out of range.
        """
        distance = float(distance_m)
        speed = float(max_speed_m_s)
        if not (np.isfinite(distance) and distance >= 0.0):
            raise ConfigError("distance_m", f"must be finite and >= 0, got {distance}")
        if not (np.isfinite(speed) and speed > 0.0):
            raise ConfigError("max_speed_m_s", f"must be finite and > 0, got {speed}")
        beta = _check_blend_fraction(blend_fraction)
        return distance / (speed * (1.0 - beta))

    def evaluate(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``s``, ``ṡ`` and ``s̈`` at once.

        Args:
            t: scalar or (n,) times [s]; clipped to ``[0, T]``.

        Returns:
            s (n,) [-], ṡ (n,) [1/s], s̈ (n,) [1/s²].
        """
        return _profile_many(as_times(t), self.duration_s, self.blend_duration_s, self.peak_sdot)

    def s(self, t: ArrayLike) -> FloatArray:
        """Path parameter (n,) in [0, 1] at times ``t`` (n,) [s]."""
        return self.evaluate(t)[0]

    def sdot(self, t: ArrayLike) -> FloatArray:
        """Rate ``ṡ`` (n,) [1/s] at times ``t`` (n,) [s]."""
        return self.evaluate(t)[1]

    def sddot(self, t: ArrayLike) -> FloatArray:
        """Second derivative ``s̈`` (n,) [1/s²] at times ``t`` (n,) [s]."""
        return self.evaluate(t)[2]


@dataclass(frozen=True, eq=False)
class BaseSamples:
    """Base frame states at n times, all in the world frame.

    Attributes:
        positions: (n, 3) base origin [m].
        rotations: (n, 3, 3) base-to-world rotation matrices.
        linear_velocity: (n, 3) [m/s].
        angular_velocity: (n, 3) world-frame angular velocity [rad/s].
        linear_acceleration: (n, 3) [m/s²].
        angular_acceleration: (n, 3) world-frame angular acceleration [rad/s²].
    """

    positions: FloatArray
    rotations: FloatArray
    linear_velocity: FloatArray
    angular_velocity: FloatArray
    linear_acceleration: FloatArray
    angular_acceleration: FloatArray


@dataclass(frozen=True, eq=False)
class BaseTrajectory:
    """Rest-to-rest base motion of one stride from ``(p0, R0)`` to ``(p1, R1)``.

    Args:
        p0: (3,) start position of the base origin in the world [m].
        R0: (3, 3) start base-to-world rotation.
        p1: (3,) target position [m].
        R1: (3, 3) target rotation.
        duration_s: stride duration ``T`` [s], > 0.
        blend_fraction: ``β`` of the :class:`TrapezoidProfile` [-].

    Raises:
        ConfigError: bad shapes, non-finite values, improper rotations, bad timing.
    """

    p0: FloatArray
    R0: FloatArray
    p1: FloatArray
    R1: FloatArray
    duration_s: float
    blend_fraction: float
    profile: TrapezoidProfile = field(init=False, repr=False)
    _rotvec_body: FloatArray = field(init=False, repr=False)
    _rotvec_world: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        p0 = as_position(self.p0, "p0")
        p1 = as_position(self.p1, "p1")
        R0 = as_rotation(self.R0, "R0")
        R1 = as_rotation(self.R1, "R1")
        profile = TrapezoidProfile(self.duration_s, self.blend_fraction)
        # Slerp is R0 exp(s [v]x) with v = log(R0^T R1) (body frame); in the world frame the
        # axis is R0 v, constant along the path.
        rotvec_body = relative_rotvec(R0, R1)
        rotvec_world = R0 @ rotvec_body
        rotvec_world.setflags(write=False)
        for name, value in (("p0", p0), ("p1", p1), ("R0", R0), ("R1", R1)):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "duration_s", profile.duration_s)
        object.__setattr__(self, "blend_fraction", profile.blend_fraction)
        object.__setattr__(self, "profile", profile)
        object.__setattr__(self, "_rotvec_body", rotvec_body)
        object.__setattr__(self, "_rotvec_world", rotvec_world)

    @property
    def distance_m(self) -> float:
        """Straight-line travel ``|p1 − p0|`` [m]."""
        return float(np.linalg.norm(self.p1 - self.p0))

    @property
    def rotvec_world(self) -> FloatArray:
        """(3,) ``θ â``, rotation vector of ``R1 R0ᵀ`` in the world frame [rad]: ``ω = ṡ θ â``."""
        return self._rotvec_world

    @property
    def rotation_angle_rad(self) -> float:
        """Angle ``θ`` of the rotation from ``R0`` to ``R1`` [rad]."""
        return float(np.linalg.norm(self._rotvec_world))

    @property
    def peak_speed_m_s(self) -> float:
        """Cruise (largest) linear speed ``v_c |p1 − p0|`` [m/s]."""
        return self.profile.peak_sdot * self.distance_m

    @property
    def peak_angular_speed_rad_s(self) -> float:
        """Cruise (largest) angular speed ``v_c θ`` [rad/s]."""
        return self.profile.peak_sdot * self.rotation_angle_rad

    def sample(self, t: ArrayLike) -> BaseSamples:
        """Base states at times ``t``.

        Args:
            t: scalar or (n,) times from the stride start [s]; clipped to ``[0, T]`` (the
                start pose before, the end pose after, both at rest).

        Returns:
            :class:`BaseSamples` with a leading axis of n samples. The end samples
            (``s = 0`` and ``s = 1``) return ``p0, R0`` and ``p1, R1`` exactly.
        """
        profile = self.profile
        positions, rotations, velocity, omega, acceleration, alpha = _base_states(
            as_times(t),
            profile.duration_s,
            profile.blend_duration_s,
            profile.peak_sdot,
            self.p0,
            self.p1,
            self.R0,
            self.R1,
            self._rotvec_body,
            self._rotvec_world,
        )
        return BaseSamples(
            positions=positions,
            rotations=rotations,
            linear_velocity=velocity,
            angular_velocity=omega,
            linear_acceleration=acceleration,
            angular_acceleration=alpha,
        )


@numba.njit(cache=True, nogil=True)
def _profile_point(time: float, duration: float, blend: float, rate: float) -> tuple:
    """``s``, ``ṡ``, ``s̈`` of the trapezoid profile at one time (clipped to ``[0, T]``);
    the second half mirrors the first about ``T / 2``."""
    t = min(max(time, 0.0), duration)
    mirrored = t > 0.5 * duration
    tau = duration - t if mirrored else t  # time from the nearer end, in [0, T/2]
    if tau < blend:
        x = min(tau / blend, 1.0)
        s_near = rate * blend * x**3 * (1.0 - 0.5 * x)
        sdot = rate * x * x * (3.0 - 2.0 * x)
        sddot = 6.0 * rate / blend * x * (1.0 - x)
    else:
        s_near = rate * (0.5 * blend + (tau - blend))
        sdot = rate
        sddot = 0.0
    if mirrored:
        return 1.0 - s_near, sdot, -sddot
    return s_near, sdot, sddot


@numba.njit(cache=True, nogil=True)
def _profile_many(times: FloatArray, duration: float, blend: float, rate: float) -> tuple:
    n = times.shape[0]
    s, sdot, sddot = np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        s[i], sdot[i], sddot[i] = _profile_point(times[i], duration, blend, rate)
    return s, sdot, sddot


@numba.njit(cache=True, nogil=True)
def _base_states(
    times: FloatArray,
    duration: float,
    blend: float,
    rate: float,
    p0: FloatArray,
    p1: FloatArray,
    R0: FloatArray,
    R1: FloatArray,
    rotvec_body: FloatArray,
    rotvec_world: FloatArray,
) -> tuple:
    """Every :class:`BaseSamples` array at ``times`` in one pass: the line, the slerp
    ``R0 exp(s [v]x)`` by Rodrigues (exactly ``R0`` / ``R1`` at ``s = 0`` / ``1``) and the
    rates ``ṡ``, ``s̈`` times the displacement and the world rotation vector."""
    n = times.shape[0]
    positions = np.empty((n, 3))
    rotations = np.empty((n, 3, 3))
    velocity, omega = np.empty((n, 3)), np.empty((n, 3))
    acceleration, alpha = np.empty((n, 3)), np.empty((n, 3))
    angle = math.sqrt(rotvec_body[0] ** 2 + rotvec_body[1] ** 2 + rotvec_body[2] ** 2)
    k = rotvec_body / angle if angle > 0.0 else np.zeros(3)
    E = np.empty((3, 3))
    for i in range(n):
        s, sdot, sddot = _profile_point(times[i], duration, blend, rate)
        for a in range(3):
            delta = p1[a] - p0[a]
            positions[i, a] = (1.0 - s) * p0[a] + s * p1[a]
            velocity[i, a] = sdot * delta
            acceleration[i, a] = sddot * delta
            omega[i, a] = sdot * rotvec_world[a]
            alpha[i, a] = sddot * rotvec_world[a]
        if s <= 0.0:
            rotations[i] = R0
            continue
        if s >= 1.0:
            rotations[i] = R1
            continue
        c, sn = math.cos(s * angle), math.sin(s * angle)
        x, y, z = k[0], k[1], k[2]
        E[0, 0], E[0, 1], E[0, 2] = (
            c + (1.0 - c) * (x * x),
            -sn * z + (1.0 - c) * (x * y),
            sn * y + (1.0 - c) * (x * z),
        )
        E[1, 0], E[1, 1], E[1, 2] = (
            sn * z + (1.0 - c) * (y * x),
            c + (1.0 - c) * (y * y),
            -sn * x + (1.0 - c) * (y * z),
        )
        E[2, 0], E[2, 1], E[2, 2] = (
            -sn * y + (1.0 - c) * (z * x),
            sn * x + (1.0 - c) * (z * y),
            c + (1.0 - c) * (z * z),
        )
        for a in range(3):
            for b in range(3):
                rotations[i, a, b] = R0[a, 0] * E[0, b] + R0[a, 1] * E[1, b] + R0[a, 2] * E[2, b]
    return positions, rotations, velocity, omega, acceleration, alpha

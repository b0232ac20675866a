"""End-effector swing trajectory of one limb: the five stages of Table "Swing Stages".

===========  ================  ==============================================================
stage        name              end-effector motion
===========  ================  ==============================================================
σ1           release           holds the start pose ``(p_s, R_s)`` while the gripper opens
σ2           normal retreat    ``p_s → p_s + c z_s`` along the current normal, ``R = R_s``
σ3           pure transit      ``T(t) = T_naive(t) T_ref(t)`` (below)
σ4           normal approach   ``p_t + c z_t → p_t − δ z_t`` along ``−z_t``, ``R = R_t``
σ5           grasp             holds the final pose ``(p_t − δ z_t, R_t)`` while it closes
===========  ================  ==============================================================

``z_s``, ``z_t`` are the z-axes (contact normals, rail → robot) of the current and target
grasp frames, ``c`` the clearance and ``δ`` the approach preload (the approach ends ``δ``
into the rail). The transit, in its path parameter ``u ∈ [0, 1]``:

.. math::

    R(u) = \\mathrm{slerp}(R_s, R_t, u) = R_s \\exp(u [v]_\\times), \\quad
    v = \\log(R_s^\\top R_t)

    p(u) = p_s + u (p_t - p_s) + R(u)\\, o(u), \\quad
    o(u) = (0, 0, c + 4 h u (1 - u))

the straight line ``T_naive`` composed with the reference transform ``T_ref`` that
interpolates the current to the target contact pose with the clearance offset (plus a
lift ``h``, zero at both ends) along its own z-axis. It starts exactly at the retreat end
and ends exactly at the approach start.

Timing (paper: "timings are allocated proportionally to each stage travel distance"):
σ1 and σ5 take their preset durations; σ2–σ4 share ``T_move = T_swing − t_release −
t_grasp`` in proportion to their path lengths. Each is a quintic rest-to-rest
``u(τ) = 10τ³ − 15τ⁴ + 6τ⁵`` in its own normalized time ``τ``, so velocity and
acceleration vanish at every stage joint (in particular at contact breakage and contact
initiation). Its peak rate ``du/dτ = 15/8`` at ``τ = 1/2`` makes each straight stage peak at
``1.875 d / T_stage``; as ``T_stage ∝ d``, all stages share ``1.875 L / T_move``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize_scalar
from scipy.spatial.transform import Rotation

from microgait.errors import ConfigError
from microgait.kinematics.rotation import rotvec_exp
from microgait.planning._validation import as_position, as_rotation, as_times

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

N_STAGES = 5
"""σ1 release, σ2 retreat, σ3 transit, σ4 approach, σ5 grasp."""
RELEASE, RETREAT, TRANSIT, APPROACH, GRASP = 1, 2, 3, 4, 5
"""Stage indices as in the paper (1-based)."""

QUINTIC_PEAK_RATE = 15.0 / 8.0
"""Peak of du/dτ = 30 τ² (1 − τ)² of the quintic rest-to-rest, at τ = 1/2 [-]."""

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
_ZERO_LENGTH_M = 1e-12
"""Transit lengths below this are treated as zero [m]."""
_ZERO_ANGLE_RAD = 1e-9
"""Rotations between the grasp frames below this are treated as none [rad]."""


def _as_length(value: float, name: str, *, positive: bool) -> float:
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
    # u is monotone on [0, 1]; the clip only removes rounding past 1 next to τ = 1.
    u = np.clip(tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau)), 0.0, 1.0)
    du = 30.0 * tau**2 * (1.0 - tau) ** 2
    d2u = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return u, du, d2u


class _TransitCurve:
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
        rotations = Rotation.from_matrix(np.stack([R_start, R_target]))
        self.p_start = p_start
        self.R_start = R_start
        self.delta = p_target - p_start
        self.clearance_m = clearance_m
        self.lift_m = lift_m
        # the slerp R(u) = R_s exp(u [v]x), evaluated by Rodrigues' formula
        self.rotvec_body = (rotations[0].inv() * rotations[1]).as_rotvec()
        self.rotvec_world = R_start @ self.rotvec_body

    def evaluate(self, u: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Curve at path parameters ``u`` (n,).

        .. math::

            p' = \\Delta + R (v \\times o + o'), \\quad
            p'' = R \\left(v \\times (v \\times o) + 2 v \\times o' + o''\\right)

        Returns:
            positions (n, 3) [m], rotations (n, 3, 3), dp/du (n, 3) [m] and
            d²p/du² (n, 3) [m].
        """
        n = u.shape[0]
        rotations = self.R_start @ rotvec_exp(self.rotvec_body, u)
        offset = np.zeros((n, 3))
        offset[:, 2] = self.clearance_m + LIFT_PROFILE_PEAK * self.lift_m * u * (1.0 - u)
        offset_du = np.zeros((n, 3))
        offset_du[:, 2] = LIFT_PROFILE_PEAK * self.lift_m * (1.0 - 2.0 * u)
        offset_du2 = np.zeros((n, 3))
        offset_du2[:, 2] = -2.0 * LIFT_PROFILE_PEAK * self.lift_m
        v = self.rotvec_body
        v_cross_offset = np.cross(v, offset)
        first_body = v_cross_offset + offset_du
        second_body = np.cross(v, v_cross_offset) + 2.0 * np.cross(v, offset_du) + offset_du2
        positions = (
            self.p_start + u[:, None] * self.delta + np.einsum("nij,nj->ni", rotations, offset)
        )
        dp_du = self.delta + np.einsum("nij,nj->ni", rotations, first_body)
        d2p_du2 = np.einsum("nij,nj->ni", rotations, second_body)
        return positions, rotations, dp_du, d2p_du2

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
        """Arc length ``∫₀¹ |p'(u)| du`` by composite Gauss–Legendre quadrature [m]."""
        nodes, weights = np.polynomial.legendre.leggauss(_TRANSIT_QUADRATURE_NODES)
        width = 1.0 / _TRANSIT_QUADRATURE_PANELS
        left = np.arange(_TRANSIT_QUADRATURE_PANELS) * width
        u = (left[:, None] + 0.5 * width * (nodes[None, :] + 1.0)).ravel()
        w = np.tile(0.5 * width * weights, _TRANSIT_QUADRATURE_PANELS)
        return float(w @ np.linalg.norm(self.dp_du(u), axis=1))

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


def swing_path_points(
    p_start: ArrayLike,
    R_start: ArrayLike,
    p_target: ArrayLike,
    R_target: ArrayLike,
    clearance_m: float,
    lift_m: float,
    preload_m: float = 0.0,
    samples: int = 160,
) -> tuple[FloatArray, IntArray, FloatArray]:
    """Geometry of σ2–σ4 without timing, for clearance checks.

    Returns:
        points (m, 3) along the retreat, the transit and the approach [m], the stage of
        each point (2, 3 or 4) and the transit parameter u of each point (NaN outside σ3).
    """
    p_s = as_position(p_start, "p_start")
    p_t = as_position(p_target, "p_target")
    R_s = as_rotation(R_start, "R_start")
    R_t = as_rotation(R_target, "R_target")
    n_line = max(2, samples // 8)
    n_transit = max(2, samples - 2 * n_line)
    a = np.linspace(0.0, 1.0, n_line)[:, None]
    retreat = p_s + a * (clearance_m * R_s[:, 2])
    curve = _TransitCurve(p_s, R_s, p_t, R_t, clearance_m, lift_m)
    u = np.linspace(0.0, 1.0, n_transit)
    transit = curve.evaluate(u)[0]
    start = p_t + clearance_m * R_t[:, 2]
    approach = start + a * (-(clearance_m + preload_m) * R_t[:, 2])
    points = np.vstack([retreat, transit, approach])
    stage = np.concatenate(
        [np.full(n_line, RETREAT), np.full(n_transit, TRANSIT), np.full(n_line, APPROACH)]
    )
    u_all = np.concatenate([np.full(n_line, np.nan), u, np.full(n_line, np.nan)])
    return points, stage, u_all


def swing_path_length(
    p_start: ArrayLike,
    R_start: ArrayLike,
    p_target: ArrayLike,
    R_target: ArrayLike,
    clearance_m: float,
    lift_m: float,
    preload_m: float = 0.0,
) -> float:
    """Travel distance ``c + L_transit + (c + δ)`` of σ2–σ4, to size swing durations.

    Args:
        p_start: (3,) gripper centre as currently grasped, world [m].
        R_start: (3, 3) current grasp frame (z = current contact normal).
        p_target: (3,) gripper centre touching the target anchor, world [m].
        R_target: (3, 3) target grasp frame (z = target contact normal).
        clearance_m: ``c``, retreat / approach distance and transit offset [m], > 0.
        lift_m: ``h``, extra mid-transit lift [m], ≥ 0.
        preload_m: ``δ``, depth of the approach end into the rail [m], ≥ 0.

    Returns:
        Path length [m] (the transit measured along its curve).

    Raises:
        ConfigError: bad shapes, improper rotations, out-of-range lengths.
    """
    p_s = as_position(p_start, "p_start")
    p_t = as_position(p_target, "p_target")
    R_s = as_rotation(R_start, "R_start")
    R_t = as_rotation(R_target, "R_target")
    clearance = _as_length(clearance_m, "clearance_m", positive=True)
    lift = _as_length(lift_m, "lift_m", positive=False)
    preload = _as_length(preload_m, "preload_m", positive=False)
    transit = _TransitCurve(p_s, R_s, p_t, R_t, clearance, lift).length_m()
    return clearance + transit + clearance + preload


@dataclass(frozen=True, eq=False)
class SwingSamples:
    """End-effector (gripper centre) states at n times, world frame.

    Attributes:
        positions: (n, 3) [m].
        rotations: (n, 3, 3) gripper-to-world rotation matrices.
        velocities: (n, 3) linear velocity [m/s].
        accelerations: (n, 3) linear acceleration [m/s²].
        angular_velocity: (n, 3) [rad/s] (non-zero only in the transit).
        angular_acceleration: (n, 3) [rad/s²] (non-zero only in the transit).
    """

    positions: FloatArray
    rotations: FloatArray
    velocities: FloatArray
    accelerations: FloatArray
    angular_velocity: FloatArray
    angular_acceleration: FloatArray


@dataclass(frozen=True, eq=False)
class SwingPlan:
    """Timed five-stage swing of one limb; build it with :func:`plan_swing`.

    Args:
        p_start: (3,) gripper centre as currently grasped, world [m].
        R_start: (3, 3) current grasp frame (z = current contact normal, rail → robot).
        p_target: (3,) gripper centre touching the target anchor, world [m].
        R_target: (3, 3) target grasp frame (z = target contact normal).
        clearance_m: ``c`` [m], > 0.
        lift_m: ``h`` [m], ≥ 0.
        preload_m: ``δ`` [m], ≥ 0.
        release_time_s: duration of σ1 [s], ≥ 0.
        grasp_time_s: duration of σ5 [s], ≥ 0.
        swing_duration_s: ``T_swing``, σ1 through σ5 [s], > release + grasp.

    Attributes:
        stage_times: (6,) stage boundaries from 0 to ``T_swing`` [s]; stage k (1-based)
            runs over ``[stage_times[k-1], stage_times[k]]``.
        stage_distances: (5,) travel of each stage [m], zero for σ1 and σ5.
        peak_speed_m_s: largest end-effector speed over the swing [m/s] (computed on
            first use: the planner sizes swings with :meth:`min_duration` and never
            needs it, and its search is most of a swing's construction cost).

    Raises:
        ConfigError: bad shapes or rotations, out-of-range lengths or times, or a transit
            of zero length that would have to rotate the gripper in zero time.
    """

    p_start: FloatArray
    R_start: FloatArray
    p_target: FloatArray
    R_target: FloatArray
    clearance_m: float
    lift_m: float
    preload_m: float
    release_time_s: float
    grasp_time_s: float
    swing_duration_s: float
    stage_times: FloatArray = field(init=False)
    stage_distances: FloatArray = field(init=False)
    _transit: _TransitCurve = field(init=False, repr=False)

    def __post_init__(self) -> None:
        p_s = as_position(self.p_start, "p_start")
        p_t = as_position(self.p_target, "p_target")
        R_s = as_rotation(self.R_start, "R_start")
        R_t = as_rotation(self.R_target, "R_target")
        clearance = _as_length(self.clearance_m, "clearance_m", positive=True)
        lift = _as_length(self.lift_m, "lift_m", positive=False)
        preload = _as_length(self.preload_m, "preload_m", positive=False)
        release = _as_length(self.release_time_s, "release_time_s", positive=False)
        grasp = _as_length(self.grasp_time_s, "grasp_time_s", positive=False)
        total = _as_length(self.swing_duration_s, "swing_duration_s", positive=True)
        move = total - release - grasp
        if move <= 0.0:
            raise ConfigError(
                "swing_duration_s",
                f"must exceed release + grasp = {release + grasp} s, got {total} s",
            )
        transit = _TransitCurve(p_s, R_s, p_t, R_t, clearance, lift)
        transit_length = transit.length_m()
        if transit_length < _ZERO_LENGTH_M:
            transit_length = 0.0
            if np.linalg.norm(transit.rotvec_body) > _ZERO_ANGLE_RAD:
                raise ConfigError("R_target", "a transit of zero length cannot rotate the gripper")
        distances = np.array([0.0, clearance, transit_length, clearance + preload, 0.0])
        moving = distances[RETREAT - 1 : APPROACH]
        durations = move * moving / moving.sum()
        times = np.empty(N_STAGES + 1)
        times[0] = 0.0
        times[RELEASE] = release
        times[RETREAT] = release + durations[0]
        times[TRANSIT] = release + durations[0] + durations[1]
        times[APPROACH] = total - grasp
        times[GRASP] = total
        times.setflags(write=False)
        distances.setflags(write=False)
        resolved = {
            "p_start": p_s,
            "p_target": p_t,
            "R_start": R_s,
            "R_target": R_t,
            "clearance_m": clearance,
            "lift_m": lift,
            "preload_m": preload,
            "release_time_s": release,
            "grasp_time_s": grasp,
            "swing_duration_s": total,
            "stage_times": times,
            "stage_distances": distances,
            "_transit": transit,
        }
        for name, value in resolved.items():
            object.__setattr__(self, name, value)

    @cached_property
    def peak_speed_m_s(self) -> float:
        """Largest end-effector speed over the swing [m/s]."""
        times = self.stage_times
        move = self.swing_duration_s - self.release_time_s - self.grasp_time_s
        straight_peak = (
            QUINTIC_PEAK_RATE * self.stage_distances[RETREAT - 1 : APPROACH].sum() / move
        )
        if self.stage_distances[TRANSIT - 1] <= 0.0:
            return straight_peak
        transit_peak = self._transit.peak_rate() / (times[TRANSIT] - times[RETREAT])
        return max(straight_peak, transit_peak)

    @staticmethod
    def min_duration(
        path_length_m: float,
        swing_speed_limit_m_s: float,
        release_time_s: float,
        grasp_time_s: float,
    ) -> float:
        """Shortest ``T_swing`` whose straight stages peak at the speed limit.

        With stage times proportional to distances every quintic stage peaks at
        ``1.875 L / T_move``, hence ``T_swing = t_release + t_grasp + 1.875 L / v_limit``.
        The curved transit's peak can differ by a few percent (its speed along the curve
        is not uniform in u); :attr:`peak_speed_m_s` of the built plan is exact and scales
        as ``1 / T_move``.

        Args:
            path_length_m: ``L`` from :func:`swing_path_length` [m], ≥ 0.
            swing_speed_limit_m_s: ``v_limit`` [m/s], > 0.
            release_time_s: duration of σ1 [s], ≥ 0.
            grasp_time_s: duration of σ5 [s], ≥ 0.

        Returns:
            ``T_swing`` [s].
        """
        length = _as_length(path_length_m, "path_length_m", positive=False)
        speed = _as_length(swing_speed_limit_m_s, "swing_speed_limit_m_s", positive=True)
        release = _as_length(release_time_s, "release_time_s", positive=False)
        grasp = _as_length(grasp_time_s, "grasp_time_s", positive=False)
        return release + grasp + QUINTIC_PEAK_RATE * length / speed

    @property
    def stage_durations(self) -> FloatArray:
        """(5,) duration of each stage [s]."""
        return np.diff(self.stage_times)

    @property
    def path_length_m(self) -> float:
        """Travel of σ2–σ4 [m] (as :func:`swing_path_length`)."""
        return float(self.stage_distances.sum())

    @property
    def retreat_end_position(self) -> FloatArray:
        """(3,) ``p_s + c z_s``, end of σ2 and start of σ3 [m]."""
        return self.p_start + self.clearance_m * self.R_start[:, 2]

    @property
    def approach_start_position(self) -> FloatArray:
        """(3,) ``p_t + c z_t``, end of σ3 and start of σ4 [m]."""
        return self.p_target + self.clearance_m * self.R_target[:, 2]

    @property
    def final_position(self) -> FloatArray:
        """(3,) ``p_t − δ z_t``, end of σ4, held in σ5 [m]."""
        return self.p_target - self.preload_m * self.R_target[:, 2]

    def stage_at(self, t: ArrayLike) -> IntArray:
        """Stage index 1..5 at times ``t``.

        Args:
            t: scalar or (n,) times from the swing start [s]; clipped to ``[0, T_swing]``.

        Returns:
            (n,) stage indices. A boundary time belongs to the stage that starts there
            (``T_swing`` to σ5); zero-duration stages are skipped.
        """
        times = as_times(t)
        inner = self.stage_times[1:N_STAGES]
        return np.searchsorted(inner, times, side="right").astype(np.int64) + 1

    def sample(self, t: ArrayLike) -> SwingSamples:
        """End-effector states at times ``t``.

        Args:
            t: scalar or (n,) times from the swing start [s]; clipped to ``[0, T_swing]``
                (the start pose before, the final pose after, both at rest).

        Returns:
            :class:`SwingSamples` with a leading axis of n samples.
        """
        times = np.clip(as_times(t), 0.0, self.swing_duration_s)
        n = times.shape[0]
        stage = self.stage_at(times)
        durations = self.stage_durations[stage - 1]
        active = durations > 0.0
        safe = np.where(active, durations, 1.0)
        tau = np.where(active, (times - self.stage_times[stage - 1]) / safe, 1.0)
        u, du, d2u = quintic_rest_to_rest(np.clip(tau, 0.0, 1.0))
        udot = np.where(active, du / safe, 0.0)
        uddot = np.where(active, d2u / safe**2, 0.0)

        positions = np.empty((n, 3))
        rotations = np.empty((n, 3, 3))
        velocities = np.zeros((n, 3))
        accelerations = np.zeros((n, 3))
        angular_velocity = np.zeros((n, 3))
        angular_acceleration = np.zeros((n, 3))

        hold_start = stage == RELEASE
        positions[hold_start] = self.p_start
        rotations[hold_start] = self.R_start

        retreat = stage == RETREAT
        self._fill_straight(
            retreat,
            (self.p_start, self.retreat_end_position, self.R_start),
            (u, udot, uddot),
            (positions, rotations, velocities, accelerations),
        )

        transit = stage == TRANSIT
        if np.any(transit):
            pos, rot, dp_du, d2p_du2 = self._transit.evaluate(u[transit])
            positions[transit] = pos
            rotations[transit] = rot
            velocities[transit] = dp_du * udot[transit, None]
            accelerations[transit] = (
                d2p_du2 * udot[transit, None] ** 2 + dp_du * uddot[transit, None]
            )
            angular_velocity[transit] = udot[transit, None] * self._transit.rotvec_world
            angular_acceleration[transit] = uddot[transit, None] * self._transit.rotvec_world

        approach = stage == APPROACH
        self._fill_straight(
            approach,
            (self.approach_start_position, self.final_position, self.R_target),
            (u, udot, uddot),
            (positions, rotations, velocities, accelerations),
        )

        hold_end = stage == GRASP
        positions[hold_end] = self.final_position
        rotations[hold_end] = self.R_target

        return SwingSamples(
            positions=positions,
            rotations=rotations,
            velocities=velocities,
            accelerations=accelerations,
            angular_velocity=angular_velocity,
            angular_acceleration=angular_acceleration,
        )

    @staticmethod
    def _fill_straight(
        mask: NDArray[np.bool_],
        segment: tuple[FloatArray, FloatArray, FloatArray],
        parameter: tuple[FloatArray, FloatArray, FloatArray],
        out: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
    ) -> None:
        """Write a straight stage into the masked rows of ``out``.

        Args:
            mask: (n,) samples in this stage.
            segment: begin (3,) [m], end (3,) [m] and the fixed rotation (3, 3).
            parameter: u (n,) [-], u̇ (n,) [1/s], ü (n,) [1/s²].
            out: positions (n, 3), rotations (n, 3, 3), velocities (n, 3),
                accelerations (n, 3), written in place.
        """
        begin, end, rotation = segment
        u, udot, uddot = parameter
        positions, rotations, velocities, accelerations = out
        direction = end - begin
        um = u[mask, None]
        positions[mask] = (1.0 - um) * begin + um * end
        rotations[mask] = rotation
        velocities[mask] = udot[mask, None] * direction
        accelerations[mask] = uddot[mask, None] * direction


def plan_swing(
    p_start: ArrayLike,
    R_start: ArrayLike,
    p_target: ArrayLike,
    R_target: ArrayLike,
    *,
    clearance_m: float,
    lift_m: float,
    preload_m: float,
    release_time_s: float,
    grasp_time_s: float,
    swing_duration_s: float,
) -> SwingPlan:
    """Plan the five-stage swing of one limb (see :class:`SwingPlan` for the arguments).

    Returns:
        The validated, timed :class:`SwingPlan`.

    Raises:
        ConfigError: as :class:`SwingPlan`.
    """
    return SwingPlan(
        p_start=np.asarray(p_start, dtype=np.float64),
        R_start=np.asarray(R_start, dtype=np.float64),
        p_target=np.asarray(p_target, dtype=np.float64),
        R_target=np.asarray(R_target, dtype=np.float64),
        clearance_m=clearance_m,
        lift_m=lift_m,
        preload_m=preload_m,
        release_time_s=release_time_s,
        grasp_time_s=grasp_time_s,
        swing_duration_s=swing_duration_s,
    )

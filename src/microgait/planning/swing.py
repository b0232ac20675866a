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
into the rail). The transit is the straight line ``T_naive`` composed with a reference
transform ``T_ref`` that slerps the current to the target grasp frame with the clearance
offset (plus a lift ``h``, zero at both ends) along its own z-axis; it starts exactly at
the retreat end and ends exactly at the approach start (the math:
:mod:`~microgait.planning.swing_transit`).

Timing (paper: "timings are allocated proportionally to each stage travel distance"):
σ1 and σ5 take their preset durations; σ2–σ4 share ``T_move = T_swing − t_release −
t_grasp`` in proportion to their path lengths. Each is a quintic rest-to-rest
``u(τ) = 10τ³ − 15τ⁴ + 6τ⁵`` in its own normalized time ``τ``, so velocity and
acceleration vanish at every stage joint (in particular at contact breakage and contact
initiation). Its peak rate ``du/dτ = 15/8`` at ``τ = 1/2`` makes each straight stage peak at
``1.875 d / T_stage``; as ``T_stage ∝ d``, all stages share ``1.875 L / T_move``.

The pieces live next to this module (names re-exported here):
:mod:`~microgait.planning.swing_stages` (stage indices, the quintic),
:mod:`~microgait.planning.swing_transit` (the σ3 curve),
:mod:`~microgait.planning.swing_path` (the untimed σ2–σ4 path and its length) and
:mod:`~microgait.planning.swing_sampling` (states at times).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from microgait.errors import ConfigError
from microgait.planning._validation import as_position, as_rotation, as_times
from microgait.planning.swing_path import swing_path_length, swing_path_points
from microgait.planning.swing_sampling import SwingSamples, sample_swing
from microgait.planning.swing_stages import (
    APPROACH,
    GRASP,
    N_STAGES,
    QUINTIC_PEAK_RATE,
    RELEASE,
    RETREAT,
    TRANSIT,
    as_length,
    quintic_rest_to_rest,
)
from microgait.planning.swing_transit import LIFT_PROFILE_PEAK, TransitCurve

__all__ = [
    "APPROACH",
    "GRASP",
    "LIFT_PROFILE_PEAK",
    "N_STAGES",
    "QUINTIC_PEAK_RATE",
    "RELEASE",
    "RETREAT",
    "TRANSIT",
    "SwingPlan",
    "SwingSamples",
    "TransitCurve",
    "plan_swing",
    "quintic_rest_to_rest",
    "swing_path_length",
    "swing_path_points",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

_ZERO_LENGTH_M = 1e-12
"""Transit lengths below this are treated as zero [m]."""
_ZERO_ANGLE_RAD = 1e-9
"""Rotations between the grasp frames below this are treated as none [rad]."""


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
        transit: the σ3 curve (:class:`~microgait.planning.swing_transit.TransitCurve`).
        kernel_args: the plan as the compiled sampling takes it (stage times, straight-stage
            ends, held rotations, the transit's world rotation vector).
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
    transit: TransitCurve = field(init=False, repr=False)
    kernel_args: tuple[FloatArray, FloatArray, FloatArray, FloatArray] = field(
        init=False, repr=False
    )

    def __post_init__(self) -> None:
        p_s = as_position(self.p_start, "p_start")
        p_t = as_position(self.p_target, "p_target")
        R_s = as_rotation(self.R_start, "R_start")
        R_t = as_rotation(self.R_target, "R_target")
        clearance = as_length(self.clearance_m, "clearance_m", positive=True)
        lift = as_length(self.lift_m, "lift_m", positive=False)
        preload = as_length(self.preload_m, "preload_m", positive=False)
        release = as_length(self.release_time_s, "release_time_s", positive=False)
        grasp = as_length(self.grasp_time_s, "grasp_time_s", positive=False)
        total = as_length(self.swing_duration_s, "swing_duration_s", positive=True)
        move = total - release - grasp
        if move <= 0.0:
            raise ConfigError(
                "swing_duration_s",
                f"must exceed release + grasp = {release + grasp} s, got {total} s",
            )
        transit = TransitCurve(p_s, R_s, p_t, R_t, clearance, lift)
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
            "transit": transit,
        }
        for name, value in resolved.items():
            object.__setattr__(self, name, value)
        ends = np.array(
            [p_s, self.retreat_end_position, self.approach_start_position, self.final_position]
        )
        kernel_args = (np.array(times), ends, np.array([R_s, R_t]), transit.rotvec_world)
        object.__setattr__(self, "kernel_args", kernel_args)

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
        transit_peak = self.transit.peak_rate() / (times[TRANSIT] - times[RETREAT])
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
        length = as_length(path_length_m, "path_length_m", positive=False)
        speed = as_length(swing_speed_limit_m_s, "swing_speed_limit_m_s", positive=True)
        release = as_length(release_time_s, "release_time_s", positive=False)
        grasp = as_length(grasp_time_s, "grasp_time_s", positive=False)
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
        """End-effector states at times ``t`` (:func:`~microgait.planning.swing_sampling.sample_swing`).

        Args:
            t: scalar or (n,) times from the swing start [s]; clipped to ``[0, T_swing]``
                (the start pose before, the final pose after, both at rest).

        Returns:
            :class:`SwingSamples` with a leading axis of n samples.
        """
        return sample_swing(self, t)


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


#: The transit curve's name before it moved to :mod:`microgait.planning.swing_transit`.
_TransitCurve = TransitCurve

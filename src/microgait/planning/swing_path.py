"""The untimed path of a swing's σ2–σ4: its points (for clearance checks) and its length
(to size the swing's duration).

The retreat and the approach are straight lines along the current and the target
contact normals, the transit the curve of :mod:`microgait.planning.swing_transit`.
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import ArrayLike, NDArray

from microgait.planning._validation import as_position, as_rotation
from microgait.planning.swing_stages import APPROACH, RETREAT, TRANSIT, as_length
from microgait.planning.swing_transit import TransitCurve

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@functools.lru_cache(maxsize=8)
def _sample_layout(samples: int) -> tuple[FloatArray, FloatArray, IntArray, FloatArray]:
    """Line fractions, transit parameters, stages and u of the ``samples`` path points
    (constants of the sample count, computed once, read-only)."""
    n_line = max(2, samples // 8)
    n_transit = max(2, samples - 2 * n_line)
    a = np.linspace(0.0, 1.0, n_line)[:, None]
    u = np.linspace(0.0, 1.0, n_transit)
    stage = np.concatenate(
        [np.full(n_line, RETREAT), np.full(n_transit, TRANSIT), np.full(n_line, APPROACH)]
    )
    u_all = np.concatenate([np.full(n_line, np.nan), u, np.full(n_line, np.nan)])
    for array in (a, u, stage, u_all):
        array.setflags(write=False)
    return a, u, stage, u_all


class SwingPathPoints:
    """Points of σ2–σ4 for one start and target pose, at any transit lift: the poses are
    validated, the straight stages sampled and the transit's slerp axis found once
    (a lift search evaluates several lifts of the same swing)."""

    def __init__(
        self,
        p_start: ArrayLike,
        R_start: ArrayLike,
        p_target: ArrayLike,
        R_target: ArrayLike,
        clearance_m: float,
        preload_m: float = 0.0,
        samples: int = 160,
    ) -> None:
        p_s = as_position(p_start, "p_start")
        p_t = as_position(p_target, "p_target")
        R_s = as_rotation(R_start, "R_start")
        R_t = as_rotation(R_target, "R_target")
        a, self.u, self.stage, self.u_all = _sample_layout(samples)
        self.retreat = p_s + a * (clearance_m * R_s[:, 2])
        start = p_t + clearance_m * R_t[:, 2]
        self.approach = start + a * (-(clearance_m + preload_m) * R_t[:, 2])
        self.curve = TransitCurve(p_s, R_s, p_t, R_t, clearance_m, 0.0)

    def points(self, lift_m: float) -> FloatArray:
        """(m, 3) points along the retreat, the transit with lift ``lift_m`` and the
        approach [m]."""
        transit = self.curve.with_lift(lift_m).evaluate(self.u)[0]
        return np.vstack([self.retreat, transit, self.approach])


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
    path = SwingPathPoints(p_start, R_start, p_target, R_target, clearance_m, preload_m, samples)
    return path.points(lift_m), path.stage.copy(), path.u_all.copy()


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
    clearance = as_length(clearance_m, "clearance_m", positive=True)
    lift = as_length(lift_m, "lift_m", positive=False)
    preload = as_length(preload_m, "preload_m", positive=False)
    transit = TransitCurve(p_s, R_s, p_t, R_t, clearance, lift).length_m()
    return clearance + transit + clearance + preload

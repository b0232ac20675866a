"""Sampling a timed swing: end-effector states (pose, velocity, acceleration) at times.

Each stage maps its time to its quintic path parameter ``u``
(:func:`~microgait.planning.swing_stages.quintic_rest_to_rest`): the holds (σ1, σ5) stay
at rest, the straight stages (σ2, σ4) move along their line at the stage's fixed
rotation, and the transit (σ3) follows :class:`~microgait.planning.swing_transit.TransitCurve`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from microgait.planning._validation import as_times
from microgait.planning.swing_stages import (
    APPROACH,
    GRASP,
    RELEASE,
    RETREAT,
    TRANSIT,
    quintic_rest_to_rest,
)

if TYPE_CHECKING:
    from microgait.planning.swing import SwingPlan

FloatArray = NDArray[np.float64]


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


def sample_swing(plan: SwingPlan, t: ArrayLike) -> SwingSamples:
    """End-effector states of ``plan`` at times ``t`` (:meth:`SwingPlan.sample`).

    Args:
        plan: the timed swing.
        t: scalar or (n,) times from the swing start [s]; clipped to ``[0, T_swing]``
            (the start pose before, the final pose after, both at rest).

    Returns:
        :class:`SwingSamples` with a leading axis of n samples.
    """
    times = np.clip(as_times(t), 0.0, plan.swing_duration_s)
    n = times.shape[0]
    stage = plan.stage_at(times)
    durations = plan.stage_durations[stage - 1]
    active = durations > 0.0
    safe = np.where(active, durations, 1.0)
    tau = np.where(active, (times - plan.stage_times[stage - 1]) / safe, 1.0)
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
    positions[hold_start] = plan.p_start
    rotations[hold_start] = plan.R_start

    retreat = stage == RETREAT
    fill_straight(
        retreat,
        (plan.p_start, plan.retreat_end_position, plan.R_start),
        (u, udot, uddot),
        (positions, rotations, velocities, accelerations),
    )

    transit = stage == TRANSIT
    if np.any(transit):
        pos, rot, dp_du, d2p_du2 = plan.transit.evaluate(u[transit])
        positions[transit] = pos
        rotations[transit] = rot
        velocities[transit] = dp_du * udot[transit, None]
        accelerations[transit] = d2p_du2 * udot[transit, None] ** 2 + dp_du * uddot[transit, None]
        angular_velocity[transit] = udot[transit, None] * plan.transit.rotvec_world
        angular_acceleration[transit] = uddot[transit, None] * plan.transit.rotvec_world

    approach = stage == APPROACH
    fill_straight(
        approach,
        (plan.approach_start_position, plan.final_position, plan.R_target),
        (u, udot, uddot),
        (positions, rotations, velocities, accelerations),
    )

    hold_end = stage == GRASP
    positions[hold_end] = plan.final_position
    rotations[hold_end] = plan.R_target

    return SwingSamples(
        positions=positions,
        rotations=rotations,
        velocities=velocities,
        accelerations=accelerations,
        angular_velocity=angular_velocity,
        angular_acceleration=angular_acceleration,
    )


def fill_straight(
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

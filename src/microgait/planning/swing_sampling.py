"""Sampling a timed swing: end-effector states (pose, velocity, acceleration) at times.

Each stage maps its time to its quintic path parameter ``u``
(:func:`~microgait.planning.swing_stages.quintic_rest_to_rest`): the holds (σ1, σ5) stay
at rest, the straight stages (σ2, σ4) move along their line at the stage's fixed
rotation, and the transit (σ3) follows :class:`~microgait.planning.swing_transit.TransitCurve`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from microgait.planning._validation import as_times
from microgait.planning.swing_stages import (
    GRASP,
    RELEASE,
    RETREAT,
    TRANSIT,
    quintic_point,
)
from microgait.planning.swing_transit import transit_state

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

    One compiled pass over the samples (:func:`_sample_kernel`): each time is clipped,
    located in its stage and mapped to the stage's quintic parameter; the holds stay at
    rest, the straight stages move along their line at the stage's fixed rotation and the
    transit follows :func:`~microgait.planning.swing_transit.transit_state`.

    Args:
        plan: the timed swing.
        t: scalar or (n,) times from the swing start [s]; clipped to ``[0, T_swing]``
            (the start pose before, the final pose after, both at rest).

    Returns:
        :class:`SwingSamples` with a leading axis of n samples.
    """
    times = np.ascontiguousarray(as_times(t))
    n = times.shape[0]
    out = SwingSamples(
        positions=np.empty((n, 3)),
        rotations=np.empty((n, 3, 3)),
        velocities=np.empty((n, 3)),
        accelerations=np.empty((n, 3)),
        angular_velocity=np.empty((n, 3)),
        angular_acceleration=np.empty((n, 3)),
    )
    _sample_kernel(
        times,
        plan.kernel_args,
        plan.transit.kernel_args,
        out.positions,
        out.rotations,
        out.velocities,
        out.accelerations,
        out.angular_velocity,
        out.angular_acceleration,
    )
    return out


@numba.njit(cache=True, nogil=True)
def _sample_kernel(
    times: FloatArray,
    swing: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
    curve: tuple[FloatArray, FloatArray, FloatArray, FloatArray, float, float],
    positions: FloatArray,
    rotations: FloatArray,
    velocities: FloatArray,
    accelerations: FloatArray,
    angular_velocity: FloatArray,
    angular_acceleration: FloatArray,
) -> None:
    """The states of :func:`sample_swing`, one sample at a time.

    ``swing`` is the plan's stage times (6,), its straight-stage ends (4, 3) (retreat
    start and end, approach start and end), its start and final rotations (2, 3, 3) and
    the transit's world rotation vector (3,) (:attr:`SwingPlan.kernel_args`).
    """
    stage_times, ends, held, rotvec_world = swing[0], swing[1], swing[2], swing[3]
    total = stage_times[GRASP]
    for row in range(times.shape[0]):
        t = min(max(times[row], 0.0), total)
        stage = RELEASE  # the stage that starts at or before t (T_swing belongs to σ5)
        while stage < GRASP and stage_times[stage] <= t:
            stage += 1
        begin = stage_times[stage - 1]
        duration = stage_times[stage] - begin
        if duration > 0.0:
            tau = min(max((t - begin) / duration, 0.0), 1.0)
            u, du, d2u = quintic_point(tau)
            udot, uddot = du / duration, d2u / duration**2
        else:
            u, udot, uddot = quintic_point(1.0)[0], 0.0, 0.0
        for i in range(3):
            angular_velocity[row, i] = 0.0
            angular_acceleration[row, i] = 0.0
        if stage == TRANSIT:
            transit_state(curve, u, row, (positions, rotations, velocities, accelerations))
            for i in range(3):
                dp, d2p = velocities[row, i], accelerations[row, i]
                velocities[row, i] = dp * udot
                accelerations[row, i] = d2p * udot**2 + dp * uddot
                angular_velocity[row, i] = udot * rotvec_world[i]
                angular_acceleration[row, i] = uddot * rotvec_world[i]
            continue
        if stage == RELEASE or stage == GRASP:
            side = 0 if stage == RELEASE else 1
            rotations[row] = held[side]
            for i in range(3):
                positions[row, i] = ends[0, i] if side == 0 else ends[3, i]
                velocities[row, i] = 0.0
                accelerations[row, i] = 0.0
            continue
        side = 0 if stage == RETREAT else 1
        rotations[row] = held[side]
        for i in range(3):
            a, b = ends[2 * side, i], ends[2 * side + 1, i]
            direction = b - a
            positions[row, i] = (1.0 - u) * a + u * b
            velocities[row, i] = udot * direction
            accelerations[row, i] = uddot * direction

"""Handrail clearance of a swing: the transit lift that keeps the swinging gripper clear of
the other handrails on its way (the swing path's fixed clearance offset, raised where a
rail between the start and the target is in the way)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from microgait.planning.collision import point_box_distances
from microgait.planning.swing import swing_path_points

if TYPE_CHECKING:
    from microgait.courses.anchors import Anchor, Course
    from microgait.planning.gait import GaitParams
    from microgait.planning.stance import LimbContact

#: Clearance the swinging gripper keeps from other handrails (sphere surface to box) [m].
RAIL_CLEARANCE_M = 0.02
#: Iterations of the lift search and samples of the swing it checks.
_LIFT_ITERATIONS = 10
_CLEARANCE_SAMPLES = 160
#: Largest transit lift the planner may use to clear handrails [m].
MAX_TRANSIT_LIFT_M = 0.35


def rail_safe_lift(
    course: Course,
    gait: GaitParams,
    gripper_offset: float,
    contact: LimbContact,
    target: Anchor,
    p_t: np.ndarray,
    R_t: np.ndarray,
) -> tuple[float, float]:
    """Transit lift that keeps the gripper sphere RAIL_CLEARANCE_M from every other rail.

    Starts from the nominal lift; while the sampled swing (sigma_2 to sigma_4) comes
    closer than the clearance to a handrail box during the transit, the lift bump is
    raised by the deficit over 4u(1-u) at the worst point. Returns the lift and the
    smallest clearance left [m] (negative: the swing cannot avoid a rail, e.g. in a
    normal retreat or approach, which the lift does not change).
    """
    lift = gait.transit_lift_m
    lo, hi = sorted((contact.anchor.pair, target.pair))
    rails = [a for a in course.side(target.side) if lo - 1 <= a.pair <= hi + 1]
    # the start rail is left by the retreat and the target rail reached by the approach:
    # they are checked during the transit only
    is_start = np.array([a.id == contact.anchor.id for a in rails])
    is_target = np.array([a.id == target.id for a in rails])
    centres = np.array([course.rail_centre(a) for a in rails])
    rotations = np.array([a.rotation for a in rails])
    half = np.array(course.rail_half_size_m)
    clearance = -np.inf
    for _ in range(_LIFT_ITERATIONS):
        points, stage, u_of = swing_path_points(
            contact.position,
            contact.rotation,
            p_t,
            R_t,
            gait.swing_clearance_m,
            lift,
            gait.approach_preload_m,
            _CLEARANCE_SAMPLES,
        )
        local = np.einsum("rji,rnj->rni", rotations, points[None] - centres[:, None])
        gaps = point_box_distances(local, half) - gripper_offset  # (rails, samples)
        gaps[np.ix_(is_start, stage <= 2)] = np.inf
        gaps[np.ix_(is_target, stage >= 4)] = np.inf
        worst = np.unravel_index(int(np.argmin(gaps)), gaps.shape)
        clearance = float(gaps[worst])
        if clearance >= RAIL_CLEARANCE_M:
            return lift, clearance
        if stage[worst[1]] != 3 or lift >= MAX_TRANSIT_LIFT_M:
            break
        u = float(np.clip(u_of[worst[1]], 0.05, 0.95))
        lift = min(
            MAX_TRANSIT_LIFT_M,
            lift + (RAIL_CLEARANCE_M - clearance) / (4 * u * (1 - u)) + 0.005,
        )
    return lift, clearance

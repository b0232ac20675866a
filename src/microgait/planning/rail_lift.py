"""Handrail clearance of a swing: the transit lift that keeps the swinging gripper clear of
the other handrails on its way (the swing path's fixed clearance offset, raised where a
rail between the start and the target is in the way)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numba
import numpy as np

from microgait.planning.distances import point_box_sq
from microgait.planning.swing_path import SwingPathPoints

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
    centres = np.array([course.rail_centre(a) for a in rails], dtype=np.float64)
    rotations = np.array([a.rotation for a in rails], dtype=np.float64)
    half = np.array(course.rail_half_size_m, dtype=np.float64)
    path = SwingPathPoints(
        contact.position,
        contact.rotation,
        p_t,
        R_t,
        gait.swing_clearance_m,
        gait.approach_preload_m,
        _CLEARANCE_SAMPLES,
    )
    stage = np.ascontiguousarray(path.stage, dtype=np.int64)
    clearance = -np.inf
    for _ in range(_LIFT_ITERATIONS):
        points = path.points(lift)
        worst, clearance = rail_gap_minimum(
            rotations, centres, half, points, stage, is_start, is_target, float(gripper_offset)
        )
        if clearance >= RAIL_CLEARANCE_M:
            return lift, clearance
        if stage[worst] != 3 or lift >= MAX_TRANSIT_LIFT_M:
            break
        u = float(np.clip(path.u_all[worst], 0.05, 0.95))
        lift = min(
            MAX_TRANSIT_LIFT_M,
            lift + (RAIL_CLEARANCE_M - clearance) / (4 * u * (1 - u)) + 0.005,
        )
    return lift, clearance


@numba.njit(cache=True, nogil=True)
def rail_gap_minimum(
    rotations: np.ndarray,
    centres: np.ndarray,
    half: np.ndarray,
    points: np.ndarray,
    stage: np.ndarray,
    is_start: np.ndarray,
    is_target: np.ndarray,
    offset: float,
) -> tuple[int, float]:
    """The smallest gripper-sphere-to-rail gap along a sampled swing and its sample.

    The gap of point ``n`` to rail ``r`` is the distance of ``R_r^T (p_n - c_r)`` to the
    rail's box less ``offset`` (:func:`~microgait.planning.distances.point_box_sq`); the
    start rail is skipped before the transit (stages <= 2), the target rail after it
    (stage >= 4). Ties keep the first (rail-major) pair, as ``argmin`` does.

    Returns:
        (sample index, gap [m]); the gap is +inf when every pair is skipped.
    """
    local = np.empty(3)
    best = np.inf
    best_n = 0
    found = False
    for r in range(rotations.shape[0]):
        for n in range(points.shape[0]):
            if (is_start[r] and stage[n] <= 2) or (is_target[r] and stage[n] >= 4):
                gap = np.inf
            else:
                for i in range(3):
                    local[i] = (
                        rotations[r, 0, i] * (points[n, 0] - centres[r, 0])
                        + rotations[r, 1, i] * (points[n, 1] - centres[r, 1])
                        + rotations[r, 2, i] * (points[n, 2] - centres[r, 2])
                    )
                gap = math.sqrt(point_box_sq(local, half)) - offset
            if not found or gap < best:
                best, best_n, found = gap, n, True
    return best_n, best

"""Geometric self-collision checking of planned limb motions (a capsule model).

Each limb is a chain of capsules (a capsule is a segment swept by a ball; a ball is a
capsule of zero length) and the base is its box: the model, and why the MuJoCo scene
needs this check, is :mod:`microgait.planning.capsules`; the exact distances are
:mod:`microgait.planning.distances` (names re-exported here).

The clearance of two capsules is the distance of their segments minus both radii
(negative = overlap: the penetration depth for two capsules; against the base, whose
distance saturates at 0 inside the box, at most the capsule radius). Checked pairs:

* every capsule of one limb against every capsule of every other limb;
* every limb capsule against the base box, except the hip ball (it sits on the mount)
  and link 1, of which only the distal half (midpoint -> knee) is checked, because its
  proximal end is attached to the base surface and always touches it.

Pairs inside one limb are not checked (the joint limits keep neighbours apart; a
limb folding onto itself is left to the joint ranges). Self-collision does not depend
on the base pose, so every point lives in the base frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from microgait.kinematics.limb import ChainPoints
from microgait.planning.capsules import (
    LINK1_BASE_EXEMPT_FRACTION,
    LINK3_RADIUS_FACTOR,
    MOTOR_BALL_FACTOR,
    Capsule,
    robot_capsules,
)
from microgait.planning.distances import (
    point_box_distances,
    point_box_sq,
    point_segment_distances,
    point_segment_sq,
    segment_box_distance,
    segment_box_sq,
    segment_distances,
    segment_segment_sq,
)
from microgait.robots.spec import RobotSpec

__all__ = [
    "BASE_NAME",
    "LINK1_BASE_EXEMPT_FRACTION",
    "LINK3_RADIUS_FACTOR",
    "MOTOR_BALL_FACTOR",
    "Capsule",
    "CollisionReport",
    "SelfCollisionChecker",
    "point_box_distances",
    "point_segment_distances",
    "robot_capsules",
    "segment_box_distance",
    "segment_distances",
]

#: Name of the base box in pair names.
BASE_NAME = "base"


@dataclass(frozen=True)
class CollisionReport:
    """Self-collision verdict of a sampled motion.

    Attributes:
        ok: the clearance is at least the margin at every sample and for every pair.
        min_clearance_m: smallest clearance over samples and pairs [m] (negative =
            overlap; see the module docstring).
        worst_sample: index of the sample where it occurs.
        worst_pair: capsule names of the worst pair, e.g. ``("LF.link2", "LH.gripper")``
            or ``("RF.link3", "base")``.
        sample_clearance_m: (n_samples,) smallest clearance at each sample [m].
        margin_m: the margin the verdict used [m].
    """

    ok: bool
    min_clearance_m: float
    worst_sample: int
    worst_pair: tuple[str, str]
    sample_clearance_m: np.ndarray
    margin_m: float


class SelfCollisionChecker:
    """Limb-limb and limb-base clearance of sampled limb configurations.

    Args:
        robot: the robot.
        margin_m: clearance below which a sample counts as colliding [m].
        include_motor_balls: model the hip, knee and wrist motor balls.

    Attributes:
        capsules: the capsule model (:func:`robot_capsules`).
        pair_names: (n_pairs,) names of the checked pairs, in the column order of
            :meth:`clearances`.
    """

    def __init__(
        self, robot: RobotSpec, margin_m: float = 0.01, include_motor_balls: bool = True
    ) -> None:
        if not np.isfinite(margin_m):
            raise ValueError(f"margin_m must be finite, got {margin_m}")
        self.robot = robot
        self.margin_m = float(margin_m)
        self.capsules = robot_capsules(robot, include_motor_balls)
        self._fk = ChainPoints(robot)
        self._half = 0.5 * np.array(robot.base.size_m)
        caps = self.capsules
        # Index of each capsule's segment start / end among the (n_limbs * P) chain points.
        per_limb = self._fk.n_points
        start = np.array([per_limb * c.limb_index + c.start for c in caps], dtype=int)
        end = np.array([per_limb * c.limb_index + c.end for c in caps], dtype=int)
        radius = np.array([c.radius_m for c in caps])
        # Limb-limb pairs by kind: segment-segment, segment-ball (segment first), ball-ball.
        ss: list[tuple[int, int]] = []
        sb: list[tuple[int, int]] = []
        bb: list[tuple[int, int]] = []
        for i, ci in enumerate(caps):
            for j in range(i + 1, len(caps)):
                cj = caps[j]
                if ci.limb_index == cj.limb_index:
                    continue
                if ci.is_ball and cj.is_ball:
                    bb.append((i, j))
                elif ci.is_ball or cj.is_ball:
                    sb.append((i, j) if cj.is_ball else (j, i))
                else:
                    ss.append((i, j))
        seg_base = [i for i, c in enumerate(caps) if c.base_from is not None and not c.is_ball]
        ball_base = [i for i, c in enumerate(caps) if c.base_from is not None and c.is_ball]
        ss_i, ss_j = np.array(ss, dtype=int).reshape(-1, 2).T
        sb_i, sb_j = np.array(sb, dtype=int).reshape(-1, 2).T
        bb_i, bb_j = np.array(bb, dtype=int).reshape(-1, 2).T
        seg_base_idx, ball_base_idx = np.array(seg_base, dtype=int), np.array(ball_base, dtype=int)
        self._ss = (start[ss_i], end[ss_i], start[ss_j], end[ss_j])
        self._sb = (start[sb_i], end[sb_i], start[sb_j])
        self._bb = (start[bb_i], start[bb_j])
        self._seg_base = (start[seg_base_idx], end[seg_base_idx])
        self._seg_base_from = np.array([caps[i].base_from for i in seg_base], dtype=float)
        self._ball_base = start[ball_base_idx]
        names = [(caps[i].name, caps[j].name) for i, j in ss + sb + bb]
        names += [(caps[i].name, BASE_NAME) for i in seg_base + ball_base]
        radii = [radius[i] + radius[j] for i, j in ss + sb + bb]
        radii += [radius[i] for i in seg_base + ball_base]
        self.pair_names: tuple[tuple[str, str], ...] = tuple(names)
        self._pair_radii = np.array(radii)
        # every pair as (kind, first point, second point, third point, fourth point), in
        # the column order; kinds as in _clearance_kernel
        rows = [(0, *idx) for idx in zip(*self._ss)]
        rows += [(1, a, b, x, 0) for a, b, x in zip(*self._sb)]
        rows += [(2, a, b, 0, 0) for a, b in zip(*self._bb)]
        rows += [(3, a, b, 0, 0) for a, b in zip(*self._seg_base)]
        rows += [(4, a, 0, 0, 0) for a in self._ball_base]
        self._kernel_pairs = np.array(rows, dtype=np.int64).reshape(-1, 5)
        self._kernel_from = np.zeros(len(rows))
        first_seg_base = len(ss) + len(sb) + len(bb)
        self._kernel_from[first_seg_base : first_seg_base + len(seg_base)] = self._seg_base_from

    def clearances(self, limb_joint_angles: np.ndarray) -> np.ndarray:
        """Clearance of every checked pair at every sample.

        Args:
            limb_joint_angles: (n_samples, n_joints) whole-body joint angles [rad], limbs
                in spec order (or one configuration, (n_joints,)); where every limb has
                six joints also (n_samples, n_limbs, 6) or (n_limbs, 6).

        Returns:
            (n_samples, n_pairs) surface distances [m] (segment distance minus radii),
            columns as in :attr:`pair_names`.

        Raises:
            ValueError: wrong shape or non-finite angles.
        """
        return self._kernel(limb_joint_angles, True)[0]

    def _kernel(
        self, limb_joint_angles: np.ndarray, every_pair: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:func:`_clearance_kernel` of the shapes :meth:`clearances` takes."""
        q = np.asarray(limb_joint_angles, dtype=float)
        if q.ndim == 1 or (q.ndim == 2 and q.shape[1] != self.robot.n_joints):
            q = q[None]
        if not np.all(np.isfinite(q)):
            raise ValueError("joint angles must be finite")
        points = self._fk(q)  # (n, L, P, 3)
        return _clearance_kernel(
            np.ascontiguousarray(points.reshape(points.shape[0], -1, 3)),
            self._kernel_pairs,
            self._kernel_from,
            self._half,
            self._pair_radii,
            every_pair,
        )

    def check(self, limb_joint_angles: np.ndarray) -> CollisionReport:
        """Self-collision verdict of a sampled motion.

        Args:
            limb_joint_angles: (n_samples, n_joints) joint angles [rad] of every limb at
                the sampled times (or the other shapes :meth:`clearances` takes).

        Returns:
            The report; ``ok`` iff every clearance is at least ``margin_m``.

        Raises:
            ValueError: wrong shape, non-finite angles or no samples.
        """
        _, least, worst_pair = self._kernel(limb_joint_angles, False)
        if least.shape[0] == 0:
            raise ValueError("no samples to check")
        sample = int(np.argmin(least))
        worst = float(least[sample])
        return CollisionReport(
            ok=bool(worst >= self.margin_m),
            min_clearance_m=worst,
            worst_sample=sample,
            worst_pair=self.pair_names[int(worst_pair[sample])],
            sample_clearance_m=least,
            margin_m=self.margin_m,
        )


#: Slack [m] of the bounding-sphere test of :func:`_clearance_kernel`: far above the rounding
#: of the bound and of the exact distances (~1e-15 m on metre-sized coordinates).
_BOUND_SLACK_M = 1e-9


@numba.njit(cache=True, nogil=True)
def _sphere_bound(x: np.ndarray, i: int, j: int, a: int, b: int) -> float:
    """A lower bound [m] of the distance of the segments [x_i, x_j] and [x_a, x_b]: each
    lies in the ball about its midpoint whose radius is its half length, so the
    distance of the midpoints minus both half lengths bounds it from below."""
    centre_sq, length_ij_sq, length_ab_sq = 0.0, 0.0, 0.0
    for c in range(3):
        gap = 0.5 * (x[i, c] + x[j, c] - x[a, c] - x[b, c])
        centre_sq += gap * gap
        length_ij_sq += (x[j, c] - x[i, c]) * (x[j, c] - x[i, c])
        length_ab_sq += (x[b, c] - x[a, c]) * (x[b, c] - x[a, c])
    return math.sqrt(centre_sq) - 0.5 * (math.sqrt(length_ij_sq) + math.sqrt(length_ab_sq))


@numba.njit(cache=True, nogil=True)
def _clearance_kernel(
    points: np.ndarray,
    pairs: np.ndarray,
    base_from: np.ndarray,
    half: np.ndarray,
    radii: np.ndarray,
    every_pair: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Clearances [m] from chain points (n, L * P, 3), compiled.

    Pair kinds: 0 segment-segment (four point indices), 1 segment-ball (segment, ball),
    2 ball-ball, 3 segment-base (its part from ``base_from`` of the way on), 4 ball-base.

    Returns:
        Every clearance (n, n_pairs) when ``every_pair`` (else an empty (0, n_pairs)),
        and per sample the least clearance (n,) and its pair (n,) (the first column on
        a tie). Without ``every_pair`` the pair worst at the previous sample is
        evaluated first, and a segment-segment pair whose :func:`_sphere_bound` minus
        its radii exceeds the least clearance so far by ``_BOUND_SLACK_M`` is skipped:
        it lies strictly above the sample's minimum, so the minimum and its first pair
        are those of the whole row, bitwise.
    """
    n, n_pairs = points.shape[0], pairs.shape[0]
    out = np.empty((n if every_pair else 0, n_pairs))
    least = np.full(n, np.inf)
    worst = np.zeros(n, dtype=np.int64)
    hint = 0
    for s in range(n):
        x = points[s]
        best, best_k = np.inf, n_pairs
        for t in range(n_pairs + 1):  # the hint first, then every other pair in order
            k = hint if t == 0 else t - 1
            if t > 0 and k == hint:
                continue
            kind, i, j, a, b = pairs[k, 0], pairs[k, 1], pairs[k, 2], pairs[k, 3], pairs[k, 4]
            if kind == 0:
                if (
                    not every_pair
                    and _sphere_bound(x, i, j, a, b) - radii[k] > best + _BOUND_SLACK_M
                ):
                    continue
                sq = segment_segment_sq(x[i], x[j], x[a], x[b])
            elif kind == 1:
                d = (x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[j, 2] - x[i, 2])
                sq = point_segment_sq(x[a], x[i], d, d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
            elif kind == 2:
                sq = 0.0
                for c in range(3):
                    gap = x[i, c] - x[j, c]
                    sq += gap * gap
            elif kind == 3:
                f = base_from[k]
                start = (
                    x[i, 0] + f * (x[j, 0] - x[i, 0]),
                    x[i, 1] + f * (x[j, 1] - x[i, 1]),
                    x[i, 2] + f * (x[j, 2] - x[i, 2]),
                )
                sq = segment_box_sq(start, x[j], half)
            else:
                sq = point_box_sq(x[i], half)
            value = math.sqrt(sq) - radii[k]
            if every_pair:
                out[s, k] = value
            if value < best or (value == best and k < best_k):
                best, best_k = value, k
        if n_pairs:
            least[s], worst[s], hint = best, best_k, best_k
    return out, least, worst

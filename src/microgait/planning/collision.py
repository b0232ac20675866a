"""Geometric self-collision checking of planned limb motions (a capsule model).

The MuJoCo scene collides grippers with handrails only, so limb-limb and limb-base
contacts along a planned motion must be caught here, geometrically. Each limb is a
chain of capsules (a capsule is a segment swept by a ball; a ball is a capsule of zero
length) and the base is its box:

=============  ==========================  ==========================================
name           segment                     radius
=============  ==========================  ==========================================
``X.hip``      hip (ball)                  0.8 x max motor radius of joints 1-2
``X.link1``    hip -> knee                 ``link_radius_m``
``X.knee``     knee (ball)                 0.8 x motor radius of joint 3
``X.link2``    knee -> wrist centre        ``link_radius_m``
``X.wrist``    wrist centre (ball)         0.8 x max motor radius of joints 4-6
``X.link3``    wrist -> end-effector       0.6 x ``link_radius_m``
``X.gripper``  end-effector centre (ball)  ``gripper.sphere_radius_m``
``base``       box ``base.size_m`` centred at the base origin, axes = base frame
=============  ==========================  ==========================================

The radii are those of the visual geoms of :mod:`microgait.robots.mjcf` (link 3 is
thinner, motor balls are drawn at 0.8 x the actuator's inertia sphere). A motor ball
no larger than a link capsule ending at the same point lies inside that capsule and is
left out.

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

from dataclasses import dataclass

import numpy as np

from microgait.kinematics.limb import ChainPoints
from microgait.robots.spec import LimbSpec, RobotSpec

#: Link 3 capsule radius as a fraction of ``link_radius_m`` (as in the MJCF).
LINK3_RADIUS_FACTOR = 0.6
#: Motor ball radius as a fraction of ``JointSpec.motor_radius_m`` (the MJCF visual).
MOTOR_BALL_FACTOR = 0.8
#: Fraction of link 1 (from the hip) that is exempt from the base check.
LINK1_BASE_EXEMPT_FRACTION = 0.5
#: Name of the base box in pair names.
BASE_NAME = "base"

#: Samples evaluated together: keeps the temporaries small (cache-resident, no fresh
#: page faults), which is several times faster than one pass over long motions.
_CHUNK_SAMPLES = 64
_PARALLEL_SIN2 = 1e-14  # relative floor of a e - b^2 in segment_distances
_TINY = 1e-300  # floor of denominators that may vanish (their numerators then vanish too)


# ------------------------------------------------------------------------- distances
#
# The private helpers take "component-first" arrays, (3, ...): a dot product is then
# three contiguous multiply-adds, several times faster than a reduction over a last
# axis of length 3. The public functions take the usual (..., 3) and convert.


def _dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def _component_first(*arrays: np.ndarray) -> list[np.ndarray]:
    """Broadcast (..., 3) arrays together and move the component axis to the front."""
    arrays = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in arrays))
    if arrays[0].shape[-1:] != (3,):
        raise ValueError(f"points must have a last axis of length 3, got {arrays[0].shape}")
    return [np.moveaxis(a, -1, 0) for a in arrays]


def _unit_clip(x: np.ndarray) -> np.ndarray:
    return np.minimum(np.maximum(x, 0.0), 1.0)


def _point_segment_sq(x: np.ndarray, a: np.ndarray, d: np.ndarray, dd: np.ndarray) -> np.ndarray:
    """Squared distance of points ``x`` to segments ``a + u d``, u in [0, 1]; dd = d.d."""
    w = x - a
    u = _unit_clip(_dot(w, d) / np.maximum(dd, _TINY))  # dd == 0 implies w.d == 0
    r = w - u * d
    return _dot(r, r)


def _segment_segment_sq(
    p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray
) -> np.ndarray:
    """Squared segment distances, component-first inputs (see segment_distances)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, b = _dot(d1, d1), _dot(d2, d2), _dot(d1, d2)
    c, f = _dot(d1, r), _dot(d2, r)
    # For (near-)parallel segments (sin^2 of the angle below _PARALLEL_SIN2) the
    # stationary pair is arbitrary but still a pair of points on the segments, hence an
    # upper bound; the endpoint terms then give the minimum.
    denom = np.maximum(a * e - b * b, _PARALLEL_SIN2 * a * e + _TINY)
    s = _unit_clip((b * f - c * e) / denom)
    t = _unit_clip((a * f - b * c) / denom)
    w = r + s * d1 - t * d2
    best = _dot(w, w)
    for candidate in (
        _point_segment_sq(p0, q0, d2, e),
        _point_segment_sq(p1, q0, d2, e),
        _point_segment_sq(q0, p0, d1, a),
        _point_segment_sq(q1, p0, d1, a),
    ):
        best = np.minimum(best, candidate)
    return best


def _point_box_sq(x: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Squared distance of points x (3, ...) to the box of half extents half (3, 1...)."""
    outside = np.maximum(np.abs(x) - half, 0.0)
    return _dot(outside, outside)


def _segment_box_sq(p0: np.ndarray, p1: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Squared segment-box distances, component-first (see segment_box_distance).

    ``p0``, ``p1``: (3, ...) of one shape; ``half``: (3, ...) broadcastable to it.
    """
    d = p1 - p0
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_d = 1.0 / d
        raw = np.concatenate([(half - p0) * inv_d, (-half - p0) * inv_d])  # (6, ...)
    # fmax/fmin drop the NaN of 0/0 (a coordinate that never moves): those knots are 0.
    crossings = np.fmin(np.fmax(raw, 0.0), 1.0)
    ends = np.zeros((2,) + crossings.shape[1:])
    ends[1] = 1.0
    knots = np.concatenate([ends, crossings])  # (8, ...), unsorted
    p0e, de, he = p0[:, None], d[:, None], half[:, None]  # (3, 1, ...)

    def slope(u: np.ndarray) -> np.ndarray:  # g'(u) / 2, u: (k, ...)
        x = p0e + u * de
        return _dot(x - np.minimum(np.maximum(x, -he), he), de)

    # g' is continuous, non-decreasing and linear between consecutive knots: the
    # minimizer lies between the last knot with g' <= 0 and the first with g' > 0.
    rising = slope(knots) > 0.0
    lo = np.max(np.where(rising, 0.0, knots), axis=0)
    hi = np.min(np.where(rising, knots, 1.0), axis=0)
    g_lo, g_hi = slope(np.stack([lo, hi]))
    step = -g_lo / np.maximum(g_hi - g_lo, _TINY)
    u = np.minimum(np.maximum(lo + step * (hi - lo), lo), hi)
    return _point_box_sq(p0 + u * d, half)


def _box_component_first(
    p0: np.ndarray, p1: np.ndarray | None, half_extents: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Component-first points (broadcast to a common shape) and small half extents."""
    p0 = np.asarray(p0, dtype=float)
    p1 = p0 if p1 is None else np.asarray(p1, dtype=float)
    half = np.asarray(half_extents, dtype=float)
    if p0.shape[-1:] != (3,) or p1.shape[-1:] != (3,) or half.shape[-1:] != (3,):
        raise ValueError("points and half extents must have a last axis of length 3")
    lead = np.broadcast_shapes(p0.shape[:-1], p1.shape[:-1], half.shape[:-1])
    p0t = np.moveaxis(np.broadcast_to(p0, lead + (3,)), -1, 0)
    p1t = np.moveaxis(np.broadcast_to(p1, lead + (3,)), -1, 0)
    half_t = np.moveaxis(half, -1, 0)
    half_t = half_t.reshape((3,) + (1,) * (len(lead) - half.ndim + 1) + half_t.shape[1:])
    return p0t, p1t, half_t


def point_segment_distances(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of points to segments, broadcast over leading axes.

    Args:
        x: (..., 3) points [m].
        a: (..., 3) segment starts [m].
        b: (..., 3) segment ends [m] (``b == a`` is a point).

    Returns:
        (...) distances [m].
    """
    x, a, b = _component_first(x, a, b)
    d = b - a
    return np.sqrt(_point_segment_sq(x, a, d, _dot(d, d)))


def segment_distances(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Exact minimum distance between segments [p0, p1] and [q0, q1], vectorized.

    With ``d1 = p1 - p0``, ``d2 = q1 - q0``, ``r = p0 - q0`` the squared distance
    ``|r + s d1 - t d2|^2`` is a convex quadratic on the unit square. Its minimum is
    either the unconstrained stationary point (both parameters interior, non-parallel
    segments)

    .. math:: s = (b f - c e) / (a e - b^2), \\quad t = (a f - b c) / (a e - b^2)

    (``a = d1.d1, b = d1.d2, c = d1.r, e = d2.d2, f = d2.r``) or lies on an edge of the
    square, i.e. is an endpoint-to-segment distance. The result is the minimum over the
    clamped stationary pair and the four endpoint-to-segment distances. Every candidate
    is a real pair of points, so parallel, collinear and zero-length segments need no
    special case.

    Args:
        p0: (..., 3) first segments' starts [m].
        p1: (..., 3) first segments' ends [m].
        q0: (..., 3) second segments' starts [m].
        q1: (..., 3) second segments' ends [m]. All four broadcast together.

    Returns:
        (...) minimum distances [m].
    """
    return np.sqrt(_segment_segment_sq(*_component_first(p0, p1, q0, q1)))


def point_box_distances(x: np.ndarray, half_extents: np.ndarray) -> np.ndarray:
    """Distance of points to an axis-aligned box centred at the origin (0 inside).

    Args:
        x: (..., 3) points in box coordinates [m].
        half_extents: (3,) or (..., 3) half sizes of the box [m].

    Returns:
        (...) distances [m].
    """
    x, _, half = _box_component_first(x, None, half_extents)
    return np.sqrt(_point_box_sq(x, half))


def segment_box_distance(p0: np.ndarray, p1: np.ndarray, half_extents: np.ndarray) -> np.ndarray:
    """Exact distance of segments to an axis-aligned box centred at the origin.

    Along the segment, ``g(u) = dist(p0 + u (p1 - p0), box)^2`` is convex and C^1, and
    piecewise quadratic: the pieces are separated by the (at most six) knots where a
    coordinate crosses a face plane ``+-h_i``. Its slope

    .. math:: g'(u) / 2 = \\sum_i (x_i(u) - \\mathrm{clip}(x_i(u), -h_i, h_i)) d_i

    is therefore non-decreasing and linear between consecutive knots. The minimizer
    lies between the last knot (0 and 1 included) where the slope is <= 0 and the first
    where it is > 0, at the zero of the linear slope there (clamped): no sorting and no
    iteration. The result is 0 when the segment meets the box.

    Args:
        p0: (..., 3) segment starts in box coordinates [m].
        p1: (..., 3) segment ends in box coordinates [m].
        half_extents: (3,) or (..., 3) half sizes of the box [m].

    Returns:
        (...) distances [m].
    """
    p0, p1, half = _box_component_first(p0, p1, half_extents)
    return np.sqrt(_segment_box_sq(p0, p1, half))


# --------------------------------------------------------------------------- checker


@dataclass(frozen=True)
class Capsule:
    """One capsule of the limb model.

    Attributes:
        name: ``"<limb>.<part>"``, e.g. ``"LF.link2"``.
        limb_index: index of the limb in ``robot.limbs``.
        start: chain point of the segment start (:data:`HIP` ... :data:`EE`).
        end: chain point of the segment end (``end == start`` for a ball).
        radius_m: capsule radius [m].
        base_from: fraction of the segment (from ``start``) beyond which it is checked
            against the base box; None: not checked against the base.
    """

    name: str
    limb_index: int
    start: int
    end: int
    radius_m: float
    base_from: float | None

    @property
    def is_ball(self) -> bool:
        return self.start == self.end


def _limb_parts(
    robot: RobotSpec, limb: LimbSpec
) -> list[tuple[str, int, int, float, float | None]]:
    """(name, start point, end point, radius, base_from) of a limb's capsules, proximal
    to distal: a ball at each joint point (the largest motor there), a capsule along each
    link (the last one thinner), the gripper ball at the end-effector.

    Chain points are the hip (0), then each link's end (the end-effector last); for the
    paper's layout they are :data:`HIP`, :data:`KNEE`, :data:`WRIST`, :data:`EE` and the
    parts those of the module docstring's table. Balls at other joint points are named
    ``joint<i>`` after their first joint, links ``link<i>``.
    """
    motor = [MOTOR_BALL_FACTOR * j.motor_radius_m for j in limb.joints]
    n_links = len(limb.link_lengths_m)
    # the joints at each chain point before the end-effector (1-based)
    groups: list[list[int]] = [[]]
    carriers = set(limb.link_carriers)
    for i in range(1, len(limb.joints) + 1):
        groups[-1].append(i)
        if i in carriers and i < len(limb.joints):
            groups.append([])
    names = {0: "hip", n_links - 1: "wrist"} | ({1: "knee"} if n_links == 3 else {})
    parts: list[tuple[str, int, int, float, float | None]] = []
    for point, group in enumerate(groups):
        ball = max(motor[i - 1] for i in group)
        parts.append(
            (names.get(point, f"joint{group[0]}"), point, point, ball, None if point == 0 else 0.0)
        )
        last = point == n_links - 1
        parts.append(
            (
                f"link{point + 1}",
                point,
                point + 1,
                LINK3_RADIUS_FACTOR * limb.link_radius_m if last else limb.link_radius_m,
                LINK1_BASE_EXEMPT_FRACTION if point == 0 else 0.0,
            )
        )
    parts.append(("gripper", n_links, n_links, robot.gripper.sphere_radius_m, 0.0))
    return parts


def robot_capsules(robot: RobotSpec, include_motor_balls: bool = True) -> tuple[Capsule, ...]:
    """The capsule model of every limb (see the module docstring for the table).

    Args:
        robot: the robot.
        include_motor_balls: add the hip, knee and wrist motor balls (each only where
            it is larger than the link capsules ending at its point).

    Returns:
        Capsules, limb by limb in ``robot.limbs`` order, proximal to distal.
    """
    out: list[Capsule] = []
    for index, limb in enumerate(robot.limbs):
        r_link = limb.link_radius_m
        for part, start, end, radius, base_from in _limb_parts(robot, limb):
            is_motor_ball = start == end and part != "gripper"
            if is_motor_ball and (not include_motor_balls or radius <= r_link):
                continue  # absent, or inside the link capsules that end here
            out.append(Capsule(f"{limb.name}.{part}", index, start, end, radius, base_from))
    return tuple(out)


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
        self.chunk_size = _CHUNK_SAMPLES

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
        q = np.asarray(limb_joint_angles, dtype=float)
        if q.ndim == 1 or (q.ndim == 2 and q.shape[1] != self.robot.n_joints):
            q = q[None]
        if not np.all(np.isfinite(q)):
            raise ValueError("joint angles must be finite")
        points = self._fk(q)  # (n, L, P, 3)
        n = points.shape[0]
        # Component-first and contiguous: (3, n, L * P).
        points = np.ascontiguousarray(np.moveaxis(points.reshape(n, -1, 3), -1, 0))
        chunks = [
            self._clearances(points[:, i : i + self.chunk_size])
            for i in range(0, n, self.chunk_size)
        ]
        return np.concatenate(chunks, axis=0) if chunks else np.empty((0, len(self.pair_names)))

    def _clearances(self, points: np.ndarray) -> np.ndarray:
        """Clearances (n, n_pairs) [m] from component-first chain points (3, n, L * P)."""

        def take(index: np.ndarray) -> np.ndarray:
            return np.take(points, index, axis=2)  # (3, n, k), C-contiguous

        half = self._half[:, None, None]
        p0, p1, q0, q1 = (take(i) for i in self._ss)
        s0, s1, x = (take(i) for i in self._sb)
        d = s1 - s0
        ball_i, ball_j = (take(i) for i in self._bb)
        gap = ball_i - ball_j
        b0, b1 = (take(i) for i in self._seg_base)
        b0 += self._seg_base_from * (b1 - b0)
        squared = [
            _segment_segment_sq(p0, p1, q0, q1),
            _point_segment_sq(x, s0, d, _dot(d, d)),
            _dot(gap, gap),
            _segment_box_sq(b0, b1, half),
            _point_box_sq(take(self._ball_base), half),
        ]
        return np.sqrt(np.concatenate(squared, axis=1)) - self._pair_radii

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
        clearance = self.clearances(limb_joint_angles)
        if clearance.shape[0] == 0:
            raise ValueError("no samples to check")
        flat = int(np.argmin(clearance))
        sample, pair = divmod(flat, clearance.shape[1])
        worst = float(clearance[sample, pair])
        return CollisionReport(
            ok=bool(worst >= self.margin_m),
            min_clearance_m=worst,
            worst_sample=sample,
            worst_pair=self.pair_names[pair],
            sample_clearance_m=clearance.min(axis=1),
            margin_m=self.margin_m,
        )

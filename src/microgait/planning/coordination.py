"""Interlimb-parameterized whole-body coordination: swing order, phase overlap, durations.

A stride swings every limb once, in a swing order. The order is cut into consecutive
overlap groups (:func:`overlap_group_size`): pairs (1-2), (3-4), (5-6) for the quadruped
gaits, ``opt`` and ``ripple``, triples (1-2-3), (4-5-6) for ``tripod``, single swings for
``wave``. Phase overlap is permitted only between consecutive swings of one group; the
first swing of a group starts when the previous group's last swing ends. The overlap of
two consecutive swings is a fraction alpha of the shorter of the two: swing 2 starts
``alpha * min(T1, T2)`` before swing 1 ends (so with alpha = 1 and equal swings a group
swings together: a tripod's three limbs at once).
Swing durations are proportional to the swing displacement: each swing lasts
``release + grasp + k * L_i`` (L_i the path length of its moving stages), with one k per
stride; the swing speed limit gives ``k >= 1.875 / v_swing`` (a rest-to-rest quintic peaks
at 1.875 times its mean speed).

Stride duration: the base needs at least ``T_base`` (its trapezoid at the maximum travel
speed); the swings need at least ``T_swing(alpha, k_min)``. The stride lasts the larger
of the two, and the swings are stretched (larger k) to fill it. ``overlap = "opt"`` picks
the smallest alpha in [0, max_overlap] with ``T_swing(alpha, k_min) <= T_base`` (the
base translation limit, the swing speed limit and the maximum allowable overlap).
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from microgait.errors import ConfigError
from microgait.planning.gait import GaitParams
from microgait.robots.spec import RobotSpec

#: A rest-to-rest quintic's peak speed over its mean speed.
QUINTIC_PEAK_RATIO = 1.875


@dataclass(frozen=True)
class SwingSchedule:
    """Timing of one stride.

    Attributes:
        order: limb names in swing order.
        overlap: the phase overlap fraction used.
        k_s_per_m: seconds of moving-stage time per metre of swing path.
        durations_s: (n,) swing durations in ``order`` [s].
        starts_s: (n,) swing start times [s]; ends = starts + durations.
        stride_duration_s: the stride's duration [s] (= the base trajectory's).
        swing_limited: the swings, not the base speed, set the stride duration.
    """

    order: tuple[str, ...]
    overlap: float
    k_s_per_m: float
    durations_s: np.ndarray
    starts_s: np.ndarray
    stride_duration_s: float
    swing_limited: bool

    @property
    def ends_s(self) -> np.ndarray:
        return self.starts_s + self.durations_s

    def swing_window(self, limb: str) -> tuple[float, float]:
        i = self.order.index(limb)
        return float(self.starts_s[i]), float(self.ends_s[i])

    def configurations(self) -> list[tuple[float, float, frozenset[str], frozenset[str]]]:
        """Contact-configuration intervals of the stride.

        Returns:
            (t0, t1, swinging limbs, limbs that already re-grasped) for each interval
            between consecutive swing events, covering [0, stride_duration].
        """
        starts = self.starts_s.tolist()
        ends = self.ends_s.tolist()
        limbs = tuple(zip(self.order, starts, ends))
        events = sorted({0.0, self.stride_duration_s, *starts, *ends})
        out = []
        for t0, t1 in zip(events[:-1], events[1:]):
            if t1 - t0 <= 1e-9:
                continue
            mid = 0.5 * (t0 + t1)
            swinging = frozenset(l for l, s, e in limbs if s <= mid < e)
            done = frozenset(l for l, _, e in limbs if e <= mid)
            out.append((t0, t1, swinging, done))
        return out


#: Swings per overlap group of each swing-order policy (the others: pairs).
_GROUP_SIZES = {"tripod": 3, "wave": 1}


def overlap_group_size(policy: str) -> int:
    """Swings per overlap group: 3 for ``tripod``, 1 for ``wave``, else 2 (pairs)."""
    return _GROUP_SIZES.get(policy, 2)


@functools.lru_cache(maxsize=64)
def _overlaps(n: int, group: int) -> tuple[int, ...]:
    """The swings (0-based) that overlap their predecessor: every one but a group's first."""
    return tuple(i for i in range(n) if i % group != 0)


def _pair_min_lengths(lengths: np.ndarray, group: int = 2) -> float:
    """Sum over overlapping consecutive swings ((1-2), (3-4), ... for pairs) of the
    shorter swing's path length."""
    values = lengths.tolist()
    return float(sum(min(values[i - 1], values[i]) for i in _overlaps(len(values), group)))


def _n_pairs(n: int, group: int = 2) -> int:
    """Number of overlapping transitions."""
    return len(_overlaps(n, group))


@dataclass(frozen=True)
class _LengthSums:
    """What the timing formulas take from a stride's path lengths, computed once."""

    n: int
    pairs: int  # overlapping transitions
    total: float  # sum of the path lengths (numpy's summation)
    pair_min: float  # sum of the shorter path of each overlapping pair

    @classmethod
    def of(cls, gait: GaitParams, lengths: np.ndarray) -> _LengthSums:
        group = overlap_group_size(gait.swing_order)
        n = len(lengths)
        return cls(n, _n_pairs(n, group), float(lengths.sum()), _pair_min_lengths(lengths, group))


def _swing_time(t_g: float, sums: _LengthSums, k: float, alpha: float) -> float:
    return t_g * (sums.n - alpha * sums.pairs) + k * (sums.total - alpha * sums.pair_min)


def _optimal_overlap(
    gait: GaitParams, sums: _LengthSums, t_g: float, k_min: float, base_duration_s: float
) -> float:
    need = _swing_time(t_g, sums, k_min, 0.0) - base_duration_s
    if need <= 0.0:
        return 0.0
    per_alpha = t_g * sums.pairs + k_min * sums.pair_min
    if per_alpha <= 0.0:  # nothing overlaps (wave): no overlap can shorten the swings
        return 0.0
    return float(min(gait.max_overlap, need / per_alpha))


def swing_time(gait: GaitParams, lengths: np.ndarray, k: float, alpha: float) -> float:
    """Stride duration of the swings alone for a time scale k and overlap alpha [s]."""
    t_g = gait.release_time_s + gait.grasp_time_s
    return _swing_time(t_g, _LengthSums.of(gait, lengths), k, alpha)


def optimal_overlap(gait: GaitParams, lengths: np.ndarray, base_duration_s: float) -> float:
    """Smallest overlap that lets the swings fit the base's duration (capped at max_overlap)."""
    k_min = QUINTIC_PEAK_RATIO / gait.swing_speed_limit_m_s
    t_g = gait.release_time_s + gait.grasp_time_s
    return _optimal_overlap(gait, _LengthSums.of(gait, lengths), t_g, k_min, base_duration_s)


def build_schedule(
    order: Sequence[str],
    path_lengths_m: dict[str, float],
    gait: GaitParams,
    base_duration_s: float,
) -> SwingSchedule:
    """Swing durations and start times of a stride (see the module docstring)."""
    order = tuple(order)
    lengths = np.array([path_lengths_m[l] for l in order], dtype=float)
    sums = _LengthSums.of(gait, lengths)
    k_min = QUINTIC_PEAK_RATIO / gait.swing_speed_limit_m_s
    t_g = gait.release_time_s + gait.grasp_time_s
    alpha = (
        _optimal_overlap(gait, sums, t_g, k_min, base_duration_s)
        if gait.overlap == "opt"
        else float(gait.overlap)
    )
    t_swing = _swing_time(t_g, sums, k_min, alpha)
    stride = max(base_duration_s, t_swing)
    n = sums.n
    group = overlap_group_size(gait.swing_order)
    denominator = sums.total - alpha * sums.pair_min
    k = (stride - t_g * (n - alpha * sums.pairs)) / denominator
    durations = t_g + k * lengths
    d = durations.tolist()
    starts = [0.0] * n
    t = 0.0
    for i in range(n):
        if i % group != 0:  # a group's later swing: alpha * shorter swing before the previous ends
            overlap = alpha * min(d[i - 1], d[i])
            starts[i] = starts[i - 1] + d[i - 1] - overlap
        else:
            starts[i] = t
        t = starts[i] + d[i]
    return SwingSchedule(
        order, alpha, float(k), durations, np.array(starts), float(t), t_swing > base_duration_s
    )


#: The canonical orders of each limb count: the policy's name, its limbs per side.
QUADRUPED_GAITS = ("amble", "trot")
HEXAPOD_GAITS = ("tripod", "ripple", "wave")
_GAIT_LIMBS = {name: 4 for name in QUADRUPED_GAITS} | {name: 6 for name in HEXAPOD_GAITS}


def canonical_gaits(n_limbs: int) -> tuple[str, ...]:
    """The canonical swing orders defined for a robot of ``n_limbs`` limbs."""
    return tuple(name for name, count in _GAIT_LIMBS.items() if count == n_limbs)


def _sides(robot: RobotSpec, policy: str) -> dict[str, list[str]]:
    """Per side, the limb names from hind to front (by mount x); refuses a robot the
    policy is not defined for, saying which policies it has."""
    count = _GAIT_LIMBS.get(policy)
    if count is None:
        raise ConfigError("gait.swing_order", f"no canonical order for {policy!r}")
    n = len(robot.limbs)
    own = canonical_gaits(n)
    others = ", ".join(("opt", *own))
    if n != count:
        raise ConfigError(
            "gait.swing_order",
            f"{policy} is a {count}-limb gait ({count // 2} limbs a side); robot "
            f"{robot.name!r} has {n} limbs: use {others}",
        )
    out = {}
    for side in ("left", "right"):
        limbs = sorted(
            (l for l in robot.limbs if l.side == side), key=lambda l: l.mount_position_m[0]
        )
        if len(limbs) != count // 2:
            raise ConfigError(
                "gait.swing_order",
                f"{policy} needs {count // 2} limbs a side; robot {robot.name!r} has "
                f"{len(limbs)} on its {side} side: use opt",
            )
        out[side] = [l.name for l in limbs]
    return out


def canonical_order(robot: RobotSpec, policy: str) -> tuple[str, ...]:
    """The canonical swing orders (see docs/planner.md for their Hildebrand diagrams).

    Quadrupeds (two limbs a side, hind H and front F, by mount x):

    * amble — lateral-sequence four-beat walk: LH, LF, RH, RF (the overlapping pairs are
      the ipsilateral hind-front pairs);
    * trot — diagonal pairs: LF, RH, then RF, LH (with overlap the diagonal limbs swing
      together).

    Hexapods (three limbs a side: hind 3, middle 2, front 1):

    * tripod — two alternating tripods, L1 R2 L3 then R1 L2 R3 (each an overlap group of
      three: with overlap 1 a tripod swings at once);
    * ripple — each side a back-to-front wave, the sides half a cycle apart: (L3, R2),
      (L2, R1), (L1, R3), each pair an overlap group;
    * wave — one limb at a time, back to front, left then right: L3 L2 L1 R3 R2 R1 (no
      overlap).

    Raises:
        ConfigError: the policy is not defined for the robot's limbs (the message lists
            the policies that are).
    """
    sides = _sides(robot, policy)
    left, right = sides["left"], sides["right"]
    if policy == "amble":
        return (left[0], left[1], right[0], right[1])
    if policy == "trot":
        return (left[1], right[0], right[1], left[0])
    hind, middle, front = 0, 1, 2
    if policy == "tripod":
        return (left[front], right[middle], left[hind], right[front], left[middle], right[hind])
    if policy == "ripple":
        return (left[hind], right[middle], left[middle], right[front], left[front], right[hind])
    return (left[hind], left[middle], left[front], right[hind], right[middle], right[front])


def all_orders(limbs: Sequence[str]) -> list[tuple[str, ...]]:
    """Every swing order of the limbs (24 for a quadruped), in a fixed order."""
    return list(itertools.permutations(limbs))

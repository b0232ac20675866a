"""Interlimb-parameterized whole-body coordination: swing order, phase overlap, durations.

A stride swings every limb once, in a swing order. Phase overlap is permitted only between
swings (1-2) and (3-4) (in general: swings 2j+1 and 2j+2); every other transition has zero
overlap, so swing 3 starts when swing 2 ends. The overlap of a pair is a fraction alpha of
the shorter swing of the pair: swing 2 starts ``alpha * min(T1, T2)`` before swing 1 ends.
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
        events = sorted({0.0, self.stride_duration_s, *self.starts_s, *self.ends_s})
        out = []
        for t0, t1 in zip(events[:-1], events[1:]):
            if t1 - t0 <= 1e-9:
                continue
            mid = 0.5 * (t0 + t1)
            swinging = frozenset(
                l for l, s, e in zip(self.order, self.starts_s, self.ends_s) if s <= mid < e
            )
            done = frozenset(l for l, e in zip(self.order, self.ends_s) if e <= mid)
            out.append((t0, t1, swinging, done))
        return out


def _pair_min_lengths(lengths: np.ndarray) -> float:
    """Sum over overlapping pairs (1-2), (3-4), ... of the shorter swing's path length."""
    return float(sum(min(lengths[i], lengths[i + 1]) for i in range(0, len(lengths) - 1, 2)))


def _n_pairs(n: int) -> int:
    return n // 2


def swing_time(gait: GaitParams, lengths: np.ndarray, k: float, alpha: float) -> float:
    """Stride duration of the swings alone for a time scale k and overlap alpha [s]."""
    t_g = gait.release_time_s + gait.grasp_time_s
    n = len(lengths)
    return t_g * (n - alpha * _n_pairs(n)) + k * (
        lengths.sum() - alpha * _pair_min_lengths(lengths)
    )


def optimal_overlap(gait: GaitParams, lengths: np.ndarray, base_duration_s: float) -> float:
    """Smallest overlap that lets the swings fit the base's duration (capped at max_overlap)."""
    k_min = QUINTIC_PEAK_RATIO / gait.swing_speed_limit_m_s
    t_g = gait.release_time_s + gait.grasp_time_s
    need = swing_time(gait, lengths, k_min, 0.0) - base_duration_s
    if need <= 0.0:
        return 0.0
    per_alpha = t_g * _n_pairs(len(lengths)) + k_min * _pair_min_lengths(lengths)
    return float(min(gait.max_overlap, need / per_alpha))


def build_schedule(
    order: Sequence[str],
    path_lengths_m: dict[str, float],
    gait: GaitParams,
    base_duration_s: float,
) -> SwingSchedule:
    """Swing durations and start times of a stride (see the module docstring)."""
    order = tuple(order)
    lengths = np.array([path_lengths_m[l] for l in order], dtype=float)
    alpha = (
        optimal_overlap(gait, lengths, base_duration_s)
        if gait.overlap == "opt"
        else float(gait.overlap)
    )
    k_min = QUINTIC_PEAK_RATIO / gait.swing_speed_limit_m_s
    t_swing = swing_time(gait, lengths, k_min, alpha)
    stride = max(base_duration_s, t_swing)
    t_g = gait.release_time_s + gait.grasp_time_s
    n = len(order)
    denominator = lengths.sum() - alpha * _pair_min_lengths(lengths)
    k = (stride - t_g * (n - alpha * _n_pairs(n))) / denominator
    durations = t_g + k * lengths
    starts = np.zeros(n)
    t = 0.0
    for i in range(n):
        if i % 2 == 1:  # second swing of a pair: starts alpha * shorter swing before the first ends
            overlap = alpha * min(durations[i - 1], durations[i])
            starts[i] = starts[i - 1] + durations[i - 1] - overlap
        else:
            starts[i] = t
        t = starts[i] + durations[i]
    return SwingSchedule(
        order, alpha, float(k), durations, starts, float(t), t_swing > base_duration_s
    )


def _quadrant(robot: RobotSpec) -> dict[tuple[str, str], str]:
    if len(robot.limbs) != 4:
        raise ConfigError("gait.swing_order", "amble and trot are defined for quadrupeds only")
    out: dict[tuple[str, str], str] = {}
    for side in ("left", "right"):
        limbs = sorted(
            (l for l in robot.limbs if l.side == side), key=lambda l: l.mount_position_m[0]
        )
        if len(limbs) != 2:
            raise ConfigError("gait.swing_order", "amble and trot need two limbs per side")
        out[(side, "hind")], out[(side, "front")] = limbs[0].name, limbs[1].name
    return out


def canonical_order(robot: RobotSpec, policy: str) -> tuple[str, ...]:
    """The canonical swing orders (see docs/planner.md for their Hildebrand diagrams).

    * amble — lateral-sequence four-beat walk: LH, LF, RH, RF (the overlapping pairs are
      the ipsilateral hind-front pairs);
    * trot — diagonal pairs: LF, RH, then RF, LH (with overlap the diagonal limbs swing
      together).
    """
    q = _quadrant(robot)
    if policy == "amble":
        return (q["left", "hind"], q["left", "front"], q["right", "hind"], q["right", "front"])
    if policy == "trot":
        return (q["left", "front"], q["right", "hind"], q["right", "front"], q["left", "hind"])
    raise ConfigError("gait.swing_order", f"no canonical order for {policy!r}")


def all_orders(limbs: Sequence[str]) -> list[tuple[str, ...]]:
    """Every swing order of the limbs (24 for a quadruped), in a fixed order."""
    return list(itertools.permutations(limbs))

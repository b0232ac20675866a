"""Seeded generator of randomized handrail courses ("Evaluation Scenarios").

Successive pairs are offset by U[0.275, 0.325] m in x, U[-0.15, 0.15] m in y and
U[-0.1, 0.1] m in z; within a pair the y-separation is U[1.6, 2.0] m and the relative
x and z offsets are U[-0.15, 0.15] m; each handrail is independently rotated by
R = Rz(yaw) Ry(pitch) Rx(roll) with each angle U[-22.5, 22.5] deg. Offsets apply to the
anchor positions (grasp points); a pair's reference point is the midpoint of its two
anchors, and pair 0's reference point is the world origin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.spatial.transform import Rotation

from microgait.constants import TRAVERSAL_M
from microgait.courses.anchors import Anchor, Course
from microgait.errors import ConfigError

#: Largest course (and study) seed: seeds are stored as SQLite INTEGER (signed 64-bit).
MAX_SEED = 2**63 - 1
#: Most handrail pairs of one course (a 10 m course has about 50).
MAX_PAIRS = 10_000


@dataclass(frozen=True)
class CourseParams:
    """Distributions of a course (defaults: the paper's). Ranges are (low, high)."""

    pair_dx_m: tuple[float, float] = (0.275, 0.325)
    pair_dy_m: tuple[float, float] = (-0.15, 0.15)
    pair_dz_m: tuple[float, float] = (-0.1, 0.1)
    separation_y_m: tuple[float, float] = (1.6, 2.0)
    in_pair_dx_m: tuple[float, float] = (-0.15, 0.15)
    in_pair_dz_m: tuple[float, float] = (-0.15, 0.15)
    max_rotation_deg: float = 22.5
    #: Distance the robot must travel [m]; the course covers it plus the start stance.
    traversal_m: float = TRAVERSAL_M
    #: Extra course length beyond the start stance and the traversal [m].
    margin_m: float = 3.0
    #: Handrail box half extents in the anchor frame: along the rail, across, thickness [m].
    rail_half_size_m: tuple[float, float, float] = (0.06, 0.025, 0.015)

    def __post_init__(self) -> None:
        for name in (
            "pair_dx_m",
            "pair_dy_m",
            "pair_dz_m",
            "separation_y_m",
            "in_pair_dx_m",
            "in_pair_dz_m",
        ):
            lo, hi = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise ConfigError(f"course.{name}", "must be a finite range (low <= high)")
        if self.pair_dx_m[0] <= 0:
            raise ConfigError("course.pair_dx_m", "pairs must advance (low > 0)")
        if not 0 <= self.max_rotation_deg < 90:
            raise ConfigError("course.max_rotation_deg", "must lie in [0, 90)")
        if not (math.isfinite(self.traversal_m) and self.traversal_m > 0):
            raise ConfigError("course.traversal_m", "must be finite and positive")
        if not (math.isfinite(self.margin_m) and self.margin_m >= 0):
            raise ConfigError("course.margin_m", "must be finite and >= 0")
        if len(self.rail_half_size_m) != 3 or not all(
            math.isfinite(h) and h > 0 for h in self.rail_half_size_m
        ):
            raise ConfigError("course.rail_half_size_m", "must be three finite positive numbers")
        if self.n_pairs > MAX_PAIRS:
            raise ConfigError(
                "course.pair_dx_m",
                f"{self.n_pairs} handrail pairs needed (at most {MAX_PAIRS}): raise the low end",
            )

    @property
    def n_pairs(self) -> int:
        """Pairs needed so that even the shortest spacing covers the whole course."""
        return int(math.ceil((self.traversal_m + self.margin_m) / self.pair_dx_m[0])) + 1


def course_rng(seed: int) -> np.random.Generator:
    """The course's random stream: derived from its seed through SeedSequence."""
    return np.random.default_rng(np.random.SeedSequence(seed))


def _rotation_quat(rng: np.random.Generator, max_deg: float) -> np.ndarray:
    yaw, pitch, roll = np.radians(rng.uniform(-max_deg, max_deg, size=3))
    x, y, z, w = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat()
    return np.array([w, x, y, z])


def generate_course(seed: int, params: CourseParams | None = None) -> Course:
    """Generate the course of ``seed`` (same seed, same course).

    Raises:
        ConfigError: negative, non-integer or too large (> MAX_SEED) seed.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError("seed", f"must be a non-negative integer, got {seed!r}")
    if seed > MAX_SEED:
        raise ConfigError("seed", f"must be at most {MAX_SEED}, got {seed}")
    params = params or CourseParams()
    rng = course_rng(int(seed))
    anchors: list[Anchor] = []
    reference = np.zeros(3)
    for pair in range(params.n_pairs):
        if pair > 0:
            reference = reference + np.array(
                [
                    rng.uniform(*params.pair_dx_m),
                    rng.uniform(*params.pair_dy_m),
                    rng.uniform(*params.pair_dz_m),
                ]
            )
        separation = rng.uniform(*params.separation_y_m)
        dx = rng.uniform(*params.in_pair_dx_m)
        dz = rng.uniform(*params.in_pair_dz_m)
        half = 0.5 * np.array([dx, separation, dz])
        sides: tuple[tuple[Literal["left", "right"], float], ...] = (("left", 1.0), ("right", -1.0))
        for side, sign in sides:
            anchors.append(
                Anchor(
                    id=len(anchors),
                    pair=pair,
                    side=side,
                    position=reference + sign * half,
                    quaternion=_rotation_quat(rng, params.max_rotation_deg),
                )
            )
    return Course(seed=int(seed), anchors=tuple(anchors), rail_half_size_m=params.rail_half_size_m)

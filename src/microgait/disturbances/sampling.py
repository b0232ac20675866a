"""The random streams of a trial's disturbances, and the draws made from them.

Every disturbance of a trial draws from its own stream,
``SeedSequence([study_seed, course_seed, STREAM, index])``: ``STREAM`` names the use
(impulses, pose noise) and ``index`` is the disturbance's place in its table. The
streams do not depend on the robot, the gait or the disturbance's size, so every
condition and every level of a robustness curve meets the impacts at the same times from
the same directions on a course (common random numbers: the pairing stays tight), and a
trial is bitwise reproducible from its two seeds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from microgait.disturbances.spec import ImpulseSpec, NoiseSpec

#: Stream numbers (the third entropy word of a disturbance's SeedSequence).
IMPULSE_STREAM = 1
NOISE_STREAM = 2


def disturbance_rng(
    study_seed: int, course_seed: int, stream: int, index: int
) -> np.random.Generator:
    """The generator of one disturbance of one trial (see the module docstring)."""
    sequence = np.random.SeedSequence([int(study_seed), int(course_seed), stream, index])
    return np.random.default_rng(sequence)


@dataclass(frozen=True)
class Impact:
    """One drawn impact."""

    time_s: float
    """When it is due [s] (applied from the first monitoring chunk at or after it)."""
    force_n: np.ndarray
    """(3,) world-frame force [N]."""


def _direction(spec: ImpulseSpec, rng: np.random.Generator) -> np.ndarray:
    """A unit vector of the spec's direction distribution (always two normal draws and
    one uniform, whatever the distribution, so that the stream's use is the same)."""
    gauss = rng.standard_normal(3)
    coin = rng.random()
    if spec.direction == "fixed":
        assert spec.direction_vector is not None
        v = np.asarray(spec.direction_vector, dtype=float)
    elif spec.direction == "horizontal":
        angle = 2.0 * math.pi * coin
        v = np.array([math.cos(angle), math.sin(angle), 0.0])
    elif spec.direction == "vertical":
        v = np.array([0.0, 0.0, 1.0 if coin < 0.5 else -1.0])
    else:
        v = gauss
    norm = float(np.linalg.norm(v))
    return v / norm if norm > 0.0 else np.array([1.0, 0.0, 0.0])


def _magnitude(spec: ImpulseSpec, rng: np.random.Generator) -> float:
    """A force magnitude [N] (one uniform draw whatever the distribution)."""
    u = rng.random()
    centre, spread = spec.magnitude_n, spec.magnitude_spread_n
    if spec.magnitude_distribution == "uniform":
        value = centre + spread * (2.0 * u - 1.0)
    elif spec.magnitude_distribution == "normal":
        from scipy.special import ndtri

        value = centre + spread * float(ndtri(min(max(u, 1e-300), 1.0 - 1e-16)))
    elif spec.magnitude_distribution == "exponential":
        value = -centre * math.log1p(-u)
    else:
        value = centre
    return max(0.0, value)


class ImpactStream:
    """The impacts of one impulse disturbance, drawn lazily in time order.

    Each impact takes, in this order: the exponential gap to it, its magnitude, its
    direction. The magnitude is a quantile of one uniform draw, so a robustness level
    that scales ``magnitude_n`` scales every impact and leaves its time and direction.
    """

    def __init__(self, spec: ImpulseSpec, rng: np.random.Generator) -> None:
        self.spec = spec
        self.rng = rng
        self._next = self._draw(spec.start_s)

    def _draw(self, after_s: float) -> Impact:
        gap = self.rng.exponential(1.0 / self.spec.rate_hz)
        magnitude = _magnitude(self.spec, self.rng)
        direction = _direction(self.spec, self.rng)
        return Impact(after_s + float(gap), magnitude * direction)

    def due(self, time_s: float) -> list[Impact]:
        """The impacts due at or before ``time_s`` not yet returned."""
        out = []
        while self._next.time_s <= time_s:
            out.append(self._next)
            self._next = self._draw(self._next.time_s)
        return out


class PoseNoise:
    """Draws the base-pose estimate error: a position error and a rotation vector."""

    def __init__(self, spec: NoiseSpec, rng: np.random.Generator) -> None:
        self.spec = spec
        self.rng = rng

    def draw(self) -> tuple[np.ndarray, np.ndarray]:
        """(3,) position error [m] and (3,) rotation-vector error [rad], world frame."""
        sample = self.rng.standard_normal(6)
        return sample[:3] * self.spec.position_std_m, sample[3:] * self.spec.rotation_std_rad

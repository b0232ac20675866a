"""A monitor probe's set-up and its record (:mod:`microgait.execution.monitor_probe`).

:func:`draw_setup` draws what a probe loads (course, posture, the holding limbs, the
external wrench) from ``SeedSequence([seed, index])``; :class:`ProbeCase` is the set-up
with its simulated outcome, what the calibration (:mod:`microgait.execution.
monitor_calibration`) reads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from microgait.execution.monitor import MonitorSettings, StanceSet, stance_wrench_set
from microgait.robots.spec import RobotSpec

#: Range of the final wrench size [N] (normalized space, torques over L = 1 m).
LOAD_RANGE_N = (10.0, 2000.0)


@dataclass(frozen=True)
class ProbeCase:
    """One probe's set-up and its simulated outcome.

    Attributes:
        index: probe number; course_seed: the course; holding: the limbs that grasp.
        points: (n, 3) contact points of the holding grippers (rail surface, world) [m].
        normals: (n, 3) their anchor normals. com: (3,) robot COM when the load starts [m].
        direction: (6,) unit direction of the external wrench in (f, tau / L), torque
            about the COM. load_n: final size of the external wrench [N].
        let_go: the stance did not hold the load; let_go_load_n: the size when it let go (or
            where the pulse stood then).
        why: what let go (a gripper, the base), or "".
    """

    index: int
    course_seed: int
    holding: tuple[str, ...]
    points: np.ndarray
    normals: np.ndarray
    com: np.ndarray
    direction: np.ndarray
    load_n: float
    let_go: bool
    let_go_load_n: float | None
    why: str

    @property
    def required_wrench(self) -> np.ndarray:
        """(6,) the wrench the contacts must supply at the final load (``-W_ext``),
        physical units (torque about :attr:`com` [N m], L = 1 m)."""
        return -self.load_n * self.direction

    def wrench_set(self, robot: RobotSpec, settings: MonitorSettings) -> StanceSet:
        """The monitor's feasible set of this stance (every holding gripper engaged)."""
        engaged = np.ones(len(self.points), dtype=bool)
        return stance_wrench_set(self.points, self.normals, engaged, self.com, robot, settings)


@dataclass(frozen=True)
class ProbeSetup:
    """What one probe loads: the course, posture, holding limbs (indices) and the load."""

    course_seed: int
    base_height_m: float
    stance_length_m: float
    holding: tuple[int, ...]
    direction: np.ndarray
    load_n: float


def draw_setup(robot: RobotSpec, index: int, seed: int) -> ProbeSetup:
    """The random set-up of probe ``index`` of probe set ``seed``."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, index]))
    course_seed = int(rng.integers(0, 2**31 - 1))
    height = float(rng.uniform(0.6, 0.9))
    stance_length = float(rng.uniform(0.6, 1.2))
    n_hold = int(rng.integers(2, len(robot.limbs) + 1))  # 2 to every limb
    holding = tuple(sorted(rng.choice(len(robot.limbs), size=n_hold, replace=False).tolist()))
    direction = rng.normal(size=6)
    direction /= np.linalg.norm(direction)
    lo, hi = LOAD_RANGE_N
    load = float(math.exp(rng.uniform(math.log(lo), math.log(hi))))
    return ProbeSetup(course_seed, height, stance_length, holding, direction, load)

"""What a stride starts from and what the planner hands to execution: the grasps, the
stance, the feasible stride plan (:mod:`microgait.planning.stride` plans it)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from microgait.courses.anchors import Anchor
    from microgait.planning.base_trajectory import BaseTrajectory
    from microgait.planning.coordination import SwingSchedule
    from microgait.planning.repair import Modification
    from microgait.planning.swing import SwingPlan


@dataclass(frozen=True)
class LimbContact:
    """A grasped anchor and the gripper's pose on it (world frame, as measured)."""

    anchor: Anchor
    position: np.ndarray
    rotation: np.ndarray


@dataclass(frozen=True)
class StanceState:
    """Where a stride starts: the planned base pose, the grasps and the joint targets."""

    base_position: np.ndarray
    base_rotation: np.ndarray
    contacts: dict[str, LimbContact]
    q: np.ndarray


@dataclass
class StridePlan:
    """A feasible stride, ready for execution.

    Attributes:
        schedule: swing order, overlap, swing windows and stride duration.
        base: the base trajectory over the stride.
        swings: per limb, its swing (time 0 = the swing's start).
        targets: per limb, the anchor it re-grasps.
        times: (n,) planning-rate sample times [s], from 0 to the stride duration.
        q: (n, n_joints) joint targets at ``times`` [rad] (limbs in spec order).
        score: duration-weighted contact configuration score of the stride.
        configurations: (t0, t1, score) of each contact configuration.
        modifications: what the plan modification module changed (empty: nominal).
        nominal_failure: why the unmodified plan failed (None when it did not).
    """

    schedule: SwingSchedule
    base: BaseTrajectory
    swings: dict[str, SwingPlan]
    targets: dict[str, Anchor]
    times: np.ndarray
    q: np.ndarray
    score: float
    configurations: list[tuple[float, float, float]]
    modifications: list[Modification] = field(default_factory=list)
    nominal_failure: str | None = None

    @property
    def duration_s(self) -> float:
        return self.schedule.stride_duration_s


#: Per limb, a gripper target pose: position (3,) [m] and rotation (3, 3), world frame.
Poses = dict[str, tuple[np.ndarray, np.ndarray]]

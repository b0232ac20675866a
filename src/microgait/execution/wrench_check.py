"""Eq. (1) during execution: the whole-body wrench against the current stance's set.

Every monitoring chunk (10 ms) the executor asks :class:`WrenchCheck` whether the
motion-induced whole-body wrench (world frame, torque about the robot COM; the recorder's
moving average over ``monitor_window_s``) lies in the feasible contact wrench set of the
grippers that touch a rail. The set is rebuilt only when that stance changes
(:class:`~microgait.execution.monitor.WrenchMonitor`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from microgait.execution.monitor import WrenchMonitor

if TYPE_CHECKING:
    from microgait.planning.stride import LimbContact

#: One touching gripper in a stance key: its limb's name and whether it is engaged.
StanceKey = tuple[tuple[str, bool], ...]


class WrenchCheck:
    """The wrench condition of one trial, with the statistics the result reports.

    Args:
        monitor: the trial's wrench monitor (its set model and threshold).
        limb_names: the robot's limbs in spec order.
        chunk_s: the time one check stands for [s] (counted in ``time_outside_s``).

    Attributes:
        min_margin: the smallest margin seen [N] (inf before the first check).
        time_outside_s: the time the wrench spent outside the set [s].
    """

    def __init__(self, monitor: WrenchMonitor, limb_names: Sequence[str], chunk_s: float) -> None:
        self.monitor = monitor
        self.limb_names = limb_names
        self.chunk_s = chunk_s
        self.min_margin = float("inf")
        self.time_outside_s = 0.0

    @staticmethod
    def stance_key(
        limb_names: Sequence[str], stance: np.ndarray, touching: np.ndarray, engaged: np.ndarray
    ) -> StanceKey:
        """The touching grippers and whether each is engaged: a stance limb always (its
        grasp monitor watches the touch), a swinging one while its touch sensor reads a
        force, engaged when its adhesion is on."""
        key = []
        for k, name in enumerate(limb_names):
            if stance[k]:
                key.append((name, True))
            elif touching[k]:
                key.append((name, bool(engaged[k])))
        return tuple(key)

    def stance_contacts(
        self,
        key: StanceKey,
        stance: np.ndarray,
        contacts: dict[str, LimbContact],
        gripper_centres: np.ndarray,
        stride_anchors: list[tuple[Any, ...]],
    ) -> dict[str, tuple[np.ndarray, np.ndarray, bool]]:
        """Gripper centre, anchor normal and engagement of every limb in ``key``: a stance
        limb at its measured grasp, a touching swing limb at its gripper centre on the
        nearest of the anchors it may touch this stride (held or targeted)."""
        out = {}
        for name, engaged in key:
            k = self.limb_names.index(name)
            if stance[k]:
                c = contacts[name]
                out[name] = (c.position, c.anchor.normal, True)
                continue
            centre = gripper_centres[k].copy()
            anchors = stride_anchors[k] if stride_anchors else (contacts[name].anchor,)
            anchor = min(anchors, key=lambda a: float(np.linalg.norm(a.position - centre)))
            out[name] = (centre, anchor.normal, engaged)
        return out

    def check(
        self,
        key: StanceKey,
        contacts_of: Any,
        com: np.ndarray,
        wrench_world: np.ndarray,
        exact: bool,
        others: np.ndarray | None = None,
    ) -> float | None:
        """Check one chunk; returns the residual [N] when the stance cannot supply the
        wrench (the trial ends as ``wrench_infeasible``), else None.

        Args:
            key: the stance (:meth:`stance_key`).
            contacts_of: called with ``key`` to get its contacts when the set must be
                rebuilt (:meth:`stance_contacts`).
            com: the robot COM (world) [m].
            wrench_world: the whole-body wrench (world, torque about ``com``).
            exact: compute every margin (the time series records it); otherwise a query
                is skipped where a bound proves it would change nothing: no new minimum,
                no failure, not outside the set (a 1e-6 N slack covers the rounding of the
                bound).
            others: the estimated W_others of known disturbances (world, torque about
                ``com``; None: none known), added to the motion wrench: Eq. (1) checks
                ``W_motion + W_others`` (:mod:`microgait.disturbances.application`).
        """
        if others is not None:
            wrench_world = wrench_world + others
        monitor = self.monitor
        if not exact:
            bound = monitor.lower_bound(key, com, wrench_world) - 1e-6
            if bound >= self.min_margin and bound >= -monitor.threshold and bound >= 0.0:
                return None
        if not monitor.current(key):
            monitor.rebuild(key, contacts_of(key), com)
        margin = monitor.margin(com, wrench_world)
        self.min_margin = min(self.min_margin, margin)
        if margin < 0.0:
            self.time_outside_s += self.chunk_s
        if monitor.infeasible(margin):
            return -margin
        return None

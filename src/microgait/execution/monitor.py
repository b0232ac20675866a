"""Locomotion stability monitor: grasp success and dynamic (wrench) feasibility.

* Grasp: every stance gripper must keep touching its rail. The touch sensor (normal
  force in a sphere around the gripper) and the proximity sensor (a rangefinder along the
  gripper axis) are read every step; a stance gripper with no touch and a range beyond
  :data:`DETACH_RANGE_M` for :data:`DETACH_STEPS` consecutive steps is lost.
* Dynamics: the estimated motion-induced whole-body wrench (rate of change of the
  robot's momentum, 0.1 s moving average, about the base origin in the base frame) is
  compared with the feasible contact wrench set of the current stance contacts; a
  residual (distance outside the set) above the stability threshold means the contacts
  cannot supply the motion. The threshold absorbs what the point-contact model leaves
  out: the small moments the gripper's contact patch and wrist carry, without which a
  two-contact set has no moment capacity about the line through its contacts.

Either condition pauses the task: the trial ends with ``grasp_lost`` or
``wrench_infeasible``.
"""

from __future__ import annotations

import numpy as np

from microgait.wrench import ContactModel, FeasibleWrenchSet

#: Proximity reading beyond which a non-touching gripper counts as detached [m].
DETACH_RANGE_M = 0.005
#: Consecutive steps of lost contact before a grasp counts as lost (debounce chatter).
DETACH_STEPS = 20
#: How often the wrench condition is evaluated [steps].
WRENCH_CHECK_EVERY = 10
#: How often the feasible set is rebuilt while the base moves [steps].
WRENCH_SET_REFRESH = 50


class GraspMonitor:
    """Debounced detachment detection from touch and proximity sensors."""

    def __init__(self, n_limbs: int) -> None:
        self.lost_steps = np.zeros(n_limbs, dtype=int)

    def update(self, touch: np.ndarray, proximity: np.ndarray, stance: np.ndarray) -> int | None:
        """Returns the index of a lost stance gripper, or None.

        Args:
            touch: (n,) touch sensor readings [N]; proximity: (n,) rangefinder [m] (-1: no hit).
            stance: (n,) bool, which limbs should be holding.
        """
        detached = (touch <= 0.0) & ((proximity < 0.0) | (proximity > DETACH_RANGE_M)) & stance
        self.lost_steps = np.where(detached, self.lost_steps + 1, 0)
        lost = np.flatnonzero(self.lost_steps >= DETACH_STEPS)
        return int(lost[0]) if len(lost) else None


class WrenchMonitor:
    """The wrench condition W_motion in W_feasible (Eq. 1) for the current stance."""

    def __init__(self, contact_model: ContactModel, residual_threshold_n: float) -> None:
        self.model = contact_model
        self.threshold = residual_threshold_n
        self._set: FeasibleWrenchSet | None = None
        self._key: tuple | None = None
        self._age = 0
        self.last_margin = float("nan")

    def margin(
        self,
        stance_key: tuple,
        contact_points_base: np.ndarray,
        normals_base: np.ndarray,
        wrench_base: np.ndarray,
    ) -> float:
        """Fast margin [N] of ``wrench_base`` (6,) for contacts given in the base frame."""
        if self._set is None or stance_key != self._key or self._age >= WRENCH_SET_REFRESH:
            self._set = FeasibleWrenchSet(contact_points_base, normals_base, self.model)
            self._key = stance_key
            self._age = 0
        self._age += WRENCH_CHECK_EVERY
        self.last_margin = float(self._set.fast_margin(wrench_base))
        return self.last_margin

    def infeasible(self, margin: float) -> bool:
        """The residual (distance outside the set, ``-margin``) exceeds the threshold."""
        return -margin > self.threshold

"""Grasp success during execution: a stance gripper that stops touching its rail and
moves away from it is lost.

The touch sensor (normal force in a sphere around the gripper) is read every step, the
proximity (a ray along the gripper axis, :mod:`microgait.execution.proximity`) where touch
is gone; a stance gripper with no touch and a range beyond :data:`DETACH_RANGE_M` for
:data:`DETACH_STEPS` consecutive steps is lost, and the trial ends as ``grasp_lost``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: Proximity reading beyond the gripper surface at which a non-touching gripper counts as
#: detached [m] (the rangefinder measures from the gripper centre).
DETACH_RANGE_M = 0.005
#: Consecutive steps of lost contact before a grasp counts as lost (debounce chatter).
DETACH_STEPS = 20


class GraspMonitor:
    """Debounced detachment detection from touch and proximity sensors."""

    def __init__(self, n_limbs: int, gripper_radius_m: float) -> None:
        self.lost_steps = np.zeros(n_limbs, dtype=int)
        self.range_limit = gripper_radius_m + DETACH_RANGE_M

    def _all_held(self, stance: np.ndarray) -> int | None:
        """Every stance grasp held through the block: a run that ended exactly at the
        last block's end may already be long enough; the counts restart."""
        held_too_long = np.flatnonzero(stance & (self.lost_steps >= DETACH_STEPS))
        self.lost_steps[:] = 0
        return int(held_too_long[0]) if len(held_too_long) else None

    def update_block(
        self,
        touch: np.ndarray,
        proximity: np.ndarray | Callable[[int], float],
        stance: np.ndarray,
    ) -> int | None:
        """Returns the index of a lost stance gripper, or None.

        Args:
            touch: (n, L) touch readings [N] of n consecutive steps.
            proximity: (n, L) range readings [m] (-1: nothing in range), or a function
                giving gripper k's range at the block's end, called only for the stance
                grippers that lost touch in the block (the rays are cast on demand,
                execution/proximity.py).
            stance: (L,) bool, which limbs should be holding (constant over the block).
        """
        no_touch = touch <= 0.0
        if callable(proximity):
            if not (no_touch & stance).any():  # the common case: every grasp touches
                return self._all_held(stance)
            ranges = np.zeros(touch.shape[1])
            for j in np.flatnonzero(stance & no_touch.any(axis=0)):
                ranges[j] = proximity(int(j))
            far = (ranges < 0.0) | (ranges > self.range_limit)
            detached = no_touch & far
        else:
            detached = no_touch & ((proximity < 0.0) | (proximity > self.range_limit))
        if not (detached & stance).any():  # the common case: every stance grasp holds
            return self._all_held(stance)
        lost: int | None = None
        for k in range(detached.shape[1]):
            if not stance[k]:
                self.lost_steps[k] = 0
                continue
            column = detached[:, k]
            ok_rows = np.flatnonzero(~column)
            if len(ok_rows) == 0:
                self.lost_steps[k] += len(column)
                longest = int(self.lost_steps[k])
            else:
                leading = int(ok_rows[0])
                longest = max(int(self.lost_steps[k]) + leading, _longest_run(column))
                self.lost_steps[k] = len(column) - 1 - int(ok_rows[-1])
            if longest >= DETACH_STEPS and lost is None:
                lost = k
        return lost


def _longest_run(column: np.ndarray) -> int:
    """Longest run of True in a 1-D bool array."""
    if not column.any():
        return 0
    edges = np.flatnonzero(np.diff(np.concatenate([[0], column.astype(np.int8), [0]])))
    return int((edges[1::2] - edges[::2]).max())

"""How a trial's loop ends early: a failure with its reason, or the traversal reached.

Both are exceptions raised inside a stride (by the loop, an event or a monitoring chunk)
and caught by :meth:`~microgait.execution.trial.TrialRunner.stride`, which records the
result; ``Contacts`` is the per-limb grasp map the stride passes around.
"""

from __future__ import annotations

import mujoco

from microgait.outcome import FailureReason
from microgait.planning.stride import LimbContact

#: Per limb, its grasp (anchor and measured gripper pose).
Contacts = dict[str, LimbContact]


class TrialEnd(Exception):
    """A failure that ends the trial."""

    def __init__(self, reason: FailureReason, detail: str) -> None:
        self.reason = reason
        self.detail = detail


class Traversed(Exception):
    """The base reached the traversal distance (mid-stride)."""


def bad_state(data: mujoco.MjData) -> TrialEnd:
    """The end of a trial whose step raised one of MuJoCo's bad-state counters."""
    return TrialEnd(
        FailureReason.DIVERGED, f"non-finite or huge state or control at t={data.time:.3f} s"
    )

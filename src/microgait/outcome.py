"""Why a trial ended: the failure reasons every layer reports and the study tabulates.

The planner, the executor and the study runner raise or record these values; the ledger
stores their strings, so the values never change.
"""

from __future__ import annotations

from enum import Enum


class FailureReason(str, Enum):
    """Why a trial failed (a successful trial has no reason)."""

    #: no feasible stride plan among the plan modification module's candidates
    PLANNING = "planning"
    #: a gripper detached, missed its re-grasp, or no limb was holding
    GRASP_LOST = "grasp_lost"
    #: the whole-body wrench left the feasible contact wrench set (Eq. 1)
    WRENCH_INFEASIBLE = "wrench_infeasible"
    #: two links of the robot touched (in simulation or, planned, predicted)
    SELF_COLLISION = "self_collision"
    #: a limb touched a rail other than its gripper's anchors
    RAIL_COLLISION = "rail_collision"
    #: MuJoCo reported a non-finite or huge state or control
    DIVERGED = "diverged"
    #: the wall-time or simulated-time budget ran out
    TIMEOUT = "timeout"
    #: the worker process running the trial died
    WORKER_LOST = "worker_lost"
    #: the trial function raised or returned a malformed result
    ERROR = "error"

    def __str__(self) -> str:
        return self.value


#: Every failure reason, in the order the study's tables list them.
FAILURE_REASONS: tuple[str, ...] = tuple(reason.value for reason in FailureReason)

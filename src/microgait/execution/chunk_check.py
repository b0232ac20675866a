"""The 10 ms monitoring chunk: divergence, the time series, the grasps, collisions and
Eq. (1), progress and budgets, the traversal.

:func:`check_chunk` runs at the chunk ends the compiled loop hands over
(:mod:`microgait.execution.quiet_chunks` settles the others), :func:`check_wrench` is the
wrench condition of Eq. (1) in the world frame about the robot COM
(:mod:`microgait.execution.wrench_check`), :func:`sample_series` one sample of the time
series (:mod:`microgait.execution.series`).
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from microgait.execution._jit_loop import forbidden_contact
from microgait.execution.options import CHUNK_STEPS
from microgait.execution.trial_end import Contacts, Traversed, TrialEnd
from microgait.execution.wrench_check import WrenchCheck
from microgait.outcome import FailureReason

if TYPE_CHECKING:
    from microgait.execution.trial import TrialRunner


def check_chunk(
    runner: TrialRunner, n_done: int, contacts: Contacts, frame_every: int, progress_every: int
) -> None:
    """Monitors and bookkeeping for the steps recorded since the last chunk."""
    data, opts = runner.data, runner.options
    rec = runner.recorder
    if runner.disturbance is not None:
        runner.disturbance.update()
    lo = rec.take_unchecked(n_done)
    # divergence: MuJoCo's auto-reset is disabled; a bad state ends the trial
    if not np.isfinite(data.qacc).all():
        raise TrialEnd(
            FailureReason.DIVERGED, f"non-finite or huge acceleration at t={data.time:.3f} s"
        )
    if opts.record_every and runner.steps % opts.record_every < CHUNK_STEPS:
        sample_series(runner, n_done)
    lost = runner.grasp_monitor.update_block(
        rec.touch(lo, n_done), runner.gripper_range, runner.grippers.stance
    )
    if lost is not None:
        name = runner.limb_names[lost]
        raise TrialEnd(FailureReason.GRASP_LOST, f"limb {name} detached at t={data.time:.3f} s")
    # the compiled loop's copy of the rule reads the contact list in place, at a small
    # fraction of the Python check's cost: the Python check names the contact only where
    # it says there may be one (the Python loop keeps the Python check alone)
    quiet = runner.quiet
    if runner.collisions.enabled and (not quiet.fast_path or forbidden_contact(quiet.tuple)):
        collision = runner.collisions.check(data)
        if collision is not None:
            raise TrialEnd(FailureReason(collision.reason), collision.detail)
    check_wrench(runner, contacts, rec.filtered_wrench(n_done - 1, rec.monitor_window))
    if frame_every and opts.frame_callback and runner.steps % frame_every < CHUNK_STEPS:
        opts.frame_callback(runner.model, data)
    if runner.steps % progress_every < CHUNK_STEPS:
        if opts.progress:
            opts.progress(runner.distance(), runner.strides, data.time)
        wall_budget, sim_budget = opts.wall_time_budget_s, runner.sim_budget_s
        wall0 = runner.wall0 if runner.wall0 is not None else time.perf_counter()
        if wall_budget is not None and time.perf_counter() - wall0 > wall_budget:
            raise TrialEnd(FailureReason.TIMEOUT, f"wall-time budget {wall_budget:g} s exceeded")
        if sim_budget is not None and data.time > sim_budget:
            raise TrialEnd(
                FailureReason.TIMEOUT, f"simulated-time budget {sim_budget:g} s exceeded"
            )
    if runner.distance() >= runner.options.traversal_m:
        raise Traversed


def sample_series(runner: TrialRunner, n_done: int) -> None:
    """One sample of the time series (see :data:`microgait.execution.series.SIGNALS`)."""
    data, idx, rec = runner.data, runner.index, runner.recorder
    wrench = rec.filtered_wrench(n_done - 1)
    runner.series_builder.append(
        time=data.time,
        stride=runner.strides,
        distance=runner.distance(),
        speed=float(np.linalg.norm(data.qvel[0:3])),
        base_position=data.qpos[0:3],
        base_quaternion=data.qpos[3:7],
        base_linear_velocity=data.qvel[0:3],
        base_angular_velocity=data.qvel[3:6],
        joint_position=data.qpos[idx.qpos_slice],
        joint_velocity=data.qvel[idx.dof_slice],
        joint_torque=data.actuator_force[idx.motor_slice],
        holding=runner.grippers.stance,
        adhesion=data.ctrl[idx.adhesion],
        touch=data.sensordata[idx.touch_adr],
        wholebody_wrench=wrench if wrench is not None else np.full(6, np.nan),
        swing_wrench=rec.swing_wrench(n_done - 1, n_done)[0],
        margin=runner.wrench_monitor.last_margin,
    )


def check_wrench(runner: TrialRunner, contacts: Contacts, wrench_world: np.ndarray | None) -> None:
    """Eq. (1) for the current stance, in the world frame about the robot COM."""
    if wrench_world is None:
        return
    if not runner.grippers.stance.any():
        raise TrialEnd(FailureReason.GRASP_LOST, "no limb is holding")
    data, idx = runner.data, runner.index
    key = WrenchCheck.stance_key(
        runner.limb_names,
        runner.grippers.stance,
        runner.touching(),
        data.ctrl[idx.adhesion] > 0.0,
    )
    check = runner.wrench_check
    residual = check.check(
        key,
        lambda key: check.stance_contacts(
            key,
            runner.grippers.stance,
            contacts,
            data.site_xpos[idx.ee_site],
            runner.stride_anchors,
        ),
        data.subtree_com[idx.base_body],
        wrench_world,
        exact=bool(runner.options.record_every),
        others=None
        if runner.disturbance is None
        else runner.disturbance.others(
            data.subtree_com[idx.base_body], runner.recorder.monitor_window * runner.dt
        ),
    )
    runner.quiet.after_wrench_check(runner.wrench_monitor, check, runner.limb_names)
    if residual is not None:
        raise TrialEnd(
            FailureReason.WRENCH_INFEASIBLE,
            f"wrench residual {residual:.1f} N at t={data.time:.3f} s",
        )

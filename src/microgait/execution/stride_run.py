"""One stride at 1 kHz: the joint splines, the loop between events, the gripper events.

:func:`execute_stride` runs a planned stride on a :class:`~microgait.execution.trial.TrialRunner`:
the whole-body targets splined to 1 kHz, the compiled loop
(:mod:`microgait.execution.kernel`) between two events (a gripper event, a monitoring
chunk it could not prove quiet, and a swing-feedback step where the loop does not run the
feedback itself), :func:`apply_event` at each gripper
event (:mod:`microgait.execution.grippers`) with the rebase after a re-grasp, and the
monitors (:mod:`microgait.execution.chunk_check`) at the chunks that need them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from microgait.execution import chunk_check, feedback
from microgait.execution.grippers import Event, GripperEvent, stride_events
from microgait.execution.joint_targets import stride_targets
from microgait.execution.options import CHUNK_STEPS
from microgait.execution.trial_end import Contacts, TrialEnd, bad_state
from microgait.outcome import FailureReason
from microgait.planning.stride import StanceState, StridePlan

if TYPE_CHECKING:
    from microgait.execution.trial import TrialRunner


def joint_splines(
    runner: TrialRunner, plan: StridePlan, n_steps: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The stride's 1 kHz joint targets and their rates (:mod:`~microgait.execution.joint_targets`)."""
    return stride_targets(plan.times, plan.q, n_steps, runner.dt)


def execute_stride(runner: TrialRunner, plan: StridePlan, stance: StanceState) -> StanceState:
    """Run one stride at 1 kHz. Per step only the controller runs in Python; signals
    are copied into per-stride buffers, and monitors, metrics and callbacks work on
    chunks of CHUNK_STEPS steps."""
    model, data, opts = runner.model, runner.data, runner.options
    n_steps = int(round(plan.duration_s / runner.dt)) + 1
    q_des, qd_des, qdd_des = joint_splines(runner, plan, n_steps)
    events = stride_events(plan, runner.limb_names, runner.dt, n_steps)
    feedback_calls = runner.feedback.schedule(plan, n_steps, events)
    # the compiled loop runs the feedback itself where it reads the true base pose (no
    # estimate error) and every limb has the closed-form IK; else it runs here
    in_loop = None
    if runner.loop.runs_feedback and runner.disturbance is None:
        idx = runner.index
        in_loop = runner.feedback.loop_inputs(
            runner.data.xpos[idx.base_body], runner.data.xmat[idx.base_body], idx.touch_adr
        )
    feedback_steps = sorted(feedback_calls) if in_loop is None else []
    fb = 0
    next_feedback = feedback_steps[0] if feedback_steps else n_steps
    contacts = dict(stance.contacts)
    runner.stride_anchors = [
        (contacts[name].anchor, plan.targets[name]) for name in runner.limb_names
    ]
    for k, name in enumerate(runner.limb_names):
        runner.collisions.allow(k, {contacts[name].anchor.id, plan.targets[name].id})
    for t0, t1, score in plan.configurations:
        runner.metrics.add_configuration_score(score, t1 - t0)
    rec = runner.recorder
    rec.start_stride(n_steps)
    runner.quiet.start_stride(runner)
    ev = 0
    frame_every = (
        max(1, int(round(1.0 / (opts.frame_rate_hz * runner.dt)))) if opts.frame_callback else 0
    )
    progress_every = runner.progress_steps
    sens, tau_buf, qvel_buf, q_buf = rec.sens, rec.tau, rec.qvel, rec.q
    rec.free[:n_steps] = runner.grippers.free  # events update it from their step on
    ctrl_log = opts.ctrl_log
    next_event = events[0].step if events else n_steps
    loop, quiet = runner.loop, runner.quiet
    ctrl_rec = np.zeros((n_steps, model.nu)) if ctrl_log is not None else None
    done = 0  # steps of this stride completed
    try:
        s = 0
        while s < n_steps:
            if s >= next_event:
                while ev < len(events) and events[ev].step <= s:
                    apply_event(runner, events[ev], plan, contacts, q_des, qd_des, qdd_des, s)
                    ev += 1
                next_event = events[ev].step if ev < len(events) else n_steps
            if s == next_feedback:
                runner.feedback.update(
                    q_des, s, feedback_calls[s], *runner.base_pose(), runner.touching()
                )
                fb += 1
                next_feedback = feedback_steps[fb] if fb < len(feedback_steps) else n_steps
            # the steps up to the next event, feedback call or stride end; the loop
            # stops early at a chunk end it cannot prove quiet (quiet_chunks.py), or
            # at every chunk end where the fast path is off
            end = min(next_event, next_feedback, n_steps)
            if not quiet.enabled:
                end = min(end, (s // CHUNK_STEPS + 1) * CHUNK_STEPS)
            reached, status = loop.run_watched(
                s,
                end,
                q_des,
                qd_des,
                qdd_des,
                sens,
                tau_buf,
                qvel_buf,
                q_buf,
                ctrl_rec,
                quiet.before_run(runner.steps - rec.written, runner.grasp_monitor),
                in_loop,
            )
            if ctrl_log is not None and ctrl_rec is not None:
                ctrl_log.extend(ctrl_rec[s:reached].copy())
            # MuJoCo counts bad states and controls; auto-reset is disabled, so any
            # count ends the trial as diverged at the step it happens
            if status == 1:
                done = reached + 1
                raise bad_state(data)
            # the chunks that ended up to ``reached`` were proven quiet, but the one
            # ending at ``reached`` when the status says so
            proven = reached - 1 if status == 2 else reached
            rec.mark_checked((proven // CHUNK_STEPS) * CHUNK_STEPS)
            done = s = reached
            if status == 2 or (done == n_steps and done % CHUNK_STEPS != 0):
                runner.steps += rec.advance(done)
                chunk_check.check_chunk(runner, done, contacts, frame_every, progress_every)
    finally:
        runner.steps += rec.advance(done)
        rec.flush(runner.metrics)
    last = plan.base.sample(np.array([plan.duration_s]))
    return StanceState(last.positions[0], last.rotations[0], contacts, q_des[-1].copy())


def apply_event(
    runner: TrialRunner,
    event: Event,
    plan: StridePlan,
    contacts: Contacts,
    q_des: np.ndarray,
    qd_des: np.ndarray,
    qdd_des: np.ndarray,
    s: int,
) -> None:
    """Act on one gripper event (see :mod:`microgait.execution.grippers`)."""
    data, idx = runner.data, runner.index
    kind, k = event.kind, event.limb
    name = runner.limb_names[k]
    if kind is GripperEvent.RELEASE:
        data.ctrl[idx.adhesion[k]] = 0.0
    elif kind is GripperEvent.FREE:
        runner.recorder.free[s:, k] = True
    elif kind is GripperEvent.GRASP:
        data.ctrl[idx.adhesion[k]] = 1.0
        runner.recorder.free[s:, k] = False
    else:
        if data.sensordata[idx.touch_adr[k]] <= 0.0:
            raise TrialEnd(
                FailureReason.GRASP_LOST,
                f"limb {name} missed its re-grasp of anchor {plan.targets[name].id}",
            )
        contacts[name] = runner.measured_contact(k, plan.targets[name])
        runner.collisions.allow(k, {plan.targets[name].id})
    runner.grippers.apply(kind, k)
    if kind is GripperEvent.GRASP_DONE:
        runner.feedback.bake_in(q_des, s, k)
        feedback.rebase(
            plan,
            runner.limb_names,
            runner.planner.iks,
            contacts,
            runner.grippers.stance,
            *runner.base_pose(),
            q_des,
            qd_des,
            qdd_des,
            s,
            runner.dt,
        )

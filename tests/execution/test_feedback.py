"""The swing feedback and the rebase after a re-grasp, tested directly on a real plan.

Swing feedback: the corrected joint command puts the gripper on its planned world pose as
seen from the measured (drifted) base; in the transit the correction closes half the gap
per update; in the grasp stage a gripper that has not touched moves on into the rail.
Rebase: after a re-grasp the stance limbs' new targets start where the old ones were
(no jump) and, once blended in, reach the measured grasps from the drifted base path.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from microgait.execution import stride_run
from microgait.execution.feedback import (
    REBASE_MIN_S,
    REGRASP_BLEND_S,
    SWING_FEEDBACK_FINE,
    SwingFeedback,
    rebase,
)
from microgait.execution.feedback_kernels import GRASP_SEARCH_M, SWING_FEEDBACK_GAIN
from microgait.execution.grippers import GripperEvent, stride_events
from microgait.execution.trial import TrialRunner
from microgait.planning.gait import condition_params
from microgait.planning.stride import LimbContact
from microgait.planning.swing import APPROACH, GRASP, TRANSIT
from microgait.robots import load_robot

#: The drift of the measured base from the plan in these tests.
P_ERR = np.array([0.012, -0.008, 0.01])
ROT_ERR = np.radians([0.8, -0.5, 1.0])


@pytest.fixture(scope="module")
def stride():
    runner = TrialRunner(load_robot("ypp"), 4, condition_params("baseline"), "baseline")
    plan = runner.planner.plan(runner.stance)
    n_steps = int(round(plan.duration_s / runner.dt)) + 1
    q_des, qd_des, qdd_des = stride_run.joint_splines(runner, plan, n_steps)
    events = stride_events(plan, runner.limb_names, runner.dt, n_steps)
    return runner, plan, n_steps, (q_des, qd_des, qdd_des), events


def _drifted_base(plan, t):
    planned = plan.base.sample(np.array([t]))
    R = Rotation.from_rotvec(ROT_ERR).as_matrix() @ planned.rotations[0]
    return planned.positions[0] + P_ERR, R


def _world_ee(runner, k, q, base_p, base_R):
    p, R = runner.planner.iks[runner.limb_names[k]].kin.forward(q)
    return base_p + base_R @ p, base_R @ R


def _step_in_stage(feedback, calls, k, stages):
    _, stage_of, _, _, _ = feedback._samples[k]
    for s in sorted(calls):
        if k in calls[s] and int(stage_of[s // SWING_FEEDBACK_FINE]) in stages:
            return s
    raise AssertionError(f"no feedback step of limb {k} in stages {stages}")


def _feedback_at(stride, k, stages):
    """A fresh feedback for the stride, a step of limb k in ``stages``, the drifted base
    there, no gripper touching, the limb's columns and the correction array."""
    runner, plan, n_steps, _, events = stride
    correction = np.zeros(6 * len(runner.limb_names))
    feedback = SwingFeedback(runner.limb_names, runner.planner.iks, runner.dt, correction)
    calls = feedback.schedule(plan, n_steps, events)
    s = _step_in_stage(feedback, calls, k, stages)
    base_p, base_R = _drifted_base(plan, s * runner.dt)
    touching = np.zeros(len(runner.limb_names), dtype=bool)
    return feedback, s, base_p, base_R, touching, slice(6 * k, 6 * k + 6), correction


def test_fine_feedback_puts_the_gripper_on_its_planned_pose_from_the_measured_base(stride):
    runner, _, _, (q_des, _, _), _ = stride
    k = 0
    feedback, s, base_p, base_R, touching, cols, correction = _feedback_at(stride, k, {APPROACH})
    before = _world_ee(runner, k, q_des[s, cols], base_p, base_R)[0]
    feedback.update(q_des, s, [k], base_p, base_R, touching)
    p, R = _world_ee(runner, k, q_des[s, cols] + correction[cols], base_p, base_R)
    _, _, positions, rotations, _ = feedback._samples[k]
    i = s // SWING_FEEDBACK_FINE
    assert np.linalg.norm(before - positions[i]) > 5e-3  # the drift moved the gripper
    np.testing.assert_allclose(p, positions[i], atol=1e-9)
    np.testing.assert_allclose(R, rotations[i], atol=1e-9)
    # only the limb asked for is corrected
    assert not np.any(np.delete(correction, np.arange(6 * k, 6 * k + 6)))


def test_transit_feedback_closes_the_gap_by_its_gain_per_update(stride):
    runner, _, _, (q_des, _, _), _ = stride
    k = 1
    feedback, s, base_p, base_R, touching, cols, correction = _feedback_at(stride, k, {TRANSIT})
    gaps = []
    for _ in range(4):
        feedback.update(q_des, s, [k], base_p, base_R, touching)
        gaps.append(correction[cols].copy())
    full = gaps[-1] / (1 - (1 - SWING_FEEDBACK_GAIN) ** 4)  # the geometric series' limit
    for n, c in enumerate(gaps, start=1):
        np.testing.assert_allclose(c, full * (1 - (1 - SWING_FEEDBACK_GAIN) ** n), atol=1e-12)
    p, _ = _world_ee(runner, k, q_des[s, cols] + full, base_p, base_R)
    _, _, positions, _, _ = feedback._samples[k]
    np.testing.assert_allclose(p, positions[s // SWING_FEEDBACK_FINE], atol=1e-9)


def test_an_untouched_gripper_searches_into_the_rail_in_the_grasp_stage(stride):
    runner, plan, n_steps, (q_des, _, _), events = stride
    touch_states = {}
    k = 2
    for touching_k in (True, False):
        correction = np.zeros(6 * len(runner.limb_names))
        feedback = SwingFeedback(runner.limb_names, runner.planner.iks, runner.dt, correction)
        calls = feedback.schedule(plan, n_steps, events)
        s = _step_in_stage(feedback, calls, k, {GRASP})
        base_p, base_R = _drifted_base(plan, s * runner.dt)
        touching = np.zeros(len(runner.limb_names), dtype=bool)
        touching[k] = touching_k
        cols = slice(6 * k, 6 * k + 6)
        feedback.update(q_des, s, [k], base_p, base_R, touching)
        touch_states[touching_k] = _world_ee(
            runner, k, q_des[s, cols] + correction[cols], base_p, base_R
        )
    local_t, _, positions, rotations, _ = feedback._samples[k]
    i = s // SWING_FEEDBACK_FINE
    st = plan.swings[runner.limb_names[k]].stage_times
    depth = GRASP_SEARCH_M * min(1.0, (local_t[i] - st[4]) / (st[5] - st[4]))
    assert depth > 0.0
    np.testing.assert_allclose(touch_states[True][0], positions[i], atol=1e-9)
    np.testing.assert_allclose(
        touch_states[False][0], positions[i] - rotations[i][:, 2] * depth, atol=1e-9
    )


def test_bake_in_moves_the_correction_into_the_targets(stride):
    runner, _, _, (q_des, _, _), _ = stride
    q = q_des.copy()
    correction = np.zeros(6 * len(runner.limb_names))
    correction[6:12] = 0.01
    feedback = SwingFeedback(runner.limb_names, runner.planner.iks, runner.dt, correction)
    feedback.bake_in(q, 100, 1)
    np.testing.assert_array_equal(q[:100], q_des[:100])
    np.testing.assert_allclose(q[100:, 6:12], q_des[100:, 6:12] + 0.01, atol=1e-15)
    np.testing.assert_array_equal(q[100:, :6], q_des[100:, :6])
    assert not correction.any()


def test_rebase_keeps_continuity_and_reaches_the_grasps_from_the_drifted_base(stride):
    runner, plan, n_steps, targets, events = stride
    q_des, qd_des, qdd_des = (a.copy() for a in targets)
    names = runner.limb_names
    dt = runner.dt
    # the first re-grasp of the stride
    first = min((e for e in events if e.kind is GripperEvent.GRASP_DONE), key=lambda e: e.step)
    s, k0 = first.step, first.limb
    t_end = (n_steps - 1) * dt
    assert t_end - s * dt >= REBASE_MIN_S + REGRASP_BLEND_S, "pick a stride with time left"
    starts = {name: plan.schedule.swing_window(name)[0] for name in names}
    ends = {name: plan.schedule.swing_window(name)[1] for name in names}
    stance = np.array([not (starts[n] < s * dt < ends[n] - dt) for n in names])
    later = [k for k, n in enumerate(names) if starts[n] > s * dt]
    assert stance[k0] and later, "the re-grasped limb holds, and some limb swings later"
    planned = plan.base.sample(np.array([s * dt]))
    base_p, base_R = _drifted_base(plan, s * dt)
    # the grippers hold where the plan put them (as seen from the planned base)
    contacts = {}
    for k, name in enumerate(names):
        p, R = _world_ee(
            runner, k, q_des[s, 6 * k : 6 * k + 6], planned.positions[0], planned.rotations[0]
        )
        contacts[name] = LimbContact(plan.targets[name], p, R)
    before = q_des.copy()
    before_qd = qd_des.copy()
    rebase(
        plan,
        names,
        runner.planner.iks,
        contacts,
        stance,
        base_p,
        base_R,
        q_des,
        qd_des,
        qdd_des,
        s,
        dt,
    )
    np.testing.assert_array_equal(q_des[:s], before[:s])
    np.testing.assert_allclose(q_des[s], before[s], atol=1e-12)  # no jump at the re-grasp
    for k in np.flatnonzero(~stance):  # swinging limbs keep their plan
        np.testing.assert_array_equal(q_des[:, 6 * k : 6 * k + 6], before[:, 6 * k : 6 * k + 6])
    # the re-grasped limb, after the blend: from the drifted base path, which fades back
    # to the plan over the rest of the stride, it reaches its grasp
    span = max(t_end - s * dt, REBASE_MIN_S)
    cols = slice(6 * k0, 6 * k0 + 6)
    worst_new = worst_old = 0.0
    for j in range(s + int(round(REGRASP_BLEND_S / dt)) + 1, n_steps, 7):
        t = j * dt
        x = min(1.0, (t - s * dt) / span)
        w = 1.0 - (10 * x**3 - 15 * x**4 + 6 * x**5)
        pl = plan.base.sample(np.array([t]))
        p_b = pl.positions[0] + w * P_ERR
        R_b = Rotation.from_rotvec(w * ROT_ERR).as_matrix() @ pl.rotations[0]
        target = contacts[names[k0]].position
        new = _world_ee(runner, k0, q_des[j, cols], p_b, R_b)[0]
        old = _world_ee(runner, k0, before[j, cols], p_b, R_b)[0]
        worst_new = max(worst_new, float(np.linalg.norm(new - target)))
        worst_old = max(worst_old, float(np.linalg.norm(old - target)))
    assert worst_new < 2e-4  # spline interpolation between planning samples
    assert worst_old > 5e-3  # without the rebase the drift would pull on the grasp
    # limbs that swing later follow the drift until their swing starts and keep their
    # plan from then on
    for k in later:
        j = int(np.searchsorted(np.arange(n_steps) * dt, starts[names[k]], side="right"))
        c = slice(6 * k, 6 * k + 6)
        np.testing.assert_array_equal(q_des[j:, c], before[j:, c])
        assert np.abs(q_des[s + 50, c] - before[s + 50, c]).max() > 1e-4  # it did move
        # and join it without a jump in target or speed
        plan_step = np.abs(before[j, c] - before[j - 1, c]).max()
        assert np.abs(q_des[j, c] - q_des[j - 1, c]).max() <= 2 * plan_step + 1e-9
        np.testing.assert_allclose(qd_des[j - 1, c], before_qd[j - 1, c], atol=1e-9)
    # the re-grasp leaves with the planned joint speed
    np.testing.assert_allclose(qd_des[s], before_qd[s], atol=1e-9)

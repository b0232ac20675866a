"""The swing feedback's compiled arithmetic against the numpy code it replaced."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from microgait.execution.feedback_kernels import (
    GRASP_SEARCH_M,
    SWING_FEEDBACK_GAIN,
    limb_feedback,
    limb_target,
)
from microgait.kinematics.ik import LimbIK
from microgait.planning.swing import APPROACH, GRASP, TRANSIT
from microgait.robots import load_robot

N_SAMPLES, N_STEPS, N_JOINTS = 40, 400, 24


def _reference(i, s, cols, q_des, correction, base_p, base_R, touching, samples, ik):
    """SwingFeedback.update's numpy code before the kernels (one limb)."""
    times, stages, positions, rotations, window = samples
    local_t, stage = times[i], int(stages[i])
    target, rotation = positions[i], rotations[i]
    if stage == GRASP and not touching:
        depth = GRASP_SEARCH_M * min(1.0, (local_t - window[0]) / max(window[1] - window[0], 1e-9))
        target = target - rotation[:, 2] * depth
    q_plan = q_des[s, cols]
    P, R = base_R.T @ (target - base_p), base_R.T @ rotation
    q_ref = q_plan + correction[cols]
    out = correction.copy()
    q = ik.solve_one(P, R, q_ref)
    if q is not None:
        gain = 1.0 if stage >= APPROACH else SWING_FEEDBACK_GAIN
        out[cols] += gain * ((q - q_plan) - out[cols])
    return P, R, q_ref, out, q is not None


def _case(seed: int, limb: int):
    rng = np.random.default_rng(seed)
    ik = LimbIK(load_robot("ypp").limbs[limb])
    cols = slice(6 * limb, 6 * limb + 6)
    base_R = Rotation.random(random_state=seed).as_matrix()
    base_p = rng.normal(size=3)
    q_des = rng.normal(scale=0.3, size=(N_STEPS, N_JOINTS))
    q_des[:, cols] = rng.uniform(ik.kin.lower, ik.kin.upper, size=(N_STEPS, 6)) * 0.5
    correction = rng.normal(scale=0.02, size=N_JOINTS)
    positions, rotations = np.empty((N_SAMPLES, 3)), np.empty((N_SAMPLES, 3, 3))
    for i in range(N_SAMPLES):  # reachable poses in the base frame, then to the world
        p, R = ik.kin.forward(q_des[10 * i, cols] + rng.normal(scale=0.05, size=6))
        positions[i], rotations[i] = base_R @ p + base_p, base_R @ R
    times = np.linspace(0.0, 2.0, N_SAMPLES)
    stages = rng.choice([TRANSIT, APPROACH, GRASP], size=N_SAMPLES).astype(np.int64)
    window = np.array([1.2, 1.9])
    return (
        ik,
        cols,
        q_des,
        correction,
        base_p,
        base_R,
        (times, stages, positions, rotations, window),
    )


@pytest.mark.parametrize("seed", range(4))
def test_limb_feedback_is_the_numpy_update(seed: int) -> None:
    limb = seed % 4
    ik, cols, q_des, correction, base_p, base_R, samples = _case(seed, limb)
    solved = 0
    for i in range(N_SAMPLES):
        s = 10 * i
        for touching in (False, True):
            P, R, q_ref, expect, ok = _reference(
                i, s, cols, q_des, correction, base_p, base_R, touching, samples, ik
            )
            got_P, got_R, got_ref, _ = limb_target(
                i, s, cols.start, 6, q_des, correction, base_p, base_R, touching, *samples
            )
            np.testing.assert_allclose(got_P, P, rtol=0, atol=1e-14)
            np.testing.assert_allclose(got_R, R, rtol=0, atol=1e-14)
            np.testing.assert_array_equal(got_ref, q_ref)
            got = correction.copy()
            assert limb_feedback(
                i, s, cols.start, q_des, got, base_p, base_R.ravel(), touching, *samples,
                ik.constants, ik.wrist_axes,
            ) == ok  # fmt: skip
            solved += ok
            # the same branch from poses equal to ~1e-16: corrections equal to rounding
            np.testing.assert_allclose(got, expect, rtol=0, atol=1e-11)
    assert solved > N_SAMPLES  # most samples solve


def test_the_guarded_approach_presses_only_in_the_grasp_stage_before_touching() -> None:
    _, _, q_des, correction, base_p, base_R, samples = _case(7, 0)
    times, stages, _, rotations, window = samples
    stages[:] = GRASP
    i = N_SAMPLES - 5  # in the window's second half
    free, _, _, _ = limb_target(i, 10 * i, 0, 6, q_des, correction, base_p, base_R, False, *samples)
    held, _, _, _ = limb_target(i, 10 * i, 0, 6, q_des, correction, base_p, base_R, True, *samples)
    depth = GRASP_SEARCH_M * min(1.0, (times[i] - window[0]) / (window[1] - window[0]))
    np.testing.assert_allclose(held - free, base_R.T @ rotations[i][:, 2] * depth, atol=1e-14)
    assert depth > 0.0


@pytest.mark.parametrize("compiled", [True, False])
def test_the_compiled_loop_runs_the_feedback_itself(compiled: bool, monkeypatch) -> None:
    """The compiled loop runs every limb's feedback in place (tests/test_step_loop.py
    checks the trial against the Python loop's bit for bit); the Python loop hands each
    feedback step back to the trial."""
    from microgait.execution.feedback import SwingFeedback
    from microgait.execution.trial import TrialOptions, TrialRunner
    from microgait.planning.gait import condition_params

    calls = []
    update = SwingFeedback.update
    monkeypatch.setattr(
        SwingFeedback, "update", lambda self, *a: calls.append(a[1]) or update(self, *a)
    )
    runner = TrialRunner(
        load_robot("ypp"),
        2,
        condition_params("baseline"),
        "baseline",
        TrialOptions(max_strides=1, compiled_loop=compiled),
    )
    result = runner.run()
    assert result.strides == 1 and result.failure_reason is None
    assert (len(calls) == 0) == compiled
    assert compiled or len(calls) > 100

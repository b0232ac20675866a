"""The swing feedback's arithmetic, compiled: one limb's target and correction update.

:class:`~microgait.execution.feedback.SwingFeedback` runs every few milliseconds per
swinging limb. In numpy its dozen tiny array operations cost several times the IK solve
they feed, so the steps are numba kernels on plain arrays:

* :func:`limb_target`: the planned gripper pose of the feedback sample, pressed along the
  contact normal by the guarded approach while the gripper has not touched in the grasp
  stage, in the measured base frame, and the IK's reference ``q_plan + correction``;
* :func:`correct`: the low-passed correction update from a solution;
* :func:`limb_feedback`: both around the closed-form IK
  (:func:`~microgait.kinematics.ik_kernels.solve_one_target`), one call per limb.

A limb with another IK solver (the numerical one) solves in Python between the two
kernels; the arithmetic is the same code on both paths.
"""

from __future__ import annotations

import numba
import numpy as np

from microgait.kinematics.ik_kernels import solve_one_target
from microgait.planning.swing import APPROACH, GRASP

#: Low-pass gain of the transit feedback per update (time constant ~ every / gain ms).
SWING_FEEDBACK_GAIN = 0.5
#: How far a gripper that has not touched yet keeps moving into the rail in sigma_5 [m].
GRASP_SEARCH_M = 0.015


@numba.njit(cache=True, nogil=True)
def limb_target(
    i: int,
    s: int,
    col0: int,
    n_cols: int,
    q_des: np.ndarray,
    correction: np.ndarray,
    base_p: np.ndarray,
    base_R: np.ndarray,
    touching: bool,
    times: np.ndarray,
    stages: np.ndarray,
    positions: np.ndarray,
    rotations: np.ndarray,
    grasp_window: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Feedback sample ``i`` (stride step ``s``) of one limb (columns ``col0 ..``): the
    target position (3,) and rotation (3, 3) in the base frame, the IK reference (n,),
    and the update gain (1 in the approach and the grasp, ``SWING_FEEDBACK_GAIN`` in the
    transit). ``base_R`` is the base rotation (3, 3) or its row-major (9,)."""
    R_b = base_R.reshape(3, 3)
    stage = stages[i]
    rotation = rotations[i]
    target = positions[i].copy()
    if stage == GRASP and not touching:
        span = max(grasp_window[1] - grasp_window[0], 1e-9)
        depth = GRASP_SEARCH_M * min(1.0, (times[i] - grasp_window[0]) / span)
        for c in range(3):
            target[c] = target[c] - rotation[c, 2] * depth
    position = np.empty(3)
    local = np.empty((3, 3))
    d0, d1, d2 = target[0] - base_p[0], target[1] - base_p[1], target[2] - base_p[2]
    for a in range(3):
        position[a] = R_b[0, a] * d0 + R_b[1, a] * d1 + R_b[2, a] * d2
        for b in range(3):
            local[a, b] = R_b[0, a] * rotation[0, b] + R_b[1, a] * rotation[1, b]
            local[a, b] = local[a, b] + R_b[2, a] * rotation[2, b]
    q_ref = np.empty(n_cols)
    for j in range(n_cols):
        q_ref[j] = q_des[s, col0 + j] + correction[col0 + j]
    gain = 1.0 if stage >= APPROACH else SWING_FEEDBACK_GAIN
    return position, local, q_ref, gain


@numba.njit(cache=True, nogil=True)
def correct(
    q: np.ndarray, s: int, col0: int, q_des: np.ndarray, correction: np.ndarray, gain: float
) -> None:
    """``correction += gain ((q - q_plan) - correction)`` in the limb's columns."""
    for j in range(q.shape[0]):
        c = col0 + j
        correction[c] += gain * ((q[j] - q_des[s, c]) - correction[c])


@numba.njit(cache=True, nogil=True)
def limb_feedback(
    i: int,
    s: int,
    col0: int,
    q_des: np.ndarray,
    correction: np.ndarray,
    base_p: np.ndarray,
    base_R: np.ndarray,
    touching: bool,
    times: np.ndarray,
    stages: np.ndarray,
    positions: np.ndarray,
    rotations: np.ndarray,
    grasp_window: np.ndarray,
    constants: np.ndarray,
    wrist: np.ndarray,
) -> bool:
    """One limb's feedback with the closed-form IK (6 joints); returns whether it solved
    (a limb that did not keeps its correction)."""
    position, local, q_ref, gain = limb_target(
        i,
        s,
        col0,
        6,
        q_des,
        correction,
        base_p,
        base_R,
        touching,
        times,
        stages,
        positions,
        rotations,
        grasp_window,
    )
    ok, q = solve_one_target(position, local, q_ref, constants, wrist)
    if ok:
        correct(q, s, col0, q_des, correction, gain)
    return ok

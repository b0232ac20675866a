"""Observation pieces both environments share: poses in the base frame, the base state.

A pose is 9 numbers: the position in the base frame [m] and the first two columns of the
rotation in the base frame (the continuous 6D rotation representation) [-]
(HandrailCrawl computes the same numbers compiled, :mod:`microgait.envs.fast`).
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
from gymnasium import spaces

from microgait.courses.anchors import Anchor
from microgait.robots.mjcf import RobotIndex

#: Numbers of one pose feature: position (3) and two rotation columns (6).
POSE_SIZE = 9
#: Numbers of the base state: position from the start (3) [m], quaternion w-first (4),
#: linear velocity (3) [m/s] and angular velocity (3) [rad/s], world frame.
BASE_SIZE = 13
#: The wrench margin an observation reports is clipped to +-MARGIN_CAP_N [N] (before the
#: first check the margin is infinite).
MARGIN_CAP_N = 1000.0


def box(shape: tuple[int, ...], low: float = -np.inf, high: float = np.inf) -> spaces.Box:
    """A float32 Box of one observation piece."""
    return spaces.Box(low=low, high=high, shape=shape, dtype=np.float32)


def base_pose(data: mujoco.MjData, index: RobotIndex) -> tuple[np.ndarray, np.ndarray]:
    """The measured base position (3,) and rotation (3, 3), world frame."""
    body = index.base_body
    return data.xpos[body].copy(), data.xmat[body].reshape(3, 3).copy()


def base_state(data: mujoco.MjData, x_start: float) -> np.ndarray:
    """(BASE_SIZE,) the base's position (x from the start), quaternion and velocities."""
    out = np.empty(BASE_SIZE, dtype=np.float32)
    out[0:7] = data.qpos[0:7]
    out[0] -= x_start
    out[7:13] = data.qvel[0:6]
    return out


def anchor_poses_in_base(
    anchors: Sequence[Anchor], base_p: np.ndarray, base_R: np.ndarray
) -> np.ndarray:
    """(n, POSE_SIZE) features of ``anchors``' frames (n may be 0)."""
    out = np.zeros((len(anchors), POSE_SIZE))
    if anchors:
        positions = np.array([a.position for a in anchors])
        local_R = base_R.T @ np.array([a.rotation for a in anchors])
        out[:, 0:3] = (positions - base_p) @ base_R
        out[:, 3:6], out[:, 6:9] = local_R[:, :, 0], local_R[:, :, 1]
    return out


def clipped_margin(margin_n: float) -> np.ndarray:
    """(1,) the margin clipped to +-MARGIN_CAP_N [N]."""
    return np.array([min(max(margin_n, -MARGIN_CAP_N), MARGIN_CAP_N)], dtype=np.float32)

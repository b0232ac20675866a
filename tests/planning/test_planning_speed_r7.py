"""Planning round 7: each rewritten path against the computation it replaced.

* the compiled chain points (:class:`~microgait.kinematics.limb.ChainPoints`, one numba
  kernel for every layout) against the numpy code it replaced (the six-joint Rodrigues
  batch and the joint-by-joint ``@`` chain of other layouts): within 1e-13 m (numpy's
  ``@`` on 3x3 need not round like the kernel's sums).
"""

from __future__ import annotations

import numpy as np
import pytest

from microgait.kinematics.limb import ChainPoints, LimbKinematics
from microgait.kinematics.rotation import axis_rotations, rotations_from, skew
from microgait.robots import load_robot
from microgait.robots.spec import AXIS_VECTORS, CLASSIC_LINK_JOINTS

ROBOTS = ("ypp", "rpp", "ypp7", "hex6")


def _reference_chain_points(robot, q: np.ndarray) -> np.ndarray:
    """The numpy ChainPoints of round 6: (n, n_limbs, n_points, 3)."""
    limbs = robot.limbs
    n_limbs = len(limbs)
    n_points = max(len(limb.link_lengths_m) for limb in limbs) + 1
    classic = all(
        len(limb.joints) == 6 and limb.link_carriers == CLASSIC_LINK_JOINTS for limb in limbs
    )
    n = len(q)
    if classic:
        q = q.reshape(n, n_limbs, 6)
        axes = np.array([[AXIS_VECTORS[j.axis] for j in limb.joints] for limb in limbs])
        lengths = np.array([limb.link_lengths_m for limb in limbs])
        mounts = np.array([limb.rotation_limb_to_base() for limb in limbs])
        hips = np.array([limb.mount_position_m for limb in limbs])
        outer = axes[..., :, None] * axes[..., None, :]
        R = rotations_from(np.cos(q), np.sin(q), skew(axes), outer)
        R01 = mounts @ R[:, :, 0] @ R[:, :, 1]
        R012 = R01 @ R[:, :, 2]
        tool_z = R[:, :, 5, :, 2]
        for i in (4, 3):
            tool_z = np.einsum("nlij,nlj->nli", R[:, :, i], tool_z)
        tool_z = np.einsum("nlij,nlj->nli", R012, tool_z)
        hip = np.broadcast_to(hips, R01.shape[:2] + (3,))
        knee = hip - lengths[:, 0, None] * R01[..., :, 2]
        wrist = knee - lengths[:, 1, None] * R012[..., :, 2]
        ee = wrist - lengths[:, 2, None] * tool_z
        return np.stack([hip, knee, wrist, ee], axis=-2)
    out = np.empty((n, n_limbs, n_points, 3))
    for k, cols in enumerate(robot.joint_slices()):
        kin = LimbKinematics(limbs[k])
        qk = q[:, cols]
        R = np.broadcast_to(kin.rotation_mount, (n, 3, 3)).copy()
        point = np.broadcast_to(kin.hip, (n, 3)).copy()
        out[:, k, 0] = point
        p = 1
        for i in range(kin.n_joints):
            R = R @ axis_rotations(kin.axes_local[i], qk[:, i])
            if i in kin.link_after:
                point = point - kin.link_after[i] * R[:, :, 2]
                out[:, k, p] = point
                p += 1
        out[:, k, p:] = point[:, None, :]
    return out


@pytest.mark.parametrize("name", ROBOTS)
def test_compiled_chain_points_match_numpy_reference(name):
    robot = load_robot(name)
    rng = np.random.default_rng(7)
    q = rng.uniform(-np.pi, np.pi, (400, robot.n_joints))
    fk = ChainPoints(robot)
    points = fk(q)
    assert points.shape == (400, len(robot.limbs), fk.n_points, 3)
    np.testing.assert_allclose(points, _reference_chain_points(robot, q), rtol=0, atol=1e-13)
    # the same as LimbKinematics.frames, chain point by chain point
    for k, cols in enumerate(robot.joint_slices()):
        f = LimbKinematics(robot.limbs[k]).frames(q[3, cols])
        np.testing.assert_allclose(points[3, k, : len(f.points)], f.points, rtol=0, atol=1e-13)


def test_chain_points_shapes():
    robot = load_robot("ypp")
    fk = ChainPoints(robot)
    q = np.random.default_rng(1).uniform(-1, 1, (5, 4, 6))
    np.testing.assert_array_equal(fk(q), fk(q.reshape(5, 24)))
    with pytest.raises(ValueError, match="joint angles must have shape"):
        fk(np.zeros((5, 23)))
    with pytest.raises(ValueError, match=r"\(n, 28\), got"):
        ChainPoints(load_robot("ypp7"))(np.zeros((5, 4, 6)))

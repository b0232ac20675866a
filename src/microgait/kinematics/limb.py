"""Forward kinematics and Jacobians of the limbs (closed form, numpy).

Frames: the limb frame is the base frame rotated by ``mount_yaw_deg`` about base z
and translated to the hip. In the zero configuration every link points along the
limb frame's -z; joint i rotates about its named axis in the frame carried by the
previous joints. The tool (gripper) frame is the frame after joint 6 placed at the
end-effector centre: its +z axis points back along link 3, so at a grasp it equals
the contact normal (pointing from the rail toward the robot).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from microgait.kinematics.rotation import axis_rotation, axis_rotations, rotations_from, skew
from microgait.robots.spec import AXIS_VECTORS, LimbSpec, RobotSpec

_DOWN = np.array([0.0, 0.0, -1.0])


@dataclass(frozen=True)
class LimbFrames:
    """Joint origins and axes of one limb at a configuration, in the base frame.

    Attributes:
        origins: (6, 3) point on each joint axis [m].
        axes: (6, 3) unit joint axes.
        knee: (3,) knee point [m]. wrist: (3,) wrist centre [m].
        ee_position: (3,) end-effector centre [m]. ee_rotation: (3, 3) tool frame.
    """

    origins: np.ndarray
    axes: np.ndarray
    knee: np.ndarray
    wrist: np.ndarray
    ee_position: np.ndarray
    ee_rotation: np.ndarray


class LimbKinematics:
    """Closed-form FK and geometric Jacobian of a :class:`LimbSpec` limb."""

    def __init__(self, limb: LimbSpec) -> None:
        self.limb = limb
        self.axes_local = np.array([AXIS_VECTORS[j.axis] for j in limb.joints])
        self.lengths = np.array(limb.link_lengths_m)
        self.hip = np.array(limb.mount_position_m)
        self.rotation_mount = limb.rotation_limb_to_base()
        self.lower = np.radians([j.range_deg[0] for j in limb.joints])
        self.upper = np.radians([j.range_deg[1] for j in limb.joints])

    def frames(self, q: np.ndarray) -> LimbFrames:
        """All joint frames at configuration ``q`` (6,) [rad], in the base frame."""
        L1, L2, L3 = self.lengths
        R = self.rotation_mount.copy()
        axes = np.empty((6, 3))
        origins = np.empty((6, 3))
        point = self.hip.copy()
        knee = wrist = point
        for i in range(6):
            axes[i] = R @ self.axes_local[i]
            origins[i] = point
            R = R @ axis_rotation(self.axes_local[i], q[i])
            if i == 1:
                knee = point + R @ (_DOWN * L1)
                point = knee
            elif i == 2:
                wrist = point + R @ (_DOWN * L2)
                point = wrist
        ee = wrist + R @ (_DOWN * L3)
        return LimbFrames(origins, axes, knee, wrist, ee, R)

    def forward(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """End-effector centre (3,) [m] and tool rotation (3, 3) in the base frame."""
        f = self.frames(q)
        return f.ee_position, f.ee_rotation

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """(6, 6) geometric Jacobian [linear; angular] of the end-effector centre."""
        f = self.frames(q)
        J = np.empty((6, 6))
        J[:3] = np.cross(f.axes, f.ee_position - f.origins).T
        J[3:] = f.axes.T
        return J

    def conditioning(self, q: np.ndarray) -> float:
        """Inverse condition number sigma_min / sigma_max of the scaled Jacobian.

        Angular rows are multiplied by the limb's reach so that both halves carry
        metres; 1 is isotropic, 0 is singular.
        """
        J = self.jacobian(q)
        J[3:] *= self.lengths.sum()
        s = np.linalg.svd(J, compute_uv=False)
        return float(s[-1] / s[0])

    def within_limits(self, q: np.ndarray, tol: float = 1e-9) -> bool:
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))


def jacobians(kin: LimbKinematics, q: np.ndarray) -> np.ndarray:
    """(n, 6, 6) geometric Jacobians [linear; angular] of many configurations (n, 6)."""
    n = len(q)
    L1, L2, L3 = kin.lengths
    R = np.broadcast_to(kin.rotation_mount, (n, 3, 3)).copy()
    point = np.broadcast_to(kin.hip, (n, 3)).copy()
    axes = np.empty((n, 6, 3))
    origins = np.empty((n, 6, 3))
    for i in range(6):
        axes[:, i] = R @ kin.axes_local[i]
        origins[:, i] = point
        R = R @ axis_rotations(kin.axes_local[i], q[:, i])
        if i == 1:
            point = point + R[:, :, 2] * -L1
        elif i == 2:
            point = point + R[:, :, 2] * -L2
    ee = point + R[:, :, 2] * -L3
    J = np.empty((n, 6, 6))
    J[:, :3] = np.cross(axes, ee[:, None, :] - origins).transpose(0, 2, 1)
    J[:, 3:] = axes.transpose(0, 2, 1)
    return J


def conditionings(kin: LimbKinematics, q: np.ndarray) -> np.ndarray:
    """(n,) inverse condition numbers of the scaled Jacobians (see LimbKinematics)."""
    J = jacobians(kin, q)
    J[:, 3:] *= kin.lengths.sum()
    s = np.linalg.svd(J, compute_uv=False)
    return s[:, -1] / s[:, 0]


#: Index of each chain point in the last-but-one axis of :func:`limb_points`.
HIP, KNEE, WRIST, EE = 0, 1, 2, 3


class ChainPoints:
    """Vectorized FK of the hip, knee, wrist and end-effector points of every limb."""

    def __init__(self, robot: RobotSpec) -> None:
        limbs = robot.limbs
        self.n_limbs = len(limbs)
        self.axes = np.array([[AXIS_VECTORS[j.axis] for j in limb.joints] for limb in limbs])
        self.hips = np.array([limb.mount_position_m for limb in limbs])
        self.mounts = np.array([limb.rotation_limb_to_base() for limb in limbs])
        self.lengths = np.array([limb.link_lengths_m for limb in limbs])
        # Rodrigues R = I cos + K sin + k k^T (1 - cos) with constant K and k k^T.
        self._skew = skew(self.axes)  # (L, 6, 3, 3)
        self._outer = self.axes[..., :, None] * self.axes[..., None, :]

    def __call__(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.ndim != 3 or q.shape[1:] != (self.n_limbs, 6):
            raise ValueError(f"joint angles must have shape (n, {self.n_limbs}, 6), got {q.shape}")
        R = rotations_from(np.cos(q), np.sin(q), self._skew, self._outer)  # (n, L, 6, 3, 3)
        R01 = self.mounts @ R[:, :, 0] @ R[:, :, 1]
        R012 = R01 @ R[:, :, 2]
        # Link 3 direction: the -z column of R012 R3 R4 R5, as matrix-vector products.
        tool_z = R[:, :, 5, :, 2]
        for i in (4, 3):
            tool_z = np.einsum("nlij,nlj->nli", R[:, :, i], tool_z)
        tool_z = np.einsum("nlij,nlj->nli", R012, tool_z)
        L = self.lengths
        hip = np.broadcast_to(self.hips, R01.shape[:2] + (3,))
        knee = hip - L[:, 0, None] * R01[..., :, 2]
        wrist = knee - L[:, 1, None] * R012[..., :, 2]
        ee = wrist - L[:, 2, None] * tool_z
        return np.stack([hip, knee, wrist, ee], axis=-2)


def limb_points(robot: RobotSpec, q: np.ndarray) -> np.ndarray:
    """Hip, knee, wrist centre and end-effector centre of every limb, vectorized.

    The fast path of :meth:`LimbKinematics.frames` for every limb at once, with the same
    conventions (limb frame = base frame yawed by ``mount_yaw_deg``, joints rotate about
    their named axes in order, links along the limb frame's -z at zero).

    Args:
        robot: the robot.
        q: (n, n_limbs, 6) joint angles [rad], limbs in ``robot.limbs`` order.

    Returns:
        (n, n_limbs, 4, 3) points in the base frame [m], indexed by
        :data:`HIP`, :data:`KNEE`, :data:`WRIST`, :data:`EE`.

    Raises:
        ValueError: ``q`` has the wrong shape.
    """
    return ChainPoints(robot)(q)

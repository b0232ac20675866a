"""Forward kinematics and Jacobians of one limb (closed form, numpy).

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

from microgait.robots.spec import AXIS_VECTORS, LimbSpec

_DOWN = np.array([0.0, 0.0, -1.0])


def axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` [rad] about the unit ``axis`` (Rodrigues)."""
    x, y, z = axis
    c, s = np.cos(angle), np.sin(angle)
    C = 1.0 - c
    return np.array(
        [
            [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
        ]
    )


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


def axis_rotations(axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations by ``angles`` (...) [rad] about one unit ``axis`` (Rodrigues)."""
    c, s = np.cos(angles)[..., None, None], np.sin(angles)[..., None, None]
    x, y, z = axis
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return c * np.eye(3) + s * K + (1.0 - c) * np.outer(axis, axis)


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

"""Forward kinematics and Jacobians of the limbs (closed form, numpy), any joint count.

Frames: the limb frame is the base frame rotated by ``mount_yaw_deg`` about base z
and translated to the hip. In the zero configuration every link points along the
limb frame's -z; joint i rotates about its named axis in the frame carried by the
previous joints, and a link carried by joint i runs along that frame's -z to joint
i + 1 (or, for the last link, to the end-effector centre). The tool (gripper) frame is
the frame after the last joint placed at the end-effector centre: its +z axis points
back along the last link, so at a grasp it equals the contact normal (pointing from the
rail toward the robot).

A limb's task (:func:`task_jacobian`): the full 6D pose for 6 or more joints; for 5 and
4 joints the gripper centre and the tilt of the tool z-axis (the rows of the angular
velocity along the tool's x and y axes), the turn about the normal left free.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from microgait.kinematics.rotation import axis_rotation
from microgait.robots.spec import AXIS_VECTORS, LimbSpec, RobotSpec

_DOWN = np.array([0.0, 0.0, -1.0])


@dataclass(frozen=True)
class LimbFrames:
    """Joint origins and axes of one limb at a configuration, in the base frame.

    Attributes:
        origins: (n_joints, 3) point on each joint axis [m].
        axes: (n_joints, 3) unit joint axes.
        knee: (3,) end of the first link [m] (the knee). wrist: (3,) start of the last
            link [m] (the wrist centre of a spherical wrist).
        ee_position: (3,) end-effector centre [m]. ee_rotation: (3, 3) tool frame.
        points: (n_links + 1, 3) the chain points: the hip and every link's end [m].
    """

    origins: np.ndarray
    axes: np.ndarray
    knee: np.ndarray
    wrist: np.ndarray
    ee_position: np.ndarray
    ee_rotation: np.ndarray
    points: np.ndarray


class LimbKinematics:
    """Closed-form FK and geometric Jacobian of a :class:`LimbSpec` limb (any layout)."""

    def __init__(self, limb: LimbSpec) -> None:
        self.limb = limb
        self.n_joints = len(limb.joints)
        self.axes_local = np.array([AXIS_VECTORS[j.axis] for j in limb.joints])
        self.lengths = np.array(limb.link_lengths_m)
        self.hip = np.array(limb.mount_position_m)
        self.rotation_mount = limb.rotation_limb_to_base()
        self.lower = np.radians([j.range_deg[0] for j in limb.joints])
        self.upper = np.radians([j.range_deg[1] for j in limb.joints])
        #: per 0-based joint index, the length of the link it carries [m] (last one: the
        #: tool link to the end-effector)
        self.link_after = {c - 1: self.lengths[i] for i, c in enumerate(limb.link_carriers)}
        #: independent gripper motions the limb's task asks for: 6, or its joint count
        self.task_rank = min(6, self.n_joints)
        #: per joint, the length of the link it carries [m] (NaN: none), for the kernels
        self.carried = np.array([self.link_after.get(i, np.nan) for i in range(self.n_joints)])

    def frames(self, q: np.ndarray) -> LimbFrames:
        """All joint frames at configuration ``q`` (n_joints,) [rad], in the base frame."""
        n = self.n_joints
        R = self.rotation_mount.copy()
        axes = np.empty((n, 3))
        origins = np.empty((n, 3))
        point = self.hip.copy()
        points = [point]
        for i in range(n - 1):
            axes[i] = R @ self.axes_local[i]
            origins[i] = point
            R = R @ axis_rotation(self.axes_local[i], q[i])
            if i in self.link_after:
                point = point + R @ (_DOWN * self.link_after[i])
                points.append(point)
        axes[n - 1] = R @ self.axes_local[n - 1]
        origins[n - 1] = point
        R = R @ axis_rotation(self.axes_local[n - 1], q[n - 1])
        ee = point + R @ (_DOWN * self.link_after[n - 1])
        points.append(ee)
        return LimbFrames(origins, axes, points[1], points[-2], ee, R, np.array(points))

    def forward(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """End-effector centre (3,) [m] and tool rotation (3, 3) in the base frame."""
        f = self.frames(q)
        return f.ee_position, f.ee_rotation

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """(6, n_joints) geometric Jacobian [linear; angular] of the end-effector centre."""
        f = self.frames(q)
        J = np.empty((6, self.n_joints))
        J[:3] = np.cross(f.axes, f.ee_position - f.origins).T
        J[3:] = f.axes.T
        return J

    def conditioning(self, q: np.ndarray) -> float:
        """Inverse condition number sigma_min / sigma_max of the scaled task Jacobian.

        Angular rows are multiplied by the limb's length (all links) so that both halves
        carry metres; 1 is isotropic, 0 is singular. The rows are the limb's task
        (:func:`task_jacobian`): all six for 6+ joints.
        """
        s = np.linalg.svd(task_jacobian(self, q), compute_uv=False)
        return float(s[-1] / s[0])

    def within_limits(self, q: np.ndarray, tol: float = 1e-9) -> bool:
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))


def task_jacobian(kin: LimbKinematics, q: np.ndarray) -> np.ndarray:
    """The scaled Jacobian of the limb's task at ``q``: (6, n) for 6+ joints, else (5, n).

    Angular rows are scaled by the limb's length. With fewer than six joints the angular
    rows are those along the tool's x and y axes (the tilt of the tool z-axis).
    """
    J = kin.jacobian(q)
    J[3:] *= kin.lengths.sum()
    if kin.n_joints >= 6:
        return J
    R = kin.forward(q)[1]
    return np.vstack([J[:3], R[:, :2].T @ J[3:]])


def jacobians(kin: LimbKinematics, q: np.ndarray) -> np.ndarray:
    """(n, 6, n_joints) geometric Jacobians [linear; angular] of configurations (n, n_joints)."""
    return _compiled_jacobians(kin, q, False)


def conditionings(kin: LimbKinematics, q: np.ndarray) -> np.ndarray:
    """(n,) inverse condition numbers of the scaled task Jacobians (see LimbKinematics):
    the Jacobians of :func:`task_jacobian` built in one compiled pass, their singular
    values by numpy's batched SVD."""
    s = np.linalg.svd(_compiled_jacobians(kin, q, True), compute_uv=False)
    out: np.ndarray = s[:, -1] / s[:, 0]
    return out


def _compiled_jacobians(kin: LimbKinematics, q: np.ndarray, task: bool) -> np.ndarray:
    out: np.ndarray = _task_jacobians(
        np.ascontiguousarray(q, dtype=float).reshape(-1, kin.n_joints),
        np.ascontiguousarray(kin.axes_local, dtype=float),
        np.ascontiguousarray(kin.rotation_mount, dtype=float),
        np.ascontiguousarray(kin.hip, dtype=float),
        kin.carried,
        float(kin.lengths.sum()),
        task,
    )
    return out


@numba.njit(cache=True, nogil=True)
def _rotate_about(
    R: np.ndarray, A: np.ndarray, T: np.ndarray, x: float, y: float, z: float, angle: float
) -> None:
    """``R <- R @ axis_rotation((x, y, z), angle)`` in place, through the scratch (3, 3)
    matrices ``A`` and ``T`` (:func:`axis_rotation`'s entries; calling the compiled
    :func:`axis_rotation` builds an array per joint, several times slower)."""
    c, s = np.cos(angle), np.sin(angle)
    C = 1.0 - c
    A[0, 0], A[0, 1], A[0, 2] = c + x * x * C, x * y * C - z * s, x * z * C + y * s
    A[1, 0], A[1, 1], A[1, 2] = y * x * C + z * s, c + y * y * C, y * z * C - x * s
    A[2, 0], A[2, 1], A[2, 2] = z * x * C - y * s, z * y * C + x * s, c + z * z * C
    for m in range(3):
        for col in range(3):
            T[m, col] = R[m, 0] * A[0, col] + R[m, 1] * A[1, col] + R[m, 2] * A[2, col]
    R[:, :] = T


@numba.njit(cache=True, nogil=True)
def _task_jacobians(
    q: np.ndarray,
    axes_local: np.ndarray,
    mount: np.ndarray,
    hip: np.ndarray,
    carried: np.ndarray,
    scale: float,
    task: bool,
) -> np.ndarray:
    """(n, 6 or 5, n_joints) Jacobians of configurations (n, n_joints): the joint axes and
    origins rotated joint by joint (``carried``: the length of the link each joint
    carries, NaN for none), linear rows ``a_i x (ee - o_i)``, angular rows ``a_i``. With
    ``task`` the limb's task (:func:`task_jacobian`): angular rows times ``scale``, for
    fewer than six joints projected on the tool's x and y; else the geometric Jacobian."""
    n, nj = q.shape
    tilt = task and nj < 6
    if not task:
        scale = 1.0
    out = np.empty((n, 5 if tilt else 6, nj))
    axes = np.empty((nj, 3))
    origins = np.empty((nj, 3))
    R = np.empty((3, 3))
    A = np.empty((3, 3))
    T = np.empty((3, 3))
    point = np.empty(3)
    for r in range(n):
        R[:, :] = mount
        point[:] = hip
        for i in range(nj):
            x, y, z = axes_local[i, 0], axes_local[i, 1], axes_local[i, 2]
            for m in range(3):
                axes[i, m] = R[m, 0] * x + R[m, 1] * y + R[m, 2] * z
                origins[i, m] = point[m]
            _rotate_about(R, A, T, x, y, z, q[r, i])
            if not np.isnan(carried[i]):
                for m in range(3):
                    point[m] = point[m] + R[m, 2] * -carried[i]
        for i in range(nj):
            d0, d1, d2 = (
                point[0] - origins[i, 0],
                point[1] - origins[i, 1],
                point[2] - origins[i, 2],
            )
            a0, a1, a2 = axes[i, 0], axes[i, 1], axes[i, 2]
            out[r, 0, i] = a1 * d2 - a2 * d1
            out[r, 1, i] = a2 * d0 - a0 * d2
            out[r, 2, i] = a0 * d1 - a1 * d0
            w0, w1, w2 = a0 * scale, a1 * scale, a2 * scale
            if tilt:
                for c in range(2):
                    out[r, 3 + c, i] = R[0, c] * w0 + R[1, c] * w1 + R[2, c] * w2
            else:
                out[r, 3, i], out[r, 4, i], out[r, 5, i] = w0, w1, w2
    return out


#: Index of each chain point of the paper's limb layout in the last-but-one axis of
#: :func:`limb_points` (a limb with other links has its hip, each link's end, the
#: end-effector last: ``n_links + 1`` points).
HIP, KNEE, WRIST, EE = 0, 1, 2, 3


class ChainPoints:
    """Compiled FK of the chain points (hip, every link's end) of every limb.

    For the paper's layout these are the hip, knee, wrist and end-effector points. Limbs
    with fewer links than the robot's longest repeat their end-effector point, so every
    limb has ``n_points`` (:attr:`n_points`) points. One numba kernel
    (:func:`_chain_points`) rotates each limb's frame joint by joint, for any layout.
    """

    def __init__(self, robot: RobotSpec) -> None:
        limbs = robot.limbs
        self.n_limbs = len(limbs)
        self.n_joints = robot.n_joints
        self.n_points = max(len(limb.link_lengths_m) for limb in limbs) + 1
        self.hips = np.array([limb.mount_position_m for limb in limbs], dtype=float)
        self.mounts = np.array([limb.rotation_limb_to_base() for limb in limbs], dtype=float)
        #: every limb has the paper's six joints: (n, n_limbs, 6) angles are accepted too
        self.six_joint = all(len(limb.joints) == 6 for limb in limbs)
        kinematics = [LimbKinematics(limb) for limb in limbs]
        #: per limb, its first column in a whole-body joint vector (and the end)
        self._starts = np.array(
            [0, *np.cumsum([kin.n_joints for kin in kinematics])], dtype=np.int64
        )
        self._axes = np.ascontiguousarray(np.vstack([kin.axes_local for kin in kinematics]))
        #: per whole-body joint, the length of the link it carries (NaN: none)
        self._carried = np.array(
            [kin.link_after.get(i, np.nan) for kin in kinematics for i in range(kin.n_joints)]
        )

    def __call__(self, q: np.ndarray) -> np.ndarray:
        """Chain points (n, n_limbs, n_points, 3) of configurations ``q``: (n, n_joints),
        or (n, n_limbs, 6) where every limb has six joints."""
        q = np.asarray(q, dtype=float)
        if self.six_joint and q.ndim == 3 and q.shape[1:] == (self.n_limbs, 6):
            q = q.reshape(len(q), self.n_joints)
        if q.ndim != 2 or q.shape[1] != self.n_joints:
            raise ValueError(
                f"joint angles must have shape (n, {self.n_joints})"
                + (f" or (n, {self.n_limbs}, 6)" if self.six_joint else "")
                + f", got {q.shape}"
            )
        out: np.ndarray = _chain_points(
            np.ascontiguousarray(q),
            self._starts,
            self._axes,
            self._carried,
            self.mounts,
            self.hips,
            self.n_points,
        )
        return out


@numba.njit(cache=True, nogil=True)
def _chain_points(
    q: np.ndarray,
    starts: np.ndarray,
    axes: np.ndarray,
    carried: np.ndarray,
    mounts: np.ndarray,
    hips: np.ndarray,
    n_points: int,
) -> np.ndarray:
    """(n, n_limbs, n_points, 3) chain points of configurations (n, n_joints): per limb
    ``k`` (joints ``starts[k]:starts[k + 1]``), ``R`` starts at its mount and is
    multiplied on the right by each joint's rotation (:func:`axis_rotation`'s entries,
    written into one scratch matrix: calling the compiled :func:`axis_rotation` builds an
    array per joint and made the kernel 7x slower); a joint carrying a link
    (``carried``: its length, NaN for none) moves the point by ``-length`` times ``R``'s
    z column. The last point repeats to ``n_points``."""
    n = q.shape[0]
    n_limbs = mounts.shape[0]
    out = np.empty((n, n_limbs, n_points, 3))
    R = np.empty((3, 3))
    A = np.empty((3, 3))
    T = np.empty((3, 3))
    point = np.empty(3)
    for r in range(n):
        for k in range(n_limbs):
            R[:, :] = mounts[k]
            point[:] = hips[k]
            out[r, k, 0] = point
            p = 1
            for i in range(starts[k], starts[k + 1]):
                _rotate_about(R, A, T, axes[i, 0], axes[i, 1], axes[i, 2], q[r, i])
                if not np.isnan(carried[i]):
                    for m in range(3):
                        point[m] = point[m] - carried[i] * R[m, 2]
                    out[r, k, p] = point
                    p += 1
            for extra in range(p, n_points):
                out[r, k, extra] = point
    return out


def limb_points(robot: RobotSpec, q: np.ndarray) -> np.ndarray:
    """Hip, every link's end and the end-effector centre of every limb, vectorized.

    The fast path of :meth:`LimbKinematics.frames` for every limb at once, with the same
    conventions (limb frame = base frame yawed by ``mount_yaw_deg``, joints rotate about
    their named axes in order, links along the limb frame's -z at zero).

    Args:
        robot: the robot.
        q: (n, n_joints) joint angles [rad], limbs in ``robot.limbs`` order (or
            (n, n_limbs, 6) where every limb has the paper's six joints).

    Returns:
        (n, n_limbs, n_points, 3) points in the base frame [m]; for the paper's layout
        indexed by :data:`HIP`, :data:`KNEE`, :data:`WRIST`, :data:`EE`.

    Raises:
        ValueError: ``q`` has the wrong shape.
    """
    return ChainPoints(robot)(q)

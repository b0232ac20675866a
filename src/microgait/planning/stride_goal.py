"""High-level stride goal planning: target base pose from the target contact points.

"The plane normal [of the best-fit plane of the target contact points] defines the
reference z-axis. The yaw is selected to align the base heading midway between the
directions of the left and right limb sets. The in-plane position of the base frame is
set to the center of the contact points, while the z position is obtained by applying a
fixed clearance offset from the plane, determined by the nominal gait posture."
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from microgait.courses.anchors import Anchor

_WORLD_X = np.array([1.0, 0.0, 0.0])
_WORLD_Z = np.array([0.0, 0.0, 1.0])


def fit_plane(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares plane through ``points`` (n, 3), n >= 3.

    Returns:
        centroid (3,) and unit normal (3,), oriented toward world +z (the robot side).
    """
    points = np.asarray(points, dtype=float)
    centroid = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centroid)
    normal = vt[-1]
    if normal @ _WORLD_Z < 0:
        normal = -normal
    return centroid, normal


def side_heading(points: np.ndarray) -> np.ndarray:
    """Unit direction of one side's contact set (principal axis, toward world +x)."""
    points = np.asarray(points, dtype=float)
    if len(points) == 1:
        return _WORLD_X.copy()
    _, _, vt = np.linalg.svd(points - points.mean(axis=0))
    heading = vt[0]
    return heading if heading @ _WORLD_X >= 0 else -heading


def base_pose_from_contacts(
    points: np.ndarray, sides: Sequence[str], height_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Target base pose for a set of contact points.

    Args:
        points: (n, 3) contact points in the world [m], n >= 3, both sides present.
        sides: n entries, ``"left"`` or ``"right"``.
        height_m: clearance of the base frame origin from the plane [m].

    Returns:
        position (3,) [m] and rotation (3, 3) of the base frame in the world.
    """
    points = np.asarray(points, dtype=float)
    centroid, z_axis = fit_plane(points)
    side_array = np.asarray(sides)
    headings = [side_heading(points[side_array == s]) for s in ("left", "right")]
    bisector = headings[0] + headings[1]
    x_axis = bisector - (bisector @ z_axis) * z_axis
    x_axis /= np.linalg.norm(x_axis)
    y_axis = np.cross(z_axis, x_axis)
    rotation = np.column_stack([x_axis, y_axis, z_axis])
    return centroid + height_m * z_axis, rotation


#: Grasp orientation rules (``GaitParams.grasp_yaw``).
GRASP_YAW_RULES = ("anchor", "free")

#: Half turn about the contact normal (a rail is symmetric about its normal).
_HALF_TURN_Z = np.diag([-1.0, -1.0, 1.0])


def grasp_rotation(
    anchor: Anchor, heading_world: np.ndarray, jaw_yaw_rad: float = 0.0
) -> np.ndarray:
    """Tool frame for grasping ``anchor``: the anchor's full 6D frame ("full 6D limb
    manipulation", methods.tex), or that frame turned half a turn about the contact normal.

    A handrail is symmetric about its normal, so both frames grasp it alike; the one whose
    x-axis points along ``heading_world`` (the base heading) is chosen, so consecutive
    grasps of rails that run along the course keep the wrist near one configuration.

    The gripper's jaw frame is the wrist flange's turned by ``jaw_yaw_rad`` about the tool
    z-axis (``GripperSpec.jaw_yaw_deg``); the flange (tool) frame returned is the one that
    puts the jaw frame on the anchor frame.

    Args:
        anchor: the anchor to grasp.
        heading_world: (3,) the base's forward direction in the world.
        jaw_yaw_rad: the gripper's jaw angle from the wrist roll axis [rad].

    Returns:
        (3, 3) rotation of the tool (flange) frame in the world (columns x, y, z; z =
        normal).
    """
    jaw = anchor.rotation
    if float(jaw[:, 0] @ heading_world) < 0.0:
        jaw = jaw @ _HALF_TURN_Z
    if jaw_yaw_rad == 0.0:
        return np.array(jaw)
    c, s = np.cos(jaw_yaw_rad), np.sin(jaw_yaw_rad)
    return jaw @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # jaw @ Rz(-yaw)


def grasp_rotation_free_yaw(anchor: Anchor, hip_world: np.ndarray) -> np.ndarray:
    """The older, free-yaw tool frame (``grasp_yaw = "free"``): z = the contact normal,
    x = the hip-to-anchor direction projected on the rail plane. The rotation about the
    normal is then chosen for the wrist's convenience, not by the anchor."""
    z = anchor.normal
    d = anchor.position - hip_world
    x = d - (d @ z) * z
    if np.linalg.norm(x) < 1e-9:
        x = anchor.rotation[:, 0]
    x = x / np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def grasp_frame(
    rule: str,
    anchor: Anchor,
    hip_world: np.ndarray,
    heading_world: np.ndarray,
    jaw_yaw_rad: float = 0.0,
) -> np.ndarray:
    """The tool frame for ``anchor`` under a ``GaitParams.grasp_yaw`` rule."""
    if rule == "free":
        return grasp_rotation_free_yaw(anchor, hip_world)
    return grasp_rotation(anchor, heading_world, jaw_yaw_rad)

"""The simulated world: a robot on a course, in zero gravity, grasping its first anchors.

Grippers touch rails; with ``limb_collisions`` (the default) the limbs' capsules, motor
balls and the base collide with each other and with rails too (``robots.mjcf``); the
model uses the physics
options of :func:`microgait.robots.mjcf.set_physics_options` (1 ms, implicitfast,
elliptic cones, impratio 10, Newton, auto-reset disabled).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from microgait.courses.anchors import Anchor, Course
from microgait.errors import KinematicsError
from microgait.kinematics import limb_ik
from microgait.planning.stride_goal import base_pose_from_contacts, grasp_frame
from microgait.robots.mjcf import (
    RAIL_CONAFFINITY,
    RAIL_CONTYPE,
    RobotIndex,
    add_robot,
    set_physics_options,
)
from microgait.robots.spec import RobotSpec

if TYPE_CHECKING:
    from microgait.disturbances.spec import PayloadSpec

#: Default nominal base height above the contact plane [m] (the paper's baseline).
DEFAULT_BASE_HEIGHT_M = 0.8
#: Default distance between the hind and front anchors of the start stance [m].
DEFAULT_STANCE_LENGTH_M = 0.9
#: Depth of a grasping gripper in its rail at the start [m]: the equilibrium sink of
#: the soft contacts under the 260 N adhesion, so the start state is at rest.
INITIAL_PRELOAD_M = 0.002
_RAIL_RGBA = (0.75, 0.75, 0.72, 1.0)


def gripper_centre_at(anchor: Anchor, robot: RobotSpec, preload_m: float = 0.0) -> np.ndarray:
    """(3,) gripper sphere centre touching ``anchor``'s rail, ``preload_m`` deep [m]."""
    return anchor.position + anchor.normal * (robot.gripper.sphere_radius_m - preload_m)


def initial_stance(
    robot: RobotSpec, course: Course, stance_length_m: float = DEFAULT_STANCE_LENGTH_M
) -> dict[str, Anchor]:
    """The first anchor of every limb.

    The hindmost limbs take pair 0; a limb's pair is the one (on its side) whose x is
    nearest to ``stance_length_m`` scaled by its mount's x-position between the
    hindmost and frontmost mounts.
    """
    xs = np.array([limb.mount_position_m[0] for limb in robot.limbs])
    span = max(xs.max() - xs.min(), 1e-9)
    stance: dict[str, Anchor] = {}
    for limb, x in zip(robot.limbs, xs):
        anchors = course.side(limb.side)
        target = anchors[0].position[0] + (x - xs.min()) / span * stance_length_m
        stance[limb.name] = min(anchors, key=lambda a: abs(a.position[0] - target))
    return stance


def add_course(spec: mujoco.MjSpec, course: Course) -> None:
    """Add every handrail of ``course`` as a static box that only grippers touch.

    Rails are geoms of the world body, not bodies of their own: a hundred static bodies
    cost ~12 us per step in kinematics and broadphase (docs/performance.md).
    """
    half = list(course.rail_half_size_m)
    world = spec.worldbody
    for anchor in course.anchors:
        quat = list(anchor.quaternion)
        world.add_geom(
            default=spec.find_default("collision"),
            name=f"rail_{anchor.pair}_{anchor.side}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=half,
            pos=list(course.rail_centre(anchor)),
            quat=quat,
            contype=RAIL_CONTYPE,
            conaffinity=RAIL_CONAFFINITY,
            condim=3,
            rgba=list(_RAIL_RGBA),
            group=0,
        )
        world.add_site(
            name=f"anchor_{anchor.id}",
            pos=list(anchor.position),
            quat=quat,
            size=[0.008, 0, 0],
            rgba=[0.1, 0.8, 0.2, 1.0],
            group=4,
        )


def _add_environment(spec: mujoco.MjSpec) -> None:
    spec.visual.headlight.ambient = [0.4, 0.4, 0.4]
    spec.worldbody.add_light(
        name="sun", pos=[0, 0, 6], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    )
    spec.worldbody.add_camera(
        name="follow",
        mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
        pos=[-2.5, -3.5, 2.5],
        xyaxes=[0.8, -0.6, 0, 0.3, 0.4, 0.87],
    )


def initial_configuration(
    robot: RobotSpec,
    course: Course,
    base_height_m: float = DEFAULT_BASE_HEIGHT_M,
    stance_length_m: float = DEFAULT_STANCE_LENGTH_M,
    grasp_yaw: str = "anchor",
) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, Anchor]]:
    """Nominal start posture: base pose from the start anchors and limb IK.

    Returns:
        base position (3,), base quaternion (4,) w-first, limb joints (n_limbs*6,),
        and the start anchor of every limb.

    Raises:
        KinematicsError: a limb cannot reach its start anchor.
    """
    stance = initial_stance(robot, course, stance_length_m)
    points = np.array([stance[n].position for n in robot.limb_names])
    sides = [limb.side for limb in robot.limbs]
    base_pos, base_rot = base_pose_from_contacts(points, sides, base_height_m)
    q = []
    for limb in robot.limbs:
        anchor = stance[limb.name]
        hip = base_pos + base_rot @ np.array(limb.mount_position_m)
        target = gripper_centre_at(anchor, robot, INITIAL_PRELOAD_M)
        rot_world = grasp_frame(
            grasp_yaw, anchor, hip, base_rot[:, 0], np.radians(robot.gripper.jaw_yaw_deg)
        )
        ik = limb_ik(limb)
        result = ik.solve(base_rot.T @ (target - base_pos), base_rot.T @ rot_world)
        if not result.ok:
            raise KinematicsError(
                f"limb {limb.name} cannot reach its start anchor {anchor.id} ({result.reason})"
            )
        q.append(result.q)
    x, y, z, w = Rotation.from_matrix(base_rot).as_quat()
    return base_pos, np.array([w, x, y, z]), np.concatenate(q), stance


@dataclass
class Scene:
    """A compiled world with its robot index and start state."""

    robot: RobotSpec
    course: Course
    spec: mujoco.MjSpec
    model: mujoco.MjModel
    index: RobotIndex
    home_qpos: np.ndarray
    start_anchors: dict[str, Anchor]

    def new_data(self) -> mujoco.MjData:
        """MjData at the home keyframe, grippers on (adhesion ctrl = 1), forward()ed."""
        data = mujoco.MjData(self.model)
        data.qpos[:] = self.home_qpos
        data.ctrl[self.index.adhesion] = 1.0
        mujoco.mj_forward(self.model, data)
        return data


def build_scene(
    robot: RobotSpec,
    course: Course,
    base_height_m: float = DEFAULT_BASE_HEIGHT_M,
    stance_length_m: float = DEFAULT_STANCE_LENGTH_M,
    grasp_yaw: str = "anchor",
    limb_collisions: bool = True,
    payload: PayloadSpec | None = None,
) -> Scene:
    """Robot + course in one MjSpec, compiled, with a ``home`` keyframe at the start stance
    (and a ``payload`` welded to the base: :func:`microgait.disturbances.application.add_payload`)."""
    spec = mujoco.MjSpec()
    spec.modelname = f"{robot.name}_course{course.seed}"
    set_physics_options(spec)
    add_robot(spec, robot, limb_collisions)
    if payload is not None:
        from microgait.disturbances.application import add_payload

        add_payload(spec, payload)
    add_course(spec, course)
    _add_environment(spec)
    base_pos, base_quat, q_limbs, stance = initial_configuration(
        robot, course, base_height_m, stance_length_m, grasp_yaw
    )
    model = spec.compile()
    index = RobotIndex.of(model, robot)
    qpos = model.qpos0.copy()
    qpos[0:3] = base_pos
    qpos[3:7] = base_quat
    qpos[index.qpos_limb] = q_limbs
    ctrl = np.zeros(model.nu)
    ctrl[index.adhesion] = 1.0
    spec.add_key(name="home", qpos=list(qpos), ctrl=list(ctrl))
    model = spec.compile()
    return Scene(robot, course, spec, model, index, qpos, stance)

"""The MuJoCo bodies of one limb: a chain of joint bodies, their links and collision geoms.

Limb body ``<limb>_link<i>`` holds joint i; it sits at the end of the link its
predecessor carries (or at its predecessor's point) and carries its own link, if any.
With ``limb_collisions`` each body also gets the planner's capsule model as collision
geoms (:mod:`microgait.planning.capsules`), and one limb never collides with itself.
The gripper at the chain's end is :func:`~microgait.robots.mjcf_gripper.add_gripper`.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from microgait.robots.fields import AXIS_VECTORS
from microgait.robots.inertia import combine, rod, solid_sphere
from microgait.robots.limb_spec import LimbSpec
from microgait.robots.mjcf_conventions import (
    BODY_CONAFFINITY,
    BODY_CONTYPE,
    LINK3_RADIUS_SCALE,
    MOTOR_BALL_SCALE,
    gripper_body_name,
    joint_name,
    set_inertial,
)
from microgait.robots.mjcf_gripper import add_gripper
from microgait.robots.spec import RobotSpec

_LINK_RGBA = (0.55, 0.6, 0.65, 1.0)
_MOTOR_RGBA = (0.25, 0.3, 0.35, 1.0)


def _yaw_quat(deg: float) -> list[float]:
    half = math.radians(deg) / 2.0
    return [math.cos(half), 0.0, 0.0, math.sin(half)]


def limb_layout(limb: LimbSpec) -> list[tuple[float, float | None]]:
    """Per joint: its body's offset from the previous body along -z [m] and the length of
    the link it carries (None: none)."""
    carried = dict(zip(limb.link_carriers, limb.link_lengths_m))
    out: list[tuple[float, float | None]] = []
    previous: float | None = None
    for index in range(1, len(limb.joints) + 1):
        out.append((previous if previous is not None else 0.0, carried.get(index)))
        previous = carried.get(index)
    return out


def add_limb(
    spec: mujoco.MjSpec,
    base: mujoco.MjsBody,
    robot: RobotSpec,
    limb: LimbSpec,
    limb_collisions: bool = False,
) -> None:
    rho = limb.link_density_kg_m
    j = limb.joints
    n = len(j)
    down = np.array([0.0, 0.0, -1.0])
    layout = limb_layout(limb)
    parent = base.add_body(
        name=f"{limb.name}_mount",
        pos=list(limb.mount_position_m),
        quat=_yaw_quat(limb.mount_yaw_deg),
    )
    parent.add_site(name=f"{limb.name}_hip", size=[0.01, 0, 0], group=4)
    for index, (offset, link_length) in enumerate(layout, start=1):
        spec_j = j[index - 1]
        last = index == n
        parts = [solid_sphere(spec_j.mass_kg, spec_j.motor_radius_m, [0, 0, 0])]
        if link_length is not None:
            parts.append(
                rod(
                    rho * link_length,
                    [0, 0, 0],
                    down * link_length,
                    limb.link_radius_m * (LINK3_RADIUS_SCALE if last else 1.0),
                )
            )
        body = parent.add_body(name=f"{limb.name}_link{index}", pos=[0.0, 0.0, -offset])
        set_inertial(body, combine(parts))
        body.add_joint(
            name=joint_name(limb.name, index),
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=list(AXIS_VECTORS[spec_j.axis]),
            range=[math.radians(spec_j.range_deg[0]), math.radians(spec_j.range_deg[1])],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            armature=spec_j.armature_kgm2,
            damping=spec_j.damping_nms,
        )
        body.add_geom(
            default=spec.find_default("visual"),
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[spec_j.motor_radius_m * 0.8, 0, 0],
            rgba=list(_MOTOR_RGBA),
        )
        if link_length is not None:
            body.add_geom(
                default=spec.find_default("visual"),
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                # the last link stops at the gripper sphere, out of the rangefinder's view
                fromto=[
                    0,
                    0,
                    0,
                    0,
                    0,
                    -(link_length - (robot.gripper.sphere_radius_m if last else 0.0)),
                ],
                size=[limb.link_radius_m * (LINK3_RADIUS_SCALE if last else 1.0), 0, 0],
                rgba=list(_LINK_RGBA),
            )
        if index == 1:
            # force/torque at the hip: the wrench between the limb and the base
            body.add_site(name=f"{limb.name}_hip_ft", size=[0.012, 0, 0], group=5)
        if limb_collisions:
            add_body_collision(spec, body, robot, limb, index)
        parent = body
    add_gripper(spec, parent, limb, limb.link_lengths_m[-1], robot, limb_collisions)
    if limb_collisions:
        # one limb never collides with itself (parent/child pairs are filtered by MuJoCo;
        # the others overlap at shared joint points by construction); the bodies at the
        # hip (the first link among them) sit on the base's mount
        names = [f"{limb.name}_link{i}" for i in range(1, n + 1)] + [gripper_body_name(limb.name)]
        for a in range(len(names)):
            for b in range(a + 2, len(names)):
                spec.add_exclude(bodyname1=names[a], bodyname2=names[b])
        for index in range(2, limb.link_carriers[0] + 1):
            spec.add_exclude(bodyname1="base", bodyname2=f"{limb.name}_link{index}")


def add_body_collision(
    spec: mujoco.MjSpec, body: mujoco.MjsBody, robot: RobotSpec, limb: LimbSpec, index: int
) -> None:
    """Collision geoms of limb body ``index`` (1-based): the planner's capsule model (a
    ball at each joint point, on the first body there; a capsule along each link)."""
    j = limb.joints
    n = len(j)
    common = dict(
        default=spec.find_default("collision"),
        contype=BODY_CONTYPE,
        conaffinity=BODY_CONAFFINITY,
        condim=3,
    )
    # the joints sharing each point: the hip's, then those after each link but the last
    groups: list[list[int]] = [[]]
    for i, (_, link_length) in enumerate(limb_layout(limb), start=1):
        groups[-1].append(i)
        if link_length is not None and i < n:
            groups.append([])
    balls = {group[0]: max(j[i - 1].motor_radius_m for i in group) for group in groups}
    links = {
        c: (
            (length - robot.gripper.sphere_radius_m, limb.link_radius_m * LINK3_RADIUS_SCALE)
            if c == n
            else (length, limb.link_radius_m)
        )
        for c, length in zip(limb.link_carriers, limb.link_lengths_m)
    }
    if index in balls:
        body.add_geom(
            name=f"{limb.name}_c{index}_ball",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[MOTOR_BALL_SCALE * balls[index], 0, 0],
            **common,
        )
    if index in links:
        length, radius = links[index]
        body.add_geom(
            name=f"{limb.name}_c{index}_link",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[0, 0, 0, 0, 0, -length],
            size=[radius, 0, 0],
            **common,
        )

"""MuJoCo model of a robot, built with :class:`mujoco.MjSpec` (no XML templates).

Menagerie conventions: ``visual`` and ``collision`` default classes, a named
end-effector site per limb (``<limb>_ee``), actuators in joint order (one motor per
joint, limbs in spec order, then one adhesion actuator per gripper) and a ``home``
keyframe. Every body has explicit mass properties: nothing relies on MuJoCo's default
density. Only gripper geoms collide (with rails, see :mod:`microgait.execution.scene`);
limb-limb and limb-base collisions are checked geometrically by the planner.

This module assembles the robot (base, limbs, actuators, sensors) and its physics
options; the pieces live next to it:

* :mod:`~microgait.robots.mjcf_conventions`: names, collision bits, shape scales,
  default classes;
* :mod:`~microgait.robots.mjcf_limb`: a limb's chain of bodies and collision geoms;
* :mod:`~microgait.robots.mjcf_gripper`: the gripper and its sensor sites;
* :mod:`~microgait.robots.mjcf_index`: :class:`RobotIndex`, addresses in a compiled model.

Their names are re-exported here, so ``from microgait.robots.mjcf import RobotIndex``
keeps working.
"""

from __future__ import annotations

import mujoco

from microgait.robots.inertia import box
from microgait.robots.mjcf_conventions import (
    BODY_BIT,
    BODY_CONAFFINITY,
    BODY_CONTYPE,
    GRIPPER_BODY_CONAFFINITY,
    GRIPPER_BODY_CONTYPE,
    GRIPPER_CONAFFINITY,
    GRIPPER_CONTYPE,
    GRIPPER_GAP_M,
    LINK3_RADIUS_SCALE,
    MOTOR_BALL_SCALE,
    RAIL_CONAFFINITY,
    RAIL_CONTYPE,
    add_defaults,
    adhesion_name,
    gripper_body_name,
    joint_name,
    set_inertial,
)
from microgait.robots.mjcf_gripper import add_gripper
from microgait.robots.mjcf_index import RobotIndex
from microgait.robots.mjcf_limb import add_limb
from microgait.robots.spec import RobotSpec

__all__ = [
    "BODY_BIT",
    "BODY_CONAFFINITY",
    "BODY_CONTYPE",
    "GRIPPER_BODY_CONAFFINITY",
    "GRIPPER_BODY_CONTYPE",
    "GRIPPER_CONAFFINITY",
    "GRIPPER_CONTYPE",
    "GRIPPER_GAP_M",
    "LINK3_RADIUS_SCALE",
    "MOTOR_BALL_SCALE",
    "RAIL_CONAFFINITY",
    "RAIL_CONTYPE",
    "RobotIndex",
    "add_defaults",
    "add_gripper",
    "add_robot",
    "adhesion_name",
    "gripper_body_name",
    "joint_name",
    "robot_model_spec",
    "set_physics_options",
]

_BASE_RGBA = (0.2, 0.35, 0.6, 1.0)


def add_robot(
    spec: mujoco.MjSpec, robot: RobotSpec, limb_collisions: bool = True
) -> mujoco.MjsBody:
    """Add the robot (free-floating base, limbs, actuators, sensors) to ``spec``.

    Args:
        limb_collisions: the links, motor balls and base collide physically with each
            other and with rails (``False``: only grippers and rails collide, the older
            model in which self-collision was a planner check only).
    """
    if spec.find_default("visual") is None:
        add_defaults(spec)
    base = spec.worldbody.add_body(name="base")
    base.add_freejoint(name="root")
    set_inertial(base, box(robot.base.mass_kg, robot.base.size_m))
    base.add_geom(
        default=spec.find_default("visual"),
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[s / 2.0 for s in robot.base.size_m],
        rgba=list(_BASE_RGBA),
    )
    base.add_site(name="base_site", size=[0.02, 0, 0], group=4)
    if limb_collisions:
        base.add_geom(
            name="base_collision",
            default=spec.find_default("collision"),
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[s / 2.0 for s in robot.base.size_m],
            contype=BODY_CONTYPE,
            conaffinity=BODY_CONAFFINITY,
            condim=3,
        )
    for limb in robot.limbs:
        add_limb(spec, base, robot, limb, limb_collisions)
    for limb in robot.limbs:
        for index, joint in enumerate(limb.joints, start=1):
            act = spec.add_actuator(
                name=f"{joint_name(limb.name, index)}_motor",
                target=joint_name(limb.name, index),
                trntype=mujoco.mjtTrn.mjTRN_JOINT,
            )
            act.set_to_motor()
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.ctrlrange = [-joint.torque_limit_nm, joint.torque_limit_nm]
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.forcerange = [-joint.torque_limit_nm, joint.torque_limit_nm]
    for limb in robot.limbs:
        act = spec.add_actuator(
            name=adhesion_name(limb.name),
            target=gripper_body_name(limb.name),
            trntype=mujoco.mjtTrn.mjTRN_BODY,
        )
        act.set_to_adhesion(robot.gripper.grasp_force_n)
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = [0.0, 1.0]
    for limb in robot.limbs:
        spec.add_sensor(
            name=f"{limb.name}_touch",
            type=mujoco.mjtSensor.mjSENS_TOUCH,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            objname=f"{limb.name}_touch",
        )
        # the gripper's proximity: a ray along the gripper axis, cast where it is read
        # (execution/proximity.py) instead of every step, in a slot of sensordata of its own
        spec.add_sensor(
            name=f"{limb.name}_range",
            type=mujoco.mjtSensor.mjSENS_USER,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            objname=f"{limb.name}_range",
            dim=1,
            needstage=mujoco.mjtStage.mjSTAGE_POS,
            datatype=mujoco.mjtDataType.mjDATATYPE_REAL,
        )
    # whole-robot momentum: COM velocity and angular momentum about the COM
    spec.add_sensor(
        name="robot_com_vel",
        type=mujoco.mjtSensor.mjSENS_SUBTREELINVEL,
        objtype=mujoco.mjtObj.mjOBJ_BODY,
        objname="base",
    )
    spec.add_sensor(
        name="robot_angmom",
        type=mujoco.mjtSensor.mjSENS_SUBTREEANGMOM,
        objtype=mujoco.mjtObj.mjOBJ_BODY,
        objname="base",
    )
    for limb in robot.limbs:
        for kind, sensor_type in (
            ("force", mujoco.mjtSensor.mjSENS_FORCE),
            ("torque", mujoco.mjtSensor.mjSENS_TORQUE),
        ):
            spec.add_sensor(
                name=f"{limb.name}_hip_{kind}",
                type=sensor_type,
                objtype=mujoco.mjtObj.mjOBJ_SITE,
                objname=f"{limb.name}_hip_ft",
            )
    return base


def set_physics_options(spec: mujoco.MjSpec, timestep_s: float = 0.001) -> None:
    """Zero gravity, 1 kHz, and the contact settings that make 260 N grasps hold."""
    spec.compiler.degree = False  # every angle this package writes is in radians
    spec.option.timestep = timestep_s
    spec.option.gravity = [0.0, 0.0, 0.0]
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
    # Never let MuJoCo silently reset a diverged state: the monitor ends the trial.
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET


def robot_model_spec(robot: RobotSpec) -> mujoco.MjSpec:
    """A stand-alone robot model (base at the origin, limbs at zero) with options set."""
    spec = mujoco.MjSpec()
    spec.modelname = robot.name
    set_physics_options(spec)
    add_robot(spec, robot)
    return spec

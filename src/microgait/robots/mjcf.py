"""MuJoCo model of a robot, built with :class:`mujoco.MjSpec` (no XML templates).

Menagerie conventions: ``visual`` and ``collision`` default classes, a named
end-effector site per limb (``<limb>_ee``), actuators in joint order (one motor per
joint, limbs in spec order, then one adhesion actuator per gripper) and a ``home``
keyframe. Limb body ``<limb>_link<i>`` holds joint i; it sits at the end of the link its
predecessor carries (or at its predecessor's point) and carries its own link, if any. Every body has explicit mass properties: nothing relies on MuJoCo's default
density. Only gripper geoms collide (with rails, see :mod:`microgait.execution.scene`);
limb-limb and limb-base collisions are checked geometrically by the planner.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import mujoco
import numpy as np

from microgait.errors import ModelBuildError
from microgait.robots.inertia import MassPart, box, combine, rod, solid_sphere
from microgait.robots.spec import AXIS_VECTORS, LimbSpec, RobotSpec

#: contype / conaffinity bits. Bit 1: grippers, bit 2: rails, bit 4: the robot's body
#: (link capsules, motor balls, base box). Grippers and rails always collide; with
#: ``limb_collisions`` the body geoms collide with each other, with grippers and with
#: rails as well (physical self-collision), and grippers collide with each other.
GRIPPER_CONTYPE, GRIPPER_CONAFFINITY = 1, 2
RAIL_CONTYPE, RAIL_CONAFFINITY = 2, 1 | 4
BODY_BIT = 4
#: Gripper bits when the body collides too.
GRIPPER_BODY_CONTYPE, GRIPPER_BODY_CONAFFINITY = 1 | BODY_BIT, 2 | BODY_BIT
#: Body geoms: touch other body geoms, grippers (their contype has BODY_BIT) and rails.
BODY_CONTYPE, BODY_CONAFFINITY = BODY_BIT, BODY_BIT | 2
#: Motor-ball and link-3 capsule radii as fractions (as the planner's capsule model,
#: :mod:`microgait.planning.collision`, so predictor and physics use the same shapes).
MOTOR_BALL_SCALE = 0.8
LINK3_RADIUS_SCALE = 0.6

#: Contact detection band of gripper geoms [m] (see add_gripper).
GRIPPER_GAP_M = 0.005

_LINK_RGBA = (0.55, 0.6, 0.65, 1.0)
_MOTOR_RGBA = (0.25, 0.3, 0.35, 1.0)
_GRIPPER_RGBA = (0.9, 0.55, 0.1, 1.0)
_BASE_RGBA = (0.2, 0.35, 0.6, 1.0)
#: Radius of the touch-sensor site, as a multiple of the gripper sphere radius.
_TOUCH_SITE_SCALE = 1.3


def joint_name(limb: str, index: int) -> str:
    """Name of joint ``index`` (1-based) of a limb, e.g. ``LF_j3``."""
    return f"{limb}_j{index}"


def gripper_body_name(limb: str) -> str:
    return f"{limb}_gripper"


def adhesion_name(limb: str) -> str:
    return f"{limb}_grip"


def _set_inertial(body: mujoco.MjsBody, part: MassPart) -> None:
    body.explicitinertial = True
    body.mass = part.mass
    body.ipos = part.com
    I = part.inertia
    body.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]


def _yaw_quat(deg: float) -> list[float]:
    half = math.radians(deg) / 2.0
    return [math.cos(half), 0.0, 0.0, math.sin(half)]


def add_defaults(spec: mujoco.MjSpec) -> None:
    """The ``visual`` and ``collision`` default classes."""
    visual = spec.add_default("visual", spec.default)
    visual.geom.contype = 0
    visual.geom.conaffinity = 0
    visual.geom.group = 2
    visual.geom.mass = 0.0
    visual.geom.density = 0.0
    collision = spec.add_default("collision", spec.default)
    collision.geom.group = 3
    collision.geom.mass = 0.0
    collision.geom.density = 0.0


def _limb_layout(limb: LimbSpec) -> list[tuple[float, float | None]]:
    """Per joint: its body's offset from the previous body along -z [m] and the length of
    the link it carries (None: none)."""
    carried = dict(zip(limb.link_carriers, limb.link_lengths_m))
    out: list[tuple[float, float | None]] = []
    previous: float | None = None
    for index in range(1, len(limb.joints) + 1):
        out.append((previous if previous is not None else 0.0, carried.get(index)))
        previous = carried.get(index)
    return out


def _add_limb(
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
    layout = _limb_layout(limb)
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
        _set_inertial(body, combine(parts))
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
            _add_body_collision(spec, body, robot, limb, index)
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


def _add_body_collision(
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
    for i, (_, link_length) in enumerate(_limb_layout(limb), start=1):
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


def add_gripper(
    spec: mujoco.MjSpec,
    parent: mujoco.MjsBody,
    limb: LimbSpec,
    L3: float,
    robot: RobotSpec,
    limb_collisions: bool = False,
) -> None:
    """The gripper body: a sphere and its peripheral contact points, sensor sites."""
    g = robot.gripper
    r = g.sphere_radius_m
    gripper = parent.add_body(name=gripper_body_name(limb.name), pos=[0.0, 0.0, -L3])
    parts = [solid_sphere(g.sphere_mass_kg, r, [0, 0, 0])]
    collision = spec.find_default("collision")
    common = dict(
        default=collision,
        contype=GRIPPER_BODY_CONTYPE if limb_collisions else GRIPPER_CONTYPE,
        conaffinity=GRIPPER_BODY_CONAFFINITY if limb_collisions else GRIPPER_CONAFFINITY,
        condim=3,
        friction=[g.friction, 0.005, 0.0001],
        # Detection band: contacts within the gap are inactive for the solver but the
        # adhesion acts on them, so a gripper a few mm short of its rail still engages.
        gap=GRIPPER_GAP_M,
    )
    gripper.add_geom(
        name=f"{limb.name}_gripper_sphere",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[r, 0, 0],
        rgba=list(_GRIPPER_RGBA),
        **common,
    )
    rp, ring = g.peripheral_radius_m, g.peripheral_ring_radius_m
    for k in range(g.peripheral_count):
        angle = 2.0 * math.pi * k / g.peripheral_count
        centre = [ring * math.cos(angle), ring * math.sin(angle), -(r - rp)]
        gripper.add_geom(
            name=f"{limb.name}_gripper_p{k}",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[rp, 0, 0],
            pos=centre,
            rgba=list(_GRIPPER_RGBA),
            **common,
        )
        parts.append(solid_sphere(g.peripheral_mass_kg, rp, centre))
    _set_inertial(gripper, combine(parts))
    gripper.add_site(name=f"{limb.name}_ee", size=[0.01, 0, 0], group=4)
    gripper.add_site(
        name=f"{limb.name}_touch",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[r * _TOUCH_SITE_SCALE, 0, 0],
        group=5,
        rgba=[0, 1, 0, 0.2],
    )
    # Rangefinders look along the site's +z: point it down the gripper axis (-z tool).
    gripper.add_site(name=f"{limb.name}_range", size=[0.005, 0, 0], quat=[0, 1, 0, 0], group=5)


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
    _set_inertial(base, box(robot.base.mass_kg, robot.base.size_m))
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
        _add_limb(spec, base, robot, limb, limb_collisions)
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


@dataclass(frozen=True)
class RobotIndex:
    """Addresses of the robot's parts in a compiled model (limbs in spec order).

    Attributes:
        qpos_limb: (n_joints,) qpos addresses of the limb joints (limbs in spec order).
        dof_limb: (n_joints,) dof addresses of the limb joints.
        motor: (n_joints,) actuator ids of the joint motors.
        adhesion: (n_limbs,) actuator ids of the grippers' adhesion.
        gripper_body: (n_limbs,) gripper body ids.
        ee_site: (n_limbs,) end-effector site ids.
        touch_adr / range_adr: (n_limbs,) sensordata addresses.
        hip_force_adr / hip_torque_adr: (n_limbs,) sensordata addresses of the hip
            force/torque sensors (the wrench the base exerts on link 1, in the hip site frame).
        hip_site: (n_limbs,) hip force/torque site ids. limb_body: (n_limbs,) link-1 body ids.
        com_vel_adr / angmom_adr: sensordata addresses of the robot's COM velocity and
            angular momentum about its COM.
        qpos_slice / dof_slice / motor_slice: the same limb addresses as contiguous slices
            (views instead of copies in the control loop).
        base_body: base body id. n_limbs: number of limbs.
    """

    qpos_limb: np.ndarray
    dof_limb: np.ndarray
    motor: np.ndarray
    adhesion: np.ndarray
    gripper_body: np.ndarray
    ee_site: np.ndarray
    touch_adr: np.ndarray
    range_adr: np.ndarray
    hip_force_adr: np.ndarray
    hip_torque_adr: np.ndarray
    hip_site: np.ndarray
    limb_body: np.ndarray
    com_vel_adr: int
    angmom_adr: int
    qpos_slice: slice
    dof_slice: slice
    motor_slice: slice
    base_body: int
    n_limbs: int

    @classmethod
    def of(cls, model: mujoco.MjModel, robot: RobotSpec) -> RobotIndex:
        def jid(name: str) -> int:
            return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)

        joints = [
            jid(joint_name(l.name, i)) for l in robot.limbs for i in range(1, len(l.joints) + 1)
        ]
        motor = [
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, joint_name(l.name, i) + "_motor")
            for l in robot.limbs
            for i in range(1, len(l.joints) + 1)
        ]

        def ids(objtype: mujoco.mjtObj, names: Iterable[str]) -> np.ndarray:
            return np.array([mujoco.mj_name2id(model, objtype, n) for n in names], dtype=int)

        names = robot.limb_names
        sensor = mujoco.mjtObj.mjOBJ_SENSOR
        return cls(
            qpos_limb=model.jnt_qposadr[joints].copy(),
            dof_limb=model.jnt_dofadr[joints].copy(),
            motor=np.array(motor, dtype=int),
            adhesion=ids(mujoco.mjtObj.mjOBJ_ACTUATOR, [adhesion_name(n) for n in names]),
            gripper_body=ids(mujoco.mjtObj.mjOBJ_BODY, [gripper_body_name(n) for n in names]),
            ee_site=ids(mujoco.mjtObj.mjOBJ_SITE, [f"{n}_ee" for n in names]),
            touch_adr=model.sensor_adr[ids(sensor, [f"{n}_touch" for n in names])].copy(),
            range_adr=model.sensor_adr[ids(sensor, [f"{n}_range" for n in names])].copy(),
            hip_force_adr=model.sensor_adr[ids(sensor, [f"{n}_hip_force" for n in names])].copy(),
            hip_torque_adr=model.sensor_adr[ids(sensor, [f"{n}_hip_torque" for n in names])].copy(),
            hip_site=ids(mujoco.mjtObj.mjOBJ_SITE, [f"{n}_hip_ft" for n in names]),
            limb_body=ids(mujoco.mjtObj.mjOBJ_BODY, [f"{n}_link1" for n in names]),
            com_vel_adr=int(model.sensor_adr[ids(sensor, ["robot_com_vel"])[0]]),
            angmom_adr=int(model.sensor_adr[ids(sensor, ["robot_angmom"])[0]]),
            qpos_slice=_as_slice(model.jnt_qposadr[joints]),
            dof_slice=_as_slice(model.jnt_dofadr[joints]),
            motor_slice=_as_slice(np.array(motor)),
            base_body=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base"),
            n_limbs=len(names),
        )


def _as_slice(addresses: np.ndarray) -> slice:
    """The contiguous run ``addresses`` as a slice (the builder lays limbs out in order)."""
    start = int(addresses[0])
    if not np.array_equal(addresses, np.arange(start, start + len(addresses))):
        raise ModelBuildError("limb joints, dofs and motors must be contiguous in the model")
    return slice(start, start + len(addresses))

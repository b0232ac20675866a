"""URDF of a robot, written from its compiled MuJoCo model (one source: nothing re-derived).

Every number comes from the :class:`mujoco.MjModel` that
:func:`microgait.robots.mjcf.robot_model_spec` compiles (body poses, joint axes and
ranges, masses, centres of mass and inertias, geoms), except the joint velocity limits,
which MJCF has no field for and which come from the :class:`RobotSpec`. So the URDF and
the MJCF cannot drift apart.

Mapping (MuJoCo -> URDF):

* every body -> a ``<link>`` of the same name; its inertia is written as a full tensor
  about the centre of mass in the link frame (``rpy="0 0 0"``);
* the free-floating base -> the root link (``base``), with no parent joint: load it with
  a floating (free-flyer) root joint, e.g. ``pinocchio.buildModelFromUrdf(path,
  pinocchio.JointModelFreeFlyer())``;
* a hinge -> a ``revolute`` joint of the same name (``LF_j1`` ... ``RH_j6``) with the
  position limits of the MJCF, the motor's force range as ``effort`` [N m] and the spec's
  ``velocity`` [rad/s]; joint damping -> ``<dynamics damping>``. URDF has no rotor inertia:
  MuJoCo's ``armature`` is written as a comment in each joint and is not in the link
  inertias (so a URDF mass matrix is MuJoCo's without the armature on its diagonal);
* a body without joints (limb mounts, grippers) -> a ``fixed`` joint ``<body>_fixed``;
* every site -> a massless link of the site's name on a ``fixed`` joint ``<site>_fixed``:
  the end-effector frames ``<limb>_ee`` (gripper sphere centre, tool z away from the rail),
  the hips ``<limb>_hip``, the sensor sites;
* geoms -> ``<collision>`` for those that collide, ``<visual>`` for those that do not (and
  for the colliding ones of a body that has no other look, the grippers); URDF has no
  capsule, so a capsule is a cylinder and two spheres.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from pathlib import Path

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from microgait.errors import ModelBuildError
from microgait.robots.mjcf import joint_name, robot_model_spec
from microgait.robots.spec import RobotSpec

#: Suffix of the fixed joint that attaches a body without joints or a site frame.
FIXED_SUFFIX = "_fixed"
#: URDF joint type of each MuJoCo joint type that has one.
_JOINT_TYPES = {
    int(mujoco.mjtJoint.mjJNT_HINGE): "revolute",
    int(mujoco.mjtJoint.mjJNT_SLIDE): "prismatic",
}
#: MuJoCo's default geom colour, which a URDF material leaves out.
_DEFAULT_RGBA = (0.5, 0.5, 0.5, 1.0)


def robot_urdf(robot: RobotSpec) -> str:
    """The URDF document of ``robot`` (its stand-alone model, base at the origin)."""
    return model_urdf(robot_model_spec(robot).compile(), robot)


def write_urdf(robot: RobotSpec, path: str | Path) -> None:
    """Write :func:`robot_urdf` to ``path`` (UTF-8)."""
    Path(path).write_text(robot_urdf(robot), encoding="utf-8")


def model_urdf(model: mujoco.MjModel, robot: RobotSpec) -> str:
    """The URDF of a compiled robot model whose joints ``robot`` names (velocity limits).

    Raises:
        ModelBuildError: a model URDF cannot describe (a ball joint, several joints in one
            body, a world geom, an ellipsoid or mesh, names that clash).
    """
    velocity_limit = {
        joint_name(limb.name, i): joint.velocity_limit_rad_s
        for limb in robot.limbs
        for i, joint in enumerate(limb.joints, start=1)
    }
    effort_limit = _motor_effort_limits(model)
    root = ET.Element("robot", name=robot.name)
    root.append(
        ET.Comment(
            f" {robot.name}, written by microgait from its MuJoCo model. Units: m, kg, kg m^2, "
            "rad, N m, rad/s. Floating base: the root link 'base' has no parent joint. "
        )
    )
    # URDF puts a joint's axis through the child link's origin: a link frame is its body
    # frame moved to the joint anchor (jnt_pos, zero for microgait's robots).
    shift = np.zeros((model.nbody, 3))
    names: set[str] = set()
    roots = [b for b in range(1, model.nbody) if model.body_parentid[b] == 0]
    if len(roots) != 1 or np.any(model.geom_bodyid == 0):
        raise ModelBuildError("URDF export needs one root body (the base) and no world geoms")
    for body in range(1, model.nbody):
        joint = _body_joint(model, body)
        if joint is not None and model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_FREE:
            shift[body] = model.jnt_pos[joint]
        name = _unique(names, model.body(body).name)
        link = ET.SubElement(root, "link", name=name)
        _add_inertial(link, model, body, shift[body])
        _add_geoms(link, model, body, shift[body])
        parent = int(model.body_parentid[body])
        if parent == 0:
            if joint is not None and model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_FREE:
                raise ModelBuildError(f"root body {name!r}: only a free joint can move it")
            continue
        rotation = _rotation(model.body_quat[body])
        origin = model.body_pos[body] + rotation @ shift[body] - shift[parent]
        element = _add_joint(
            root, names, model, joint, name, model.body(parent).name, origin, rotation
        )
        if joint is not None:
            jname = model.joint(joint).name
            if jname not in effort_limit or jname not in velocity_limit:
                raise ModelBuildError(f"joint {jname!r}: no motor or no velocity limit")
            ET.SubElement(
                element,
                "limit",
                lower=_num(model.jnt_range[joint][0]),
                upper=_num(model.jnt_range[joint][1]),
                effort=_num(effort_limit[jname]),
                velocity=_num(velocity_limit[jname]),
            )
    for site in range(model.nsite):
        body = int(model.site_bodyid[site])
        name = _unique(names, model.site(site).name)
        ET.SubElement(root, "link", name=name)
        _add_joint(
            root,
            names,
            model,
            None,
            name,
            model.body(body).name,
            model.site_pos[site] - shift[body],
            _rotation(model.site_quat[site]),
        )
    ET.indent(root)
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _body_joint(model: mujoco.MjModel, body: int) -> int | None:
    count = int(model.body_jntnum[body])
    if count > 1:
        raise ModelBuildError(f"body {model.body(body).name!r}: URDF allows one joint per link")
    return int(model.body_jntadr[body]) if count else None


def _motor_effort_limits(model: mujoco.MjModel) -> dict[str, float]:
    """Joint name -> the largest force its joint motor may apply [N m]."""
    limits: dict[str, float] = {}
    for act in range(model.nu):
        if model.actuator_trntype[act] != mujoco.mjtTrn.mjTRN_JOINT:
            continue
        force = (
            np.abs(model.actuator_forcerange[act]).max()
            if model.actuator_forcelimited[act]
            else np.abs(model.actuator_ctrlrange[act]).max() * abs(model.actuator_gear[act][0])
        )
        jname = model.joint(int(model.actuator_trnid[act][0])).name
        limits[jname] = limits.get(jname, 0.0) + float(force)
    return limits


def _add_joint(
    root: ET.Element,
    names: set[str],
    model: mujoco.MjModel,
    joint: int | None,
    child: str,
    parent: str,
    origin: np.ndarray,
    rotation: np.ndarray,
) -> ET.Element:
    """A joint ``parent`` -> ``child`` whose child frame sits at ``origin``, ``rotation``."""
    kind: str | None
    if joint is None:
        kind, name = "fixed", child + FIXED_SUFFIX
    else:
        kind = _JOINT_TYPES.get(int(model.jnt_type[joint]))
        name = model.joint(joint).name
        if kind is None or not model.jnt_limited[joint]:
            raise ModelBuildError(f"joint {name!r}: only limited hinges and slides are exported")
    assert kind is not None
    element = ET.SubElement(root, "joint", name=_unique(names, name, "joint"), type=kind)
    ET.SubElement(element, "origin", xyz=_vec(origin), rpy=_rpy(rotation))
    ET.SubElement(element, "parent", link=parent)
    ET.SubElement(element, "child", link=child)
    if joint is not None:
        dof = int(model.jnt_dofadr[joint])
        element.append(ET.Comment(f" MuJoCo armature {_num(model.dof_armature[dof])} kg m^2 "))
        ET.SubElement(element, "axis", xyz=_vec(model.jnt_axis[joint]))
        ET.SubElement(
            element,
            "dynamics",
            damping=_num(model.dof_damping[dof]),
            friction=_num(model.dof_frictionloss[dof]),
        )
    return element


def _add_inertial(link: ET.Element, model: mujoco.MjModel, body: int, shift: np.ndarray) -> None:
    mass = float(model.body_mass[body])
    if mass == 0.0:  # a massless frame (limb mount): URDF leaves the inertial out
        return
    rotation = _rotation(model.body_iquat[body])
    inertia = rotation @ np.diag(model.body_inertia[body]) @ rotation.T
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz=_vec(model.body_ipos[body] - shift), rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=_num(mass))
    ET.SubElement(
        inertial,
        "inertia",
        ixx=_num(inertia[0, 0]),
        ixy=_num(inertia[0, 1]),
        ixz=_num(inertia[0, 2]),
        iyy=_num(inertia[1, 1]),
        iyz=_num(inertia[1, 2]),
        izz=_num(inertia[2, 2]),
    )


def _add_geoms(link: ET.Element, model: mujoco.MjModel, body: int, shift: np.ndarray) -> None:
    geoms = np.flatnonzero(model.geom_bodyid == body)
    collides = (model.geom_contype[geoms] != 0) | (model.geom_conaffinity[geoms] != 0)
    looks = geoms[~collides] if np.any(~collides) else geoms
    for geom in looks:
        for name, shape, attributes, pos, rotation in _shapes(model, int(geom), shift):
            _add_shape(
                link, "visual", name, shape, attributes, pos, rotation, rgba=model.geom_rgba[geom]
            )
    for geom in geoms[collides]:
        for name, shape, attributes, pos, rotation in _shapes(model, int(geom), shift):
            _add_shape(link, "collision", name, shape, attributes, pos, rotation)


#: A URDF shape: name, tag, attributes, position and rotation.
_Shape = tuple[str, str, dict[str, str], np.ndarray, np.ndarray]


def _shapes(model: mujoco.MjModel, geom: int, shift: np.ndarray) -> list[_Shape]:
    """(name, tag, attributes, position, rotation) of the URDF shapes of one geom."""
    kind, size = mujoco.mjtGeom(int(model.geom_type[geom])), model.geom_size[geom]
    pos, rotation = model.geom_pos[geom] - shift, _rotation(model.geom_quat[geom])
    name = model.geom(geom).name
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return [(name, "sphere", {"radius": _num(size[0])}, pos, rotation)]
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return [(name, "box", {"size": _vec(2.0 * size)}, pos, rotation)]
    if kind in (mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_CAPSULE):
        shaft = {"radius": _num(size[0]), "length": _num(2.0 * size[1])}
        shapes = [(name, "cylinder", shaft, pos, rotation)]
        if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:  # URDF has no capsule: two end caps
            for end, sign in ((1, 1.0), (2, -1.0)):
                centre = pos + rotation[:, 2] * (sign * size[1])
                cap = f"{name}_end{end}" if name else ""
                shapes.append((cap, "sphere", {"radius": _num(size[0])}, centre, rotation))
        return shapes
    raise ModelBuildError(f"geom {name or geom!r}: URDF has no shape for a {kind.name}")


def _add_shape(
    link: ET.Element,
    tag: str,
    name: str,
    shape: str,
    attributes: dict[str, str],
    pos: np.ndarray,
    rotation: np.ndarray,
    rgba: np.ndarray | None = None,
) -> None:
    element = ET.SubElement(link, tag, {"name": name} if name else {})
    ET.SubElement(element, "origin", xyz=_vec(pos), rpy=_rpy(rotation))
    ET.SubElement(ET.SubElement(element, "geometry"), shape, attributes)
    if rgba is not None and tuple(rgba) != _DEFAULT_RGBA:
        colour = [str(np.float32(c)) for c in rgba]  # MuJoCo stores colours as float32
        material = ET.SubElement(element, "material", name="rgba_" + "_".join(colour))
        ET.SubElement(material, "color", rgba=" ".join(colour))


def _unique(names: set[str], name: str, kind: str = "link") -> str:
    if not name:
        raise ModelBuildError(f"URDF export needs every body and site named (an unnamed {kind})")
    key = f"{kind}:{name}"
    if key in names:
        raise ModelBuildError(f"URDF {kind} name {name!r} is used twice (body and site?)")
    names.add(key)
    return name


def _rotation(quat: np.ndarray) -> np.ndarray:
    """(3, 3) rotation of a MuJoCo quaternion (w, x, y, z)."""
    matrix = np.empty(9)
    mujoco.mju_quat2Mat(matrix, np.asarray(quat, dtype=float))
    return matrix.reshape(3, 3)


def _rpy(rotation: np.ndarray) -> str:
    """URDF's fixed-axis roll, pitch, yaw of ``rotation`` (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    if np.array_equal(rotation, np.eye(3)):
        return "0 0 0"
    return _vec(Rotation.from_matrix(rotation).as_euler("xyz"))


def _num(value: float) -> str:
    """Shortest text that reads back as the same double (``repr``); -0 as 0."""
    value = float(value)
    if not math.isfinite(value):
        raise ModelBuildError(f"URDF export met a non-finite number ({value})")
    return repr(value + 0.0)


def _vec(values: Iterable[float]) -> str:
    return " ".join(_num(v) for v in values)


__all__ = ["model_urdf", "robot_urdf", "write_urdf"]

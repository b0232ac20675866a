"""The conventions every part of the MuJoCo robot model shares.

Names of joints, gripper bodies and adhesion actuators (``<limb>_j<i>``,
``<limb>_gripper``, ``<limb>_grip``), the contype / conaffinity bits of grippers, rails and
the robot's body, the shape scales the planner's capsule model mirrors, Menagerie's
``visual`` and ``collision`` default classes, and explicit mass properties (nothing relies
on MuJoCo's default density). :mod:`microgait.robots.mjcf` assembles the model from them.
"""

from __future__ import annotations

import mujoco

from microgait.robots.inertia import MassPart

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
#: :mod:`microgait.planning.capsules`, so predictor and physics use the same shapes).
MOTOR_BALL_SCALE = 0.8
LINK3_RADIUS_SCALE = 0.6

#: Contact detection band of gripper geoms [m] (see add_gripper).
GRIPPER_GAP_M = 0.005


def joint_name(limb: str, index: int) -> str:
    """Name of joint ``index`` (1-based) of a limb, e.g. ``LF_j3``."""
    return f"{limb}_j{index}"


def gripper_body_name(limb: str) -> str:
    return f"{limb}_gripper"


def adhesion_name(limb: str) -> str:
    return f"{limb}_grip"


def set_inertial(body: mujoco.MjsBody, part: MassPart) -> None:
    body.explicitinertial = True
    body.mass = part.mass
    body.ipos = part.com
    I = part.inertia
    body.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]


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

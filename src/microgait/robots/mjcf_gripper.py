"""The MuJoCo gripper of a limb: a sphere, its peripheral contact spheres, sensor sites.

Gripper geoms collide with rails (and, with ``limb_collisions``, with the robot's body);
their detection band (:data:`~microgait.robots.mjcf_conventions.GRIPPER_GAP_M`) lets the
adhesion engage a gripper a few mm short of its rail. The sites are the end-effector
(``<limb>_ee``), the touch sensor's volume (``<limb>_touch``) and the proximity ray
(``<limb>_range``, along the gripper axis).
"""

from __future__ import annotations

import math

import mujoco

from microgait.robots.inertia import combine, solid_sphere
from microgait.robots.limb_spec import LimbSpec
from microgait.robots.mjcf_conventions import (
    GRIPPER_BODY_CONAFFINITY,
    GRIPPER_BODY_CONTYPE,
    GRIPPER_CONAFFINITY,
    GRIPPER_CONTYPE,
    GRIPPER_GAP_M,
    gripper_body_name,
    set_inertial,
)
from microgait.robots.spec import RobotSpec

_GRIPPER_RGBA = (0.9, 0.55, 0.1, 1.0)
#: Radius of the touch-sensor site, as a multiple of the gripper sphere radius.
_TOUCH_SITE_SCALE = 1.3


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
    set_inertial(gripper, combine(parts))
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

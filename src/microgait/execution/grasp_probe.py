"""Measure a gripper's grasp capacity in simulation (a slow pull along the normal).

A single gripper, carried by a body with the mass of the limb's distal part (the last
link and the joints that carry it: the wrist actuators and link 3 of the paper's limb,
:func:`distal_mass_kg`), is adhered to a flat rail and pulled along the contact normal
with a slowly rising force until it lets go. A nearly massless gripper under-reports
the capacity (the soft-contact solver needs some inertia behind the contact), so the
carrier mass is part of the probe; see docs/decisions.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from microgait.robots.mjcf import (
    RAIL_CONAFFINITY,
    RAIL_CONTYPE,
    add_defaults,
    add_gripper,
    gripper_body_name,
    set_physics_options,
)
from microgait.robots.spec import LimbSpec, RobotSpec

#: Lift of the gripper (from its rest height) that counts as "let go" [m].
RELEASE_LIFT_M = 0.01
#: Equilibrium sink of a grasping gripper in its rail [m] (see execution.scene).
_PRELOAD_M = 0.002


@dataclass(frozen=True)
class PullResult:
    """Outcome of a pull.

    Attributes:
        release_force_n: force at release [N], None if the grasp held throughout.
        hold_creep_m: lift accumulated during the constant-force hold [m] (the elastic
            unloading of the contact during the ramp is not creep and is excluded).
    """

    release_force_n: float | None
    hold_creep_m: float


def distal_mass_kg(limb: LimbSpec) -> float:
    """Mass behind the gripper [kg]: the last link and the joints that carry it (those
    after the joint that carries the link before it; the paper's limb: the three wrist
    joints and link 3). A one-link limb's whole chain is distal."""
    carriers = limb.link_carriers
    first = carriers[-2] if len(carriers) > 1 else 0  # 1-based: joints after it, 0-based
    joints = sum(j.mass_kg for j in limb.joints[first:])
    return joints + limb.link_density_kg_m * limb.link_lengths_m[-1]


def _probe_model(robot: RobotSpec) -> tuple[mujoco.MjModel, int]:
    limb = robot.limbs[0]
    spec = mujoco.MjSpec()
    set_physics_options(spec)
    add_defaults(spec)
    half = [0.1, 0.025, 0.015]
    rail = spec.worldbody.add_body(name="rail", pos=[0, 0, -half[2]])
    rail.add_geom(
        default=spec.find_default("collision"),
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=half,
        contype=RAIL_CONTYPE,
        conaffinity=RAIL_CONAFFINITY,
        condim=3,
    )
    carrier = spec.worldbody.add_body(
        name="carrier", pos=[0, 0, robot.gripper.sphere_radius_m - _PRELOAD_M]
    )
    carrier.add_freejoint()
    distal_mass = distal_mass_kg(limb)
    carrier.explicitinertial = True
    carrier.mass = distal_mass
    carrier.inertia = [0.4 * distal_mass * 0.04**2] * 3
    add_gripper(spec, carrier, limb, 0.0, robot)
    act = spec.add_actuator(
        name="grip", target=gripper_body_name(limb.name), trntype=mujoco.mjtTrn.mjTRN_BODY
    )
    act.set_to_adhesion(robot.gripper.grasp_force_n)
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.ctrlrange = [0.0, 1.0]
    model = spec.compile()
    return model, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "carrier")


def pull_test(
    robot: RobotSpec,
    start_force_n: float,
    end_force_n: float,
    rate_n_per_s: float = 20.0,
    hold_s: float = 0.0,
    grasp_ctrl: float = 1.0,
) -> PullResult:
    """Ramp a normal pull from ``start_force_n`` to ``end_force_n``, then hold it.

    Returns:
        The force at which the gripper lifted by :data:`RELEASE_LIFT_M` (None if it
        held throughout) and the creep during the hold [m].
    """
    model, body = _probe_model(robot)
    data = mujoco.MjData(model)
    data.ctrl[0] = grasp_ctrl
    for _ in range(300):  # settle under the adhesion preload
        mujoco.mj_step(model, data)
    z0 = float(data.xpos[body, 2])
    dt = model.opt.timestep
    ramp_steps = int(np.ceil((end_force_n - start_force_n) / rate_n_per_s / dt))
    hold_steps = int(round(hold_s / dt))
    lift_at_hold = 0.0
    lift = 0.0
    for k in range(ramp_steps + hold_steps):
        if k == ramp_steps:
            lift_at_hold = lift
        force = min(start_force_n + rate_n_per_s * k * dt, end_force_n)
        data.xfrc_applied[body, 2] = force
        mujoco.mj_step(model, data)
        lift = float(data.xpos[body, 2]) - z0
        if lift > RELEASE_LIFT_M:
            return PullResult(force, lift - lift_at_hold if k >= ramp_steps else 0.0)
    return PullResult(None, lift - lift_at_hold if hold_steps else 0.0)

"""Specs of a robot's parts other than its limbs' layout: the base, a joint, the gripper.

Each is a frozen pydantic model (:class:`~microgait.robots.fields.FrozenModel`) whose
fields carry their units; :mod:`microgait.robots.limb_spec` and
:mod:`microgait.robots.spec` assemble them into limbs and a robot.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field, Strict, field_validator, model_validator

from microgait.robots.fields import (
    AxisName,
    FiniteFloat,
    FrozenModel,
    Length,
    Mass,
    NonNegFloat,
    NonNegMass,
    PositiveFloat,
)


class BaseSpec(FrozenModel):
    """The rigid base (a box)."""

    size_m: tuple[Length, Length, Length]
    """Box extent along base x (travel), y (left) and z (away from the rails) [m]."""
    mass_kg: Mass
    """Mass of the base body alone [kg]."""


class JointSpec(FrozenModel):
    """One revolute joint of a limb."""

    axis: AxisName
    """Axis name in the joint's frame (roll = x, pitch = y, yaw = z)."""
    mass_kg: Mass
    """Actuator mass, a solid sphere centred on the joint [kg] (> 0: some joint bodies
    carry nothing else)."""
    torque_limit_nm: PositiveFloat
    """Peak actuator torque [N m]; enforced by the MuJoCo actuator."""
    velocity_limit_rad_s: PositiveFloat
    """Peak joint speed [rad/s]; planned motions must respect it."""
    range_deg: tuple[FiniteFloat, FiniteFloat]
    """Joint position limits [deg] about the zero configuration."""
    armature_kgm2: NonNegFloat = 0.01
    """Rotor inertia reflected to the joint [kg m^2] (stabilises the light wrist links)."""
    damping_nms: NonNegFloat = 0.0
    """Viscous joint damping [N m s/rad]."""
    motor_radius_m: Length = 0.04
    """Radius of the sphere that carries the actuator mass and inertia [m]."""

    @field_validator("range_deg")
    @classmethod
    def _range_ordered(cls, value: tuple[float, float]) -> tuple[float, float]:
        if not value[0] < value[1]:
            raise ValueError("lower limit must be below the upper limit")
        if value[0] < -360.0 or value[1] > 360.0:
            raise ValueError("limits must lie within [-360, 360] deg")
        return value


class GripperSpec(FrozenModel):
    """Sphere end-effector with peripheral contact points and a bounded grasp."""

    sphere_radius_m: Length
    """Radius of the end-effector sphere [m]."""
    sphere_mass_kg: Mass
    """Mass of the sphere [kg] (explicit, never MuJoCo's default density)."""
    peripheral_count: Annotated[int, Strict(), Field(ge=0, le=12)]
    """Number of small contact spheres on a ring around the contact point."""
    peripheral_radius_m: Length
    """Radius of each peripheral sphere [m]."""
    peripheral_ring_radius_m: Length
    """Distance of the peripheral spheres from the gripper axis [m]."""
    peripheral_mass_kg: NonNegMass
    """Mass of each peripheral sphere [kg]."""
    grasp_force_n: PositiveFloat
    """Maximum grasping (adhesion) force [N]."""
    friction: PositiveFloat = 1.0
    """Sliding friction coefficient of gripper-rail contacts [-]."""
    jaw_yaw_deg: Annotated[float, Strict(), Field(ge=-180.0, le=180.0, allow_inf_nan=False)] = 0.0
    """Angle of the gripper's jaw axis (the axis a grasp aligns with the rail) from the wrist
    roll axis, about the tool z-axis [deg]. The simulated gripper is symmetric under
    quarter turns, so this fixes only which flange orientation a 6D grasp asks for."""

    @property
    def mass_kg(self) -> float:
        """Total gripper mass [kg]."""
        return self.sphere_mass_kg + self.peripheral_count * self.peripheral_mass_kg

    @model_validator(mode="after")
    def _peripherals_fit(self) -> GripperSpec:
        if self.peripheral_count and self.peripheral_radius_m >= self.sphere_radius_m:
            raise ValueError("peripheral_radius_m must be smaller than sphere_radius_m")
        if (
            self.peripheral_count
            and self.peripheral_ring_radius_m + self.peripheral_radius_m > self.sphere_radius_m
        ):
            raise ValueError(  # the model places them on the sphere's contact face
                "peripheral_ring_radius_m: the peripheral spheres must lie within the gripper "
                f"sphere (ring {self.peripheral_ring_radius_m:g} m + sphere "
                f"{self.peripheral_radius_m:g} m > sphere_radius_m {self.sphere_radius_m:g} m)"
            )
        return self

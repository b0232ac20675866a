"""Low-level control: computed-torque joint control (Eq. 3). The limb IK lives in
:mod:`microgait.kinematics`."""

from microgait.control.computed_torque import ComputedTorqueController, ControlGains

__all__ = ["ComputedTorqueController", "ControlGains"]

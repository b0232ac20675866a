"""Low-level control: limb inverse kinematics and computed-torque joint control."""

from microgait.control.ik import IKResult, LimbIK

__all__ = ["IKResult", "LimbIK"]

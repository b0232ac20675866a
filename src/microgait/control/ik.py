"""Moved: the limb IK is :mod:`microgait.kinematics.ik` (this name stays for old imports)."""

from microgait.kinematics.ik import IKResult, LimbIK

__all__ = ["IKResult", "LimbIK"]

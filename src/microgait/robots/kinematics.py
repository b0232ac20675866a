"""Moved: limb kinematics is :mod:`microgait.kinematics.limb` (this name stays for old
imports)."""

from microgait.kinematics.limb import LimbFrames, LimbKinematics, conditionings, jacobians
from microgait.kinematics.rotation import axis_rotation, axis_rotations

__all__ = [
    "LimbFrames",
    "LimbKinematics",
    "axis_rotation",
    "axis_rotations",
    "conditionings",
    "jacobians",
]

"""Limb kinematics, the one source of truth: rotations, forward kinematics, Jacobians, IK.

* :mod:`~microgait.kinematics.rotation`: Rodrigues rotations (one formula, three forms);
* :mod:`~microgait.kinematics.limb`: per-limb FK and Jacobian (:class:`LimbKinematics`,
  the reference), their batched forms, and every limb's chain points at once;
* :mod:`~microgait.kinematics.ik`: closed-form IK (:class:`LimbIK`).

The planner, the executor, the collision checker and the recorder all use these (the
MuJoCo scene is built from the same spec; ``tests/kinematics`` checks FK against
MuJoCo's own kinematics).
"""

from microgait.kinematics.ik import IKResult, LimbIK
from microgait.kinematics.limb import LimbFrames, LimbKinematics

__all__ = ["IKResult", "LimbFrames", "LimbIK", "LimbKinematics"]

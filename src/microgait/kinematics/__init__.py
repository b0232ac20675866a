"""Limb kinematics, the one source of truth: rotations, forward kinematics, Jacobians, IK.

* :mod:`~microgait.kinematics.rotation`: Rodrigues rotations (one formula, three forms);
* :mod:`~microgait.kinematics.limb`: per-limb FK and Jacobian (:class:`LimbKinematics`,
  the reference, any joint count), their batched forms, and every limb's chain points;
* :mod:`~microgait.kinematics.ik`: closed-form IK of the paper's limb (:class:`LimbIK`);
* :mod:`~microgait.kinematics.numerical_ik`: damped least-squares IK of any limb of 4 to
  8 joints (:class:`NumericalLimbIK`).

:func:`limb_ik` picks the path: the closed form where the limb has the paper's geometry
(:attr:`~microgait.robots.spec.LimbSpec.has_closed_form_ik`), the numerical one
otherwise. Both have one interface (:class:`LimbSolver`).

The planner, the executor, the collision checker and the recorder all use these (the
MuJoCo scene is built from the same spec; ``tests/kinematics`` checks FK against
MuJoCo's own kinematics).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from microgait.constants import DEFAULT_SINGULARITY_THRESHOLD
from microgait.kinematics.ik import IKResult, LimbIK
from microgait.kinematics.limb import LimbFrames, LimbKinematics
from microgait.kinematics.numerical_ik import NumericalLimbIK
from microgait.robots.spec import LimbSpec


class LimbSolver(Protocol):
    """The IK interface both paths share (base frame; see :class:`LimbIK`)."""

    kin: LimbKinematics
    threshold: float

    def solve(
        self, position: np.ndarray, rotation: np.ndarray, q_ref: np.ndarray | None = None
    ) -> IKResult: ...

    def solve_many(
        self,
        positions: np.ndarray,
        rotations: np.ndarray,
        q_ref: np.ndarray,
        with_conditioning: bool = False,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]: ...

    def solve_one(
        self, position: np.ndarray, rotation: np.ndarray, q_ref: np.ndarray
    ) -> np.ndarray | None: ...

    def solve_continuous(
        self,
        positions: np.ndarray,
        rotations: np.ndarray,
        q_start: np.ndarray,
        passes: int,
        with_conditioning: bool = False,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]: ...


def limb_ik(
    limb: LimbSpec, singularity_threshold: float = DEFAULT_SINGULARITY_THRESHOLD
) -> LimbSolver:
    """The IK of one limb: closed form for the paper's geometry, numerical otherwise."""
    if limb.has_closed_form_ik:
        return LimbIK(limb, singularity_threshold)
    return NumericalLimbIK(limb, singularity_threshold)


__all__ = [
    "IKResult",
    "LimbFrames",
    "LimbIK",
    "LimbKinematics",
    "LimbSolver",
    "NumericalLimbIK",
    "limb_ik",
]

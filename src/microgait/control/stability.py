r"""Is Eq. (3) at the simulation's step within its discrete stability limit?

The computed-torque law scales the commanded joint accelerations by ``M_ll``, the limb
block of MuJoCo's mass matrix (the base acceleration taken as zero). Within one step the
base is not held, so a commanded joint acceleration ``a`` is realised as ``A a`` with

.. math:: A = K_{ll} M_{ll}, \qquad K = M^{-1} - M^{-1} J^T (J M^{-1} J^T)^{+} J M^{-1}

where ``J`` stacks the translational Jacobians of the grippers that hold a rail (a grasp
resists forces, hardly moments). With no gripper held ``K_ll = (M⁻¹)_ll = S⁻¹``, ``S``
the limbs' inertia on the free base (the Schur complement of the base). ``A``'s
eigenvalues are real and non-negative; a mode with eigenvalue ``λ`` closes the PD loop
with gains ``λ K_P`` and ``λ K_D``. The step is semi-implicit (MuJoCo's Euler;
``implicitfast`` is the same for explicit motor torques and undamped joints), and the
loop is stable while

.. math:: \lambda_{max} (K_P\,dt^2 + 2 K_D\,dt) < 4

(the characteristic polynomial's root at -1: a period-2 oscillation at the Nyquist
frequency). A limb in swing is free while the others hold, so the check takes the worst
``λ_max`` over every set of ``free_limbs`` limbs released (the gait's swing group: two
for the quadruped gaits, three for a tripod), the other grippers held.
:func:`controller_stability` returns that ``λ_max``, the margin
``4 / (λ_max (K_P dt² + 2 K_D dt))`` (> 1: stable) and the largest stable ``K_D``;
:func:`check_controller_stability` logs a warning on the ``microgait`` logger where the
margin is ≤ 1: every effort metric of such a trial measures the limit cycle, not the gait.
The check never changes the gains or the trial. ``tests/test_controller_stability.py``.
"""

from __future__ import annotations

import itertools
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from microgait.control.computed_torque import ControlGains

__all__ = [
    "STABILITY_BOUND",
    "ControllerStability",
    "check_controller_stability",
    "controller_stability",
    "realised_gain_eigenvalues",
    "stability_margin",
    "stable_kd_limit",
    "worst_lambda_max",
]

log = logging.getLogger("microgait")

#: ``λ (K_P dt² + 2 K_D dt)`` must stay below this for the discrete loop to be stable.
STABILITY_BOUND = 4.0


@dataclass(frozen=True)
class ControllerStability:
    """Eq. (3)'s discrete stability at one configuration.

    Attributes:
        lambda_max: the largest eigenvalue of the realised gain ``A`` [-], the worst
            over the sets of ``free_limbs`` limbs released.
        margin: ``4 / (λ_max (K_P dt² + 2 K_D dt))`` [-]; > 1: stable.
        kd_limit_per_s: the ``K_D`` below which the loop is stable at this ``K_P`` and
            ``dt`` [1/s] (≤ 0: no ``K_D`` is, ``K_P`` alone is past the limit).
        kp_per_s2, kd_per_s: the gains checked [1/s², 1/s].
        dt_s: the control (simulation) step [s].
        free_limbs: how many limbs were released at once (the others' grippers held).
    """

    lambda_max: float
    margin: float
    kd_limit_per_s: float
    kp_per_s2: float
    kd_per_s: float
    dt_s: float
    free_limbs: int

    @property
    def stable(self) -> bool:
        """The margin exceeds 1."""
        return self.margin > 1.0


def realised_gain_eigenvalues(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    dof_limb: np.ndarray,
    held_bodies: Sequence[int] | np.ndarray = (),
) -> np.ndarray:
    """Eigenvalues (ascending) of ``A = K_ll M_ll`` at the state in ``data``.

    ``data`` must hold its mass matrix and kinematics (after ``mj_forward`` or
    ``mj_step1``); ``dof_limb`` are the limb joints' dof addresses; ``held_bodies`` the
    gripper bodies held in place (none: the free base, ``K_ll = S⁻¹``).
    """
    nv = model.nv
    full = np.zeros((nv, nv))
    mujoco.mj_fullM(model, data, full)
    inverse = np.linalg.inv(full)
    if len(held_bodies):
        jac = np.zeros((3 * len(held_bodies), nv))
        for k, body in enumerate(held_bodies):
            mujoco.mj_jacBody(model, data, jac[3 * k : 3 * k + 3], None, int(body))
        mj = inverse @ jac.T
        inverse = inverse - mj @ np.linalg.pinv(jac @ mj) @ mj.T
    limb = np.asarray(dof_limb, dtype=int)
    # M_ll = L Lᵀ: A's eigenvalues are those of the symmetric Lᵀ K_ll L
    chol = np.linalg.cholesky(full[np.ix_(limb, limb)])
    sym = chol.T @ inverse[np.ix_(limb, limb)] @ chol
    return np.asarray(np.linalg.eigvalsh(0.5 * (sym + sym.T)))


def worst_lambda_max(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    dof_limb: np.ndarray,
    gripper_bodies: Sequence[int] | np.ndarray,
    free_limbs: int,
) -> float:
    """The largest ``λ_max`` over every set of ``free_limbs`` limbs released, the other
    limbs' grippers held (``free_limbs`` ≥ the limb count: the free base)."""
    grippers = [int(b) for b in gripper_bodies]
    if free_limbs >= len(grippers):
        return float(realised_gain_eigenvalues(model, data, dof_limb)[-1])
    return max(
        float(
            realised_gain_eigenvalues(
                model, data, dof_limb, [b for b in grippers if b not in released]
            )[-1]
        )
        for released in itertools.combinations(grippers, max(free_limbs, 0))
    )


def stability_margin(lambda_max: float, kp_per_s2: float, kd_per_s: float, dt_s: float) -> float:
    """``4 / (λ_max (K_P dt² + 2 K_D dt))`` [-]: > 1 stable, ≤ 1 a period-2 mode."""
    load = lambda_max * (kp_per_s2 * dt_s**2 + 2.0 * kd_per_s * dt_s)
    return STABILITY_BOUND / load if load > 0.0 else math.inf


def stable_kd_limit(lambda_max: float, kp_per_s2: float, dt_s: float) -> float:
    """The ``K_D`` [1/s] below which the loop is stable at ``K_P`` and ``dt``."""
    return (STABILITY_BOUND / lambda_max - kp_per_s2 * dt_s**2) / (2.0 * dt_s)


def controller_stability(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    dof_limb: np.ndarray,
    gripper_bodies: Sequence[int] | np.ndarray,
    gains: ControlGains,
    free_limbs: int = 2,
    dt_s: float | None = None,
) -> ControllerStability:
    """Eq. (3)'s stability at the state in ``data`` with ``free_limbs`` limbs released
    (the worst such set; ``dt_s``: the model's timestep)."""
    dt = float(model.opt.timestep) if dt_s is None else float(dt_s)
    lam = worst_lambda_max(model, data, dof_limb, gripper_bodies, free_limbs)
    kp, kd = float(gains.kp_per_s2), float(gains.kd_per_s)
    return ControllerStability(
        lambda_max=lam,
        margin=stability_margin(lam, kp, kd, dt),
        kd_limit_per_s=stable_kd_limit(lam, kp, dt),
        kp_per_s2=kp,
        kd_per_s=kd,
        dt_s=dt,
        free_limbs=free_limbs,
    )


def check_controller_stability(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    dof_limb: np.ndarray,
    gripper_bodies: Sequence[int] | np.ndarray,
    gains: ControlGains,
    robot_name: str,
    free_limbs: int = 2,
) -> ControllerStability:
    """:func:`controller_stability`, with a warning on the ``microgait`` logger where the
    margin is ≤ 1 (the trial goes on with its gains; its effort metrics then measure the
    controller's limit cycle)."""
    result = controller_stability(model, data, dof_limb, gripper_bodies, gains, free_limbs)
    if not result.stable:
        log.warning(
            "robot %s: Eq. (3) at dt = %g s is beyond its discrete stability limit: "
            "lambda_max of the realised gain %.3g (%d limb(s) in swing, the others held), "
            "margin %.3g <= 1 (K_P %g 1/s^2, K_D %g 1/s; stable for K_D < %.4g 1/s); the "
            "limbs will oscillate with a 2-step period and the effort metrics measure that "
            "limit cycle, not the gait",
            robot_name,
            result.dt_s,
            result.lambda_max,
            result.free_limbs,
            result.margin,
            result.kp_per_s2,
            result.kd_per_s,
            result.kd_limit_per_s,
        )
    return result

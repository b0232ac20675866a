"""Locomotion stability monitor: grasp success and dynamic (wrench) feasibility.

* Grasp: every stance gripper must keep touching its rail
  (:class:`~microgait.execution.grasp_monitor.GraspMonitor`, re-exported here).
* Dynamics (Eq. 1): the estimated motion-induced whole-body wrench (rate of change of
  the robot's momentum over ``monitor_window_s``) is compared with the feasible contact
  wrench set of the grippers that touch a rail. Both are in the WORLD frame with torques
  about the robot COM at the start of the stance (not the base frame of the paper's
  score, Eq. (2)): the set is built once per stance about that fixed point and the motion
  wrench is moved to it. The set is one of :data:`CONTACT_MODELS`, each calibrated against
  simulated detachment (:mod:`microgait.execution.monitor_probe`) except ``point``:

  - ``compliant`` (the default): the load follows the stance limbs' stiffness and every
    engaged gripper must hold its share within its own capacity
    (:mod:`microgait.wrench.compliant_set`);
  - ``gripper``: point contacts plus patch moments, derated per stance size for load
    sharing (:mod:`microgait.wrench.gripper_set`);
  - ``point``: the paper's point-contact set.

  A residual (distance outside the set) above the threshold (0 N for the calibrated
  sets) means the contacts cannot supply the motion.

Either condition pauses the task: the trial ends with ``grasp_lost`` or
``wrench_infeasible``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from microgait.errors import ConfigError
from microgait.execution.grasp_monitor import DETACH_RANGE_M, DETACH_STEPS, GraspMonitor
from microgait.planning.gait import (
    MONITOR_FRICTION,
    MONITOR_MOMENT_STIFFNESS_M2,
    MONITOR_NORMAL_STIFFNESS_RATIO,
    MONITOR_TIPPING_MOMENT_NM,
    MONITOR_TORSION_ARM_M,
)
from microgait.robots.spec import RobotSpec
from microgait.wrench import ContactModel, FeasibleWrenchSet
from microgait.wrench.compliant_set import CompliantStanceSet, GripperCapacity, LoadSharing
from microgait.wrench.gripper_set import GripperWrenchSet

if TYPE_CHECKING:
    from microgait.planning.gait import GaitParams

__all__ = [
    "CONTACT_MODELS",
    "DETACH_RANGE_M",
    "DETACH_STEPS",
    "GraspMonitor",
    "MonitorSettings",
    "StanceSet",
    "WrenchMonitor",
    "stance_wrench_set",
]

#: The wrench monitor's feasible sets (:class:`MonitorSettings`, ``contact_model``).
CONTACT_MODELS = ("compliant", "gripper", "point")

#: A stance set of any model: what the monitor queries (``fast_margin``,
#: ``characteristic_length_m``).
StanceSet = FeasibleWrenchSet | CompliantStanceSet


@dataclass(frozen=True)
class MonitorSettings:
    """The wrench monitor's model (one of :data:`CONTACT_MODELS`) and its numbers.

    ``compliant`` (the default; constants ``MONITOR_*`` of :mod:`microgait.planning.gait`):
    ``friction`` [-], ``tipping_moment_nm`` [N m] and ``torsion_arm_m`` [m] are an engaged
    gripper's capacity (its pull limit is the robot's grasp force), and
    ``moment_stiffness_m2`` [m^2] and ``normal_stiffness_ratio`` [-] the limbs' relative
    stiffness that shares the load (:mod:`microgait.wrench.compliant_set`).

    ``gripper``: per number of engaged grippers (2 or fewer, 3, 4 or more), the effective
    patch moment [N m] and the load-sharing deratings of forces and of torques [-].

    ``threshold_n``: the residual the monitor tolerates [N], for every model.

    Raises:
        ConfigError: an unknown ``contact_model``.
    """

    contact_model: str = "compliant"
    patch_moment_nm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    force_derating: tuple[float, float, float] = (1.0, 1.0, 1.0)
    torque_derating: tuple[float, float, float] = (1.0, 1.0, 1.0)
    threshold_n: float = 0.0
    friction: float = MONITOR_FRICTION
    tipping_moment_nm: float = MONITOR_TIPPING_MOMENT_NM
    torsion_arm_m: float = MONITOR_TORSION_ARM_M
    moment_stiffness_m2: float = MONITOR_MOMENT_STIFFNESS_M2
    normal_stiffness_ratio: float = MONITOR_NORMAL_STIFFNESS_RATIO

    def __post_init__(self) -> None:
        if self.contact_model not in CONTACT_MODELS:
            names = ", ".join(CONTACT_MODELS)
            raise ConfigError(
                "contact_model", f"must be one of {names}, got {self.contact_model!r}"
            )

    @classmethod
    def of(cls, gait: GaitParams) -> MonitorSettings:
        """The gait's monitor settings (its ``monitor_*`` fields)."""
        patch, force, torque = (
            (float(a), float(b), float(c))
            for a, b, c in (
                gait.monitor_patch_moment_nm,
                gait.monitor_force_derating,
                gait.monitor_torque_derating,
            )
        )
        return cls(
            gait.monitor_contact_model,
            patch,
            force,
            torque,
            gait.wrench_residual_threshold_n,
            friction=gait.monitor_friction,
            tipping_moment_nm=gait.monitor_tipping_moment_nm,
            torsion_arm_m=gait.monitor_torsion_arm_m,
            moment_stiffness_m2=gait.monitor_moment_stiffness_m2,
            normal_stiffness_ratio=gait.monitor_normal_stiffness_ratio,
        )

    def capacity(self, robot: RobotSpec) -> GripperCapacity:
        """An engaged gripper's capacity in the compliant model."""
        return GripperCapacity(
            robot.gripper.grasp_force_n,
            self.friction,
            self.tipping_moment_nm,
            self.torsion_arm_m,
        )

    @property
    def sharing(self) -> LoadSharing:
        """The compliant model's load sharing."""
        return LoadSharing(self.moment_stiffness_m2, self.normal_stiffness_ratio)

    @staticmethod
    def column(engaged: int) -> int:
        """Which entry applies to a stance of ``engaged`` engaged grippers."""
        return min(max(engaged, 2), 4) - 2


def stance_wrench_set(
    points: np.ndarray,
    normals: np.ndarray,
    engaged: np.ndarray,
    reference: np.ndarray,
    robot: RobotSpec,
    settings: MonitorSettings,
) -> StanceSet:
    """The monitor's feasible set of a stance (torques about ``reference``).

    All vectors in one frame (the monitor: the world frame, the reference the COM).

    Args:
        points: (n, 3) contact points (gripper centre less its radius) [m].
        normals: (n, 3) anchor normals.
        engaged: (n,) the gripper's adhesion holds (else it only touches).
        reference: (3,) the point torques are taken about [m].
        robot: the robot (gripper friction and capacity).
        settings: the monitor's model (:data:`CONTACT_MODELS`).

    A gripper that only touches counts with its friction cone in the ``gripper`` model;
    the ``compliant`` model leaves it out of the load sharing (it cannot pull, and what it
    may push is not counted: conservative) unless no gripper is engaged, when the stance
    is its friction cones.
    """
    g = robot.gripper
    model = ContactModel(friction_coefficient=g.friction, grasp_force_n=g.grasp_force_n)
    if settings.contact_model == "point":
        return FeasibleWrenchSet(points[engaged], normals[engaged], model, reference=reference)
    if settings.contact_model == "compliant" and np.any(engaged):
        return CompliantStanceSet(
            points[engaged],
            normals[engaged],
            settings.capacity(robot),
            settings.sharing,
            reference=reference,
        )
    if settings.contact_model == "compliant":
        return GripperWrenchSet(points, normals, model, engaged=engaged, reference=reference)
    k = settings.column(int(np.sum(engaged)))
    return GripperWrenchSet(
        points,
        normals,
        model,
        engaged=engaged,
        patch_moment_nm=settings.patch_moment_nm[k],
        derating=settings.force_derating[k],
        reference=reference,
        torque_derating=settings.torque_derating[k],
    )


class WrenchMonitor:
    """The wrench condition W_motion in W_feasible (Eq. 1) for the current stance.

    The stance set counts the grippers that touch a rail: an engaged grasp (adhesion on)
    with the monitor's model, a gripper that only touches (adhesion off after the release,
    or not yet engaged) as :func:`stance_wrench_set` says. The set is built in the world
    frame about the robot COM at the moment the stance begins (a fixed point) and reused
    until the stance changes: a change of coordinates, exact for every model. The motion
    wrench (world frame, torque about the current COM) is moved to that point.

    Args:
        robot: the robot (gripper model).
        settings: the monitor's model and threshold (:class:`MonitorSettings`).
    """

    def __init__(self, robot: RobotSpec, settings: MonitorSettings) -> None:
        self.robot = robot
        self.settings = settings
        self.threshold = settings.threshold_n
        self.radius = robot.gripper.sphere_radius_m
        self._set: StanceSet | None = None
        self._key: tuple | None = None
        self._reference = np.zeros(3)
        self.last_margin = float("nan")
        self._last_wrench: list[float] | None = None  # of the last query in this stance

    def current(self, stance_key: tuple) -> bool:
        """Whether the set of ``stance_key`` is the one built."""
        return self._set is not None and stance_key == self._key

    def rebuild(
        self,
        stance_key: tuple,
        contacts: dict[str, tuple[np.ndarray, np.ndarray, bool]],
        com: np.ndarray,
    ) -> None:
        """Build the set of a new stance.

        Args:
            stance_key: ((limb, engaged), ...) of the touching grippers.
            contacts: per limb in the key: gripper centre (3,) [m], anchor normal (3,), engaged
                (world frame).
            com: (3,) the robot COM now (world frame): the set's reference point [m].
        """
        names = [n for n, _ in stance_key]
        centres = np.array([contacts[n][0] for n in names])
        normals = np.array([contacts[n][1] for n in names])
        engaged = np.array([contacts[n][2] for n in names], dtype=bool)
        self._reference = com.copy()
        self._set = stance_wrench_set(
            centres - self.radius * normals,
            normals,
            engaged,
            self._reference,
            self.robot,
            self.settings,
        )
        self._key = stance_key
        self._last_wrench = None

    def margin(self, com: np.ndarray, wrench_world: np.ndarray) -> float:
        """Fast margin [N] of the motion wrench (world, torque about the COM) in the set
        last built (-inf when the stance touches nothing it could hold with)."""
        wrench = self._at_reference(com, wrench_world)
        if self._set is None:
            self.last_margin = -math.inf
        else:
            self.last_margin = float(self._set.fast_margin(np.array(wrench)))
        self._last_wrench = wrench
        return self.last_margin

    def _at_reference(self, com: np.ndarray, wrench_world: np.ndarray) -> list[float]:
        """The motion wrench with its torque moved from the COM to the set's reference
        point (``+= r x f``), in plain floats: a few scalar operations, which numpy arrays
        of three would cost several times over."""
        fx, fy, fz, tx, ty, tz = wrench_world.tolist()
        cx, cy, cz = com.tolist()
        px, py, pz = self._reference.tolist()
        rx, ry, rz = cx - px, cy - py, cz - pz
        return [
            fx,
            fy,
            fz,
            tx + (ry * fz - rz * fy),
            ty + (rz * fx - rx * fz),
            tz + (rx * fy - ry * fx),
        ]

    def lower_bound(self, stance_key: tuple, com: np.ndarray, wrench_world: np.ndarray) -> float:
        """A lower bound of :meth:`margin` for this wrench without the table query.

        The fast margin is a minimum of ``h_k - d_k . w_n`` over unit directions ``d_k``
        (``w_n`` the normalized wrench, torques over L): 1-Lipschitz in ``w_n``. So
        ``m(w) >= m(w0) - |w_n - w0_n|`` for the last wrench ``w0`` queried in this
        stance; ``-inf`` when there is none. The trial skips the query when this bound
        already proves that the margin neither sets a new minimum nor fails Eq. (1), so
        its results are the same as with a query every chunk.
        """
        if not self.current(stance_key) or self._last_wrench is None:
            return -np.inf
        w, w0 = self._at_reference(com, wrench_world), self._last_wrench
        assert self._set is not None  # current(): built for this stance
        inv_l = 1.0 / self._set.characteristic_length_m
        d = sum((w[i] - w0[i]) ** 2 for i in range(3)) + sum(
            ((w[i] - w0[i]) * inv_l) ** 2 for i in range(3, 6)
        )
        return self.last_margin - math.sqrt(d)

    def bound_state(self, limb_names: Sequence[str], out: np.ndarray, codes: np.ndarray) -> None:
        """What :meth:`lower_bound` reads, for the compiled loop's copy of it
        (:func:`microgait.execution._jit_loop.chunk_is_quiet`).

        Args:
            limb_names: the robot's limbs in spec order.
            out: (14,) float: valid (1.0 when a set is built and queried in this
                stance), the reference point (3), the last wrench queried (6), its margin
                and 1 / the set's characteristic length; entries 12-13 are the caller's.
            codes: (n_limbs,) int: the built stance key per limb (0 absent, 1 touching
                and not engaged, 2 engaged).
        """
        codes[:] = 0
        if self._set is None or self._last_wrench is None or self._key is None:
            out[0] = 0.0
            return
        for name, engaged in self._key:
            codes[list(limb_names).index(name)] = 2 if engaged else 1
        out[0] = 1.0
        out[1:4] = self._reference
        out[4:10] = self._last_wrench
        out[10] = self.last_margin
        out[11] = 1.0 / self._set.characteristic_length_m

    def infeasible(self, margin: float) -> bool:
        """The residual (distance outside the set, ``-margin``) exceeds the threshold."""
        return -margin > self.threshold

"""Score and fit the wrench monitor against the probes' simulated detachment.

:func:`evaluate` compares the monitor's verdicts on the probes' loads (inside iff the
margin is at least ``-threshold``) with what the simulation did; :func:`calibrate_many`
fits the ``compliant`` or ``gripper`` contact model's parameters to the outcomes over the
grids below; :func:`calibration_plot` draws margin against load. The probes themselves:
:mod:`microgait.execution.monitor_probe`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from microgait.errors import ConfigError
from microgait.execution.monitor import MonitorSettings
from microgait.execution.probe_setup import ProbeCase
from microgait.robots.spec import RobotSpec
from microgait.wrench.compliant_set import (
    CompliantStanceSet,
    GripperCapacity,
    LoadSharing,
    required_capacity,
)
from microgait.wrench.gripper_set import GripperWrenchSet

#: Marker of each stance size in the calibration plot, from 2 grasps (more: the last one).
_GRASP_MARKERS = ("o", "s", "^", "D", "v", "P", "X")
#: The stance sizes of the monitor's per-grasp settings (``MonitorSettings.column``).
_COLUMN_LABELS = ("2", "3", "4+")


def evaluate(
    cases: list[ProbeCase], margins: list[float] | np.ndarray, threshold_n: float
) -> dict[str, Any]:
    """Agreement of the verdicts (inside iff margin >= -threshold) with the simulation."""
    let_go = np.array([c.let_go for c in cases])
    inside = np.asarray(margins) >= -threshold_n
    n = len(cases)
    grasps = np.array([len(c.holding) for c in cases])
    by = {}
    for g in sorted(set(grasps.tolist())):
        sel = grasps == g
        by[str(g)] = {
            "n": int(sel.sum()),
            "let_go": int(let_go[sel].sum()),
            "agreement": float(np.mean(inside[sel] == ~let_go[sel])),
            "false_safe": int((inside[sel] & let_go[sel]).sum()),
            "false_unsafe": int((~inside[sel] & ~let_go[sel]).sum()),
        }
    return {
        "n": n,
        "agreement": float(np.mean(inside == ~let_go)) if n else float("nan"),
        "false_safe_rate": float(np.mean(inside & let_go)) if n else float("nan"),
        "false_unsafe_rate": float(np.mean(~inside & ~let_go)) if n else float("nan"),
        "threshold_n": float(threshold_n),
        "let_go": int(let_go.sum()),
        "by_grasps": by,
    }


#: Calibration grid of the ``gripper`` model: effective patch moment [N m] and derating [-].
PATCH_GRID_NM = (0.0, 10.0, 20.0, 40.0, 60.0, 80.0, 120.0, 160.0, 240.0)
DERATING_GRID = tuple(round(0.1 * k, 1) for k in range(1, 11))
#: Calibration grid of the ``compliant`` model: the limbs' rotational over tangential
#: stiffness [m^2] and normal over tangential stiffness [-] (the computed-torque limbs
#: measure about 0.05 m^2 and 7-25 at their grippers, less in series with the soft
#: contact: docs/wrench.md), and a gripper's effective friction [-], tipping moment [N m]
#: and torsion arm [m] (one gripper alone on a free carrier: 0.22 in shear at its centre,
#: 4 N m, 9 N m of torsion at 260 N = 0.036 m).
MOMENT_STIFFNESS_GRID_M2 = (0.01, 0.02, 0.05, 0.1)
NORMAL_STIFFNESS_GRID = (2.0, 5.0, 10.0, 20.0)
FRICTION_GRID = tuple(round(0.05 * k, 2) for k in range(4, 21))
TIPPING_GRID_NM = (5.0, 10.0, 15.0, 20.0, 30.0, 40.0, 50.0, 60.0, 80.0, 100.0, 150.0)
TORSION_ARM_GRID_M = (0.02, 0.03, 0.04, 0.05, 0.06, 0.08, 0.1)
#: Largest false-safe rate a calibration may accept (overall and for each stance size).
MAX_FALSE_SAFE = 0.02
#: How much worse a false "safe" verdict (a detachment the monitor missed) counts than a
#: false alarm in the calibration's cost (the targets: <= 2 % against <= 5 %).
FALSE_SAFE_WEIGHT = 3.0
#: The compliant model's calibration maximizes agreement (a missed detachment costs as
#: much as a false alarm) with at most half the target's false safes (overall and for each
#: stance size), a margin for probe sets it was not fitted on: leave-one-set-out over the
#: fitting sets chose this over the gripper model's 3x weight (docs/wrench.md).
COMPLIANT_MAX_FALSE_SAFE = 0.01
COMPLIANT_FALSE_SAFE_WEIGHT = 1.0


def calibrate(
    cases: list[ProbeCase], robot: RobotSpec, contact_model: str = "compliant"
) -> MonitorSettings:
    """:func:`calibrate_many` of one robot's probes."""
    return calibrate_many([(robot, cases)], contact_model)


def calibrate_many(
    runs: list[tuple[RobotSpec, list[ProbeCase]]], contact_model: str = "compliant"
) -> MonitorSettings:
    """Fit the monitor's ``compliant`` (:func:`calibrate_compliant`) or ``gripper``
    (:func:`calibrate_gripper`) model to probe outcomes.

    Raises:
        ConfigError: a model with nothing to fit (``point``) or an unknown one.
        ValueError: no candidate meets the false-safe limit.
    """
    if contact_model == "compliant":
        return calibrate_compliant(runs)
    if contact_model == "gripper":
        return calibrate_gripper(runs)
    raise ConfigError(
        "contact_model", f"only compliant and gripper are calibrated, not {contact_model!r}"
    )


def _misclassified(inside: np.ndarray, let_go: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """False alarms and missed detachments of verdicts (..., n) against outcomes (n,)."""
    return (~inside & ~let_go).sum(axis=-1), (inside & let_go).sum(axis=-1)


def calibrate_compliant(
    runs: list[tuple[RobotSpec, list[ProbeCase]]],
    max_false_safe: float = COMPLIANT_MAX_FALSE_SAFE,
    false_safe_weight: float = COMPLIANT_FALSE_SAFE_WEIGHT,
) -> MonitorSettings:
    """Fit the compliant model: one gripper capacity and one load sharing for every stance.

    For each load sharing of :data:`MOMENT_STIFFNESS_GRID_M2` x :data:`NORMAL_STIFFNESS_GRID`
    the probes' loads are shared out once; a probe is "inside" for a capacity iff every
    gripper holds its share (:func:`~microgait.wrench.compliant_set.required_capacity`:
    the pull within the robot's grasp force, friction, tipping and torsion at least what
    the share needs), so the whole capacity grid (:data:`FRICTION_GRID` x
    :data:`TIPPING_GRID_NM` x :data:`TORSION_ARM_GRID_M`) is decided at once. It minimizes
    false alarms + :data:`FALSE_SAFE_WEIGHT` x missed detachments, with at most
    :data:`MAX_FALSE_SAFE` false safes overall and for each stance size; ties go to the
    larger capacities (the least conservative set the data allow), then to the first
    sharing of the grids. The threshold stays at the set's boundary (0 N).

    Raises:
        ValueError: no candidate meets the false-safe limit.
    """
    cases = [(robot, c) for robot, robot_cases in runs for c in robot_cases]
    let_go = np.array([c.let_go for _, c in cases], dtype=bool)
    sizes = np.array([MonitorSettings.column(len(c.holding)) for _, c in cases])
    groups = [sizes == k for k in np.unique(sizes)]
    mu = np.array(FRICTION_GRID)[:, None, None, None]
    tip = np.array(TIPPING_GRID_NM)[None, :, None, None]
    tor = np.array(TORSION_ARM_GRID_M)[None, None, :, None]
    best: tuple | None = None
    for l2 in MOMENT_STIFFNESS_GRID_M2:
        for kappa in NORMAL_STIFFNESS_GRID:
            sharing = LoadSharing(l2, kappa)
            need = np.array([_required(robot, c, sharing) for robot, c in cases]).T  # (4, n)
            inside = (need[0] <= 1.0) & (need[1] <= mu) & (need[2] <= tip) & (need[3] <= tor)
            alarms, missed = _misclassified(inside, let_go)
            allowed = missed <= max_false_safe * len(cases)
            for group in groups:
                group_missed = _misclassified(inside[..., group], let_go[group])[1]
                allowed &= group_missed <= max_false_safe * group.sum()
            cost = np.where(allowed, alarms + false_safe_weight * missed, np.inf)
            if not np.isfinite(cost.min()):
                continue
            for i, j, k in zip(*np.nonzero(cost == cost.min()), strict=True):
                key = (-cost[i, j, k], FRICTION_GRID[i], TIPPING_GRID_NM[j], TORSION_ARM_GRID_M[k])
                if best is None or key > best[0]:
                    best = (key, l2, kappa)
    if best is None:
        raise ValueError("no compliant calibration meets the false-safe limit")
    (_, friction, tipping, torsion), l2, kappa = best
    return MonitorSettings(
        "compliant",
        threshold_n=0.0,
        friction=friction,
        tipping_moment_nm=tipping,
        torsion_arm_m=torsion,
        moment_stiffness_m2=l2,
        normal_stiffness_ratio=kappa,
    )


def _required(robot: RobotSpec, case: ProbeCase, sharing: LoadSharing) -> np.ndarray:
    """(4,) what a probe's stance needs to hold its load under ``sharing``: the largest
    pull over the grasp force, friction, tipping and torsion any of its grippers needs."""
    grasp = robot.gripper.grasp_force_n
    # the capacity does not change the shares: any valid one will do
    stance = CompliantStanceSet(
        case.points,
        case.normals,
        GripperCapacity(grasp, 0.0, 0.0, 0.0),
        sharing,
        reference=case.com,
    )
    return required_capacity(stance.gripper_loads(case.required_wrench), grasp).max(axis=0)


def calibrate_gripper(runs: list[tuple[RobotSpec, list[ProbeCase]]]) -> MonitorSettings:
    """Fit the gripper model to probe outcomes, separately for 2, 3 and 4+ grasps.

    For each stance size, over :data:`PATCH_GRID_NM` x :data:`DERATING_GRID` squared
    (patch moment, force derating, torque derating), it minimizes the misclassification
    cost (false alarms + :data:`FALSE_SAFE_WEIGHT` x missed detachments) subject to a
    false-safe rate of at most :data:`MAX_FALSE_SAFE`; ties go to the larger deratings
    (the least conservative set the data allow), then the smaller moment. A verdict is
    exact membership: ``w`` lies in ``A W`` iff ``A^-1 w`` lies in ``W``. The threshold
    stays at the set's boundary (0 N). Sizes without probes keep (0, 1, 1).

    Raises:
        ValueError: a stance size for which no combination meets the false-safe limit.
    """
    rows: dict[int, list[tuple]] = {}
    for robot, robot_cases in runs:
        for c in robot_cases:
            ws = c.wrench_set(robot, MonitorSettings("gripper"))
            assert isinstance(ws, GripperWrenchSet)
            t = ws._default_table
            w = c.required_wrench.copy()
            w[3:] /= t.characteristic_length_m
            moment = np.linalg.norm(t.directions[:, 3:], axis=1) * len(c.points)
            rows.setdefault(MonitorSettings.column(len(c.holding)), []).append(
                (
                    t.support,
                    moment / t.characteristic_length_m,
                    t.directions[:, :3] @ w[:3],
                    t.directions[:, 3:] @ w[3:],
                    c.let_go,
                )
            )
    moments, forces, torques = [0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0]
    for k, group in rows.items():
        let_go = np.array([r[4] for r in group])
        best: tuple | None = None
        for m_patch in PATCH_GRID_NM:
            for kf in DERATING_GRID:
                for kt in DERATING_GRID:
                    inside = np.array(
                        [
                            np.min(h + m_patch * tn - pf / kf - pt / kt) >= 0.0
                            for h, tn, pf, pt, _ in group
                        ]
                    )
                    false_safe = float(np.mean(inside & let_go))
                    if false_safe > MAX_FALSE_SAFE:
                        continue
                    cost = int((~inside & ~let_go).sum()) + FALSE_SAFE_WEIGHT * int(
                        (inside & let_go).sum()
                    )
                    key = (-cost, kf + kt, -m_patch)
                    if best is None or key > best[0]:
                        best = (key, m_patch, kf, kt)
        if best is None:
            raise ValueError(
                f"no calibration meets the false-safe limit for {_COLUMN_LABELS[k]} grasps"
            )
        _, moments[k], forces[k], torques[k] = best
    return MonitorSettings("gripper", tuple(moments), tuple(forces), tuple(torques), 0.0)  # type: ignore[arg-type]


def calibration_plot(
    cases: list[ProbeCase], margins: list[float] | np.ndarray, threshold_n: float, path: str
) -> None:
    """Margin of every probe against its outcome, by number of grasps."""
    margins = np.asarray(margins, dtype=float)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    grasps = np.array([len(c.holding) for c in cases])
    let_go = np.array([c.let_go for c in cases])
    loads = np.array([c.load_n for c in cases])
    for g in sorted(set(grasps.tolist())):
        marker = _GRASP_MARKERS[min(g - 2, len(_GRASP_MARKERS) - 1)]
        for outcome, colour in ((False, "tab:blue"), (True, "tab:red")):
            sel = (grasps == g) & (let_go == outcome)
            if sel.any():
                ax.scatter(
                    loads[sel],
                    margins[sel],
                    marker=marker,
                    c=colour,
                    s=18,
                    label=f"{g} grasps, {'let go' if outcome else 'held'}",
                )
    ax.axhline(-threshold_n, color="k", lw=1, ls="--", label="monitor threshold")
    ax.set_xscale("log")
    ax.set_yscale("symlog", linthresh=50.0)
    ax.set_xlabel("external wrench on the base |W| [N] (torque / 1 m)")
    ax.set_ylabel("monitor margin [N]")
    ax.set_title("Wrench monitor vs simulated detachment (above the line: 'inside')")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)

"""The monitor probe: simulated detachment against closed-form grasp capacity, determinism,
the verdicts of the calibrated monitor, and the calibrations themselves."""

from __future__ import annotations

import numpy as np
import pytest

from microgait.errors import ConfigError
from microgait.execution.monitor import MonitorSettings
from microgait.execution.monitor_probe import (
    TIPPING_GRID_NM,
    TORSION_ARM_GRID_M,
    ProbeCase,
    ProbeSetup,
    calibrate,
    calibrate_many,
    draw_setup,
    evaluate,
    probe_margin,
    run_probe,
)
from microgait.planning.gait import GaitParams
from microgait.robots import load_robot

ROBOT = load_robot("ypp")
#: A pull straight away from the rails (the world z-axis; the rails tilt by <= 22.5 deg).
PULL = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])


def _pull(load_n: float, holding=(0, 1, 2, 3)) -> ProbeSetup:
    return ProbeSetup(3, 0.8, 0.9, tuple(holding), PULL, load_n)


@pytest.mark.slow
def test_four_grasps_hold_a_light_pull_and_let_go_of_one_beyond_their_capacity() -> None:
    """Four 260 N grasps cannot hold a pull of 1.3 x 4 x 260 N; they hold 0.2 x that."""
    capacity = 4 * ROBOT.gripper.grasp_force_n
    held = run_probe(ROBOT, 0, 0, setup=_pull(0.2 * capacity))
    lost = run_probe(ROBOT, 0, 0, setup=_pull(1.3 * capacity))
    assert not held.let_go
    assert lost.let_go and lost.why.startswith("gripper")
    settings = MonitorSettings.of(GaitParams())
    assert probe_margin(held, settings, ROBOT) > 0.0  # the monitor agrees both times
    assert probe_margin(lost, settings, ROBOT) < 0.0


def test_probes_are_deterministic_and_seeded() -> None:
    a, b = draw_setup(ROBOT, 5, 1), draw_setup(ROBOT, 5, 1)
    assert a.course_seed == b.course_seed and np.array_equal(a.direction, b.direction)
    assert draw_setup(ROBOT, 5, 2).course_seed != a.course_seed
    assert 2 <= len(a.holding) <= 4 and abs(np.linalg.norm(a.direction) - 1.0) < 1e-12


@pytest.mark.slow
def test_same_probe_same_outcome() -> None:
    first, second = run_probe(ROBOT, 3, 7), run_probe(ROBOT, 3, 7)
    assert first.let_go == second.let_go and first.let_go_load_n == second.let_go_load_n
    np.testing.assert_array_equal(first.points, second.points)


@pytest.mark.slow
def test_calibration_separates_held_from_let_go_probes() -> None:
    cases = [run_probe(ROBOT, 0, 0, setup=_pull(f * 1040.0)) for f in (0.1, 0.3, 1.3, 2.0)]
    for model in ("compliant", "gripper"):
        settings = calibrate(cases, ROBOT, model)
        assert settings.contact_model == model
        margins = [probe_margin(c, settings, ROBOT) for c in cases]
        report = evaluate(cases, margins, settings.threshold_n)
        assert report["agreement"] == 1.0 and report["false_safe_rate"] == 0.0
        assert report["n"] == 4 and report["let_go"] == 2


def _shear_case(load_n: float, let_go: bool) -> ProbeCase:
    """Four grippers on a flat rail, a shear through their centroid: equal shares."""
    points = np.array([[0.4, 0.3, 0.0], [0.4, -0.3, 0.0], [-0.4, 0.3, 0.0], [-0.4, -0.3, 0.0]])
    return ProbeCase(
        0,
        0,
        ("LF", "RF", "LH", "RH"),
        points,
        np.tile([0.0, 0.0, 1.0], (4, 1)),
        np.zeros(3),
        np.array([-1.0, 0, 0, 0, 0, 0]),
        load_n,
        let_go,
        load_n if let_go else None,
        "",
    )


def test_the_compliant_calibration_recovers_a_friction_from_outcomes() -> None:
    """Simulated-like outcomes of a stance that slips beyond mu = 0.5 per gripper (no
    simulation): the fit finds mu = 0.5, and the other capacities (never needed) go to
    the largest candidates."""
    capacity = 4 * 0.5 * ROBOT.gripper.grasp_force_n  # 520 N, the polygon keeps 98 % of it
    cases = [_shear_case(f, f > capacity) for f in (300.0, 400.0, 480.0, 560.0, 650.0, 800.0)]
    settings = calibrate_many([(ROBOT, cases)])
    assert settings.contact_model == "compliant" and settings.friction == 0.5
    assert settings.tipping_moment_nm == TIPPING_GRID_NM[-1]
    assert settings.torsion_arm_m == TORSION_ARM_GRID_M[-1]
    margins = [probe_margin(c, settings, ROBOT) for c in cases]
    assert evaluate(cases, margins, 0.0)["agreement"] == 1.0


def test_the_point_model_has_nothing_to_calibrate() -> None:
    with pytest.raises(ConfigError) as info:
        calibrate_many([(ROBOT, [_shear_case(300.0, False)])], "point")
    assert info.value.field == "contact_model"

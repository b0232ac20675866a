"""The measurement tools with any robot (issue 19): bench and probe-monitor accept every
built-in and robot TOML files, the grasp and monitor probes handle any limb and joint
count, and the plan export names each limb's own joints."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np
import pytest
from click.testing import CliRunner

import microgait.bench
import microgait.robots as robots_pkg
from microgait.cli import main
from microgait.execution import monitor_probe as mp
from microgait.execution.grasp_probe import _probe_model, distal_mass_kg
from microgait.execution.monitor import MonitorSettings
from microgait.execution.plan_export import plan_joint_names, plan_schema
from microgait.planning.gait import GaitParams
from microgait.robots import load_robot, load_robot_toml
from microgait.robots.builtin import ALL_BUILTIN_ROBOTS, MORPHOLOGY_ROBOTS

YPP5 = Path(__file__).parent / "robots" / "ypp5.toml"
#: A pull straight away from the rails (world z).
PULL = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])


def test_the_robots_package_exports_every_builtin() -> None:
    assert robots_pkg.ALL_BUILTIN_ROBOTS == ALL_BUILTIN_ROBOTS
    assert robots_pkg.MORPHOLOGY_ROBOTS == MORPHOLOGY_ROBOTS
    assert {"hex6", "ypp7"} <= set(robots_pkg.ALL_BUILTIN_ROBOTS)


def _invoke(*args: str) -> Any:
    return CliRunner().invoke(main, list(args), standalone_mode=False, catch_exceptions=False)


@pytest.mark.parametrize("robot", ["hex6", "ypp7", str(YPP5)])
def test_bench_accepts_any_builtin_and_a_toml_file(
    robot: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    seen: list[str] = []

    def fake_bench(name: str, *args: Any, **kwargs: Any) -> dict[str, Any]:
        seen.append(name)
        return {"robot": name}

    monkeypatch.setattr(microgait.bench, "run_bench", fake_bench)
    result = _invoke("bench", "--robot", robot, "--json")
    assert seen == [robot]
    assert json.loads(result.stdout) == {"robot": robot}


@pytest.mark.parametrize("command", ["bench", "probe-monitor"])
def test_a_bad_robot_is_a_one_line_error_naming_the_option(
    command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for value in ("hex7", str(tmp_path / "missing.toml")):
        with pytest.raises(SystemExit) as stop:
            main.main([command, "--robot", value], prog_name="microgait")
        assert stop.value.code == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("microgait: error: --robot: "), err


def test_the_unknown_robot_error_lists_every_builtin(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main.main(["bench", "--robot", "hex7"], prog_name="microgait")
    err = capsys.readouterr().err
    assert all(name in err for name in ALL_BUILTIN_ROBOTS), err


def test_probe_monitor_runs_the_new_morphologies() -> None:
    result = _invoke("probe-monitor", "--robot", "hex6,ypp7", "--probes", "1", "--json")
    out = json.loads(result.stdout)
    assert out["robot"] == "hex6,ypp7" and out["n"] == 2
    assert sum(row["n"] for row in out["by_grasps"].values()) == 2


def test_the_grasp_probe_carries_the_distal_mass_of_any_limb() -> None:
    """The carrier weighs the last link and the joints after the previous link's carrier:
    ypp7's extra elbow roll sits before the knee, so its distal part is ypp's."""
    ypp, ypp7 = load_robot("ypp").limbs[0], load_robot("ypp7").limbs[0]
    wrist = sum(j.mass_kg for j in ypp.joints[3:]) + ypp.link_density_kg_m * ypp.link_lengths_m[2]
    assert distal_mass_kg(ypp) == pytest.approx(wrist)
    assert distal_mass_kg(ypp7) == pytest.approx(wrist)
    five = load_robot_toml(YPP5).limbs[0]  # links carried by joints 2, 3, 4, 5
    expected = five.joints[4].mass_kg + five.link_density_kg_m * five.link_lengths_m[-1]
    assert distal_mass_kg(five) == pytest.approx(expected)
    model, body = _probe_model(load_robot("ypp7"))
    assert model.body_mass[body] == pytest.approx(wrist)


def test_probe_setups_hold_two_to_every_limb() -> None:
    hex6, ypp = load_robot("hex6"), load_robot("ypp")
    six = {len(mp.draw_setup(hex6, i, 1).holding) for i in range(80)}
    four = {len(mp.draw_setup(ypp, i, 1).holding) for i in range(80)}
    assert six == {2, 3, 4, 5, 6} and four == {2, 3, 4}


@pytest.mark.parametrize("name", ["ypp7", "hex6"])
def test_monitor_probe_holds_a_light_pull_and_loses_a_heavy_one(name: str, tmp_path: Path) -> None:
    """Every limb grasps; a pull of 0.2x the summed grasp force holds, 1.3x lets go, and
    the monitor agrees both times; the plot takes any stance size."""
    robot = load_robot(name)
    every = tuple(range(len(robot.limbs)))
    capacity = len(every) * robot.gripper.grasp_force_n
    cases = [
        mp.run_probe(robot, 0, 0, setup=mp.ProbeSetup(3, 0.8, 0.9, every, PULL, f * capacity))
        for f in (0.2, 1.3)
    ]
    held, lost = cases
    assert not held.let_go and lost.let_go and lost.why.startswith("gripper")
    assert held.holding == robot.limb_names and held.points.shape == (len(every), 3)
    settings = MonitorSettings.of(GaitParams())
    margins = [mp.probe_margin(c, settings, robot) for c in cases]
    assert margins[0] > 0.0 > margins[1]
    plot = tmp_path / "probe.png"
    mp.calibration_plot(cases, margins, settings.threshold_n, str(plot))
    assert plot.stat().st_size > 1000


def test_plan_export_names_each_limbs_own_joints() -> None:
    ypp7 = load_robot("ypp7")
    names = plan_joint_names(ypp7)
    assert len(names) == ypp7.n_joints == 28
    assert names[:8] == [*(f"LF_j{i}" for i in range(1, 8)), "RF_j1"]
    hex6 = plan_joint_names(load_robot("hex6"))
    assert len(hex6) == 36 and hex6[5:7] == ["L1_j6", "L2_j1"] and hex6[-1] == "R3_j6"


@pytest.mark.slow
def test_a_ypp7_plan_has_seven_joints_a_limb(tmp_path: Path) -> None:
    out = tmp_path / "plan.json"
    _invoke(
        "trial", "--robot", "ypp7", "--course-seed", "0", "--strides", "1", "-q",
        "--plan-out", str(out),
    )  # fmt: skip
    plan = json.loads(out.read_text())
    jsonschema.Draft202012Validator(plan_schema()).validate(plan)
    trajectory = plan["strides"][0]["joint_trajectory"]
    assert trajectory["joint_names"] == plan_joint_names(load_robot("ypp7"))
    assert {len(row) for row in trajectory["q_rad"]} == {28}

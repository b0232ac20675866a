"""Studies of any robots (issue 19): each condition checked against each robot, the
default conditions of a robot set, and the split config modules' import paths."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from microgait.errors import ConfigError
from microgait.planning.gait import CONDITIONS, HEXAPOD_CONDITIONS, GaitParams
from microgait.robots import load_robot
from microgait.study import config
from microgait.study.conditions import default_condition_tables
from microgait.study.config import (
    apply_overrides,
    default_study,
    load_study,
    quick_study,
    study_from_dict,
)
from microgait.study.results import METRIC_NAMES

FOUR = "ypp,rpp,hex6,ypp7"
#: The paper's conditions that do not need a quadruped.
ANY_LIMBS = tuple(name for name in CONDITIONS if name not in ("amble", "trot"))


def test_the_paper_robots_keep_the_paper_conditions() -> None:
    assert default_study().condition_names == tuple(CONDITIONS)
    assert quick_study().condition_names == tuple(CONDITIONS)
    assert tuple(default_condition_tables([load_robot("ypp"), load_robot("ypp7")])) == tuple(
        CONDITIONS
    )


def test_default_conditions_are_those_every_robot_has() -> None:
    study = apply_overrides(quick_study(), robots=FOUR)
    assert study.robots == ("ypp", "rpp", "hex6", "ypp7")
    assert study.condition_names == ANY_LIMBS
    assert study.n_trials == 4 * len(ANY_LIMBS) * 2 and study.traversal_m == 2.0
    for condition in study.conditions:
        assert condition.params == GaitParams(**CONDITIONS[condition.name])
    hexapods = apply_overrides(quick_study(), robots="hex6")
    assert hexapods.condition_names == ANY_LIMBS + tuple(HEXAPOD_CONDITIONS)
    in_file = study_from_dict({"study": {"robots": ["hex6", "ypp"], "courses": "0:1"}})
    assert in_file.condition_names == ANY_LIMBS


def test_conditions_picked_from_the_defaults_must_apply_to_every_robot() -> None:
    picked = apply_overrides(quick_study(), robots="hex6", conditions="tripod,baseline")
    assert picked.condition_names == ("baseline", "tripod")
    assert picked.condition("tripod").params.swing_order == "tripod"
    with pytest.raises(ConfigError) as error:
        apply_overrides(quick_study(), robots=FOUR, conditions="baseline,trot")
    assert error.value.field == "--conditions"
    assert (
        "trot applies to 4-limb robots" in error.value.message and "'hex6'" in error.value.message
    )


def test_a_written_condition_that_does_not_apply_names_its_field(tmp_path: Path) -> None:
    text = (
        '[study]\nrobots = ["ypp", "hex6"]\ncourses = "0:2"\n\n'
        '[conditions.baseline]\n\n[conditions.diagonal]\nswing_order = "trot"\n'
    )
    path = tmp_path / "study.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError) as error:
        load_study(path)
    assert error.value.field == "conditions.diagonal.swing_order"
    assert "'hex6'" in error.value.message and "tripod" in error.value.message
    inherited = {
        "study": {"robots": ["hex6"]},
        "conditions": {"baseline": {"swing_order": "amble"}, "slow": {"max_base_speed_m_s": 0.1}},
    }
    with pytest.raises(ConfigError) as error:
        study_from_dict(inherited)
    assert error.value.field == "conditions.baseline.swing_order"
    quadruped = study_from_dict({**inherited, "study": {"robots": ["ypp"]}})
    with pytest.raises(ConfigError) as error:
        apply_overrides(quadruped, robots="ypp,hex6")
    assert error.value.field == "--robots"


def test_the_cli_refuses_a_condition_of_the_wrong_limb_count(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from microgait.cli import main

    for args, flag in (
        (["study", "--quick", "--robots", FOUR, "--conditions", "amble"], "--conditions"),
        (
            ["robustness", "--robot", "hex6", "--condition", "trot", "--kind", "noise"],
            "--condition",
        ),
        (
            ["robustness", "--robot", "ypp7", "--condition", "wave", "--kind", "noise"],
            "--condition",
        ),
    ):
        extra = ["--levels", "0,1"] if args[0] == "robustness" else []
        with pytest.raises(SystemExit) as stop:
            main.main([*args, *extra, "--out", str(tmp_path / "o")], prog_name="microgait")
        assert stop.value.code == 2
        err = capsys.readouterr().err
        assert err.startswith(f"microgait: error: {flag}: ") and err.count("\n") == 1, err
    assert not (tmp_path / "o").exists()


def test_a_default_study_round_trips_with_its_conditions_written_out(tmp_path: Path) -> None:
    study = apply_overrides(quick_study(), robots=FOUR)
    path = tmp_path / "again.toml"
    path.write_text(study.to_toml(), encoding="utf-8")
    again = load_study(path)
    assert again == study and not again.default_conditions and study.default_conditions


def test_the_split_config_keeps_its_import_paths() -> None:
    from microgait.study.definition import Condition, StudyDefinition

    assert config.StudyDefinition is StudyDefinition and config.Condition is Condition
    for name in ("BASELINE", "MAX_COURSES", "MAX_WORKERS", "MAX_WALL_TIME_BUDGET_S"):
        assert hasattr(config, name), name
    assert config.parse_course_range("3:6") == (3, 4, 5)


def test_the_morphology_comparison_has_a_row_for_each_robot_against_the_first(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Fake trials of four robots: stats.csv pairs each robot's baseline with the first
    robot's, the report names each pair, and the heatmap has one row per robot."""
    monkeypatch.syspath_prepend(str(Path(__file__).parent / "study"))
    from matplotlib import image as mpimg
    from study_fakes import fake_trial

    from microgait.study.executors import SerialExecutor
    from microgait.study.runner import run_study

    study = apply_overrides(quick_study(), robots=FOUR, courses="0:6", conditions="baseline")
    run_study(study, tmp_path, executor=SerialExecutor(), trial_fn=fake_trial, progress=False)
    morphology = [r for r in _stats(tmp_path) if r["comparison"] == "morphology"]
    assert {(r["variant"], r["reference"]) for r in morphology} == {
        ("rpp", "ypp"),
        ("hex6", "ypp"),
        ("ypp7", "ypp"),
    }
    for row in morphology:  # the fake makes every robot but ypp 25 % above it
        assert float(row["pct_change"]) == pytest.approx(25.0, abs=3.0)
    report = (tmp_path / "report.md").read_text(encoding="utf-8")
    assert all(f"**{robot} vs ypp**" in report for robot in ("rpp", "hex6", "ypp7"))
    two = apply_overrides(quick_study(), courses="0:6", conditions="baseline")
    run_study(two, tmp_path / "two", executor=SerialExecutor(), trial_fn=fake_trial, progress=False)
    heights = [
        mpimg.imread(folder / "heatmap_morphology.png").shape[0]
        for folder in (tmp_path / "two", tmp_path)
    ]
    assert heights[1] > heights[0]  # three rows against one
    paper = [r for r in _stats(tmp_path / "two") if r["comparison"] == "morphology"]
    assert [r["metric"] for r in paper] == list(METRIC_NAMES)  # the pair: one row, as before
    assert {(r["variant"], r["reference"]) for r in paper} == {("rpp", "ypp")}


def _stats(folder: Path) -> list[dict[str, str]]:
    import csv

    with (folder / "stats.csv").open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


ROBOT_STUDY = """
[study]
name = "four robots"
courses = "0:2"
robots = ["ypp", "rpp", "hex6", "ypp7"]
traversal_m = 0.3
workers = 2

[conditions.baseline]
"""


@pytest.mark.slow
def test_a_real_four_robot_study_writes_its_report(tmp_path: Path) -> None:
    """The real simulation: 4 robots x baseline x 2 courses, 0.3 m each (part of a stride),
    through the CLI; the report holds every robot and the morphology rows."""
    path = tmp_path / "study.toml"
    path.write_text(ROBOT_STUDY, encoding="utf-8")
    out = tmp_path / "out"
    result = subprocess.run(
        [sys.executable, "-m", "microgait.cli", "study", "--config", str(path), "--out", str(out),
         "--no-progress"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("8 trials (0 already done, 8 run)")
    report = (out / "report.md").read_text(encoding="utf-8")
    assert "# Study report: four robots" in report and "### Morphology" in report
    with (out / "trials.csv").open(encoding="utf-8") as f:
        header, *lines = f.read().splitlines()
    robots = [line.split(",")[header.split(",").index("robot")] for line in lines]
    assert sorted(robots) == sorted(["ypp", "rpp", "hex6", "ypp7"] * 2)
    assert (out / "heatmap_morphology.png").stat().st_size > 1000
    variants = {r["variant"] for r in _stats(out) if r["comparison"] == "morphology"}
    assert variants == {"rpp", "hex6", "ypp7"}


def test_a_canonical_order_needs_its_limbs_on_each_side() -> None:
    """Four limbs, three of them on the left: the count fits amble and trot, the sides
    do not, so neither is a default and picking one is refused."""
    from microgait.robots import robot_from_dict
    from microgait.study.conditions import named_condition_tables

    data = load_robot("ypp").to_dict()
    data["name"] = "lopsided"
    data["limbs"] = [
        {**limb, "side": "left"} if limb["name"] == "RH" else limb for limb in data["limbs"]
    ]
    robot = robot_from_dict(data)
    assert tuple(default_condition_tables([robot])) == ANY_LIMBS
    with pytest.raises(ConfigError) as error:
        named_condition_tables(["baseline", "trot"], [robot], "--conditions")
    assert error.value.field == "--conditions" and "3 on its left side" in error.value.message

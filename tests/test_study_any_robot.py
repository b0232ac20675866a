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


def test_the_cli_refuses_a_condition_of_the_wrong_limb_count(tmp_path: Path) -> None:
    for args in (
        ["study", "--quick", "--robots", FOUR, "--conditions", "amble"],
        ["robustness", "--robot", "hex6", "--condition", "trot", "--kind", "noise"],
        ["robustness", "--robot", "ypp7", "--condition", "wave", "--kind", "noise"],
    ):
        extra = ["--levels", "0,1"] if args[0] == "robustness" else []
        result = subprocess.run(
            [sys.executable, "-m", "microgait.cli", *args, *extra, "--out", str(tmp_path / "o")],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert result.returncode == 2, result.stderr
        flag = "--conditions" if args[0] == "study" else "--condition"
        assert result.stderr.startswith(f"microgait: error: {flag}: ")
        assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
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

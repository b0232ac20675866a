"""Values that validated but crashed, hung or blew up later: each is now refused where the
user wrote it, naming the field, or handled without a traceback (issue 15, round two).

Every test here reproduced its defect before the fix; the module docstring of each group
names the item of the issue.
"""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Any

import pytest
from reliability_support import (
    FIGURES,
    assert_names_field,
    error_line,
    fast_fake_trial,
    invoke,
    ledger_rows,
    toml_dumps,
)

from microgait.robots import builtin_path
from microgait.study.executors import LocalExecutor

YPP: dict[str, Any] = tomllib.loads(builtin_path("ypp").read_text(encoding="utf-8"))
TINY = {
    "study": {"name": "bounds", "courses": "0:1", "robots": ["ypp"], "traversal_m": 0.3},
    "conditions": {"baseline": {}},
}


def _study_error(tmp_path: Path, data: dict[str, Any] | str, *extra: str) -> str:
    config = tmp_path / "study.toml"
    config.write_text(data if isinstance(data, str) else toml_dumps(data), encoding="utf-8")
    out = tmp_path / "out"
    line = error_line(
        *invoke(["study", "--config", str(config), "--out", str(out), "--no-progress", *extra])
    )
    assert ledger_rows(out) == 0 and not (out / "trials.sqlite").exists()
    FIGURES["round two: refused inputs"] += 1
    return line


def _with_study(**changes: Any) -> dict[str, Any]:
    data = copy.deepcopy(TINY)
    data["study"].update(changes)
    return data


# -- item 2: times and budgets overflowed the executor's wait() ------------------------------
@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("wall_time_budget_s", 1e10),  # OverflowError: timestamp out of range in wait()
        ("wall_time_budget_s", 1e300),
        ("sim_time_budget_s", 1e10),
        ("sim_time_budget_s", 1e300),
        ("workers", 10**6),  # a million worker processes
    ],
)
def test_huge_budgets_are_refused_naming_the_field(tmp_path: Path, key: str, value: Any) -> None:
    line = _study_error(tmp_path, _with_study(**{key: value}))
    assert_names_field(line, f"study.{key}")


@pytest.mark.parametrize(
    "args",
    [
        ["trial", "--robot", "ypp", "--course-seed", "0", "--wall-budget", "1e10"],
        ["study", "--quick", "--out", "o", "--workers", "1000000"],
    ],
)
def test_huge_cli_budgets_are_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, args: list[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    line = error_line(*invoke(args))
    assert_names_field(line, "--wall-budget" if "--wall-budget" in args else "--workers")
    assert not (tmp_path / "o").exists()


def test_executor_survives_a_budget_beyond_the_wait_limit() -> None:
    """The executor itself (an API caller can skip the study's validation) clamps its wait."""
    job = {
        "robot_name": "ypp",
        "condition": "baseline",
        "course_seed": 0,
        "study_seed": 0,
        "params": {},
        "wall_time_budget_s": 1e10,
    }
    ((done, result),) = list(LocalExecutor(1).submit_all([job], fast_fake_trial))
    assert done is job and result["failure_reason"] != "error", result


def test_cli_worker_bound_is_the_study_bound() -> None:
    from microgait.cli import main
    from microgait.study.config import MAX_WORKERS

    (workers,) = [p for p in main.commands["study"].params if p.name == "workers"]
    assert workers.type.max == MAX_WORKERS


# -- item 3: long names validated, then crashed the report after every trial had run ---------
@pytest.mark.parametrize(
    ("path", "value", "field"),
    [
        (("name",), "r" * 244, "name"),  # 'File name too long' for heatmap_<name>.png
        (("limbs", 0, "name"), "L" * 300, "limbs.0.name"),
        (("description",), "d" * 100_000, "description"),
    ],
)
def test_long_names_are_refused(tmp_path: Path, path: tuple, value: str, field: str) -> None:
    data = copy.deepcopy(YPP)
    target = data
    for part in path[:-1]:
        target = target[part]
    target[path[-1]] = value
    robot = tmp_path / "robot.toml"
    robot.write_text(toml_dumps(data), encoding="utf-8")
    args = ["scene", "--robot", str(robot), "--course-seed", "0", "--out", str(tmp_path / "w.xml")]
    assert_names_field(error_line(*invoke(args)), field)
    FIGURES["round two: refused inputs"] += 1


@pytest.mark.parametrize(
    ("data", "field"),
    [
        (_with_study(name="s" * 1000), "study.name"),
        (
            {**TINY, "conditions": {"baseline": {}, "c" * 300: {"stride_length_m": 0.3}}},
            "conditions." + "c" * 300,
        ),
    ],
)
def test_long_study_and_condition_names_are_refused(tmp_path: Path, data: dict, field: str) -> None:
    assert_names_field(_study_error(tmp_path, data), field)


# -- item 9: digit strings beyond Python's int() limit -----------------------------------------
ZEROS = "0" * 5000


def test_a_seed_with_thousands_of_leading_zeros_is_its_value() -> None:
    import json

    from click.testing import CliRunner

    from microgait.cli import main

    result = CliRunner().invoke(main, ["course", "--seed", ZEROS + "7", "--json"])
    assert result.exit_code == 0, (result.exception, result.stderr)
    assert json.loads(result.stdout)["seed"] == 7


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (["course", "--seed", ZEROS + "1" + "0" * 30], "--seed"),
        (
            ["scene", "--robot", "ypp", "--course-seed", "1" + ZEROS, "--out", "w.xml"],
            "--course-seed",
        ),
        (["study", "--quick", "--courses", f"{ZEROS}:{'9' * 30}", "--out", "o"], "--courses"),
        (["study", "--quick", "--courses", f"1{ZEROS}:2{ZEROS}", "--out", "o"], "--courses"),
    ],
)
def test_huge_digit_strings_are_one_line_errors(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, args: list[str], field: str
) -> None:
    monkeypatch.chdir(tmp_path)
    assert_names_field(error_line(*invoke(args)), field)
    assert not (tmp_path / "o").exists()
    FIGURES["round two: refused inputs"] += 1


@pytest.mark.parametrize("text", [f"{ZEROS}:{ZEROS}3", f"{ZEROS}2:{ZEROS}5"])
def test_course_ranges_with_thousands_of_leading_zeros_are_their_values(text: str) -> None:
    from microgait.study.config import parse_course_range

    assert parse_course_range(text) in ((0, 1, 2), (2, 3, 4))


def test_study_file_course_range_with_leading_zeros(tmp_path: Path) -> None:
    from microgait.study.config import load_study

    config = tmp_path / "study.toml"
    config.write_text(f'[study]\ncourses = "{ZEROS}4:{ZEROS}6"\n', encoding="utf-8")
    assert load_study(config).courses == (4, 5)


# -- item 10: small inputs that asked for unbounded work ------------------------------------------
def _contacts(n: int) -> list[dict[str, list[float]]]:
    import numpy as np

    rng = np.random.default_rng(n)
    return [
        {"position": rng.uniform(-0.5, 0.5, 3).tolist(), "normal": rng.normal(size=3).tolist()}
        for _ in range(n)
    ]


def _timed(args: list[str]) -> tuple[tuple[int, str], float]:
    import time

    started = time.perf_counter()
    outcome = invoke(args)
    return outcome, time.perf_counter() - started


@pytest.mark.parametrize(
    ("stance", "field"),
    [
        ({"contacts": _contacts(200), "wrench": [1, 2, 3, 4, 5, 6]}, "contacts"),  # 54 s, 3.7 GB
        ({"contacts": _contacts(2000)}, "contacts"),  # a 202 GiB allocation
        ({"contacts": _contacts(3), "directions": [[0, 0, 1]] * 10_000}, "directions"),
        ({"contacts": _contacts(3), "swing_directions": [[1, 0, 0]] * 10_000}, "swing_directions"),
    ],
)
def test_stances_that_ask_for_unbounded_work_are_refused_at_once(
    tmp_path: Path, stance: dict, field: str
) -> None:
    import json

    path = tmp_path / "stance.json"
    path.write_text(json.dumps(stance), encoding="utf-8")
    (code, stderr), elapsed = _timed(["wrench", "--input", str(path)])
    assert_names_field(error_line(code, stderr), field)
    assert elapsed < 5.0, elapsed
    FIGURES["round two: refused inputs"] += 1


def test_the_largest_accepted_stance_is_analysed(tmp_path: Path) -> None:
    import json

    from microgait.wrench.stance_file import MAX_CONTACTS

    path = tmp_path / "stance.json"
    path.write_text(json.dumps({"contacts": _contacts(MAX_CONTACTS)}), encoding="utf-8")
    (code, stderr), elapsed = _timed(["wrench", "--input", str(path), "--json"])
    assert code == 0, stderr
    assert elapsed < 10.0, elapsed


DEEP_KEYS = ".".join(["a"] * 50_000) + " = 1\n"  # 100 KB: 53 s and 9.9 GB in tomllib


@pytest.mark.parametrize("kind", ["study", "robot"])
@pytest.mark.parametrize(
    "text",
    [
        DEEP_KEYS,
        "[" + ".".join(["b"] * 50_000) + "]\nx = 1\n",
        '[study]\nname = "x"\n' + "# padding\n" * 400_000,  # 4 MB
    ],
    ids=["dotted keys", "dotted table header", "4 MB file"],
)
def test_toml_files_that_ask_for_unbounded_work_are_refused_at_once(
    tmp_path: Path, kind: str, text: str
) -> None:
    path = tmp_path / f"{kind}.toml"
    path.write_text(text, encoding="utf-8")
    if kind == "study":
        args = ["study", "--config", str(path), "--out", str(tmp_path / "o")]
    else:
        args = ["scene", "--robot", str(path), "--course-seed", "0", "--out", str(tmp_path / "w")]
    (code, stderr), elapsed = _timed(args)
    line = error_line(code, stderr)
    assert_names_field(line, kind)
    assert str(path) in line, line
    assert elapsed < 5.0, elapsed
    FIGURES["round two: refused inputs"] += 1


def test_a_stance_file_beyond_the_size_cap_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "stance.json"
    path.write_text('{"contacts": []' + " " * 5_000_000 + "}", encoding="utf-8")
    (code, stderr), elapsed = _timed(["wrench", "--input", str(path)])
    line = error_line(code, stderr)
    assert_names_field(line, str(path))
    assert "MiB" in line and elapsed < 5.0, (line, elapsed)


def test_an_endless_config_file_is_refused(tmp_path: Path) -> None:
    (code, stderr), elapsed = _timed(["study", "--config", "/dev/zero", "--out", str(tmp_path)])
    assert_names_field(error_line(code, stderr), "study")
    assert elapsed < 5.0


# -- item 12: values that validated but made every trial an `error` -------------------------------
@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"score_w_a": 0.0, "score_w_s": 0.0, "score_w_b": 0.0}, "score_w_b"),
        ({"swing_clearance_m": 1e308}, "swing_clearance_m"),
        ({"transit_lift_m": 1e308}, "transit_lift_m"),
        ({"approach_preload_m": 1e308}, "approach_preload_m"),
        ({"stride_length_m": 1e308}, "stride_length_m"),
        ({"base_height_m": 1e308}, "base_height_m"),
        ({"kp_per_s2": 1e308}, "kp_per_s2"),
        ({"kd_per_s": 1e308}, "kd_per_s"),
        ({"max_base_speed_m_s": 1e308}, "max_base_speed_m_s"),
        ({"singularity_threshold": 2.0}, "singularity_threshold"),
        ({"score_w_a": 1e308}, "score_w_a"),
        ({"score_dtheta_rad": 1e308}, "score_dtheta_rad"),
        ({"base_height_m": 9.0}, "base_height_m"),  # beyond the robot's reach
    ],
)
def test_gait_values_that_fail_every_trial_are_refused_naming_the_field(
    tmp_path: Path, changes: dict[str, float], field: str
) -> None:
    data = copy.deepcopy(TINY)
    data["conditions"]["slow"] = {"max_base_speed_m_s": 0.1, **changes}
    line = _study_error(tmp_path, data)
    assert_names_field(line, f"conditions.slow.{field}")


@pytest.mark.parametrize(
    ("item", "field"),
    [
        ("swing_clearance_m=1e308", "gait.swing_clearance_m"),
        ("approach_preload_m=1e308", "gait.approach_preload_m"),
        ("transit_lift_m=1e308", "gait.transit_lift_m"),
        ("base_height_m=9", "gait.base_height_m"),  # the start stance is out of reach
    ],
)
def test_gait_values_that_fail_the_trial_are_one_line_errors_at_the_cli(
    item: str, field: str
) -> None:
    args = ["trial", "--robot", "ypp", "--course-seed", "0", "--strides", "1", "--json"]
    assert_names_field(error_line(*invoke([*args, "--set", item])), field)
    FIGURES["round two: refused inputs"] += 1


@pytest.mark.parametrize(
    "changes",
    [
        {"swing_clearance_m": "max", "transit_lift_m": "max"},
        {"approach_preload_m": "max"},
        {"score_w_a": "max", "score_w_s": 0.0, "score_w_b": 0.0},
    ],
    ids=lambda c: ",".join(c),
)
def test_trials_at_the_upper_bounds_fail_plainly_without_numpy_warnings(changes: dict) -> None:
    """At the largest accepted values a trial is a planning or grasp failure at worst,
    never an ``error``, and numpy warns of no overflow on the way."""
    import warnings

    from microgait.execution.trial import TrialOptions, run_trial
    from microgait.planning.gait import condition_params
    from microgait.robots import load_robot

    values = {key: _upper_bound(key) if value == "max" else value for key, value in changes.items()}
    gait = condition_params("baseline", values)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = run_trial(load_robot("ypp"), 0, gait, "baseline", TrialOptions(max_strides=1))
    assert result.failure_reason != "error", result.failure_detail
    numpy_warnings = [w for w in caught if issubclass(w.category, RuntimeWarning)]
    assert not numpy_warnings, [str(w.message) for w in numpy_warnings]
    FIGURES["round two: trials at the bounds"] += 1


def _upper_bound(key: str) -> float:
    from microgait.planning.gait import GaitParams

    for item in GaitParams.model_fields[key].metadata:
        if getattr(item, "le", None) is not None:
            return float(item.le)
    raise AssertionError(f"{key} has no upper bound")


# -- item 13: a string where a number belongs ------------------------------------------------------
@pytest.mark.parametrize("value", ["0.5", "0", " 0.3 ", "1e-1"])
def test_a_string_overlap_is_a_wrong_type_in_a_study_file(tmp_path: Path, value: str) -> None:
    data = copy.deepcopy(TINY)
    data["conditions"]["half"] = {"overlap": value}
    line = _study_error(tmp_path, data)
    assert_names_field(line, "conditions.half.overlap")


def test_set_overlap_still_takes_a_number_or_opt() -> None:
    from microgait.planning.gait import condition_params, parse_set_option

    assert condition_params("baseline", parse_set_option(["overlap=0.5"])).overlap == 0.5
    assert condition_params("baseline", parse_set_option(["overlap= opt"])).overlap == "opt"
    assert condition_params("baseline", {"overlap": "opt"}).overlap == "opt"

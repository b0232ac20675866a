"""The public API: a light import, a documented surface, run_trial's arguments and result,
and the same trial from Python as from the command line."""

from __future__ import annotations

import inspect
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import microgait
from microgait.errors import ConfigError
from microgait.execution.result import UNITS
from microgait.execution.series import SIGNALS
from microgait.planning.gait import CONDITIONS, GaitParams
from microgait.robots import builtin_path

ROOT = Path(__file__).resolve().parents[2]
#: The public functions (the rest of __all__ are types and the version).
FUNCTIONS = (
    "run_trial", "trial_runner", "load_robot", "generate_course", "plan_stride", "build_scene",
    "analyse_stance", "run_study", "conditions", "gait_params",
)  # fmt: skip


def test_import_microgait_is_light() -> None:
    code = (
        "import sys, microgait; "
        "print(sorted(m for m in ('mujoco', 'scipy', 'pydantic', 'microgait.api', "
        "'microgait.execution') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout


def test_every_public_name_resolves_and_is_documented() -> None:
    api_page = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    for name in microgait.__all__:
        if name == "__version__":
            continue
        value = getattr(microgait, name)
        assert inspect.getdoc(value), f"microgait.{name} has no docstring"
        assert name in api_page, f"docs/api.md does not mention {name}"
    assert set(FUNCTIONS) <= set(microgait.__all__)
    assert set(dir(microgait)) >= set(microgait.__all__)
    with pytest.raises(AttributeError, match="no attribute 'nothing_here'"):
        microgait.nothing_here  # noqa: B018


def test_public_functions_are_typed() -> None:
    for name in FUNCTIONS:
        signature = inspect.signature(getattr(microgait, name))
        assert signature.return_annotation is not inspect.Signature.empty, name
        for parameter in signature.parameters.values():
            assert parameter.annotation is not inspect.Parameter.empty, (name, parameter.name)


def test_run_trial_signature_is_the_documented_one() -> None:
    parameters = inspect.signature(microgait.run_trial).parameters
    assert list(parameters) == [
        "robot", "course_seed", "condition", "strides", "distance_m", "record",
        "disturbance", "study_seed", "gait_overrides",
    ]  # fmt: skip
    # W_others (issue 18): none by default, drawn from the study seed when given
    assert parameters["disturbance"].default is None and parameters["study_seed"].default == 0
    assert parameters["condition"].default == "baseline"
    assert parameters["distance_m"].default == 10.0 and parameters["record"].default is True
    assert parameters["strides"].kind is inspect.Parameter.KEYWORD_ONLY


def test_an_unknown_gait_override_names_the_key_and_lists_the_valid_ones() -> None:
    with pytest.raises(ConfigError) as raised:
        microgait.run_trial("ypp", 0, strides=1, stride_lenght_m=0.4)
    error = raised.value
    assert error.field == "gait.stride_lenght_m"
    assert "did you mean stride_length_m?" in error.message
    assert all(field in error.message for field in GaitParams.model_fields)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"condition": "sprint"}, "condition"),
        ({"strides": 0}, "strides"),
        ({"distance_m": -1.0}, "distance_m"),
        ({"stride_length_m": -0.4}, "gait.stride_length_m"),
    ],
)
def test_bad_arguments_are_config_errors(kwargs: dict, field: str) -> None:
    with pytest.raises(ConfigError) as raised:
        microgait.run_trial("ypp", 0, **kwargs)
    assert raised.value.field == field


def test_a_robot_is_a_name_a_path_or_a_spec(tmp_path: Path) -> None:
    by_name = microgait.load_robot("rpp")
    path = tmp_path / "mine.toml"
    path.write_text(builtin_path("rpp").read_text(encoding="utf-8"), encoding="utf-8")
    assert microgait.load_robot(path) == by_name
    assert microgait.load_robot(str(path)) == by_name
    assert microgait.load_robot(by_name) is by_name
    with pytest.raises(ConfigError, match="unknown robot"):
        microgait.load_robot("hexapod")
    with pytest.raises(ConfigError, match="must be a name"):
        microgait.load_robot(42)  # type: ignore[arg-type]


def test_conditions_are_the_study_conditions_and_a_copy() -> None:
    conditions = microgait.conditions()
    assert conditions == CONDITIONS and next(iter(conditions)) == "baseline"
    conditions["amble"]["swing_order"] = "trot"
    assert microgait.conditions()["amble"] == {"swing_order": "amble"}
    gait = microgait.gait_params("stride-short", max_base_speed_m_s=0.1)
    assert gait.stride_length_m == 0.3 and gait.max_base_speed_m_s == 0.1
    assert isinstance(gait, microgait.GaitParams)


def test_conditions_of_a_limb_count() -> None:
    quadruped, hexapod = microgait.conditions(4), microgait.conditions(6)
    assert quadruped == CONDITIONS
    assert {"tripod", "ripple", "wave"} <= set(hexapod)
    assert not {"amble", "trot"} & set(hexapod)
    assert set(hexapod) - {"tripod", "ripple", "wave"} == set(CONDITIONS) - {"amble", "trot"}


def test_build_scene_from_a_seed_or_a_course() -> None:
    course = microgait.generate_course(3)
    scene = microgait.build_scene("ypp", course, base_height_m=0.7)
    same = microgait.build_scene("ypp", 3, base_height_m=0.7)
    assert scene.course is course and same.course.seed == 3
    np.testing.assert_array_equal(scene.home_qpos, same.home_qpos)
    data = scene.new_data()
    assert data.qpos[2] == pytest.approx(scene.home_qpos[2])


def test_analyse_stance_from_a_dict_or_a_file(tmp_path: Path) -> None:
    stance = {
        "contacts": [
            {"position": [0.5, 0.4, -0.6], "normal": [0, 0, 1]},
            {"position": [0.5, -0.4, -0.6], "normal": [0, 0, 1]},
            {"position": [-0.5, 0.4, -0.6], "normal": [0, 0, 1]},
        ],
        "wrench": [0, 0, 10, 0, 0, 0],
    }
    path = tmp_path / "stance.json"
    path.write_text(json.dumps(stance), encoding="utf-8")
    from_dict, from_file = microgait.analyse_stance(stance), microgait.analyse_stance(path)
    assert from_dict == from_file
    assert from_dict["n_contacts"] == 3 and from_dict["contains"] is True
    with pytest.raises(ConfigError):
        microgait.analyse_stance({"contacts": []})


def test_plan_stride_from_the_start_stance_and_from_a_runner() -> None:
    plan = microgait.plan_stride("ypp", 0)
    runner = microgait.trial_runner("ypp", 0, record=False)
    again = microgait.plan_stride("ypp", 0, runner.stance)
    assert set(plan.targets) == set(runner.robot.limb_names)
    assert plan.duration_s == again.duration_s
    assert {k: a.id for k, a in plan.targets.items()} == {k: a.id for k, a in again.targets.items()}
    np.testing.assert_array_equal(plan.q, again.q)
    assert plan.q.shape == (len(plan.times), 6 * len(runner.robot.limbs))


def test_run_study_runs_a_study_through_the_api(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import microgait.study.runner as runner

    monkeypatch.setattr(runner, "DEFAULT_TRIAL_FN", "study_fakes:fake_trial")
    summary = microgait.run_study(
        "quick", tmp_path, robots="ypp", conditions=["baseline", "trot"], courses="0:3",
        workers=1, progress=False,
    )  # fmt: skip
    assert summary.total == summary.ran == 6
    assert (tmp_path / "report.md").is_file() and (tmp_path / "trials.csv").is_file()
    again = microgait.run_study(
        "quick", tmp_path, robots="ypp", conditions="baseline,trot", courses="0:3",
        workers=1, progress=False,
    )  # fmt: skip
    assert again.skipped == 6 and again.ran == 0


@pytest.mark.slow
def test_run_trial_returns_the_outcome_metrics_units_and_series(api_trial) -> None:
    result = api_trial
    assert result.outcome == "completed_strides" and not result.success
    assert result.completed_strides == result.strides == 2
    assert result.failure_reason is None
    assert set(result.metrics) <= set(result.units) and set(result.units) == set(UNITS)
    series = result.series
    assert isinstance(series, microgait.TrialSeries)
    assert list(series.keys()) == list(SIGNALS)
    time = series["time"]
    steps = np.diff(time)
    np.testing.assert_allclose(steps[:-1], 0.01, atol=1e-9)  # 100 Hz
    assert 0.0 < steps[-1] <= 0.01 + 1e-9  # the last sample: the trial's end
    assert series.n_samples == pytest.approx(result.sim_steps / 10, abs=2)
    assert series["stride"][0] == 0 and series["stride"][-1] == 1
    frame = series.to_dataframe()
    assert len(frame) == series.n_samples and "joint_position.LF.1" in frame.columns
    quiet = microgait.run_trial("ypp", 0, strides=1, record=False)
    assert quiet.series is None


@pytest.mark.slow
def test_the_cli_trial_is_the_api_trial(api_trial, cli_trial) -> None:
    assert cli_trial.returncode == 0, cli_trial.stderr
    cli = json.loads(cli_trial.stdout)
    api = api_trial.to_dict()
    for key in ("outcome", "strides", "sim_steps", "distance_m", "min_wrench_margin_n"):
        assert cli[key] == api[key], key
    assert cli["metrics"] == api["metrics"]


def _unit_cells(text: str) -> dict[str, str]:
    """Per name in the first cell of a Markdown table row (``| `a`, `b` | unit | ...``), the
    row's second cell."""
    cells = {}
    for line in text.splitlines():
        parts = [p.strip() for p in line.strip().strip("|").split("|")]
        if line.startswith("|") and len(parts) >= 2:
            for name in re.findall(r"`([a-z_]+)`", parts[0]):
                cells.setdefault(name, parts[1])
    return cells


def test_docs_metrics_gives_the_unit_of_every_result_field_and_signal() -> None:
    text = (ROOT / "docs" / "metrics.md").read_text(encoding="utf-8")
    table = _unit_cells(text)
    for name, unit in UNITS.items():
        if name in table:
            assert table[name] == unit, (name, table[name], unit)
        else:
            assert f"`{name}` ({unit}" in text, name
    for name, (unit, _, _) in SIGNALS.items():
        assert table.get(name) == unit, (name, table.get(name), unit)

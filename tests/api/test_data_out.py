"""Data out: ``trial --series`` (Parquet, CSV, NPZ), ``trial --plan-out`` against the shipped
JSON Schema, and the study's ``trials.parquet``."""

from __future__ import annotations

import json
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from api_support import TRIAL, CliTrial, has_pyarrow
from click.testing import CliRunner
from study_fakes import fake_trial

import microgait
from microgait.cli import main
from microgait.execution.plan_export import JOINT_RATE_HZ, plan_schema
from microgait.study.config import apply_overrides, default_study
from microgait.study.executors import SerialExecutor
from microgait.study.runner import run_study

jsonschema = pytest.importorskip("jsonschema", reason="jsonschema is in the dev extra")

ROOT = Path(__file__).resolve().parents[2]


def _no_trial(monkeypatch: pytest.MonkeyPatch) -> None:
    def ran(*args: object, **kwargs: object) -> None:
        raise AssertionError("the trial started before the check")

    monkeypatch.setattr("microgait.execution.session.run_cli_trial", ran)


def _without_pyarrow(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("pyarrow", "pyarrow.parquet"):
        monkeypatch.setitem(sys.modules, name, None)  # import raises ImportError


# -- the schema ----------------------------------------------------------------------------
def test_the_schema_ships_with_the_package_and_is_a_valid_schema() -> None:
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert "schemas/*.json" in pyproject["tool"]["setuptools"]["package-data"]["microgait"]
    schema = plan_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    assert schema["properties"]["format"] == {"const": "microgait.plan"}


# -- --plan-out ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def plan(cli_trial: CliTrial) -> dict:
    assert cli_trial.returncode == 0, cli_trial.stderr
    return json.loads(cli_trial.plan.read_text(encoding="utf-8"))


@pytest.mark.slow
def test_plan_out_follows_the_schema(plan: dict) -> None:
    jsonschema.Draft202012Validator(plan_schema()).validate(plan)
    broken = {**plan, "strides": [{**plan["strides"][0], "targets": None}]}
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(broken, plan_schema())


@pytest.mark.slow
def test_plan_out_holds_every_executed_stride(plan: dict) -> None:
    strides = plan["strides"]
    assert [s["index"] for s in strides] == [0, 1] and all(s["completed"] for s in strides)
    assert plan["robot"] == "ypp" and plan["course_seed"] == 0 and plan["condition"] == "baseline"
    assert {"world", "base", "gripper", "quaternion", "time"} <= set(plan["frames"])
    assert plan["units"]["q_rad"] == "rad" and plan["units"]["position_m"] == "m"
    first, second = strides
    # one stride follows the other in the trial's simulated time
    assert first["start_time_s"] == 0.0
    assert second["start_time_s"] == pytest.approx(first["duration_s"], abs=2e-3)
    # the second stride starts from the anchors the first one grasped
    assert second["start_anchors"] == {k: t["anchor_id"] for k, t in first["targets"].items()}
    limbs = plan["limbs"]
    for stride in strides:
        assert set(stride["targets"]) == set(limbs) == set(stride["swings"])
        joints = stride["joint_trajectory"]
        t = np.array(joints["t_s"])
        assert joints["rate_hz"] == JOINT_RATE_HZ
        np.testing.assert_allclose(np.diff(t)[:-1], 1.0 / JOINT_RATE_HZ, atol=1e-12)
        assert t[0] == 0.0 and t[-1] == pytest.approx(stride["duration_s"])
        assert np.shape(joints["q_rad"]) == np.shape(joints["qd_rad_s"]) == (len(t), 6 * len(limbs))
        assert joints["joint_names"][:2] == [f"{limbs[0]}_j1", f"{limbs[0]}_j2"]
        knots = stride["base_trajectory"]["knots"]
        assert knots[0]["t_s"] == 0.0 and knots[-1]["t_s"] == pytest.approx(stride["duration_s"])
        assert knots[0]["s"] == 0.0 and knots[-1]["s"] == 1.0
        for limb, swing in stride["swings"].items():
            times = swing["stage_times_s"]
            assert times == sorted(times) and times[0] == swing["start_s"]
            assert times[-1] == pytest.approx(swing["end_s"])
            assert [w["t_s"] for w in swing["waypoints"]] == times
            # the swing ends on its target anchor, pressed in by the preload
            target = np.array(stride["targets"][limb]["position_m"])
            end = np.array(swing["waypoints"][-1]["position_m"])
            assert np.linalg.norm(end - target) < 0.1


@pytest.mark.slow
def test_the_first_exported_stride_is_the_api_plan(plan: dict) -> None:
    api = microgait.plan_stride("ypp", 0)
    first = plan["strides"][0]
    assert first["duration_s"] == api.duration_s
    assert first["swing_order"] == list(api.schedule.order)
    assert {k: t["anchor_id"] for k, t in first["targets"].items()} == {
        k: a.id for k, a in api.targets.items()
    }
    # the 50 Hz resampling goes through the planner's own samples (also 50 Hz here)
    np.testing.assert_allclose(first["joint_trajectory"]["q_rad"][0], api.q[0], atol=1e-12)


# -- --series ------------------------------------------------------------------------------
@pytest.mark.slow
def test_series_file_holds_the_api_series(api_trial, cli_trial: CliTrial, tmp_path: Path) -> None:
    assert cli_trial.returncode == 0, cli_trial.stderr
    series = api_trial.series
    flat = series.flat_columns()
    if cli_trial.series.suffix == ".parquet":
        pd = pytest.importorskip("pandas")
        frame = pd.read_parquet(cli_trial.series)
        assert list(frame.columns) == list(flat)
        np.testing.assert_array_equal(frame["margin"].to_numpy(), flat["margin"])
    csv = series.save(tmp_path / "series.csv")
    header = csv.read_text(encoding="utf-8").splitlines()[0].split(",")
    assert header == list(flat)
    table = np.loadtxt(csv, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(table[:, header.index("time")], series["time"])
    npz = np.load(series.save(tmp_path / "series.npz"))
    np.testing.assert_array_equal(npz["joint_torque"], series["joint_torque"])
    assert list(npz["limb_names"]) == series.limb_names


def test_parquet_without_pyarrow_is_a_one_line_error_naming_the_extra(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _no_trial(monkeypatch)
    _without_pyarrow(monkeypatch)
    result = CliRunner().invoke(main, [*TRIAL, "--series", str(tmp_path / "s.parquet")])
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert lines == [
        "microgait: error: --series: writing .parquet needs pyarrow: pip install 'microgait[data]'"
    ]
    assert not (tmp_path / "s.parquet").exists()


@pytest.mark.parametrize("name", ["series.xlsx", "series"])
def test_an_unknown_series_format_is_refused(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _no_trial(monkeypatch)
    result = CliRunner().invoke(main, [*TRIAL, "--series", str(tmp_path / name)])
    assert result.exit_code == 2
    (line,) = result.stderr.strip().splitlines()
    assert line.startswith("microgait: error: --series: unknown format") and ".parquet" in line


# -- the study's trials.parquet ------------------------------------------------------------
def _small_study(out: Path) -> None:
    study = apply_overrides(
        default_study(), robots="ypp", conditions="baseline,trot", courses="0:3"
    )
    run_study(study, out, executor=SerialExecutor(), trial_fn=fake_trial, progress=False)


@pytest.mark.skipif(not has_pyarrow(), reason="needs the data extra (pyarrow)")
def test_the_study_writes_trials_parquet_next_to_trials_csv(tmp_path: Path) -> None:
    pd = pytest.importorskip("pandas")
    _small_study(tmp_path)
    parquet = pd.read_parquet(tmp_path / "trials.parquet")
    csv = pd.read_csv(tmp_path / "trials.csv")
    assert list(parquet.columns) == list(csv.columns) and len(parquet) == len(csv) == 6
    assert list(parquet["key"]) == list(csv["key"])
    np.testing.assert_allclose(parquet["wb_force_rms"], csv["wb_force_rms"], equal_nan=True)
    assert "trials.parquet" in (tmp_path / "report.md").read_text(encoding="utf-8")


def test_without_pyarrow_the_study_writes_only_trials_csv(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _without_pyarrow(monkeypatch)
    _small_study(tmp_path)
    assert (tmp_path / "trials.csv").is_file() and not (tmp_path / "trials.parquet").exists()

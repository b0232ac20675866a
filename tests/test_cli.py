"""The CLI: JSON outputs, MJCF export, and one-line errors with exit code 2."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import mujoco
import pytest

from microgait.robots import builtin_path


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "microgait.cli", *args],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def assert_one_line_error(result: subprocess.CompletedProcess, *words: str) -> None:
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr
    for word in words:
        assert word in lines[0]


def test_course_json() -> None:
    result = run("course", "--seed", "3", "--json")
    assert result.returncode == 0
    data = json.loads(result.stdout)
    assert data["seed"] == 3
    first = data["anchors"][0]
    assert set(first) == {"id", "pair", "side", "position", "quaternion"}
    assert first["side"] in ("left", "right") and len(first["quaternion"]) == 4


def test_scene_writes_loadable_mjcf(tmp_path: Path) -> None:
    out = tmp_path / "world.xml"
    result = run("scene", "--robot", "rpp", "--course-seed", "1", "--out", str(out))
    assert result.returncode == 0, result.stderr
    model = mujoco.MjModel.from_xml_path(str(out))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(
        model, data, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    )
    mujoco.mj_forward(model, data)
    assert data.ncon == 20
    assert model.nu == 28


@pytest.mark.parametrize("command", [[], ["course"], ["scene"]])
def test_help(command: list[str]) -> None:
    result = run(*command, "--help")
    assert result.returncode == 0 and "Usage" in result.stdout


@pytest.mark.parametrize(
    "args, words",
    [
        (["course", "--seed", "-3"], ["--seed", "non-negative"]),
        (["course", "--seed", "2.5"], ["--seed"]),
        (["course"], ["--seed"]),
        (
            ["scene", "--robot", "hexapod9", "--course-seed", "1", "--out", "x.xml"],
            ["robot", "hexapod9"],
        ),
        (["scene", "--robot", "ypp", "--course-seed", "x", "--out", "x.xml"], ["--course-seed"]),
        (["frobnicate"], ["frobnicate"]),
    ],
)
def test_bad_values_are_one_line_errors(args: list[str], words: list[str]) -> None:
    assert_one_line_error(run(*args), *words)


def test_malformed_and_invalid_robot_toml(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("name = 'x'\n[base\n")
    assert_one_line_error(
        run("scene", "--robot", str(bad), "--course-seed", "1", "--out", str(tmp_path / "o.xml")),
        "malformed TOML",
    )
    negative = tmp_path / "neg.toml"
    negative.write_text(
        builtin_path("ypp").read_text().replace("mass_kg = 200.0", "mass_kg = -200.0")
    )
    assert_one_line_error(
        run(
            "scene",
            "--robot",
            str(negative),
            "--course-seed",
            "1",
            "--out",
            str(tmp_path / "o.xml"),
        ),
        "base.mass_kg",
    )
    missing = tmp_path / "nope.toml"
    assert_one_line_error(
        run(
            "scene", "--robot", str(missing), "--course-seed", "1", "--out", str(tmp_path / "o.xml")
        ),
        "not found",
    )


@pytest.mark.slow
def test_bench_reports_every_figure() -> None:
    result = run("bench", "--repeats", "1", "--no-parallel", "--memory-trials", "4", "--json")
    assert result.returncode == 0, result.stderr
    figures = json.loads(result.stdout)
    for key in (
        "bare_step_us",
        "physics_step_us",
        "contact_free_step_us",
        "trial_step_us",
        "plan_stride_ms",
        "score_orders_ms",
        "trials_per_core_hour",
    ):
        stats = figures[key]
        assert 0.0 < stats["min"] <= stats["median"] <= stats["max"] < float("inf"), key
    # one repeat: each ratio is the quotient of the figures measured (no timing is asserted)
    med = {
        key: figures[key]["median"]
        for key in ("bare_step_us", "physics_step_us", "contact_free_step_us", "trial_step_us")
    }
    assert figures["floor_ratio"]["median"] == pytest.approx(
        med["trial_step_us"] / med["physics_step_us"], rel=1e-12
    )
    assert figures["sensor_overhead_ratio"]["median"] == pytest.approx(
        med["bare_step_us"] / med["physics_step_us"], rel=1e-12
    )
    assert 0.0 < figures["planning_share"]["median"] < 1.0
    # progress on stderr, one line per stage (logs are not silent for minutes)
    assert "bench: repeat 1/1" in result.stderr and "memory growth" in result.stderr
    assert figures["overhead_ratio"]["median"] == pytest.approx(
        med["trial_step_us"] / med["bare_step_us"], rel=1e-12
    )
    assert figures["contact_ratio"]["median"] == pytest.approx(
        med["bare_step_us"] / med["contact_free_step_us"], rel=1e-12
    )
    # this process imported MuJoCo, numpy and scipy and built scenes: tens of MB at least,
    # and less than the machine has
    assert 50.0 < figures["peak_rss_mb"] < 24 * 1024
    assert math.isfinite(figures["rss_growth_mb_per_100_trials"])


def test_bench_rejects_an_unknown_robot() -> None:
    assert_one_line_error(run("bench", "--robot", "nope"), "--robot")

"""The command line, round two (issue 15): no GLFW dump without a display, outputs checked
before the trial, a plain remote scheduler refused, an empty study file refused, bare
``microgait`` is help, ``--set`` numbers are plain ASCII, impossible robots refused.

Each test reproduced its defect before the fix; none runs a trial to the end.
"""

from __future__ import annotations

import copy
import subprocess
import time
import tomllib
from pathlib import Path
from typing import Any

import pytest
from reliability_support import (
    FAKE_SLEEP_ENV,
    FIGURES,
    assert_names_field,
    error_line,
    invoke,
    ledger_rows,
    microgait_command,
    toml_dumps,
)

from microgait.robots import builtin_path

YPP: dict[str, Any] = tomllib.loads(builtin_path("ypp").read_text(encoding="utf-8"))
TRIAL = ["trial", "--robot", "ypp", "--course-seed", "0", "--strides", "1", "--json"]
#: Longest a refused command may take [s]: it must not run the trial first.
FAST_S = 20.0


@pytest.fixture(autouse=True)
def _no_trial(monkeypatch: pytest.MonkeyPatch) -> None:
    """A trial that starts is a failure here: every check must come before it."""

    def ran(*args: object, **kwargs: object) -> None:
        raise AssertionError("the trial started before the check")

    monkeypatch.setattr("microgait.execution.session.run_cli_trial", ran)


def _quick(args: list[str]) -> str:
    started = time.perf_counter()
    line = error_line(*invoke(args))
    assert time.perf_counter() - started < FAST_S, "too slow for a refusal"
    FIGURES["round two: refused CLI calls"] += 1
    return line


# -- item 17: --view without a display ----------------------------------------------------
def test_view_without_a_display_is_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    line = _quick([*TRIAL[:-1], "--view"])
    assert_names_field(line, "--view")
    assert "display" in line


def test_view_without_a_display_in_a_real_process(tmp_path: Path) -> None:
    env = {
        k: v for k, v in __import__("os").environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")
    }
    proc = subprocess.run(
        [*microgait_command(), *TRIAL[:-1], "--view"],
        capture_output=True, text=True, timeout=120, env=env, cwd=tmp_path, check=False,
    )  # fmt: skip
    assert_names_field(error_line(proc.returncode, proc.stderr), "--view")
    assert "GLFW" not in proc.stderr


# -- item 18: outputs checked before the trial -----------------------------------------------
@pytest.mark.parametrize("flag", ["--plot", "--video"])
@pytest.mark.parametrize("where", ["missing folder", "a directory"])
def test_unwritable_plot_and_video_paths_fail_before_the_trial(
    tmp_path: Path, flag: str, where: str
) -> None:
    path = tmp_path / "no" / "such" / "x.png" if where == "missing folder" else tmp_path
    assert_names_field(_quick([*TRIAL, flag, str(path)]), flag)


# -- item 18: bare microgait ----------------------------------------------------------------
def test_bare_microgait_prints_help(tmp_path: Path) -> None:
    proc = subprocess.run(
        microgait_command(), capture_output=True, text=True, timeout=60, cwd=tmp_path, check=False
    )
    assert proc.returncode in (0, 2), proc
    assert "Usage:" in proc.stdout and "Commands:" in proc.stdout, proc.stdout
    assert "error" not in proc.stderr, proc.stderr


# -- item 18: --set numbers ------------------------------------------------------------------
@pytest.mark.parametrize(
    "raw", ["1_0000", "0_5", "٠.٥", "０.５", "1e1_0", "0x10", "½", "1.5\u200b"]
)
def test_set_numbers_are_ascii(raw: str) -> None:
    from microgait.errors import ConfigError
    from microgait.planning.gait import parse_set_option

    with pytest.raises(ConfigError) as caught:
        parse_set_option([f"stride_length_m={raw}"])
    assert caught.value.field == "--set stride_length_m"
    line = _quick([*TRIAL, "--set", f"stride_length_m={raw}"])
    assert_names_field(line, "--set stride_length_m")


@pytest.mark.parametrize(("raw", "value"), [("0.4", 0.4), ("+.5", 0.5), ("4e-1", 0.4), ("1", 1.0)])
def test_set_takes_plain_numbers(raw: str, value: float) -> None:
    from microgait.planning.gait import parse_set_option

    assert parse_set_option([f"stride_length_m={raw}"]) == {"stride_length_m": value}


# -- item 18: physically impossible robots -------------------------------------------------------
def _robot(tmp_path: Path, data: dict[str, Any]) -> list[str]:
    path = tmp_path / "robot.toml"
    path.write_text(toml_dumps(data), encoding="utf-8")
    return ["scene", "--robot", str(path), "--course-seed", "0", "--out", str(tmp_path / "w.xml")]


def test_limbs_on_one_mount_point_are_refused(tmp_path: Path) -> None:
    data = copy.deepcopy(YPP)
    first = data["limbs"][0]
    data["limbs"] = [
        {**first, "name": f"L{i}", "side": "left" if i % 2 else "right"} for i in range(7)
    ]
    assert_names_field(_quick(_robot(tmp_path, data)), "limbs.1.mount_position_m")
    assert not (tmp_path / "w.xml").exists()


def test_a_peripheral_ring_beyond_the_gripper_is_refused(tmp_path: Path) -> None:
    data = copy.deepcopy(YPP)
    data["gripper"]["peripheral_ring_radius_m"] = 100.0
    assert_names_field(_quick(_robot(tmp_path, data)), "gripper.peripheral_ring_radius_m")


def test_the_builtin_robots_are_possible() -> None:
    from microgait.robots import BUILTIN_ROBOTS, load_robot

    for name in BUILTIN_ROBOTS:
        load_robot(name)


# -- item 16: an empty study file ------------------------------------------------------------
@pytest.mark.parametrize("text", ["", "# nothing yet\n", "[study]\n", "\n[study]  # soon\n\n"])
def test_an_empty_study_file_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, text: str
) -> None:
    monkeypatch.setattr(  # should the 1600-trial paper study start, it runs fake trials
        "microgait.study.runner.DEFAULT_TRIAL_FN", "reliability_support:fast_fake_trial"
    )
    monkeypatch.setenv(FAKE_SLEEP_ENV, "0")
    config = tmp_path / "study.toml"
    config.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    line = _quick(["study", "--config", str(config), "--out", str(out)])
    assert_names_field(line, str(config))
    assert "--paper" in line, line
    assert ledger_rows(out) == 0 and not out.exists()


def test_the_paper_study_is_asked_for_by_name() -> None:
    from microgait.cli import main

    (paper,) = [p for p in main.commands["study"].params if p.name == "paper"]
    assert paper.is_flag


# -- item 15: a plain-TCP remote scheduler ---------------------------------------------------
@pytest.mark.parametrize(
    "address", ["tcp://10.1.2.3:8786", "tcp://cluster.example.org", "node7:8786"]
)
def test_a_plain_remote_scheduler_is_refused_without_insecure(tmp_path: Path, address: str) -> None:
    args = ["study", "--quick", "--executor", "dask", "--scheduler", address,
            "--out", str(tmp_path / "o")]  # fmt: skip
    line = _quick(args)
    assert_names_field(line, "--scheduler")
    assert "--insecure" in line and "tls://" in line, line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "address", ["tcp://127.0.0.1:8786", "tcp://localhost:8786", "tcp://[::1]:8786", "127.0.0.2"]
)
def test_a_loopback_scheduler_needs_no_tls(address: str) -> None:
    from microgait.study.dask_executor import check_scheduler_security, parse_scheduler_address

    check_scheduler_security(parse_scheduler_address(address), tls=False, insecure=False)


def test_insecure_allows_a_plain_remote_scheduler_with_a_warning(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from microgait.study.dask_executor import check_scheduler_security

    check_scheduler_security("tcp://10.1.2.3:8786", tls=False, insecure=True)
    assert "unencrypted" in capsys.readouterr().err

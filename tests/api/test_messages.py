"""Logs and messages: study progress in a log, trial progress only on a terminal, Ctrl-C on a
study, ``--set`` and ``--help`` texts, output paths checked before the trial, and
``completed_strides`` for ``--strides N``."""

from __future__ import annotations

import os
import pty
import re
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from api_support import CLI, STUDY_TESTS, TRIAL
from click.testing import CliRunner
from study_fakes import fake_trial

import microgait.study.runner as runner
from microgait.cli import main
from microgait.errors import StudyInterrupted
from microgait.planning.gait import ALL_CONDITIONS, GaitParams
from microgait.study.config import apply_overrides, default_study
from microgait.study.executors import SerialExecutor

SRC = Path(__file__).resolve().parents[2] / "src"
#: A progress line of a study in a log.
PROGRESS_LINE = re.compile(r"study: (\d+)/(\d+) trials done \((\d+) failed\), \S+ elapsed, ETA \S+")


@pytest.fixture
def no_trial(monkeypatch: pytest.MonkeyPatch) -> None:
    """A trial that starts is a failure: every check must come before it."""

    def ran(*args: object, **kwargs: object) -> None:
        raise AssertionError("the trial started before the check")

    monkeypatch.setattr("microgait.execution.session.run_cli_trial", ran)


def one_error_line(result) -> str:
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    return lines[0]


# -- --set and --help ----------------------------------------------------------------------
@pytest.mark.parametrize("command", [TRIAL, ["probe-monitor", "--probes", "1"]])
def test_an_unknown_set_key_lists_the_valid_keys(command: list[str], no_trial) -> None:
    line = one_error_line(CliRunner().invoke(main, [*command, "--set", "stride_len=0.4"]))
    assert line.startswith("microgait: error: --set stride_len: unknown gait parameter")
    assert "did you mean stride_length_m?" in line
    listed = line.split("valid keys: ", 1)[1].rstrip(")").split(", ")
    assert listed == list(GaitParams.model_fields)


def test_a_known_set_key_with_a_bad_value_still_names_the_key(no_trial) -> None:
    line = one_error_line(CliRunner().invoke(main, [*TRIAL, "--set", "stride_length_m=abc"]))
    assert line.startswith("microgait: error: --set stride_length_m: must be a number")


@pytest.mark.parametrize(
    ("command", "option"), [("trial", "--condition"), ("study", "--conditions")]
)
def test_help_lists_the_conditions(command: str, option: str) -> None:
    result = CliRunner().invoke(main, [command, "--help"])
    assert result.exit_code == 0
    text = re.sub(r"-\s+", "-", " ".join(result.output.split()))  # help text wraps, at "-" too
    assert option in text
    for name in ALL_CONDITIONS:
        assert name in text, name
    assert "tripod (6 limbs)" in text and "amble (4 limbs)" in text


# -- output paths are checked before the trial ---------------------------------------------
@pytest.mark.parametrize("flag", ["--plot", "--video", "--series", "--plan-out"])
@pytest.mark.parametrize("where", ["missing folder", "a directory", "a file as its folder"])
def test_output_paths_are_checked_before_the_trial(
    flag: str, where: str, tmp_path: Path, no_trial
) -> None:
    suffix = {"--plot": ".png", "--video": ".mp4", "--series": ".csv", "--plan-out": ".json"}
    if where == "missing folder":
        path = tmp_path / "nowhere" / f"out{suffix[flag]}"
    elif where == "a directory":
        path = tmp_path / f"folder{suffix[flag]}"
        path.mkdir()
    else:
        (tmp_path / "file").write_text("", encoding="utf-8")
        path = tmp_path / "file" / f"out{suffix[flag]}"
    line = one_error_line(CliRunner().invoke(main, [*TRIAL, flag, str(path)]))
    assert line.startswith(f"microgait: error: {flag}: "), line


# -- trial progress ------------------------------------------------------------------------
def _trial_on_a_terminal(*flags: str) -> tuple[str, str]:
    """Run a one-stride trial with stderr on a pseudo-terminal: (stdout, terminal text)."""
    leader, follower = pty.openpty()
    try:
        proc = subprocess.Popen(
            [*CLI, *TRIAL[:-1], "1", *flags],
            stdout=subprocess.PIPE,
            stderr=follower,
            text=True,
        )
        os.close(follower)
        follower = -1
        chunks = []
        while True:
            try:
                chunk = os.read(leader, 4096)
            except OSError:  # the terminal closed: the trial is over
                break
            if not chunk:
                break
            chunks.append(chunk)
        stdout = proc.stdout.read()
        assert proc.wait(timeout=300) == 0
    finally:
        os.close(leader)
        if follower >= 0:
            os.close(follower)
    return stdout, b"".join(chunks).decode(errors="replace")


@pytest.mark.slow
def test_trial_progress_only_on_a_terminal_and_not_with_quiet() -> None:
    logged = subprocess.run(
        [*CLI, *TRIAL[:-1], "1"], capture_output=True, text=True, timeout=300, check=True
    )
    assert logged.stderr == ""  # a log gets no \r progress
    # with --strides N the result says completed_strides, not a traversal or a success
    first = logged.stdout.splitlines()[0]
    assert first == "ypp / baseline / course 0: completed_strides (1; no traversal)"
    stdout, terminal = _trial_on_a_terminal()
    assert "\r  distance" in terminal and "stride" in terminal
    assert stdout.splitlines()[0] == first
    _, quiet = _trial_on_a_terminal("--quiet")
    assert "distance" not in quiet


# -- study progress in a log ---------------------------------------------------------------
def _study(courses: str):
    return apply_overrides(
        default_study(), robots="ypp", conditions="baseline,trot", courses=courses
    )


def _failures(out: Path) -> int:
    with sqlite3.connect(out / "trials.sqlite") as conn:
        return conn.execute("SELECT COUNT(*) FROM trials WHERE NOT success").fetchone()[0]


def test_study_progress_in_a_log_is_a_line_every_tenth(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    runner.run_study(
        _study("0:10"), tmp_path, executor=SerialExecutor(), trial_fn=fake_trial, report=False
    )
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "study: 20 trials to run"
    matches = [PROGRESS_LINE.fullmatch(line) for line in err[1:]]
    assert all(matches), err
    assert [int(m[1]) for m in matches] == [2, 4, 6, 8, 10, 12, 14, 16, 18, 20]
    assert all(int(m[2]) == 20 for m in matches)
    assert int(matches[-1][3]) == _failures(tmp_path) > 0
    assert err[-1].endswith("ETA 0s")


def test_study_progress_in_a_log_comes_at_least_every_30_s(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(runner, "LOG_EVERY_S", 0.0)  # every trial is "30 s" after the last line
    runner.run_study(
        _study("0:10"), tmp_path, executor=SerialExecutor(), trial_fn=fake_trial, report=False
    )
    lines = capsys.readouterr().err.splitlines()[1:]
    assert [int(PROGRESS_LINE.fullmatch(line)[1]) for line in lines] == list(range(1, 21))


def test_no_progress_prints_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    runner.run_study(
        _study("0:3"), tmp_path, executor=SerialExecutor(), trial_fn=fake_trial, report=False,
        progress=False,
    )  # fmt: skip
    assert capsys.readouterr().err == ""


# -- Ctrl-C on a study ---------------------------------------------------------------------
DRIVER = textwrap.dedent(
    """
    import sys
    import microgait.study.runner as runner
    runner.DEFAULT_TRIAL_FN = "study_fakes:slow_fake_trial"
    from microgait.cli import main
    main(["study", "--robots", "ypp", "--conditions", "baseline,trot", "--courses", "0:12",
          "--out", sys.argv[1], "--workers", "2"])
    """
)
N_TRIALS = 24


def _rows(out: Path) -> int:
    try:
        with sqlite3.connect(f"file:{out / 'trials.sqlite'}?mode=ro", uri=True) as conn:
            return conn.execute("SELECT COUNT(*) FROM trials").fetchone()[0]
    except sqlite3.OperationalError:
        return 0


def _driver(out: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(SRC), str(STUDY_TESTS)])}
    return subprocess.Popen(
        [sys.executable, "-c", DRIVER, str(out)],
        env=env,
        start_new_session=True,  # its own process group, as a terminal's foreground job
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="process groups, signals")
def test_ctrl_c_says_how_many_trials_are_saved_and_rerunning_resumes(tmp_path: Path) -> None:
    out = tmp_path / "study"
    proc = _driver(out)
    deadline = time.monotonic() + 120
    while _rows(out) < 2:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the study recorded no trial"
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: the driver and its workers
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGINT, stderr
    assert "Traceback" not in stderr
    last = stderr.strip().splitlines()[-1]
    saved = _rows(out)
    assert 2 <= saved < N_TRIALS
    assert last == (
        f"microgait: interrupted by SIGINT (Ctrl-C): {saved} of {N_TRIALS} trials saved in "
        f"{out} ({saved} run now); run the same command again to resume"
    )
    again = _driver(out)
    stdout, stderr = again.communicate(timeout=300)
    assert again.returncode == 0, stderr
    assert stdout.startswith(f"{N_TRIALS} trials ({saved} already done, {N_TRIALS - saved} run)"), (
        stdout
    )
    assert stderr.splitlines()[0] == f"study: {N_TRIALS - saved} trials to run"


def test_ctrl_c_while_the_report_is_written_says_the_trials_are_saved(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def interrupted_report(*args: object, **kwargs: object) -> list[Path]:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(5)  # the handler raises first
        raise AssertionError("SIGINT was not handled")

    monkeypatch.setattr("microgait.study.report.write_report", interrupted_report)
    with pytest.raises(StudyInterrupted) as raised:
        runner.run_study(
            _study("0:2"), tmp_path, executor=SerialExecutor(), trial_fn=fake_trial,
            progress=False,
        )  # fmt: skip
    message = str(raised.value)
    assert raised.value.signum == signal.SIGINT
    assert message == (
        f"interrupted by SIGINT (Ctrl-C) while writing the report: 4 of 4 trials saved in "
        f"{tmp_path}; run `microgait report {tmp_path}` (or the same command again) to write "
        f"the report"
    )

"""Shared helpers of the reliability tests: input writers, error-line checks, fake trials.

The fake trial functions are module level so that worker processes (``spawn``) can import
them: pytest puts this directory on ``sys.path`` and spawned workers inherit the parent's
``sys.path``.
"""

from __future__ import annotations

import hashlib
import math
import os
import sqlite3
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

#: Inputs run per figure of the report (printed at the end of the session by conftest.py).
FIGURES: Counter[str] = Counter()

#: Environment variable: seconds a fast fake trial sleeps (default FAKE_SLEEP_S).
FAKE_SLEEP_ENV = "MICROGAIT_RELIABILITY_FAKE_SLEEP_S"
#: Environment variable: file that fake trials append their label to when they start.
FAKE_LOG_ENV = "MICROGAIT_RELIABILITY_FAKE_LOG"
#: Default sleep of a fake trial [s]: long enough to look like work to the pool.
FAKE_SLEEP_S = 0.01
#: Course of the job that the wrappers below make diverge or hang.
BAD_COURSE = 1
#: Simulated time at which the diverging wrapper writes NaN into the state [s].
INJECT_AT_S = 0.3
#: How long the hanging fake sleeps [s] ("forever" for any test).
HANG_S = 3600.0


# -- writing inputs -------------------------------------------------------------------------
def toml_string(text: str) -> str:
    """A TOML basic string: quotes, backslashes and control characters (incl. DEL) escaped."""
    out = []
    for ch in text:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def toml_value(value: Any) -> str:
    """A TOML literal of ``value`` (str, bool, int, float incl. nan/inf, list, dict)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return toml_string(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        items = ", ".join(f"{toml_string(str(k))} = {toml_value(v)}" for k, v in value.items())
        return "{" + items + "}"
    raise TypeError(f"no TOML form for {type(value).__name__}")


def toml_dumps(data: dict[str, Any]) -> str:
    """A TOML document of ``data``: top-level scalars first, then one table per dict value
    (nested dicts one level down become ``[a."b"]`` tables, deeper ones inline tables)."""
    q = toml_string
    lines = [f"{q(k)} = {toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for key, table in data.items():
        if not isinstance(table, dict):
            continue
        lines.append(f"[{q(key)}]")
        subtables = {k: v for k, v in table.items() if isinstance(v, dict)}
        lines += [f"{q(k)} = {toml_value(v)}" for k, v in table.items() if k not in subtables]
        for name, sub in subtables.items():
            lines.append(f"[{q(key)}.{q(name)}]")
            lines += [f"{q(k)} = {toml_value(v)}" for k, v in sub.items()]
    return "\n".join(lines) + "\n"


# -- checking errors -------------------------------------------------------------------------
def escaped(text: str) -> str:
    """``text`` as the CLI prints it in an error line (non-printable characters escaped)."""
    return "".join(ch if ch.isprintable() else ascii(ch)[1:-1] for ch in text)


def error_line(exit_code: int, stderr: str) -> str:
    """The single error line of a failed CLI call; asserts exit code 2 and no traceback."""
    assert exit_code == 2, f"exit code {exit_code}, stderr {stderr!r}"
    assert "Traceback" not in stderr, stderr
    lines = stderr.splitlines()
    assert len(lines) == 1, f"{len(lines)} stderr lines: {stderr!r}"
    assert lines[0].startswith("microgait: error: "), lines[0]
    return lines[0]


def assert_names_field(line: str, field: str, *, prefix: bool = False) -> None:
    """The error line names ``field`` as ``<field>: <problem>`` (``prefix``: or a sub-field
    of it, such as ``study.courses.2`` for ``study.courses``)."""
    text = line.removeprefix("microgait: error: ")
    want = escaped(field)
    if prefix:
        assert text.startswith(want), f"expected field {want!r} in {line!r}"
        rest = text[len(want) :]
        assert rest.startswith((":", ".")), f"expected field {want!r} in {line!r}"
    else:
        assert text.startswith(want + ": "), f"expected field {want!r} in {line!r}"


def microgait_command() -> list[str]:
    """The installed ``microgait`` entry point of this interpreter's environment (or
    ``python -m microgait.cli`` where the script is missing)."""
    script = Path(sys.executable).with_name("microgait")
    return [str(script)] if script.exists() else [sys.executable, "-m", "microgait.cli"]


def invoke(args: list[str]) -> tuple[int, str]:
    """Run the CLI in this process; (exit code, stderr). Any exception but SystemExit is a
    crash that a user would see as a traceback."""
    from click.testing import CliRunner

    from microgait.cli import main

    result = CliRunner().invoke(main, args, catch_exceptions=True)
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise AssertionError(f"{args!r} raised {result.exception!r}") from result.exception
    return result.exit_code, result.stderr


def ledger_rows(out_dir: Path) -> int:
    """Rows of a study directory's ledger (0 when there is none)."""
    path = Path(out_dir) / "trials.sqlite"
    if not path.exists():
        return 0
    conn = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=10)
    try:
        return int(conn.execute("SELECT COUNT(*) FROM trials").fetchone()[0])
    except sqlite3.OperationalError:  # no table yet
        return 0
    finally:
        conn.close()


# -- fake and wrapped trial functions ---------------------------------------------------------
def _digest(*parts: object) -> int:
    return int(hashlib.sha256("|".join(map(str, parts)).encode()).hexdigest()[:15], 16)


def fast_fake_trial(job: dict[str, Any]) -> dict[str, Any]:
    """A deterministic stand-in for a trial: every value follows from the job's labels and
    seeds; about one trial in five fails. Logs its label to $FAKE_LOG_ENV when set."""
    label = f"{job['robot_name']}/{job['condition']}/{job['course_seed']}"
    log = os.environ.get(FAKE_LOG_ENV)
    if log:
        with open(log, "a", encoding="utf-8") as handle:
            handle.write(label + "\n")
    time.sleep(float(os.environ.get(FAKE_SLEEP_ENV, FAKE_SLEEP_S)))
    from microgait.study.results import METRIC_NAMES

    h = _digest(label, job["study_seed"])
    rng = np.random.default_rng(h)
    success = h % 5 != 0
    values = rng.uniform(0.5, 5.0, size=len(METRIC_NAMES))
    return {
        "robot": job["robot_name"],
        "condition": job["condition"],
        "course_seed": job["course_seed"],
        "success": success,
        "failure_reason": None if success else ("planning", "grasp_lost", "timeout")[h % 3],
        "failure_detail": None if success else f"fake failure {h % 1000}",
        "distance_m": 10.0 if success else float(h % 97) / 10.0,
        "traversal_time_s": float(values[-1] * 20.0),
        "strides": int(h % 17 + 5),
        "sim_steps": int(h % 50_000),
        "wall_time_s": float(h % 400) / 100.0,
        "params": job["params"],
        "versions": {"microgait": "fake", "mujoco": "fake", "numpy": np.__version__},
        "metrics": {name: (float(v) if success else None) for name, v in zip(METRIC_NAMES, values)},
    }


def hanging_trial(job: dict[str, Any]) -> dict[str, Any]:
    """Hangs (sleeps HANG_S) on course BAD_COURSE; a fast fake trial otherwise."""
    if job["course_seed"] == BAD_COURSE:
        time.sleep(HANG_S)
    return fast_fake_trial(job)


def nan_injector(field: str, at_s: float = INJECT_AT_S, value: float = math.nan):
    """A frame callback that writes ``value`` (NaN) into all of ``data.<field>`` once, at
    sim time ``at_s``.

    Returns (callback, record): ``record["t"]`` is the sim time of the write.
    """
    record: dict[str, float] = {}

    def callback(model, data) -> None:
        if "t" not in record and data.time >= at_s:
            getattr(data, field)[:] = value
            record["t"] = float(data.time)

    return callback, record


def diverging_trial(job: dict[str, Any]) -> dict[str, Any]:
    """The real trial of ``job``; on course BAD_COURSE NaN is written into ``qvel`` at
    INJECT_AT_S of simulated time (the trial must end ``diverged``)."""
    from microgait.execution.trial import TrialOptions, run_trial, run_trial_job
    from microgait.planning.gait import gait_from_dict
    from microgait.robots.spec import robot_from_dict

    if job["course_seed"] != BAD_COURSE:
        return run_trial_job(job)
    callback, _ = nan_injector("qvel")
    options = TrialOptions(
        wall_time_budget_s=job.get("wall_time_budget_s"),
        sim_time_budget_s=job.get("sim_time_budget_s"),
        traversal_m=float(job["traversal_m"]),
        frame_callback=callback,
        frame_rate_hz=1000.0,
    )
    result = run_trial(
        robot_from_dict(job["robot"]),
        int(job["course_seed"]),
        gait_from_dict(job["params"]),
        job["condition"],
        options,
    ).to_dict()
    result["robot"] = job["robot_name"]
    return result

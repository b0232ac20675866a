"""``microgait study --executor dask``: option errors, the missing extra, and a real study."""

from __future__ import annotations

import json
import os
import socket
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from microgait.study.ledger import ledger_path

#: A real study small enough for CI: 1 course x 2 robots x 1 condition, 0.3 m each.
TINY_STUDY = """\
[study]
name = "tiny"
courses = [0]
robots = ["ypp", "rpp"]
traversal_m = 0.3

[conditions.baseline]
"""
#: Result fields that measure the machine, not the trial.
MACHINE_FIELDS = ("wall_time_s",)


def run_cli(*args: str, env: dict[str, str] | None = None, timeout: float = 60):
    return subprocess.run(
        [sys.executable, "-m", "microgait.cli", *args],
        check=False,
        capture_output=True,
        text=True,
        timeout=timeout,
        env={**os.environ, **(env or {})},
    )


def assert_one_line_error(result: subprocess.CompletedProcess, *words: str) -> None:
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("microgait: error: ")
    for word in words:
        assert word in lines[0], lines[0]


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def test_help_lists_the_executor_options() -> None:
    result = run_cli("study", "--help")
    assert result.returncode == 0
    for option in (
        "--executor [local|dask]",
        "--scheduler ADDRESS",
        "--tls-ca",
        "--tls-cert",
        "--tls-key",
    ):
        assert option in result.stdout


@pytest.mark.parametrize(
    "args, words",
    [
        (["--executor", "ray"], ["--executor", "ray"]),
        (["--scheduler", "tcp://head:8786"], ["--scheduler", "needs --executor dask"]),
        (["--tls-ca", "ca.pem"], ["--tls-ca", "needs --executor dask"]),
        (["--executor", "dask", "--scheduler", "http://head:8786"], ["--scheduler", "tcp://"]),
        (["--executor", "dask", "--scheduler", "tcp://head:99999"], ["--scheduler", "port"]),
        (["--executor", "dask", "--scheduler", "tls://head:8786"], ["--scheduler", "--tls-ca"]),
        (["--executor", "dask", "--tls-ca", "ca.pem"], ["--tls-cert", "needed with --tls-ca"]),
        (["--executor", "dask", "--scheduler", "tcp://head:8786", "--workers", "4"], ["--workers"]),
    ],
)
def test_bad_options_are_one_line_errors(args: list[str], words: list[str], tmp_path: Path) -> None:
    assert_one_line_error(run_cli("study", "--out", str(tmp_path / "out"), *args), *words)


def test_unreachable_scheduler_is_one_line_error(tmp_path: Path) -> None:
    address = f"tcp://127.0.0.1:{free_port()}"
    result = run_cli(
        "study",
        "--executor",
        "dask",
        "--scheduler",
        address,
        "--out",
        str(tmp_path / "out"),
        env={"DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "1s"},
    )
    assert_one_line_error(result, "--scheduler", f"cannot connect to {address}")


def test_dask_without_the_extra_is_one_line_error(tmp_path: Path) -> None:
    no_dask = (
        "import sys; sys.modules['distributed'] = None; from microgait.cli import main; main()"
    )
    result = subprocess.run(
        [sys.executable, "-c", no_dask, "study", "--executor", "dask", "--out", str(tmp_path)],
        check=False,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert_one_line_error(result, "--executor", "pip install 'microgait[cluster]'")


def test_base_install_never_imports_dask() -> None:
    code = (
        "import sys, microgait.cli, microgait.study.runner, microgait.study.dask_executor\n"
        "print([m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')])"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], check=False, capture_output=True, text=True
    )
    assert result.stdout.strip() == "[]", result.stderr


def ledger_results(out: Path) -> dict[str, dict]:
    """Every stored result by key, less the fields that measure the machine."""
    conn = sqlite3.connect(f"file:{ledger_path(out)}?mode=ro", uri=True)
    try:
        rows = conn.execute("SELECT key, result_json FROM trials").fetchall()
    finally:
        conn.close()
    results = {}
    for key, text in rows:
        result = json.loads(text)  # floats round-trip exactly: == is bit for bit
        for name in MACHINE_FIELDS:
            result.pop(name)
        results[key] = result
    assert len(results) == len(rows)
    return results


@pytest.mark.slow
def test_real_study_same_ledger_on_dask_and_local(tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    config = tmp_path / "tiny.toml"
    config.write_text(TINY_STUDY)
    outs = {}
    for executor in ("local", "dask"):
        outs[executor] = tmp_path / executor
        result = run_cli(
            "study",
            "--config",
            str(config),
            "--workers",
            "2",
            "--executor",
            executor,
            "--out",
            str(outs[executor]),
            "--no-progress",
            timeout=300,
        )
        assert result.returncode == 0, result.stderr
        assert "2 trials (0 already done, 2 run)" in result.stdout
    local, dask = ledger_results(outs["local"]), ledger_results(outs["dask"])
    assert len(local) == 2 and local.keys() == dask.keys()
    assert any(r["success"] for r in local.values())  # real metrics are compared
    for key, result in local.items():
        assert dask[key] == result

"""Shared fixtures of the API tests: one short trial from Python and the same trial from the
CLI with every data output, each run once."""

from __future__ import annotations

import subprocess
from typing import Any

import pytest
from api_support import CLI, TRIAL, CliTrial, has_pyarrow


@pytest.fixture(scope="session")
def api_trial() -> Any:
    """``microgait.run_trial`` of the same trial as :func:`cli_trial` (a TrialResult)."""
    import microgait

    return microgait.run_trial("ypp", 0, strides=2)


@pytest.fixture(scope="session")
def cli_trial(tmp_path_factory: pytest.TempPathFactory) -> CliTrial:
    out = tmp_path_factory.mktemp("cli_trial")
    series = out / ("series.parquet" if has_pyarrow() else "series.csv")
    plan = out / "plan.json"
    proc = subprocess.run(
        [*CLI, *TRIAL, "--json", "--series", str(series), "--plan-out", str(plan)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    return CliTrial(proc.returncode, proc.stdout, proc.stderr, series, plan)

"""Shared pieces of the API tests (a uniquely named module: every test folder has a conftest)."""

from __future__ import annotations

import importlib.util
import sys
from dataclasses import dataclass
from pathlib import Path

#: The study tests' fake trials (study_fakes), for studies that need no simulation.
STUDY_TESTS = Path(__file__).resolve().parents[1] / "study"
sys.path.insert(0, str(STUDY_TESTS))

#: The short trial every data-out and message test reads (2 strides of ypp on course 0).
TRIAL = ["trial", "--robot", "ypp", "--course-seed", "0", "--strides", "2"]
#: The CLI as a user starts it (a fresh interpreter).
CLI = [sys.executable, "-c", "from microgait.cli import main; main()"]


def has_pyarrow() -> bool:
    return importlib.util.find_spec("pyarrow") is not None


@dataclass(frozen=True)
class CliTrial:
    """What ``microgait trial ... --json --series FILE --plan-out plan.json`` printed and
    wrote (stdout: the result's JSON)."""

    returncode: int
    stdout: str
    stderr: str
    series: Path
    plan: Path

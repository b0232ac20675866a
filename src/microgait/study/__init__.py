"""The design study: robots × gait conditions × courses, run, recorded, compared, reported.

Modules, in data-flow order: ``config`` (study definition as data: reading and changing
it; ``definition`` the dataclasses, ``config_fields`` the field checks, ``conditions`` the
conditions and which apply to which robots), ``jobs`` (expansion
into trial jobs, content-hash keys, seeds), ``results`` (the result record), ``executors``
(where trials run), ``ledger`` (SQLite record of finished trials), ``runner`` (the
campaign), ``stats`` (paired t-tests), ``corrections`` (Holm, Benjamini–Hochberg),
``stability`` (plan modifications, wrench margins), ``figures`` (heatmaps, margins),
``report`` (tables and ``report.md``). Names are imported on first use, so worker processes stay light.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "StudyDefinition": "config",
    "Condition": "config",
    "default_study": "config",
    "quick_study": "config",
    "load_study": "config",
    "apply_overrides": "config",
    "expand_jobs": "jobs",
    "trial_key": "jobs",
    "trial_seed_sequence": "jobs",
    "Executor": "executors",
    "LocalExecutor": "executors",
    "SerialExecutor": "executors",
    "Ledger": "ledger",
    "run_study": "runner",
    "StudySummary": "runner",
    "PairedComparison": "stats",
    "Correction": "corrections",
    "write_report": "report",
}

__all__ = list(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"microgait.study.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'microgait.study' has no attribute {name!r}")

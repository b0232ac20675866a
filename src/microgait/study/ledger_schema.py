"""The ledger's schema: its file, versions, columns and statements, and its error.

Version 2 (``PRAGMA user_version``) is the version-1 table plus ``DERIVED_COLUMNS`` (plan
modifications, wrench margin, threshold, time outside the set); the columns and their SQL
types are :data:`COLUMNS`. :class:`~microgait.study.ledger.Ledger` reads and writes it.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from microgait.errors import ConfigError
from microgait.study.results import DERIVED_COLUMNS, METRIC_NAMES, SCALAR_FIELDS

#: File name of the ledger inside a study directory.
LEDGER_FILE = "trials.sqlite"
#: Schema version (``PRAGMA user_version``).
SCHEMA_VERSION = 2
#: Older schema versions this code reads (read-only) and migrates (when writing).
READABLE_VERSIONS = (1, SCHEMA_VERSION)

#: Columns of the trials table, in order, with their SQL types.
COLUMNS: dict[str, str] = {
    "key": "TEXT PRIMARY KEY",
    "robot": "TEXT NOT NULL",
    "condition": "TEXT NOT NULL",
    "course_seed": "INTEGER NOT NULL",
    "study_seed": "INTEGER NOT NULL",
    "success": "INTEGER NOT NULL",
    "failure_reason": "TEXT",
    "failure_detail": "TEXT",
    **SCALAR_FIELDS,
    **DERIVED_COLUMNS,
    **{name: "REAL" for name in METRIC_NAMES},
    "result_json": "TEXT NOT NULL",
    "created_at": "TEXT NOT NULL",
}
#: The columns of a version-1 ledger (before the stability columns).
V1_COLUMNS: tuple[str, ...] = tuple(c for c in COLUMNS if c not in DERIVED_COLUMNS)
#: The flat columns (everything but the full result JSON).
FLAT_COLUMNS: tuple[str, ...] = tuple(c for c in COLUMNS if c != "result_json")

#: The statement that creates the trials table.
CREATE_TABLE = (
    "CREATE TABLE IF NOT EXISTS trials ("
    + ", ".join(f"{name} {kind}" for name, kind in COLUMNS.items())
    + ")"
)
#: The statement that records one trial (a key already there: nothing).
INSERT_ROW = (
    f"INSERT OR IGNORE INTO trials ({', '.join(COLUMNS)}) "
    f"VALUES ({', '.join('?' for _ in COLUMNS)})"
)


class LedgerError(ConfigError):
    """A ledger that cannot be opened, read or written: damaged, of the wrong shape, or on
    full or read-only storage. The field is the file's path."""


def job_label_text(job: Mapping[str, Any]) -> str:
    """``robot/condition/course`` of a job, for messages."""
    return f"{job.get('robot_name')}/{job.get('condition')}/{job.get('course_seed')}"


def ledger_path(out_dir: str | Path) -> Path:
    """The ledger file of a study directory."""
    return Path(out_dir) / LEDGER_FILE

"""SQLite ledger of finished trials: ``DIR/trials.sqlite``, one row per trial key.

Only the driver process writes. Each finished trial is one transaction (``INSERT OR
IGNORE`` on the primary key), in WAL mode with full synchronisation: a killed run leaves
every committed trial and no partial row, and recording a key twice keeps the first row.

Schema versions (``PRAGMA user_version``): 1 had no stability columns; 2 adds
``DERIVED_COLUMNS`` (plan modifications, wrench margin, threshold, time outside the set).
Opening a version-1 ledger for writing migrates it in one transaction (``ALTER TABLE ADD
COLUMN``, the new columns filled from each row's ``result_json``, NULL where the result
lacks them). Opened read-only (the report), a version-1 ledger is read as it is and the
new columns are derived from ``result_json`` on the fly: a finished study stays readable.
"""

from __future__ import annotations

import datetime as dt
import json
import sqlite3
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Self

from microgait.errors import ConfigError
from microgait.study.results import (
    DERIVED_COLUMNS,
    METRIC_NAMES,
    SCALAR_FIELDS,
    derived_columns,
)

#: File name of the ledger inside a study directory.
LEDGER_FILE = "trials.sqlite"
#: Schema version (``PRAGMA user_version``).
SCHEMA_VERSION = 2
#: Older schema versions this code reads (read-only) and migrates (when writing).
READABLE_VERSIONS = (1, SCHEMA_VERSION)
#: How long a statement waits for a lock held by a reader [s].
_BUSY_TIMEOUT_S = 30.0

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
#: The flat columns (everything but the full result JSON).
FLAT_COLUMNS: tuple[str, ...] = tuple(c for c in COLUMNS if c != "result_json")

_CREATE = (
    "CREATE TABLE IF NOT EXISTS trials ("
    + ", ".join(f"{name} {kind}" for name, kind in COLUMNS.items())
    + ")"
)
_INSERT = (
    f"INSERT OR IGNORE INTO trials ({', '.join(COLUMNS)}) "
    f"VALUES ({', '.join('?' for _ in COLUMNS)})"
)


def ledger_path(out_dir: str | Path) -> Path:
    """The ledger file of a study directory."""
    return Path(out_dir) / LEDGER_FILE


def _backfill(key: str, result_json: str, columns: list[str]) -> list[Any]:
    """UPDATE parameters of one migrated row: its derived ``columns``, then its key."""
    values = derived_columns(json.loads(result_json))
    return [values[c] for c in columns] + [key]


class Ledger:
    """The trials table of one study directory.

    Args:
        path: the SQLite file (created with its table unless ``readonly``).
        readonly: open an existing ledger for reading only (the report).

    Raises:
        ConfigError: the file cannot be opened, or is not a microgait ledger.
    """

    def __init__(self, path: str | Path, *, readonly: bool = False) -> None:
        self.path = Path(path)
        opened: sqlite3.Connection | None = None
        try:
            if readonly:
                uri = f"{self.path.resolve().as_uri()}?mode=ro"
                opened = sqlite3.connect(uri, uri=True, timeout=_BUSY_TIMEOUT_S)
            else:
                opened = sqlite3.connect(self.path, timeout=_BUSY_TIMEOUT_S)
            self._conn = opened
            version = self._user_version()
            known = READABLE_VERSIONS if readonly else (0, *READABLE_VERSIONS)
            if version not in known:
                self._conn.close()
                raise ConfigError(
                    str(self.path), f"ledger schema version {version}, expected {SCHEMA_VERSION}"
                )
            if not readonly:
                self._conn.execute("PRAGMA journal_mode=WAL")
                self._conn.execute("PRAGMA synchronous=FULL")
                if version < SCHEMA_VERSION:
                    self._upgrade()
            present = self._table_columns()
        except (sqlite3.Error, ValueError) as error:  # ValueError: a migrated row's bad JSON
            if opened is not None:
                opened.close()
            raise ConfigError(str(self.path), f"cannot open the trial ledger: {error}") from None
        #: Derived columns this (read-only, older) ledger lacks: computed from result_json.
        self._derived_on_read = tuple(c for c in DERIVED_COLUMNS if c not in present)
        self._conn.row_factory = sqlite3.Row

    def _user_version(self) -> int:
        return int(self._conn.execute("PRAGMA user_version").fetchone()[0])

    def _table_columns(self) -> set[str]:
        return {r[1] for r in self._conn.execute("PRAGMA table_info(trials)")}

    def _upgrade(self) -> None:
        """Create the table (a new file) or migrate an older one, in one transaction.

        A version-1 table gets the :data:`DERIVED_COLUMNS` (``ALTER TABLE ADD COLUMN``),
        filled from each row's ``result_json`` (NULL where the result lacks the field).
        """
        conn = self._conn
        conn.execute("BEGIN IMMEDIATE")  # the write lock: a concurrent opener waits
        try:
            if self._user_version() < SCHEMA_VERSION:  # re-read under the lock
                conn.execute(_CREATE)
                added = [c for c in DERIVED_COLUMNS if c not in self._table_columns()]
                for name in added:
                    conn.execute(f"ALTER TABLE trials ADD COLUMN {name} {DERIVED_COLUMNS[name]}")
                if added:
                    rows = conn.execute("SELECT key, result_json FROM trials").fetchall()
                    update = (
                        f"UPDATE trials SET {', '.join(f'{c} = ?' for c in added)} WHERE key = ?"
                    )
                    conn.executemany(update, [_backfill(key, text, added) for key, text in rows])
                conn.execute(f"PRAGMA user_version={SCHEMA_VERSION}")
            conn.commit()
        except BaseException:
            conn.rollback()
            raise

    def record(self, key: str, job: Mapping[str, Any], result: Mapping[str, Any]) -> bool:
        """Write one finished trial in its own transaction.

        ``result`` must be plain (``results.normalize_result``). Returns False (and writes
        nothing) when the key is already in the ledger.
        """
        metrics = result.get("metrics") or {}
        row: dict[str, Any] = {
            "key": key,
            "robot": job["robot_name"],
            "condition": job["condition"],
            "course_seed": int(job["course_seed"]),
            "study_seed": int(job["study_seed"]),
            "success": int(bool(result["success"])),
            "failure_reason": result.get("failure_reason"),
            "failure_detail": result.get("failure_detail"),
            **{name: result.get(name) for name in SCALAR_FIELDS},
            **derived_columns(result),
            **{name: metrics.get(name) for name in METRIC_NAMES},
            "result_json": json.dumps(result, sort_keys=True, allow_nan=False),
            "created_at": dt.datetime.now(dt.UTC).isoformat(timespec="microseconds"),
        }
        with self._conn:
            cursor = self._conn.execute(_INSERT, [row[name] for name in COLUMNS])
        return cursor.rowcount == 1

    def finished_keys(self) -> set[str]:
        """The keys of every trial in the ledger."""
        return {r[0] for r in self._conn.execute("SELECT key FROM trials")}

    def __len__(self) -> int:
        return int(self._conn.execute("SELECT COUNT(*) FROM trials").fetchone()[0])

    def rows(self) -> list[dict[str, Any]]:
        """The flat trial table (every column but ``result_json``), in insertion order.

        ``success`` is a bool; NaN metrics read back as None. The derived columns of an
        older ledger opened read-only are computed from ``result_json``.
        """
        stored = [c for c in FLAT_COLUMNS if c not in self._derived_on_read]
        if self._derived_on_read:
            stored.append("result_json")
        query = f"SELECT {', '.join(stored)} FROM trials ORDER BY rowid"
        out = []
        for r in self._conn.execute(query):
            row = dict(r)
            if self._derived_on_read:
                row.update(derived_columns(json.loads(row.pop("result_json"))))
            row = {name: row[name] for name in FLAT_COLUMNS}
            row["success"] = bool(row["success"])
            out.append(row)
        return out

    def results(self) -> list[dict[str, Any]]:
        """The full result dict of every trial, in insertion order (each with its ``key``)."""
        query = "SELECT key, result_json FROM trials ORDER BY rowid"
        return [
            {**json.loads(r["result_json"]), "key": r["key"]} for r in self._conn.execute(query)
        ]

    def close(self) -> None:
        """Close the connection (every recorded trial is already committed)."""
        self._conn.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

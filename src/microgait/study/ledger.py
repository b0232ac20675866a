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
import os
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
#: The columns of a version-1 ledger (before the stability columns).
V1_COLUMNS: tuple[str, ...] = tuple(c for c in COLUMNS if c not in DERIVED_COLUMNS)
#: Types the label columns of every row must have when read back.
_ROW_TYPES: dict[str, tuple[type, ...]] = {
    "key": (str,),
    "robot": (str,),
    "condition": (str,),
    "course_seed": (int,),
    "study_seed": (int,),
    "success": (int,),
}
#: Most problems ``PRAGMA quick_check`` lists.
_CHECK_LINES = 5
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


class LedgerError(ConfigError):
    """A ledger that cannot be opened, read or written: damaged, of the wrong shape, or on
    full or read-only storage. The field is the file's path."""


def job_label_text(job: Mapping[str, Any]) -> str:
    """``robot/condition/course`` of a job, for messages."""
    return f"{job.get('robot_name')}/{job.get('condition')}/{job.get('course_seed')}"


def _read_only_mount(folder: Path) -> bool:
    """Whether ``folder`` lies on a read-only file system (where even root cannot write)."""
    try:
        return bool(os.statvfs(folder).f_flag & os.ST_RDONLY)
    except (OSError, AttributeError):  # no statvfs (Windows)
        return False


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
                opened = self._connect_readonly()
            else:
                opened = sqlite3.connect(self.path, timeout=_BUSY_TIMEOUT_S)
            self._conn = opened
            version = self._user_version()
            known = READABLE_VERSIONS if readonly else (0, *READABLE_VERSIONS)
            if version not in known:
                raise LedgerError(
                    str(self.path), f"ledger schema version {version}, expected {SCHEMA_VERSION}"
                )
            self._check_integrity()
            self._check_columns(version)
            if not readonly:
                self._conn.execute("PRAGMA journal_mode=WAL")
                self._conn.execute("PRAGMA synchronous=FULL")
                if version < SCHEMA_VERSION:
                    self._upgrade()
            present = self._table_columns()
        except ConfigError:
            if opened is not None:
                opened.close()
            raise
        except (sqlite3.Error, ValueError, TypeError) as error:  # a migrated row's bad JSON
            if opened is not None:
                opened.close()
            raise LedgerError(str(self.path), f"cannot open the trial ledger: {error}") from None
        #: Derived columns this (read-only, older) ledger lacks: computed from result_json.
        self._derived_on_read = tuple(c for c in DERIVED_COLUMNS if c not in present)
        self._conn.row_factory = sqlite3.Row

    def _connect_readonly(self) -> sqlite3.Connection:
        """A read-only connection (``mode=ro``). In a folder that cannot be written (a
        read-only mount, another user's files) SQLite cannot create the WAL index, so the
        file is opened ``immutable`` instead, unless a WAL file holds trials not yet
        copied into it (those would be missed)."""
        uri = self.path.resolve().as_uri()
        conn = sqlite3.connect(f"{uri}?mode=ro", uri=True, timeout=_BUSY_TIMEOUT_S)
        try:
            conn.execute("PRAGMA user_version").fetchone()
            return conn
        except sqlite3.OperationalError:
            conn.close()
            if os.access(self.path.parent, os.W_OK) and not _read_only_mount(self.path.parent):
                raise
        wal = self.path.with_name(self.path.name + "-wal")
        if wal.exists() and wal.stat().st_size > 0:
            raise LedgerError(
                str(self.path),
                "cannot read a ledger with pending writes (a -wal file) in a read-only folder: "
                "copy the folder somewhere writable",
            )
        return sqlite3.connect(f"{uri}?mode=ro&immutable=1", uri=True, timeout=_BUSY_TIMEOUT_S)

    def _user_version(self) -> int:
        return int(self._conn.execute("PRAGMA user_version").fetchone()[0])

    def _table_columns(self) -> set[str]:
        return {r[1] for r in self._conn.execute("PRAGMA table_info(trials)")}

    def _check_integrity(self) -> None:
        """``PRAGMA quick_check`` (every page and index; about 1 ms per 1000 trials).

        Raises:
            LedgerError: the file is damaged.
        """
        rows = [str(r[0]) for r in self._conn.execute(f"PRAGMA quick_check({_CHECK_LINES})")]
        if rows != ["ok"]:
            lines = [line for row in rows for line in row.splitlines()]
            problems = [line for line in lines if not line.startswith("***")] or lines
            raise LedgerError(
                str(self.path),
                f"the trial ledger is damaged (quick_check: {problems[0]}"
                f"{', and more' if len(problems) > 1 else ''}); "
                f"restore a copy, or move it away to run the study afresh",
            )

    def _check_columns(self, version: int) -> None:
        """The trials table has the columns of its schema version (none when new).

        Raises:
            LedgerError: missing columns, or a version-0 file that holds a table already.
        """
        present = self._table_columns()
        if version == 0:
            if present:
                raise LedgerError(
                    str(self.path), "not a microgait ledger (a trials table without a version)"
                )
            return
        expected = set(COLUMNS) if version == SCHEMA_VERSION else set(V1_COLUMNS)
        missing = [c for c in COLUMNS if c in expected - present]
        if missing:
            raise LedgerError(
                str(self.path),
                f"the trials table of this version-{version} ledger lacks the columns "
                f"{', '.join(missing[:5])}{', ...' if len(missing) > 5 else ''}",
            )

    def _query(self, sql: str) -> list[sqlite3.Row]:
        """All rows of a read query; damage found while reading is a LedgerError."""
        try:
            return self._conn.execute(sql).fetchall()
        except sqlite3.DatabaseError as error:
            raise LedgerError(str(self.path), f"cannot read the trial ledger: {error}") from None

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
        try:
            with self._conn:
                cursor = self._conn.execute(_INSERT, [row[name] for name in COLUMNS])
        except sqlite3.DatabaseError as error:  # a full disk, a file damaged meanwhile
            raise LedgerError(
                str(self.path), f"cannot record trial {job_label_text(job)}: {error}"
            ) from None
        return cursor.rowcount == 1

    def finished_keys(self) -> set[str]:
        """The keys of every trial in the ledger."""
        return {r[0] for r in self._query("SELECT key FROM trials")}

    def __len__(self) -> int:
        return int(self._query("SELECT COUNT(*) FROM trials")[0][0])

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
        for r in self._query(query):
            row = dict(r)
            self._check_row(row)
            if self._derived_on_read:
                row.update(derived_columns(self._result(row["key"], row.pop("result_json"))))
            row = {name: row[name] for name in FLAT_COLUMNS}
            row["success"] = bool(row["success"])
            out.append(row)
        return out

    def results(self) -> list[dict[str, Any]]:
        """The full result dict of every trial, in insertion order (each with its ``key``)."""
        query = "SELECT key, result_json FROM trials ORDER BY rowid"
        return [
            {**self._result(r["key"], r["result_json"]), "key": r["key"]}
            for r in self._query(query)
        ]

    def _check_row(self, row: Mapping[str, Any]) -> None:
        """The label columns of a row have their types (the report relies on them).

        Raises:
            LedgerError: naming the row's key and the column.
        """
        for column, kinds in _ROW_TYPES.items():
            value = row.get(column)
            if not isinstance(value, kinds) or (column == "success" and value not in (0, 1)):
                raise LedgerError(
                    str(self.path),
                    f"trial {str(row.get('key'))[:16]}: column {column} holds {value!r:.40}, "
                    f"not {' or '.join(k.__name__ for k in kinds)}",
                )

    def _result(self, key: Any, text: Any) -> dict[str, Any]:
        """A row's ``result_json`` as a dict.

        Raises:
            LedgerError: not JSON, or not a JSON object.
        """
        try:
            value = json.loads(text)
        except (TypeError, ValueError, RecursionError) as error:
            raise LedgerError(
                str(self.path), f"trial {str(key)[:16]}: result_json is not JSON ({error})"
            ) from None
        if not isinstance(value, dict):
            raise LedgerError(
                str(self.path), f"trial {str(key)[:16]}: result_json is not a JSON object"
            )
        return value

    def close(self) -> None:
        """Close the connection (every recorded trial is already committed)."""
        self._conn.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

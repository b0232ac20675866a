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

The schema (columns, versions, statements, :class:`LedgerError`) is in
:mod:`microgait.study.ledger_schema`, the checks of a damaged or foreign file in
:mod:`microgait.study.ledger_checks` and the migration in
:mod:`microgait.study.ledger_migration` (their public names are re-exported here).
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
from microgait.study.ledger_checks import (
    check_columns,
    check_integrity,
    check_row,
    parse_result,
    table_columns,
    user_version,
)
from microgait.study.ledger_migration import migrate
from microgait.study.ledger_schema import (
    COLUMNS,
    FLAT_COLUMNS,
    INSERT_ROW,
    LEDGER_FILE,
    READABLE_VERSIONS,
    SCHEMA_VERSION,
    V1_COLUMNS,
    LedgerError,
    job_label_text,
    ledger_path,
)
from microgait.study.results import (
    DERIVED_COLUMNS,
    METRIC_NAMES,
    SCALAR_FIELDS,
    derived_columns,
)

__all__ = [  # the ledger and what its callers import from here (re-exported)
    "COLUMNS",
    "FLAT_COLUMNS",
    "LEDGER_FILE",
    "READABLE_VERSIONS",
    "SCHEMA_VERSION",
    "V1_COLUMNS",
    "Ledger",
    "LedgerError",
    "job_label_text",
    "ledger_path",
]

#: How long a statement waits for a lock held by a reader [s].
_BUSY_TIMEOUT_S = 30.0


def _read_only_mount(folder: Path) -> bool:
    """Whether ``folder`` lies on a read-only file system (where even root cannot write)."""
    try:
        return bool(os.statvfs(folder).f_flag & os.ST_RDONLY)
    except (OSError, AttributeError):  # no statvfs (Windows)
        return False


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
            version = user_version(self._conn)
            known = READABLE_VERSIONS if readonly else (0, *READABLE_VERSIONS)
            if version not in known:
                raise LedgerError(
                    str(self.path), f"ledger schema version {version}, expected {SCHEMA_VERSION}"
                )
            check_integrity(self._conn, self.path)
            check_columns(self._conn, self.path, version)
            if not readonly:
                self._conn.execute("PRAGMA journal_mode=WAL")
                self._conn.execute("PRAGMA synchronous=FULL")
                if version < SCHEMA_VERSION:
                    migrate(self._conn)
            present = table_columns(self._conn)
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

    def _query(self, sql: str) -> list[sqlite3.Row]:
        """All rows of a read query; damage found while reading is a LedgerError."""
        try:
            return self._conn.execute(sql).fetchall()
        except sqlite3.DatabaseError as error:
            raise LedgerError(str(self.path), f"cannot read the trial ledger: {error}") from None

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
                cursor = self._conn.execute(INSERT_ROW, [row[name] for name in COLUMNS])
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
            check_row(self.path, row)
            if self._derived_on_read:
                row.update(
                    derived_columns(parse_result(self.path, row["key"], row.pop("result_json")))
                )
            row = {name: row[name] for name in FLAT_COLUMNS}
            row["success"] = bool(row["success"])
            out.append(row)
        return out

    def results(self) -> list[dict[str, Any]]:
        """The full result dict of every trial, in insertion order (each with its ``key``)."""
        query = "SELECT key, result_json FROM trials ORDER BY rowid"
        return [
            {**parse_result(self.path, r["key"], r["result_json"]), "key": r["key"]}
            for r in self._query(query)
        ]

    def close(self) -> None:
        """Close the connection (every recorded trial is already committed)."""
        self._conn.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

"""The checks that turn a damaged or foreign ledger into one ``LedgerError`` line.

On opening: the file's pages (``PRAGMA quick_check``) and the columns of its schema
version; on reading: each row's label columns and its ``result_json``. A report on a
damaged ledger names the file and the trial instead of failing somewhere later.
"""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from microgait.study.ledger_schema import (
    COLUMNS,
    SCHEMA_VERSION,
    V1_COLUMNS,
    LedgerError,
)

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


def user_version(conn: sqlite3.Connection) -> int:
    """The schema version of an open ledger (``PRAGMA user_version``; 0: a new file)."""
    return int(conn.execute("PRAGMA user_version").fetchone()[0])


def table_columns(conn: sqlite3.Connection) -> set[str]:
    """The columns the trials table has (none: no table yet)."""
    return {r[1] for r in conn.execute("PRAGMA table_info(trials)")}


def check_integrity(conn: sqlite3.Connection, path: Path) -> None:
    """``PRAGMA quick_check`` (every page and index; about 1 ms per 1000 trials).

    Raises:
        LedgerError: the file is damaged.
    """
    rows = [str(r[0]) for r in conn.execute(f"PRAGMA quick_check({_CHECK_LINES})")]
    if rows != ["ok"]:
        lines = [line for row in rows for line in row.splitlines()]
        problems = [line for line in lines if not line.startswith("***")] or lines
        raise LedgerError(
            str(path),
            f"the trial ledger is damaged (quick_check: {problems[0]}"
            f"{', and more' if len(problems) > 1 else ''}); "
            f"restore a copy, or move it away to run the study afresh",
        )


def check_columns(conn: sqlite3.Connection, path: Path, version: int) -> None:
    """The trials table has the columns of its schema version (none when new).

    Raises:
        LedgerError: missing columns, or a version-0 file that holds a table already.
    """
    present = table_columns(conn)
    if version == 0:
        if present:
            raise LedgerError(
                str(path), "not a microgait ledger (a trials table without a version)"
            )
        return
    expected = set(COLUMNS) if version == SCHEMA_VERSION else set(V1_COLUMNS)
    missing = [c for c in COLUMNS if c in expected - present]
    if missing:
        raise LedgerError(
            str(path),
            f"the trials table of this version-{version} ledger lacks the columns "
            f"{', '.join(missing[:5])}{', ...' if len(missing) > 5 else ''}",
        )


def check_row(path: Path, row: Mapping[str, Any]) -> None:
    """The label columns of a row have their types (the report relies on them).

    Raises:
        LedgerError: naming the row's key and the column.
    """
    for column, kinds in _ROW_TYPES.items():
        value = row.get(column)
        if not isinstance(value, kinds) or (column == "success" and value not in (0, 1)):
            raise LedgerError(
                str(path),
                f"trial {str(row.get('key'))[:16]}: column {column} holds {value!r:.40}, "
                f"not {' or '.join(k.__name__ for k in kinds)}",
            )


def parse_result(path: Path, key: Any, text: Any) -> dict[str, Any]:
    """A row's ``result_json`` as a dict.

    Raises:
        LedgerError: not JSON, or not a JSON object.
    """
    try:
        value = json.loads(text)
    except (TypeError, ValueError, RecursionError) as error:
        raise LedgerError(
            str(path), f"trial {str(key)[:16]}: result_json is not JSON ({error})"
        ) from None
    if not isinstance(value, dict):
        raise LedgerError(str(path), f"trial {str(key)[:16]}: result_json is not a JSON object")
    return value

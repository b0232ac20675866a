"""Opening an older ledger for writing: create the table, or migrate version 1 to 2.

Version 1 had no stability columns. Its migration is one transaction: ``ALTER TABLE ADD
COLUMN`` for each of :data:`~microgait.study.results.DERIVED_COLUMNS`, filled from each
row's ``result_json`` (NULL where the result lacks them). A ledger opened read-only is
never migrated: :class:`~microgait.study.ledger.Ledger` derives the columns on the fly.
"""

from __future__ import annotations

import json
import sqlite3
from typing import Any

from microgait.study.ledger_checks import table_columns, user_version
from microgait.study.ledger_schema import CREATE_TABLE, SCHEMA_VERSION
from microgait.study.results import DERIVED_COLUMNS, derived_columns


def migrate(conn: sqlite3.Connection) -> None:
    """Create the table (a new file) or migrate an older one, in one transaction.

    A version-1 table gets the :data:`DERIVED_COLUMNS` (``ALTER TABLE ADD COLUMN``),
    filled from each row's ``result_json`` (NULL where the result lacks the field).
    """
    conn.execute("BEGIN IMMEDIATE")  # the write lock: a concurrent opener waits
    try:
        if user_version(conn) < SCHEMA_VERSION:  # re-read under the lock
            conn.execute(CREATE_TABLE)
            added = [c for c in DERIVED_COLUMNS if c not in table_columns(conn)]
            for name in added:
                conn.execute(f"ALTER TABLE trials ADD COLUMN {name} {DERIVED_COLUMNS[name]}")
            if added:
                rows = conn.execute("SELECT key, result_json FROM trials").fetchall()
                update = f"UPDATE trials SET {', '.join(f'{c} = ?' for c in added)} WHERE key = ?"
                conn.executemany(update, [_backfill(key, text, added) for key, text in rows])
            conn.execute(f"PRAGMA user_version={SCHEMA_VERSION}")
        conn.commit()
    except BaseException:
        conn.rollback()
        raise


def _backfill(key: str, result_json: str, columns: list[str]) -> list[Any]:
    """UPDATE parameters of one migrated row: its derived ``columns``, then its key."""
    values = derived_columns(json.loads(result_json))
    return [values[c] for c in columns] + [key]

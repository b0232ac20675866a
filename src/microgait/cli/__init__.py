"""Command-line interface: one thin layer that parses, validates and calls the library.

``microgait <command>``; one module per group of commands (``world``, ``trial``, ``study``,
``robustness``, ``search``, ``tools``), the shared checks and the one-line error handling in ``_common``. Every user
error is printed as one line, ``microgait: error: <field>: <problem>``, and exits with
code 2 — never a traceback.
"""

from microgait.cli import robustness, search, study, tools, trial, world  # noqa: F401  (registers the commands)
from microgait.cli._common import EXIT_USAGE, main

__all__ = ["EXIT_USAGE", "main"]

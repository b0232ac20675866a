"""Signals during a study: SIGTERM, SIGINT and SIGHUP end it cleanly.

While :class:`Interrupts` is active (``with Interrupts() as interrupts:``), those signals
raise :class:`~microgait.errors.StudyInterrupted` in the main thread. The runner lets it
unwind the executor (whose pool then kills its workers) and reports what the ledger holds.
A signal that arrives while a trial is being recorded waits until the transaction is
committed (:meth:`Interrupts.deferred`), so an interrupt never costs a finished trial.

Outside the main thread (where Python cannot install handlers) nothing changes.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any, Self

from microgait.errors import StudyInterrupted

#: The signals that end a study cleanly (those that exist on this platform).
HANDLED_SIGNALS: tuple[signal.Signals, ...] = tuple(
    getattr(signal, name) for name in ("SIGTERM", "SIGINT", "SIGHUP") if hasattr(signal, name)
)


class Interrupts:
    """Turns the HANDLED_SIGNALS into :class:`StudyInterrupted` while active."""

    def __init__(self) -> None:
        self._previous: dict[int, Any] = {}
        self._deferring = 0
        self.pending: int | None = None
        """A signal that arrived while deferred (raised when the deferral ends)."""

    def __enter__(self) -> Self:
        if threading.current_thread() is threading.main_thread():
            for signum in HANDLED_SIGNALS:
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self._deferring:
            self.pending = signum
            return
        raise StudyInterrupted(signum)

    @contextmanager
    def deferred(self) -> Iterator[None]:
        """A signal inside this block is raised when the block ends."""
        self._deferring += 1
        try:
            yield
        finally:
            self._deferring -= 1
        if not self._deferring and self.pending is not None:
            signum, self.pending = self.pending, None
            raise StudyInterrupted(signum)

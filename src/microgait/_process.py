"""Process helpers shared by every process pool (study executors, the monitor probe)."""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time

#: How often a worker checks that its driver is still alive [s].
PARENT_POLL_S = 0.25
#: Exit status of a worker that ends because its driver died.
ORPHAN_EXIT_CODE = 75
#: ``prctl`` option that sends a signal to a process when its parent dies (linux/prctl.h).
_PR_SET_PDEATHSIG = 1


def die_with_driver(driver_pid: int) -> None:
    """Worker initializer: the worker ends when the driver process ``driver_pid`` ends.

    On Linux the kernel sends SIGKILL when the worker's parent dies (``PR_SET_PDEATHSIG``).
    Everywhere on POSIX a daemon thread checks every ``PARENT_POLL_S`` that the worker
    still has its first parent and that the driver still exists (a forkserver worker's
    parent is the fork server, not the driver), and exits the process otherwise.
    """
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):  # no libc symbol: the watchdog still runs
            pass
    parent_pid = os.getppid()
    if not _parent_alive(parent_pid, driver_pid):  # the driver died before prctl
        os._exit(ORPHAN_EXIT_CODE)
    threading.Thread(
        target=_watch_driver,
        args=(parent_pid, driver_pid),
        name="microgait-driver-watch",
        daemon=True,
    ).start()


def _parent_alive(parent_pid: int, driver_pid: int) -> bool:
    if os.name != "posix":  # os.kill(pid, 0) would terminate a process on Windows
        return True
    if os.getppid() != parent_pid:  # reparented: the parent has exited
        return False
    try:
        os.kill(driver_pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else (a reused pid)
        return True
    return True


def _watch_driver(parent_pid: int, driver_pid: int) -> None:
    while _parent_alive(parent_pid, driver_pid):
        time.sleep(PARENT_POLL_S)
    os._exit(ORPHAN_EXIT_CODE)

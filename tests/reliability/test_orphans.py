"""No orphans: the worker processes of a study die with their driver.

A study driver (the real ``microgait study`` command, with fast fake trials in place of the
simulation) runs in its own session, as ``setsid microgait study ... &`` would. Once its
pool is busy the driver alone is killed: with SIGKILL, every process it started (the pool
workers and multiprocessing's resource tracker) must be gone within a few seconds; with
SIGTERM, the driver must also end its pool itself and exit with a one-line note of the
trials saved.

Linux only: the processes are found through ``/proc``.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from reliability_support import FAKE_SLEEP_ENV, FIGURES, ledger_rows

HERE = Path(__file__).resolve().parent
SRC = HERE.parents[1] / "src"
#: How long the workers may outlive a killed driver [s].
GRACE_S = 5.0
#: Longest wait for the pool to start and record a first trial [s].
START_TIMEOUT_S = 90.0

DRIVER = textwrap.dedent(
    """
    import sys
    import microgait.study.runner as runner
    runner.DEFAULT_TRIAL_FN = "reliability_support:fast_fake_trial"
    from microgait.cli import main
    main(["study", "--config", sys.argv[1], "--out", sys.argv[2], "--workers", "2",
          "--no-progress"])
    """
)
STUDY = """\
[study]
name = "orphans"
courses = "0:200"
robots = ["ypp", "rpp"]
[conditions.baseline]
"""

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")


def _status(pid: int) -> tuple[int, str] | None:
    """(parent pid, state letter) of a live process, None for a gone or zombie one."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return None
    state, ppid = text.rsplit(")", 1)[1].split()[:2]
    return None if state in ("Z", "X") else (int(ppid), state)


def _descendants(root: int) -> set[int]:
    parents: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and (status := _status(int(entry.name))) is not None:
            parents[int(entry.name)] = status[0]
    found: set[int] = set()
    frontier = {root}
    while frontier:
        frontier = {pid for pid, ppid in parents.items() if ppid in frontier} - found
        found |= frontier
    return found


def _start(tmp_path: Path) -> tuple[subprocess.Popen, Path, set[int]]:
    config = tmp_path / "study.toml"
    config.write_text(STUDY, encoding="utf-8")
    out = tmp_path / "out"
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(SRC), str(HERE)]),
        FAKE_SLEEP_ENV: "0.2",
    }
    proc = subprocess.Popen(
        [sys.executable, "-c", DRIVER, str(config), str(out)],
        env=env,
        cwd=tmp_path,
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + START_TIMEOUT_S
    while ledger_rows(out) == 0:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the study recorded no trial"
        time.sleep(0.05)
    children = _descendants(proc.pid)
    assert len(children) >= 2, children  # two workers (and the resource tracker)
    return proc, out, children


def _wait_gone(pids: set[int], timeout_s: float) -> set[int]:
    deadline = time.monotonic() + timeout_s
    alive = set(pids)
    while alive and time.monotonic() < deadline:
        alive = {pid for pid in alive if _status(pid) is not None}
        time.sleep(0.05)
    return alive


def _cleanup(children: set[int]) -> None:
    for pid in children:
        if _status(pid) is not None:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def test_workers_die_with_a_sigkilled_driver(tmp_path: Path) -> None:
    proc, _, children = _start(tmp_path)
    try:
        os.kill(proc.pid, signal.SIGKILL)  # the driver alone, not its process group
        proc.wait(timeout=10)
        left = _wait_gone(children, GRACE_S)
        assert not left, f"orphans alive {GRACE_S} s after the driver died: {sorted(left)}"
    finally:
        _cleanup(children)
    FIGURES["orphans: SIGKILLed drivers"] += 1
    FIGURES["orphans: processes left"] += 0


def test_sigterm_ends_the_pool_and_reports_the_saved_trials(tmp_path: Path) -> None:
    proc, out, children = _start(tmp_path)
    try:
        os.kill(proc.pid, signal.SIGTERM)
        _, stderr = proc.communicate(timeout=GRACE_S + 10)
        assert proc.returncode == 128 + signal.SIGTERM, stderr
        left = _wait_gone(children, GRACE_S)
        assert not left, f"workers alive {GRACE_S} s after SIGTERM: {sorted(left)}"
    finally:
        _cleanup(children)
    assert "Traceback" not in stderr, stderr
    lines = stderr.splitlines()
    assert len(lines) == 1, stderr
    saved = ledger_rows(out)
    assert lines[0].startswith("microgait: interrupted by SIGTERM: "), lines[0]
    assert f"{saved} of 400 trials saved" in lines[0], (lines[0], saved)
    FIGURES["orphans: SIGTERMed drivers"] += 1

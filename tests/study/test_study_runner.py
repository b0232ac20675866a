"""The campaign runner: resume after SIGKILL, failures recorded never raised, --out checks."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
from study_fakes import fake_trial, raising_trial

from microgait.errors import ConfigError, MicrogaitError
from microgait.study.config import apply_overrides, default_study
from microgait.study.executors import Executor, LocalExecutor, SerialExecutor, guarded_call
from microgait.study.jobs import current_versions, expand_jobs, trial_key
from microgait.study.ledger import Ledger, ledger_path
from microgait.study.runner import MANIFEST_FILE, STUDY_FILE, resolve_trial_fn, run_study

HERE = Path(__file__).resolve().parent
SRC = HERE.parents[1] / "src"
#: The resume study: 2 robots x 2 conditions x 6 courses.
RESUME_ARGS = {"conditions": "baseline,speed-slow", "courses": "0:6"}
N_RESUME = 2 * 2 * 6

DRIVER = f"""
import sys
from microgait.study.config import apply_overrides, default_study
from microgait.study.runner import run_study
from study_fakes import slow_fake_trial
study = apply_overrides(default_study(), **{RESUME_ARGS!r})
run_study(study, sys.argv[1], workers=2, trial_fn=slow_fake_trial, progress=False, report=False)
"""


def count_rows(path: Path) -> int:
    if not path.exists():
        return 0
    try:
        conn = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=5)
        try:
            return conn.execute("SELECT COUNT(*) FROM trials").fetchone()[0]
        finally:
            conn.close()
    except sqlite3.OperationalError:  # not created yet
        return 0


def ledger_by_key(out: Path) -> dict[str, dict]:
    with Ledger(ledger_path(out), readonly=True) as ledger:
        results = ledger.results()
    by_key = {r["key"]: r for r in results}
    assert len(by_key) == len(results)
    return by_key


def test_resume_after_sigkill(tmp_path: Path) -> None:
    study = apply_overrides(default_study(), **RESUME_ARGS)
    killed = tmp_path / "killed"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(SRC), str(HERE)])}
    proc = subprocess.Popen(
        [sys.executable, "-c", DRIVER, str(killed)],
        env=env,
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + 60
        while count_rows(ledger_path(killed)) < 4:
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "the study made no progress"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the driver and its workers (its own session)
        proc.wait()
    done_before = count_rows(ledger_path(killed))
    assert 4 <= done_before < N_RESUME, "the kill must land mid-way"

    summary = run_study(study, killed, workers=2, trial_fn=fake_trial, progress=False, report=False)
    assert (summary.total, summary.skipped, summary.ran) == (
        N_RESUME,
        done_before,
        N_RESUME - done_before,
    )

    reference = tmp_path / "reference"
    run_study(
        study,
        reference,
        executor=SerialExecutor(),
        trial_fn=fake_trial,
        progress=False,
        report=False,
    )
    resumed, uninterrupted = ledger_by_key(killed), ledger_by_key(reference)
    assert len(resumed) == N_RESUME
    assert resumed == uninterrupted
    labels = {(r["robot"], r["condition"], r["course_seed"]) for r in resumed.values()}
    assert len(labels) == N_RESUME

    # a third run finds nothing to do
    again = run_study(
        study, killed, executor=SerialExecutor(), trial_fn=fake_trial, progress=False, report=False
    )
    assert (again.skipped, again.ran) == (N_RESUME, 0)
    assert again.succeeded + again.failed == N_RESUME
    assert sum(again.failure_reasons.values()) == again.failed


def test_changed_parameters_run_new_trials(tmp_path: Path) -> None:
    study = apply_overrides(default_study(), conditions="baseline,speed-slow", courses="0:3")
    run_study(
        study,
        tmp_path,
        executor=SerialExecutor(),
        trial_fn=fake_trial,
        progress=False,
        report=False,
    )
    text = (
        (tmp_path / STUDY_FILE)
        .read_text()
        .replace("max_base_speed_m_s = 0.1", "max_base_speed_m_s = 0.12")
    )
    (tmp_path / "changed.toml").write_text(text)
    from microgait.study.config import load_study

    changed = load_study(tmp_path / "changed.toml")
    summary = run_study(
        changed,
        tmp_path,
        executor=SerialExecutor(),
        trial_fn=fake_trial,
        progress=False,
        report=False,
    )
    assert (summary.skipped, summary.ran) == (6, 6)  # baseline kept, speed-slow re-run
    assert count_rows(ledger_path(tmp_path)) == 18


def test_worker_exceptions_and_deaths_are_recorded(tmp_path: Path) -> None:
    study = apply_overrides(
        default_study(), robots="ypp", conditions="baseline,amble", courses="0:4"
    )
    summary = run_study(
        study, tmp_path, workers=2, trial_fn=raising_trial, progress=False, report=False
    )
    assert summary.ran == 8
    results = ledger_by_key(tmp_path)
    assert len(results) == 8
    jobs = {(j["condition"], j["course_seed"]): j for j in expand_jobs(study)}
    for r in results.values():
        if r["course_seed"] == 1:
            assert (r["success"], r["failure_reason"]) == (False, "error")
            assert r["failure_detail"] == "ValueError: boom on course 1"
            assert "raising_trial" in r["traceback"]
        elif r["course_seed"] == 2:
            assert (r["success"], r["failure_reason"]) == (False, "worker_lost")
            assert "worker process died" in r["failure_detail"]
        else:
            expected = guarded_call(fake_trial, jobs[(r["condition"], r["course_seed"])])
            assert r == {**expected, "key": r["key"]}
    assert summary.failure_reasons == {"error": 2, "worker_lost": 2}


def test_local_executor_yields_every_job_once() -> None:
    jobs = expand_jobs(
        apply_overrides(default_study(), robots="ypp", conditions="baseline", courses="0:5")
    )
    executor = LocalExecutor(workers=2)
    assert isinstance(executor, Executor) and isinstance(SerialExecutor(), Executor)
    pairs = list(executor.submit_all(jobs, fake_trial))
    assert sorted(id(job) for job, _ in pairs) == sorted(id(job) for job in jobs)
    for job, result in pairs:
        assert result == guarded_call(fake_trial, job)
    assert LocalExecutor().workers == (os.cpu_count() or 1)
    with pytest.raises(ValueError):
        LocalExecutor(workers=0)


class SpyExecutor:
    calls = 0

    def submit_all(self, jobs, trial_fn):
        SpyExecutor.calls += 1
        yield from ()


@pytest.mark.parametrize("kind", ["file", "under-file"])
def test_out_dir_checked_before_any_trial(tmp_path: Path, kind: str) -> None:
    (tmp_path / "a-file").write_text("x")
    out = tmp_path / "a-file" if kind == "file" else tmp_path / "a-file" / "sub"
    study = apply_overrides(default_study(), courses="0:1")
    with pytest.raises(ConfigError) as caught:
        run_study(study, out, executor=SpyExecutor(), trial_fn=fake_trial, progress=False)
    assert caught.value.field == "--out" and str(out) in caught.value.message
    assert SpyExecutor.calls == 0


def _unwritable_dir(tmp_path: Path) -> Path:
    """A directory this process cannot write in: chmod 500 for a normal user; for root
    (who writes anywhere) procfs, where even root cannot create files."""
    if os.geteuid() != 0:
        locked = tmp_path / "locked"
        locked.mkdir()
        locked.chmod(0o500)
        return locked
    return Path("/proc/self")


def test_out_dir_not_writable(tmp_path: Path) -> None:
    locked = _unwritable_dir(tmp_path)
    assert locked.is_dir()
    try:
        with pytest.raises(ConfigError) as caught:
            run_study(default_study(), locked, executor=SpyExecutor(), trial_fn=fake_trial)
        assert caught.value.field == "--out" and "cannot write" in caught.value.message
        assert SpyExecutor.calls == 0
    finally:
        if locked.is_relative_to(tmp_path):
            locked.chmod(0o700)


def test_out_dir_full_disk(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import errno
    import tempfile

    def no_space(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(tempfile, "NamedTemporaryFile", no_space)
    with pytest.raises(ConfigError) as caught:
        run_study(default_study(), tmp_path / "out", executor=SpyExecutor(), trial_fn=fake_trial)
    assert caught.value.field == "--out" and "No space left" in caught.value.message
    assert SpyExecutor.calls == 0


def test_definition_files_written(tmp_path: Path) -> None:
    import json

    from microgait.study.config import load_study

    study = apply_overrides(default_study(), robots="rpp", conditions="baseline", courses="2:4")
    run_study(
        study,
        tmp_path / "new" / "dir",
        executor=SerialExecutor(),
        trial_fn=fake_trial,
        progress=False,
        report=False,
    )
    out = tmp_path / "new" / "dir"
    assert load_study(out / STUDY_FILE) == study
    manifest = json.loads((out / MANIFEST_FILE).read_text())
    assert manifest["versions"] == current_versions()
    assert [t[0] for t in manifest["trials"]] == [
        trial_key(j, current_versions()) for j in expand_jobs(study)
    ]


def test_trial_function_by_name() -> None:
    assert resolve_trial_fn("study_fakes:fake_trial") is fake_trial
    with pytest.raises(MicrogaitError, match="not available"):
        resolve_trial_fn("microgait.no_such_module:run")


def test_progress_bar_on_a_terminal(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    study = apply_overrides(default_study(), robots="ypp", conditions="baseline", courses="0:3")
    summary = run_study(
        study, tmp_path, executor=SerialExecutor(), trial_fn=fake_trial, progress=True, report=False
    )
    assert summary.ran == 3 and summary.succeeded + summary.failed == 3

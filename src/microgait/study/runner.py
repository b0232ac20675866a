"""Campaign runner: expand a study, skip finished trials, run the rest, record, report.

The driver process owns the ledger: executors hand results back and the driver writes
each one at once, in its own transaction. Killing the driver loses at most the trials in
flight; running the same study again in the same directory runs only what is missing.
"""

from __future__ import annotations

import importlib
import math
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Self

from microgait.errors import ConfigError, MicrogaitError, StudyInterrupted
from microgait.study.config import StudyDefinition
from microgait.study.corrections import Correction
from microgait.study.executors import Executor, Job, LocalExecutor, TrialFn
from microgait.study.folder import StudyLock, prepare_out_dir, same_file
from microgait.study.interrupts import Interrupts
from microgait.study.jobs import current_versions, expand_jobs, job_label, trial_key
from microgait.study.ledger import Ledger, LedgerError, ledger_path
from microgait.study.manifest import MANIFEST_FILE, Manifest, StudySection, write_manifest_text
from microgait.study.paths import write_text_atomic
from microgait.study.results import normalize_result

#: The trial simulation run by default ("module:function", imported when first needed).
DEFAULT_TRIAL_FN = "microgait.execution.trial:run_trial_job"
#: Files the runner writes next to the ledger.
STUDY_FILE = "study.toml"


@dataclass(frozen=True)
class StudySummary:
    """What a call of :func:`run_study` did, and where the study stands."""

    out_dir: Path
    total: int
    """Trials in the study."""
    skipped: int
    """Trials already in the ledger before this call (not run again)."""
    ran: int
    """Trials run by this call."""
    succeeded: int
    """Successful trials of the study (all of them, run now or before)."""
    failed: int
    failure_reasons: dict[str, int] = field(default_factory=dict)
    """Failed trials of the study per reason."""
    wall_time_s: float = 0.0
    report_files: tuple[Path, ...] = ()


def run_study(
    study: StudyDefinition,
    out_dir: str | Path,
    workers: int | None = None,
    trial_fn: TrialFn | str | None = None,
    progress: bool = True,
    executor: Executor | None = None,
    report: bool = True,
    correction: Correction | str = Correction.NONE,
    force: bool = False,
    config_path: str | Path | None = None,
) -> StudySummary:
    """Run every trial of ``study`` that ``out_dir``'s ledger does not hold yet.

    Args:
        study: the study definition.
        out_dir: study directory (created): ``trials.sqlite``, ``study.toml``,
            ``manifest.json`` and the report files.
        workers: worker processes of the default executor (default: ``study.workers``,
            then ``os.cpu_count()``); ignored when ``executor`` is given.
        trial_fn: job dict -> result dict, a picklable module-level function, or its name
            ``"module:function"``; default ``microgait.execution.trial.run_trial_job``.
        progress: show the progress: a bar on a terminal, else a line on stderr at the
            start, every tenth of the trials and at least every 30 s (as trials end):
            ``study: 12/64 trials done (3 failed), 1m05s elapsed, ETA 4m20s``.
        executor: where trials run (default :class:`LocalExecutor`).
        report: write the report (``report.write_report``) at the end.
        correction: the report's multiple-comparison correction (``none``: the paper's
            uncorrected paired t-test; ``holm``; ``bh``).
        force: write into a non-empty folder that is not a study (``folder.prepare_out_dir``).
        config_path: the study file the definition came from; when it is ``DIR/study.toml``
            it is left as the user wrote it (``manifest.json`` holds the definition run).

    Raises:
        ConfigError: ``--out`` not creatable, not writable, holding someone else's files,
            or locked by another study; a robot that does not load.
        MicrogaitError: the trial function cannot be imported.
        StudyInterrupted: SIGTERM, SIGINT or SIGHUP arrived; the workers were stopped and
            every finished trial is in the ledger (the message says how many).
        ValueError: an unknown ``correction`` (checked before any trial runs).
    """
    correction = Correction(correction)
    started = time.perf_counter()
    keep = [Path(config_path)] if config_path is not None else []
    out = prepare_out_dir(out_dir, force=force, keep=keep)
    jobs = expand_jobs(study)
    versions = current_versions()
    keyed = [(trial_key(job, versions), job) for job in jobs]
    fn = resolve_trial_fn(trial_fn)
    with StudyLock(out):
        with Ledger(ledger_path(out)) as ledger:
            _write_definition(out, study, versions, keyed, keep)
            finished = ledger.finished_keys()
            todo = [(key, job) for key, job in keyed if key not in finished]
            if executor is None:
                executor = LocalExecutor(workers or study.workers)
            _run_todo(out, ledger, executor, fn, todo, keyed, progress)
            study_keys = {key for key, _ in keyed}
            rows = [row for row in ledger.rows() if row["key"] in study_keys]
        files: tuple[Path, ...] = ()
        if report:
            from microgait.study.report import write_report

            try:
                with Interrupts():
                    files = tuple(write_report(out, correction))
            except ConfigError as error:  # every trial is in the ledger: say so
                saved = sum(1 for row in rows)
                raise ConfigError(
                    error.field,
                    f"{error.message}; {saved} of {len(keyed)} trials are saved in the ledger: "
                    f"fix this and run `microgait report {out}`",
                ) from None
            except StudyInterrupted as stop:
                raise StudyInterrupted(
                    stop.signum,
                    f"interrupted by {_signal_text(stop)} while writing the report: {len(rows)} "
                    f"of {len(keyed)} trials saved in {out}; run `microgait report {out}` (or "
                    f"the same command again) to write the report",
                ) from None
    reasons = Counter(row["failure_reason"] for row in rows if not row["success"])
    return StudySummary(
        out_dir=out,
        total=len(keyed),
        skipped=len(keyed) - len(todo),
        ran=len(todo),
        succeeded=sum(row["success"] for row in rows),
        failed=sum(not row["success"] for row in rows),
        failure_reasons=dict(sorted(reasons.items())),
        wall_time_s=time.perf_counter() - started,
        report_files=files,
    )


def _run_todo(
    out: Path,
    ledger: Ledger,
    executor: Executor,
    fn: TrialFn,
    todo: list[tuple[str, Job]],
    keyed: list[tuple[str, Job]],
    progress: bool,
) -> None:
    """Run the missing trials and record each as it finishes.

    Raises:
        StudyInterrupted: a signal; the message says how many trials are saved.
    """
    key_of = {job_label(job): key for key, job in todo}
    study_keys = {key for key, _ in keyed}
    try:
        with Interrupts() as interrupts, _Progress(len(todo), enabled=progress) as bar:
            results = executor.submit_all([job for _, job in todo], fn)
            try:
                for job, raw in results:
                    result = normalize_result(job, raw)
                    with interrupts.deferred():  # a signal waits for the commit
                        ledger.record(key_of[job_label(job)], job, result)
                    bar.advance(result["success"])
            finally:
                _close(results)  # the executor's pool ends (and kills its workers) now
    except LedgerError as error:  # a full disk, a ledger damaged meanwhile: stop, keep all
        saved = len(study_keys & ledger.finished_keys())
        raise LedgerError(
            error.field,
            f"{error.message}; {saved} of {len(keyed)} trials are saved: fix this (free some "
            f"space) and run the same command again to resume",
        ) from None
    except StudyInterrupted as stop:
        saved = len(study_keys & ledger.finished_keys())
        raise StudyInterrupted(
            stop.signum,
            f"interrupted by {_signal_text(stop)}: {saved} of {len(keyed)} trials saved in "
            f"{out} ({saved - (len(keyed) - len(todo))} run now); run the same command "
            f"again to resume",
        ) from None


def _signal_text(stop: StudyInterrupted) -> str:
    """``SIGTERM``; ``SIGINT (Ctrl-C)``."""
    return f"{stop.signal_name} (Ctrl-C)" if stop.signal_name == "SIGINT" else stop.signal_name


def _close(results: Any) -> None:
    """Close an executor's result generator (runs its clean-up at once, not at GC)."""
    close = getattr(results, "close", None)
    if close is not None:
        close()


def check_out_dir(out_dir: str | Path, force: bool = False) -> Path:
    """Create ``out_dir`` if needed and check that a study may write there
    (:func:`microgait.study.folder.prepare_out_dir`).

    Raises:
        ConfigError: naming ``--out``.
    """
    return prepare_out_dir(out_dir, force=force)


def resolve_trial_fn(trial_fn: TrialFn | str | None) -> TrialFn:
    """The trial function itself (importing ``"module:function"`` names).

    Raises:
        MicrogaitError: the module or function does not exist.
    """
    if callable(trial_fn):
        return trial_fn
    name = trial_fn or DEFAULT_TRIAL_FN
    module_name, _, attr = name.partition(":")
    try:
        fn = getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError) as error:
        raise MicrogaitError(f"trial function {name} is not available: {error}") from None
    if not callable(fn):
        raise MicrogaitError(f"trial function {name} is not callable")
    return fn


def _write_definition(
    out: Path,
    study: StudyDefinition,
    versions: dict[str, str],
    keyed: list[tuple[str, dict]],
    keep: list[Path],
) -> None:
    """``study.toml`` (reload it to rerun) and ``manifest.json`` (versions, trial keys).

    ``study.toml`` is not written when it is one of ``keep`` (the user's input config)."""
    manifest = Manifest(
        study=StudySection(**study.to_dict()),
        versions=versions,
        python=sys.version.split()[0],
        robots=sorted({job["robot_name"] for _, job in keyed}),
        conditions={c.name: c.params.to_dict() for c in study.conditions},
        n_trials=len(keyed),
        trials=[(key, *job_label(job)) for key, job in keyed],
    )
    if not any(same_file(out / STUDY_FILE, path) for path in keep):
        write_text_atomic(out / STUDY_FILE, study.to_toml())
    write_text_atomic(out / MANIFEST_FILE, write_manifest_text(manifest))


#: Off a terminal the progress is a plain line on stderr: when the run starts, every
#: ``ceil(total / LOG_LINES)`` trials, and after a trial that ends LOG_EVERY_S or more
#: after the last line.
LOG_LINES = 10
LOG_EVERY_S = 30.0


def _duration(seconds: float) -> str:
    """``45s``, ``4m05s``, ``2h03m``."""
    seconds = max(0, round(seconds))
    if seconds < 60:
        return f"{seconds}s"
    if seconds < 3600:
        return f"{seconds // 60}m{seconds % 60:02d}s"
    return f"{seconds // 3600}h{seconds % 3600 // 60:02d}m"


class _Progress:
    """Progress of the trials to run: a rich bar with ETA and running counts on a terminal,
    a plain line now and then otherwise (a log file, CI): count, failures, ETA."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.enabled = enabled and total > 0
        self.tty = sys.stderr.isatty()
        self.ok = self.failed = 0
        self._progress: Any = None
        self._total = total
        self._every = max(1, math.ceil(total / LOG_LINES))
        self._started = self._last_line = time.monotonic()

    def __enter__(self) -> Self:
        if self.enabled and not self.tty:
            self._line(f"study: {self._total} trials to run")
        if self.enabled and self.tty:
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self._progress = Progress(
                TextColumn("trials"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("[green]{task.fields[ok]} ok[/] [red]{task.fields[failed]} failed[/]"),
                TimeElapsedColumn(),
                TextColumn("ETA"),
                TimeRemainingColumn(),
                console=Console(stderr=True),
            )
            self._progress.__enter__()
            self._task = self._progress.add_task("trials", total=self._total, ok=0, failed=0)
        return self

    def advance(self, success: bool) -> None:
        if success:
            self.ok += 1
        else:
            self.failed += 1
        if self._progress is not None:
            self._progress.update(self._task, advance=1, ok=self.ok, failed=self.failed)
        elif self.enabled:
            done, now = self.ok + self.failed, time.monotonic()
            if (
                done % self._every == 0
                or done == self._total
                or now - self._last_line >= LOG_EVERY_S
            ):
                elapsed = now - self._started
                eta = elapsed / done * (self._total - done)
                self._line(
                    f"study: {done}/{self._total} trials done ({self.failed} failed), "
                    f"{_duration(elapsed)} elapsed, ETA {_duration(eta)}"
                )

    def _line(self, text: str) -> None:
        print(text, file=sys.stderr, flush=True)
        self._last_line = time.monotonic()

    def __exit__(self, *exc: object) -> None:
        if self._progress is not None:
            self._progress.__exit__(*exc)

"""Executors: where the trials of a study run. The runner only sees this small interface.

An executor takes the job dicts and a trial function and yields ``(job, result)`` pairs as
trials finish, in any order. It never raises for a failing trial: a trial that raises, or
whose worker process dies, yields an :func:`~microgait.study.results.error_result`. Writing
results is the driver's business (the runner records each pair as it arrives).

* :class:`LocalExecutor`: a process pool on this machine (the default).
* :class:`SerialExecutor`: in the driver process, one by one (debugging, profiling).

A cluster executor (Dask) implements the same ``submit_all``.

Workers never outlive their driver: each one asks the kernel for SIGKILL when its parent
dies (``prctl(PR_SET_PDEATHSIG)`` on Linux) and runs a watchdog thread that exits the
worker once its parent is gone (every POSIX system). A pool that is left early (an
exception, a signal, a closed generator) has its workers killed, not waited for.
"""

from __future__ import annotations

import multiprocessing
import os
import time
from collections import deque
from collections.abc import Callable, Generator, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol, runtime_checkable

from microgait._process import die_with_driver
from microgait.study.results import error_result, exception_result, normalize_result

Job = dict[str, Any]
Result = dict[str, Any]
#: A trial function: job dict -> result dict. Must be picklable (a module-level function).
TrialFn = Callable[[Job], Result]

#: Start method of worker processes: "spawn" starts clean interpreters (no inherited
#: threads, locks or MuJoCo state) and behaves the same on Linux, macOS and Windows.
DEFAULT_START_METHOD = "spawn"
#: Time a trial may run past its own wall budget before the watchdog records it as a
#: timeout and restarts the pool [s].
DEFAULT_WATCHDOG_GRACE_S = 60.0
#: Longest single wait for a result [s]: the wait is repeated, so this bounds nothing but
#: keeps the timeout within what the platform's clocks can represent.
MAX_WAIT_S = 3600.0


@runtime_checkable
class Executor(Protocol):
    """Runs trial jobs and yields ``(job, result)`` as each finishes."""

    def submit_all(self, jobs: Sequence[Job], trial_fn: TrialFn) -> Iterator[tuple[Job, Result]]:
        """Run every job once; yield each job (the same object) with its plain result."""
        ...


def guarded_call(trial_fn: TrialFn, job: Job) -> Result:
    """Run one trial; an exception or a malformed result becomes a recorded failure.

    This is what every executor runs on its worker.
    """
    try:
        raw = trial_fn(job)
    except Exception as error:  # noqa: BLE001 -- any trial error is a result, never a crash
        return exception_result(job, error)
    return normalize_result(job, raw)


class SerialExecutor:
    """Runs the jobs one by one in the calling process (a crash of a trial ends the study)."""

    def submit_all(self, jobs: Sequence[Job], trial_fn: TrialFn) -> Iterator[tuple[Job, Result]]:
        for job in jobs:
            yield job, guarded_call(trial_fn, job)


class LocalExecutor:
    """A pool of worker processes on this machine.

    At most ``workers`` jobs are in flight at a time, so when a worker process dies (a
    segfault, the out-of-memory killer) the suspects are exactly the jobs in flight: each is
    re-run alone in a one-process pool, the one that dies again is recorded as an ``error``
    failure, and the others complete normally. Then the pool restarts for the rest.

    A watchdog bounds every trial: a job with a ``wall_time_budget_s`` that has no result
    ``watchdog_grace_s`` after its budget (a trial stuck in C code, or ignoring its budget)
    is recorded as ``timeout``; the pool is killed and the other jobs in flight run again
    from the start in a fresh pool (trials are deterministic, so nothing changes).

    Args:
        workers: worker processes (default ``os.cpu_count()``; never more than the jobs).
        start_method: multiprocessing start method (``spawn`` or ``forkserver``).
        watchdog_grace_s: time past a job's wall budget before the watchdog fires [s].
    """

    def __init__(
        self,
        workers: int | None = None,
        start_method: str = DEFAULT_START_METHOD,
        watchdog_grace_s: float = DEFAULT_WATCHDOG_GRACE_S,
    ):
        if workers is not None and (isinstance(workers, bool) or workers < 1):
            raise ValueError(f"workers must be a positive integer, got {workers!r}")
        if not watchdog_grace_s >= 0:
            raise ValueError(f"watchdog_grace_s must be >= 0, got {watchdog_grace_s!r}")
        self.workers = workers or os.cpu_count() or 1
        self.watchdog_grace_s = float(watchdog_grace_s)
        self._context = multiprocessing.get_context(start_method)

    def submit_all(self, jobs: Sequence[Job], trial_fn: TrialFn) -> Iterator[tuple[Job, Result]]:
        queue: deque[Job] = deque(jobs)
        while queue:
            suspects = yield from self._run_pool(queue, trial_fn, min(self.workers, len(queue)))
            if suspects:
                yield from self._isolate(suspects, trial_fn)

    def _pool(self, workers: int) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(
            max_workers=workers,
            mp_context=self._context,
            initializer=die_with_driver,
            initargs=(os.getpid(),),
        )

    def _run_pool(
        self, queue: deque[Job], trial_fn: TrialFn, workers: int
    ) -> Generator[tuple[Job, Result], None, list[Job]]:
        """Run jobs from ``queue`` until it is empty or the pool breaks; return the suspects."""
        pool = self._pool(workers)
        in_flight: dict[Future[Result], Job] = {}
        deadlines: dict[Future[Result], float] = {}
        # start every worker and import the trial function's module before any watchdog
        # clock runs, so interpreter start-up never counts against a trial's budget
        warm = [pool.submit(_warm_up, trial_fn) for _ in range(workers)]
        wait(warm)
        if any(_broke(future) for future in warm):
            pool.shutdown(wait=False, cancel_futures=True)
            pool = self._pool(workers)
        clean = False
        try:
            while queue or in_flight:
                while queue and len(in_flight) < workers:
                    job = queue.popleft()
                    try:
                        future = pool.submit(guarded_call, trial_fn, job)
                    except BrokenProcessPool:
                        queue.appendleft(job)  # never started: not a suspect
                        return (yield from self._drain_broken(in_flight))
                    in_flight[future] = job
                    budget = job.get("wall_time_budget_s")
                    if budget is not None:
                        deadlines[future] = time.monotonic() + float(budget) + self.watchdog_grace_s
                timeout = None
                if deadlines:
                    timeout = min(MAX_WAIT_S, max(0.0, min(deadlines.values()) - time.monotonic()))
                done, _ = wait(in_flight, timeout=timeout, return_when=FIRST_COMPLETED)
                now = time.monotonic()
                if not done and not any(d <= now for d in deadlines.values()):
                    continue  # a long budget: wait again
                if not done:  # the watchdog: some trial overran its budget and grace
                    for future, deadline in list(deadlines.items()):
                        if deadline <= now and not future.done():
                            job = in_flight.pop(future)
                            del deadlines[future]
                            budget = float(job["wall_time_budget_s"])
                            yield (
                                job,
                                error_result(
                                    job,
                                    f"no result {budget + self.watchdog_grace_s:g} s after the trial "
                                    f"started (wall budget {budget:g} s): the worker was stopped",
                                    reason="timeout",
                                ),
                            )
                    for future, job in list(in_flight.items()):  # run again in a new pool
                        if not future.done():
                            queue.appendleft(job)
                        else:
                            yield job, _result(future, job)
                    in_flight.clear()
                    _kill_workers(pool)
                    return []
                if any(_broke(future) for future in done):
                    return (yield from self._drain_broken(in_flight))
                for future in done:
                    deadlines.pop(future, None)
                for future in done:
                    job = in_flight.pop(future)
                    yield job, _result(future, job)
            clean = True
            return []
        finally:
            if not clean:  # left early: a running trial must not outlive the study
                _kill_workers(pool)
            pool.shutdown(wait=clean, cancel_futures=True)

    @staticmethod
    def _drain_broken(
        in_flight: dict[Future[Result], Job],
    ) -> Generator[tuple[Job, Result], None, list[Job]]:
        """After the pool broke: yield what finished, return the rest (the suspects)."""
        wait(in_flight)  # a broken pool fails every pending future at once
        suspects = []
        for future, job in in_flight.items():
            if _broke(future):
                suspects.append(job)
            else:
                yield job, _result(future, job)
        in_flight.clear()
        return suspects

    def _isolate(self, suspects: list[Job], trial_fn: TrialFn) -> Iterator[tuple[Job, Result]]:
        """Re-run each suspect in its own one-process pool, all at once."""
        pools = [self._pool(1) for _ in suspects]
        futures = {
            pool.submit(guarded_call, trial_fn, job): job for pool, job in zip(pools, suspects)
        }
        pending = set(futures)
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    job = futures[future]
                    if _broke(future):
                        yield (
                            job,
                            error_result(
                                job,
                                "worker process died while running this trial",
                                reason="worker_lost",
                            ),
                        )
                    else:
                        yield job, _result(future, job)
        finally:
            for pool in pools:
                if pending:
                    _kill_workers(pool)
                pool.shutdown(wait=not pending, cancel_futures=True)


def _broke(future: Future[Any]) -> bool:
    return isinstance(future.exception(), BrokenProcessPool)


def _result(future: Future[Result], job: Job) -> Result:
    """The result of a finished future; an executor-side error (e.g. an unpicklable
    result) becomes a recorded failure."""
    error = future.exception()
    return future.result() if error is None else exception_result(job, error)


def _warm_up(trial_fn: TrialFn) -> None:
    """Runs on each new worker: unpickling ``trial_fn`` imports its module."""
    del trial_fn


def _kill_workers(pool: ProcessPoolExecutor) -> None:
    """Stop every worker process of ``pool`` (a hung trial cannot be cancelled otherwise)."""
    for process in list(getattr(pool, "_processes", {}).values()):
        try:
            process.kill()
        except (OSError, AttributeError):
            pass

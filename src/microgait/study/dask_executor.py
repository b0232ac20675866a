"""The Dask executor: trials on a Dask cluster, a local one or a running scheduler.

Same contract as :class:`~microgait.study.executors.LocalExecutor`: ``submit_all`` yields
``(job, result)`` as trials finish and never raises for a failing trial. Workers only run
:func:`~microgait.study.executors.guarded_call` and send the plain result back; the driver
writes the ledger. Dask is imported here, and only when a ``DaskExecutor`` is made, so the
base install never needs it (``pip install 'microgait[cluster]'``).

* Without a scheduler address it starts a ``LocalCluster`` of single-threaded worker
  processes that listens on loopback only, with no dashboard.
* With an address (``tcp://host:8786``, ``tls://host:8786``) it connects to a running
  scheduler, with mutual TLS (:class:`TLSFiles`) for ``tls://``.

The scheduler's address and TLS files are checked in
:mod:`microgait.study.dask_scheduler`, a task's key and outcome are read in
:mod:`microgait.study.dask_tasks` (their names are re-exported here).

Worker deaths use Dask's own mechanism: the scheduler re-runs a task whose worker died,
and after ``distributed.scheduler.allowed-failures`` re-runs it fails the task with
``KilledWorker``, recorded here as ``failure_reason = "worker_lost"``. On the local cluster
that setting is ``retries``, and each worker holds one task at a time, so a dying trial
never takes an innocent one with it.

Jobs are submitted incrementally: at most ``IN_FLIGHT_PER_THREAD`` per worker thread are
on the cluster at a time, so a study of 10k+ trials never floods the scheduler.
"""

from __future__ import annotations

import os
import pickle
import time
import uuid
from collections.abc import Iterator, Sequence
from typing import Any, Self

from microgait.errors import ConfigError
from microgait.study.dask_scheduler import (
    DEFAULT_PORT,
    SCHEMES,
    TLSFiles,
    check_scheduler_security,
    is_loopback_address,
    parse_scheduler_address,
)
from microgait.study.dask_tasks import WORKER_LOST, task_key, task_outcome, worker_lost_result
from microgait.study.executors import Job, Result, TrialFn, guarded_call
from microgait.study.jobs import current_versions

__all__ = [  # the executor and what its callers import from here (re-exported)
    "DEFAULT_PORT",
    "DEFAULT_RETRIES",
    "INSTALL_HINT",
    "IN_FLIGHT_PER_THREAD",
    "LOOPBACK",
    "RESIZE_EVERY_S",
    "SCHEMES",
    "WORKER_LOST",
    "DaskExecutor",
    "TLSFiles",
    "check_scheduler_security",
    "is_loopback_address",
    "parse_scheduler_address",
    "worker_lost_result",
]

#: Re-runs of a trial whose worker died, before it is recorded as ``worker_lost``.
DEFAULT_RETRIES = 2
#: Jobs on the cluster per worker thread: enough to keep each worker busy while results
#: travel back, few enough that the scheduler holds a bounded number of tasks.
IN_FLIGHT_PER_THREAD = 3
#: How often the in-flight bound follows a cluster that grows or shrinks [s].
RESIZE_EVERY_S = 10.0
#: Interface every local cluster process listens on.
LOOPBACK = "127.0.0.1"
#: How to get Dask.
INSTALL_HINT = "pip install 'microgait[cluster]'"


class DaskExecutor:
    """Runs trials on a Dask cluster.

    Use it as a context manager to start (or connect to) the cluster once for several
    studies; a bare :meth:`submit_all` starts it and closes it when done.

    Args:
        workers: worker processes of the local cluster (default ``os.cpu_count()``);
            not with ``scheduler`` (a running cluster has its own workers).
        scheduler: address of a running scheduler (``tcp://`` or ``tls://``); default: start
            a local cluster on loopback.
        tls: certificate files; required by, and only for, a ``tls://`` scheduler.
        retries: re-runs of a trial whose worker died on the local cluster (default
            ``DEFAULT_RETRIES``). A running scheduler uses its own
            ``distributed.scheduler.allowed-failures``.
        max_in_flight: jobs on the cluster at a time (default ``IN_FLIGHT_PER_THREAD`` per
            worker thread, following the cluster's size).
        connect_timeout_s: give up connecting to ``scheduler`` after this long [s]
            (default: Dask's ``distributed.comm.timeouts.connect``, 30 s, also set by the
            environment variable ``DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT``).
        insecure: allow a plain ``tcp://`` scheduler on another machine
            (:func:`check_scheduler_security`; refused otherwise).

    Raises:
        ConfigError: Dask is not installed (naming ``--executor``), a bad scheduler address,
            or TLS files that do not match the address's scheme.
        ValueError: a bad ``workers``, ``retries`` or ``max_in_flight``.
    """

    def __init__(
        self,
        workers: int | None = None,
        scheduler: str | None = None,
        tls: TLSFiles | None = None,
        retries: int | None = None,
        max_in_flight: int | None = None,
        connect_timeout_s: float | None = None,
        insecure: bool = False,
    ) -> None:
        _import_distributed()
        for name, value in (("workers", workers), ("max_in_flight", max_in_flight)):
            if value is not None and (isinstance(value, bool) or value < 1):
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        if retries is not None and (isinstance(retries, bool) or retries < 0):
            raise ValueError(f"retries must be a non-negative integer, got {retries!r}")
        self.scheduler = None if scheduler is None else parse_scheduler_address(scheduler)
        if self.scheduler is not None and (workers is not None or retries is not None):
            raise ValueError("workers and retries belong to the local cluster, not to a scheduler")
        is_tls = self.scheduler is not None and self.scheduler.startswith("tls://")
        if is_tls and tls is None:
            raise ConfigError(
                "--scheduler", "a tls:// scheduler needs --tls-ca, --tls-cert and --tls-key"
            )
        if tls is not None and not is_tls:
            raise ConfigError("--tls-ca", "TLS files need a tls:// scheduler address")
        if self.scheduler is not None:
            check_scheduler_security(self.scheduler, tls=is_tls, insecure=insecure)
        self.workers = None if self.scheduler else (workers or os.cpu_count() or 1)
        self.retries = DEFAULT_RETRIES if retries is None else retries
        self.tls = tls
        self.max_in_flight = max_in_flight
        self.connect_timeout_s = connect_timeout_s
        self._cluster: Any = None
        self._client: Any = None

    # -- lifecycle -------------------------------------------------------------------------

    def start(self) -> Self:
        """Start the local cluster or connect to the scheduler (nothing if already done).

        Raises:
            ConfigError: the scheduler cannot be reached (naming ``--scheduler``).
        """
        if self._client is not None:
            return self
        import dask
        from distributed import Client, LocalCluster

        if self.scheduler is None:
            settings = {
                "distributed.scheduler.allowed-failures": self.retries,
                # one task per worker thread: a dying trial takes no queued one with it
                "distributed.scheduler.worker-saturation": 1.0,
            }
            with dask.config.set(settings):
                self._cluster = LocalCluster(
                    n_workers=self.workers,
                    threads_per_worker=1,
                    processes=True,
                    host=LOOPBACK,
                    protocol="tcp://",
                    scheduler_port=0,
                    dashboard_address=None,
                    worker_dashboard_address=None,
                    # no dashboard; the scheduler's bare HTTP server (health, metrics) on
                    # a free loopback port rather than 0.0.0.0 or a fixed 8787
                    scheduler_kwargs={"dashboard": False, "dashboard_address": f"{LOOPBACK}:0"},
                )
            self._client = Client(self._cluster)
            return self
        options: dict[str, Any] = {}
        if self.tls is not None:
            options["security"] = self.tls.security()
        if self.connect_timeout_s is not None:
            options["timeout"] = self.connect_timeout_s
        try:
            self._client = Client(self.scheduler, **options)
        except (OSError, TimeoutError, ValueError) as error:
            message = str(error).replace("\n", " ") or type(error).__name__
            raise ConfigError(
                "--scheduler", f"cannot connect to {self.scheduler}: {message}"
            ) from None
        return self

    def close(self) -> None:
        """Disconnect, and stop the local cluster if this executor started it."""
        client, cluster = self._client, self._cluster
        self._client = self._cluster = None
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def client(self) -> Any:
        """The ``distributed.Client`` (None before :meth:`start`)."""
        return self._client

    @property
    def scheduler_address(self) -> str | None:
        """Where the scheduler listens (None before :meth:`start`)."""
        return None if self._client is None else self._client.scheduler.address

    # -- running ---------------------------------------------------------------------------

    def submit_all(self, jobs: Sequence[Job], trial_fn: TrialFn) -> Iterator[tuple[Job, Result]]:
        """Run every job once; yield each job (the same object) with its plain result.

        Raises:
            ConfigError: the workers cannot import ``trial_fn`` or run other versions of
                microgait, MuJoCo or numpy than this driver (their results would not
                match the trial keys).
            MicrogaitError: the scheduler was lost mid-study (the ledger keeps every
                finished trial; run the study again to resume).
        """
        if not jobs:
            return
        owned = self._client is None
        self.start()
        try:
            self._check_workers(trial_fn)
            yield from self._run(jobs, trial_fn)
        finally:
            if owned:
                self.close()

    def _check_workers(self, trial_fn: TrialFn) -> None:
        """Run one probe task: it unpickles ``trial_fn`` and reports the worker's versions.

        The function travels as bytes and is unpickled inside the task, so a worker that
        cannot import it fails the probe instead of its connection to the scheduler.
        """
        import cloudpickle

        payload = cloudpickle.dumps(trial_fn)  # by reference, like Dask (by value in __main__)
        probe = self._client.submit(_probe, payload, key=f"probe-{uuid.uuid4().hex}", pure=False)
        try:
            versions = probe.result()
        except Exception as error:  # noqa: BLE001 -- any failure of the probe is a setup error
            raise ConfigError(
                "--executor", f"Dask workers cannot run the trial function: {_one_line(error)}"
            ) from None
        if versions != current_versions():
            raise ConfigError(
                "--executor",
                f"Dask workers run {versions}, this driver {current_versions()}: "
                "install the same versions on every node",
            )

    def _run(self, jobs: Sequence[Job], trial_fn: TrialFn) -> Iterator[tuple[Job, Result]]:
        from distributed import as_completed

        pending = iter(jobs)
        in_flight: dict[str, tuple[Any, Job]] = {}  # task key -> (future, job)
        completed = as_completed()
        limit, resized_at = self._in_flight_limit(), time.monotonic()
        try:
            while True:
                if time.monotonic() - resized_at > RESIZE_EVERY_S:
                    limit, resized_at = self._in_flight_limit(), time.monotonic()
                while len(in_flight) < limit and (job := next(pending, None)) is not None:
                    future = self._client.submit(
                        guarded_call, trial_fn, job, key=task_key(job), pure=False
                    )
                    in_flight[future.key] = (future, job)
                    completed.add(future)
                if not in_flight:
                    return
                future, job = in_flight.pop(next(completed).key)
                result = task_outcome(future, job)
                future.release()
                yield job, result
        finally:
            if in_flight:  # the consumer stopped early, or the scheduler was lost
                self._client.cancel([future for future, _ in in_flight.values()])

    def _in_flight_limit(self) -> int:
        if self.max_in_flight is not None:
            return self.max_in_flight
        threads = sum(self._client.nthreads().values())
        return IN_FLIGHT_PER_THREAD * max(threads, 1)


def _import_distributed() -> None:
    try:
        import distributed  # noqa: F401
    except ImportError as error:
        raise ConfigError(
            "--executor", f"dask needs the cluster extra: {INSTALL_HINT} ({error})"
        ) from None


def _probe(trial_fn_pickle: bytes) -> dict[str, str]:
    """Runs on a worker: unpickle the trial function (importing it), report the versions."""
    pickle.loads(trial_fn_pickle)
    return current_versions()


def _one_line(error: BaseException) -> str:
    return f"{type(error).__name__}: {error}".replace("\n", " ")

"""The Dask executor: same ledger as the local executor, worker loss, loopback, TLS, queue."""

from __future__ import annotations

import functools
import os
import shutil
import sqlite3
import subprocess
import sys
import types
from pathlib import Path

import pytest

pytest.importorskip("distributed")

import psutil  # a dependency of distributed
from cluster_fakes import dies_once_trial, fake_trial, raising_trial

from microgait.errors import ConfigError
from microgait.study.config import apply_overrides, default_study
from microgait.study.dask_executor import (
    IN_FLIGHT_PER_THREAD,
    LOOPBACK,
    WORKER_LOST,
    DaskExecutor,
    TLSFiles,
    parse_scheduler_address,
)
from microgait.study.executors import (
    Executor,
    LocalExecutor,
    SerialExecutor,
    guarded_call,
)
from microgait.study.jobs import expand_jobs, job_label
from microgait.study.ledger import ledger_path
from microgait.study.runner import run_study

#: 2 courses x 2 robots x 2 conditions.
SMALL = {"robots": "ypp,rpp", "conditions": "baseline,speed-slow", "courses": "0:2"}
N_SMALL = 8
#: Ledger columns that are not the trial's result (when the row was written).
NOT_RESULT = ("created_at",)


def small_study():
    return apply_overrides(default_study(), **SMALL)


def ledger_rows(out: Path, ignore: tuple[str, ...] = NOT_RESULT) -> dict[str, dict]:
    """Every ledger row by key, with ``result_json`` as stored (its exact text)."""
    conn = sqlite3.connect(f"file:{ledger_path(out)}?mode=ro", uri=True)
    conn.row_factory = sqlite3.Row
    try:
        rows = [dict(r) for r in conn.execute("SELECT * FROM trials ORDER BY rowid")]
    finally:
        conn.close()
    by_key = {row["key"]: {k: v for k, v in row.items() if k not in ignore} for row in rows}
    assert len(by_key) == len(rows), "a trial was recorded twice"
    return by_key


@pytest.fixture(scope="module")
def dask_local():
    """One local Dask cluster of 2 workers for the module (started by the executor)."""
    with DaskExecutor(workers=2) as executor:
        yield executor


@pytest.fixture(scope="module")
def local_ledger(tmp_path_factory) -> dict[str, dict]:
    out = tmp_path_factory.mktemp("local")
    run_study(
        small_study(),
        out,
        trial_fn=fake_trial,
        progress=False,
        report=False,
        executor=LocalExecutor(2),
    )
    return ledger_rows(out)


def test_is_an_executor(dask_local: DaskExecutor) -> None:
    assert isinstance(dask_local, Executor)


def test_same_ledger_as_local_executor(
    dask_local: DaskExecutor, local_ledger: dict[str, dict], tmp_path: Path
) -> None:
    summary = run_study(
        small_study(),
        tmp_path,
        trial_fn=fake_trial,
        progress=False,
        report=False,
        executor=dask_local,
    )
    assert (summary.total, summary.ran) == (N_SMALL, N_SMALL)
    assert 0 < summary.failed < N_SMALL  # the fakes fail some trials: NaN metrics are compared too
    dask_ledger = ledger_rows(tmp_path)
    assert dask_ledger.keys() == local_ledger.keys()
    for key, row in dask_ledger.items():
        assert row == local_ledger[key]  # every column, result_json as text: bit for bit


def test_resume_runs_only_missing_trials(dask_local: DaskExecutor, tmp_path: Path) -> None:
    first = apply_overrides(small_study(), courses="0:1")
    run_study(
        first, tmp_path, trial_fn=fake_trial, progress=False, report=False, executor=dask_local
    )
    summary = run_study(
        small_study(),
        tmp_path,
        trial_fn=fake_trial,
        progress=False,
        report=False,
        executor=dask_local,
    )
    assert (summary.skipped, summary.ran, summary.total) == (4, 4, N_SMALL)
    assert len(ledger_rows(tmp_path)) == N_SMALL


def test_worker_killed_mid_study_is_retried(
    dask_local: DaskExecutor, local_ledger: dict[str, dict], tmp_path: Path
) -> None:
    marker_dir = tmp_path / "markers"
    marker_dir.mkdir()
    pids_before = set(dask_local.client.run(os.getpid).values())
    out = tmp_path / "study"
    trial = functools.partial(dies_once_trial, marker_dir=str(marker_dir))
    summary = run_study(
        small_study(), out, trial_fn=trial, progress=False, report=False, executor=dask_local
    )
    died_pid = int((marker_dir / "died").read_text())
    assert died_pid in pids_before  # a worker of the cluster died running the doomed job
    assert not psutil.pid_exists(died_pid)
    assert summary.ran == N_SMALL
    assert WORKER_LOST not in summary.failure_reasons
    assert ledger_rows(out) == local_ledger  # the retry gave the same result, recorded once
    dask_local.client.wait_for_workers(2, timeout=30)  # the nanny restarts the dead worker


def test_trial_that_always_kills_its_worker_is_worker_lost(
    dask_local: DaskExecutor, tmp_path: Path
) -> None:
    study = apply_overrides(default_study(), robots="ypp", conditions="baseline", courses="0:4")
    summary = run_study(
        study, tmp_path, trial_fn=raising_trial, progress=False, report=False, executor=dask_local
    )
    by_course = {row["course_seed"]: row for row in ledger_rows(tmp_path).values()}
    assert sorted(by_course) == [0, 1, 2, 3]  # every trial recorded exactly once
    assert by_course[0]["success"] == fake_trial(expand_jobs(study)[0])["success"]
    assert by_course[1]["failure_reason"] == "error"  # an exception, as with LocalExecutor
    assert by_course[1]["failure_detail"] == "ValueError: boom on course 1"
    assert by_course[2]["failure_reason"] == WORKER_LOST
    assert by_course[2]["failure_detail"].startswith("worker died on each of 3 attempts")
    assert by_course[2]["success"] == 0
    assert summary.failure_reasons[WORKER_LOST] == 1
    dask_local.client.wait_for_workers(2, timeout=30)


def test_local_cluster_listens_on_loopback_only(dask_local: DaskExecutor) -> None:
    assert dask_local.scheduler_address.startswith(f"tcp://{LOOPBACK}:")
    info = dask_local.client.scheduler_info()
    workers = info["workers"]
    assert len(workers) == 2
    for address, worker in workers.items():
        assert address.startswith(f"tcp://{LOOPBACK}:")
        assert worker["nanny"].startswith(f"tcp://{LOOPBACK}:")
    # every listening socket of the driver (scheduler, nannies) and of each worker process
    pids = [os.getpid(), *dask_local.client.run(os.getpid).values()]
    for pid in pids:
        listening = [
            c.laddr
            for c in psutil.Process(pid).net_connections(kind="inet")
            if c.status == psutil.CONN_LISTEN
        ]
        assert listening, pid
        assert {addr.ip for addr in listening} == {LOOPBACK}, (pid, listening)


def test_in_flight_jobs_are_bounded(dask_local: DaskExecutor, tmp_path: Path) -> None:
    jobs = expand_jobs(apply_overrides(small_study(), courses="0:5"))
    with DaskExecutor(scheduler=dask_local.scheduler_address, max_in_flight=3) as executor:
        submitted = []
        submit = executor.client.submit

        def counting_submit(*args, **kwargs):
            future = submit(*args, **kwargs)
            if future.key.startswith("trial-"):
                submitted.append(future.key)
            return future

        executor.client.submit = counting_submit
        outstanding = []
        results = []
        for job, result in executor.submit_all(jobs, fake_trial):
            outstanding.append(len(submitted) - len(results))
            results.append((job, result))
    assert max(outstanding) == 3  # pipelined, never more than the bound
    assert len(results) == len(submitted) == len(jobs)
    assert sorted(job_label(job) for job, _ in results) == sorted(map(job_label, jobs))
    assert all(result == guarded_call(fake_trial, job) for job, result in results)
    assert dask_local._in_flight_limit() == IN_FLIGHT_PER_THREAD * 2


def test_results_match_serial_executor(dask_local: DaskExecutor) -> None:
    jobs = expand_jobs(small_study())
    serial = {job_label(j): r for j, r in SerialExecutor().submit_all(jobs, fake_trial)}
    dask = {job_label(j): r for j, r in dask_local.submit_all(jobs, fake_trial)}
    assert dask == serial
    assert list(dask_local.submit_all([], fake_trial)) == []


def _driver_only_trial(job: dict) -> dict:
    return fake_trial(job)


def test_trial_function_workers_cannot_import_is_one_config_error(
    dask_local: DaskExecutor, monkeypatch: pytest.MonkeyPatch
) -> None:
    name = "module_only_on_the_driver"  # pickles by reference here, no such module on workers
    module = types.ModuleType(name)
    module.trial = _driver_only_trial
    monkeypatch.setitem(sys.modules, name, module)
    monkeypatch.setattr(_driver_only_trial, "__module__", name)
    monkeypatch.setattr(_driver_only_trial, "__qualname__", "trial")
    with pytest.raises(ConfigError, match="Dask workers cannot run the trial function"):
        list(dask_local.submit_all(expand_jobs(small_study())[:1], module.trial))


@pytest.mark.parametrize(
    "text, expected",
    [
        ("tcp://10.0.0.5:8786", "tcp://10.0.0.5:8786"),
        ("tls://head.cluster.lab:9000", "tls://head.cluster.lab:9000"),
        ("head", "tcp://head:8786"),
        ("tls://[::1]:8786", "tls://[::1]:8786"),
    ],
)
def test_scheduler_addresses(text: str, expected: str) -> None:
    assert parse_scheduler_address(text) == expected


@pytest.mark.parametrize("text", ["http://head:8786", "tcp://head:0", "tcp://", "a b", "tcp://h:x"])
def test_bad_scheduler_addresses(text: str) -> None:
    with pytest.raises(ConfigError, match="--scheduler"):
        parse_scheduler_address(text)


def test_unreachable_scheduler_is_config_error() -> None:
    executor = DaskExecutor(scheduler=f"tcp://{LOOPBACK}:9", connect_timeout_s=0.5)
    with pytest.raises(ConfigError, match=r"--scheduler: cannot connect to tcp://127\.0\.0\.1:9"):
        executor.start()


def test_tls_needs_a_tls_address_and_existing_files(tmp_path: Path) -> None:
    pem = tmp_path / "x.pem"
    pem.write_text("")
    with pytest.raises(ConfigError, match="--tls-ca: no such file"):
        TLSFiles(tmp_path / "missing.pem", pem, pem)
    with pytest.raises(ConfigError, match="tls://"):
        DaskExecutor(scheduler="tcp://head:8786", tls=TLSFiles(pem, pem, pem))
    with pytest.raises(ConfigError, match="--tls-ca, --tls-cert and --tls-key"):
        DaskExecutor(scheduler="tls://head:8786")
    with pytest.raises(ValueError, match="local cluster"):
        DaskExecutor(scheduler="tcp://head:8786", workers=2)


# -- a remote scheduler over mutual TLS ----------------------------------------------------


def _openssl(*args: str, cwd: Path) -> None:
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True)


def make_certificates(directory: Path, name: str) -> tuple[Path, Path, Path]:
    """A throw-away CA and one certificate it signed: (ca.pem, NAME.pem, NAME.key)."""
    ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"]
    _openssl(
        "req",
        "-x509",
        *ec,
        "-keyout",
        f"{name}-ca.key",
        "-out",
        f"{name}-ca.pem",
        "-days",
        "1",
        "-subj",
        f"/CN={name}-ca",
        cwd=directory,
    )
    _openssl(
        "req",
        *ec,
        "-keyout",
        f"{name}.key",
        "-out",
        f"{name}.csr",
        "-subj",
        f"/CN={name}",
        cwd=directory,
    )
    (directory / "san.ext").write_text(f"subjectAltName=IP:{LOOPBACK}\n")
    _openssl(
        "x509",
        "-req",
        "-in",
        f"{name}.csr",
        "-CA",
        f"{name}-ca.pem",
        "-CAkey",
        f"{name}-ca.key",
        "-CAcreateserial",
        "-out",
        f"{name}.pem",
        "-days",
        "1",
        "-extfile",
        "san.ext",
        cwd=directory,
    )
    return directory / f"{name}-ca.pem", directory / f"{name}.pem", directory / f"{name}.key"


@pytest.mark.skipif(shutil.which("openssl") is None, reason="needs the openssl command")
def test_remote_scheduler_over_tls(tmp_path: Path) -> None:
    from distributed import LocalCluster, Security

    ca, cert, key = make_certificates(tmp_path, "node")
    security = Security(
        tls_ca_file=str(ca),
        tls_scheduler_cert=str(cert),
        tls_scheduler_key=str(key),
        tls_worker_cert=str(cert),
        tls_worker_key=str(key),
        tls_client_cert=str(cert),
        tls_client_key=str(key),
        require_encryption=True,
    )
    jobs = expand_jobs(apply_overrides(small_study(), courses="0:1"))
    with LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=False,
        host=LOOPBACK,
        protocol="tls://",
        security=security,
        dashboard_address=None,
    ) as cluster:
        address = cluster.scheduler_address
        assert address.startswith(f"tls://{LOOPBACK}:")
        with DaskExecutor(scheduler=address, tls=TLSFiles(ca, cert, key)) as executor:
            results = {job_label(j): r for j, r in executor.submit_all(jobs, fake_trial)}
        assert results == {job_label(j): guarded_call(fake_trial, j) for j in jobs}
        # a client whose certificate another CA signed is refused
        other_ca, other_cert, other_key = make_certificates(tmp_path, "stranger")
        stranger = DaskExecutor(
            scheduler=address, tls=TLSFiles(other_ca, other_cert, other_key), connect_timeout_s=1.0
        )
        with pytest.raises(ConfigError, match="--scheduler: cannot connect"):
            stranger.start()

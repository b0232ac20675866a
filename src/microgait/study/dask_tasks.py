"""A trial as a Dask task: its key, and the ledger result of a finished one.

A task whose worker died on every attempt (Dask's ``KilledWorker``) is recorded with
``failure_reason = "worker_lost"``; any other executor-side error becomes a recorded
failure as :class:`~microgait.study.executors.LocalExecutor` records it; a cancelled task
(the scheduler was lost or restarted) stops the study instead.
"""

from __future__ import annotations

import asyncio
import uuid
from typing import Any

from microgait.errors import MicrogaitError
from microgait.study.executors import Job, Result
from microgait.study.jobs import job_label
from microgait.study.results import error_result, exception_result

#: Failure reason of a trial whose worker died on every attempt.
WORKER_LOST = "worker_lost"


def worker_lost_result(job: Job, detail: str) -> Result:
    """The result recorded for a trial whose worker died on every attempt."""
    return {**error_result(job, detail), "failure_reason": WORKER_LOST}


def task_key(job: Job) -> str:
    """A unique Dask key that names the trial (robot, condition, course seed)."""
    robot, condition, course_seed = job_label(job)
    return f"trial-{robot}-{condition}-{course_seed}-{uuid.uuid4().hex[:12]}"


def task_outcome(future: Any, job: Job) -> Result:
    """The plain result of a finished future. A trial whose worker died on every attempt
    or an executor-side error (e.g. an unpicklable result) becomes a recorded failure; a
    cancelled future (the scheduler was lost or restarted) stops the study."""
    from distributed import CancelledError, KilledWorker

    try:
        return future.result()  # a result lost with its worker is recomputed, then returned
    except (CancelledError, asyncio.CancelledError):
        raise MicrogaitError(
            f"Dask cancelled trial {job_label(job)} (scheduler lost or restarted); "
            "run the study again to resume"
        ) from None
    except KilledWorker as error:
        return worker_lost_result(
            job,
            f"worker died on each of {error.allowed_failures + 1} attempts "
            f"(last on {error.last_worker.address})",
        )
    except Exception as error:  # noqa: BLE001 -- recorded, as LocalExecutor does
        return exception_result(job, error)

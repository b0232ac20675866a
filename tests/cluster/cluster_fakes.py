"""Fake trials for the cluster tests, importable by Dask worker processes.

Workers unpickle a trial function by reference, so it must live in a module they can
import. Local-cluster workers are spawned with the driver's ``sys.path`` (pytest puts this
directory on it), and this module puts ``tests/study`` on it for ``study_fakes``.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

_STUDY_TESTS = str(Path(__file__).resolve().parents[1] / "study")
if _STUDY_TESTS not in sys.path:
    sys.path.insert(0, _STUDY_TESTS)

from study_fakes import fake_trial, raising_trial  # noqa: E402 (after the path setup)

__all__ = ["dies_once_trial", "fake_trial", "raising_trial"]

#: The job whose worker dies the first time it runs it.
DOOMED_LABEL = ("ypp", "speed-slow", 1)
#: Exit status of a worker killed by a fake trial.
DEATH_EXIT_CODE = 1


def dies_once_trial(job: dict, marker_dir: str) -> dict:
    """A fake trial; the worker running ``DOOMED_LABEL`` dies the first time (the marker
    file in ``marker_dir`` tells the retry that it already died)."""
    label = (job["robot_name"], job["condition"], job["course_seed"])
    if label == DOOMED_LABEL:
        try:
            fd = os.open(Path(marker_dir) / "died", os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            pass
        else:
            os.write(fd, str(os.getpid()).encode())
            os.close(fd)
            os._exit(DEATH_EXIT_CODE)
    return fake_trial(job)

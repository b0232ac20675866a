"""The study folder is untrusted input and the user's property (issue 15, round two).

* labels read from a ledger or manifest never make a path outside the folder, and long
  labels never make a file name the file system refuses (items 3, 4);
* one study at a time per folder (item 6);
* a damaged ledger or manifest is a one-line error naming the file (item 7);
* read-only and full storage give one-line errors and lose no finished trial (item 8);
* a folder that is not a study is not overwritten without ``--force``, and the input
  config is never overwritten (item 14).

Fast fake trials (``reliability_support.fast_fake_trial``) stand in for the simulation.
"""

from __future__ import annotations

import json
import os
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
from reliability_support import (
    FAKE_SLEEP_ENV,
    FIGURES,
    error_line,
    fast_fake_trial,
    invoke,
    ledger_rows,
)

from microgait.study.config import study_from_dict
from microgait.study.executors import SerialExecutor
from microgait.study.ledger import ledger_path
from microgait.study.runner import MANIFEST_FILE, run_study

SMALL = {
    "study": {"name": "folder", "courses": "0:4", "robots": ["ypp", "rpp"]},
    "conditions": {"baseline": {}, "speed-slow": {"max_base_speed_m_s": 0.1}},
}


@pytest.fixture(autouse=True)
def _no_sleep(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(FAKE_SLEEP_ENV, "0")


def make_study(out: Path, report: bool = True, data: dict = SMALL) -> Path:
    run_study(
        study_from_dict(data),
        out,
        executor=SerialExecutor(),
        trial_fn=fast_fake_trial,
        progress=False,
        report=report,
    )
    return out


def relabel(out: Path, old: str, new: str) -> None:
    """Rename robot ``old`` to ``new`` in the ledger and the manifest (as an attacker or a
    damaged disk could)."""
    conn = sqlite3.connect(ledger_path(out))
    with conn:
        conn.execute("UPDATE trials SET robot = ? WHERE robot = ?", (new, old))
    conn.close()
    manifest = json.loads((out / MANIFEST_FILE).read_text())
    manifest["trials"] = [[k, new if r == old else r, c, s] for k, r, c, s in manifest["trials"]]
    (out / MANIFEST_FILE).write_text(json.dumps(manifest))


def files_under(root: Path) -> set[Path]:
    return {p for p in root.rglob("*") if p.is_file()}


# -- items 3 and 4: labels in file names ---------------------------------------------------
@pytest.mark.parametrize(
    "label",
    ["x/../../PWNED", "../PWNED", "/tmp/PWNED", "a\\..\\..\\PWNED", "..", "x\x00y", "r" * 300],
)
def test_report_writes_only_inside_the_study_folder(tmp_path: Path, label: str) -> None:
    out = make_study(tmp_path / "deep" / "er" / "study", report=False)
    (out / "heatmap_x").mkdir()  # so that "heatmap_x/../../PWNED.png" resolves
    relabel(out, "ypp", label)
    before = files_under(tmp_path) - files_under(out)
    code, stderr = invoke(["report", str(out)])
    assert code == 0, stderr
    assert files_under(tmp_path) - files_under(out) == before, "wrote outside the folder"
    assert not any("PWNED" in p.name for p in files_under(tmp_path) - files_under(out))
    heatmaps = sorted(p.name for p in out.glob("heatmap_*.png"))
    assert len(heatmaps) == 3, heatmaps  # both robots and the morphology, none lost
    assert all(len(name.encode()) <= 120 for name in heatmaps), heatmaps
    FIGURES["study folder: hostile labels"] += 1


def test_two_labels_that_sanitize_alike_get_two_heatmaps(tmp_path: Path) -> None:
    out = make_study(tmp_path / "study", report=False)
    relabel(out, "ypp", "a/b")
    relabel(out, "rpp", "a_b")
    code, stderr = invoke(["report", str(out)])
    assert code == 0, stderr
    assert len(list(out.glob("heatmap_*.png"))) == 3


# -- item 6: one study at a time in a folder -------------------------------------------------
LOCK_DRIVER = """
import json, sys
from microgait.study.config import study_from_dict
from microgait.study.runner import run_study
from reliability_support import fast_fake_trial
run_study(study_from_dict(json.loads(sys.argv[2])), sys.argv[1], workers=1,
          trial_fn=fast_fake_trial, progress=False, report=False)
"""


def test_a_second_study_in_the_same_folder_is_refused_naming_the_first(tmp_path: Path) -> None:
    here = Path(__file__).resolve().parent
    out = tmp_path / "out"
    data = {**SMALL, "study": {**SMALL["study"], "courses": "0:100"}}
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(here.parents[1] / "src"), str(here)]),
        FAKE_SLEEP_ENV: "0.1",
    }
    first = subprocess.Popen(
        [sys.executable, "-c", LOCK_DRIVER, str(out), json.dumps(data)],
        env=env,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + 60
        while ledger_rows(out) == 0:
            assert first.poll() is None, first.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.05)
        config = tmp_path / "study.toml"
        config.write_text(
            '[study]\ncourses = "0:100"\nrobots = ["ypp", "rpp"]\n[conditions.baseline]\n'
            '[conditions.speed-slow]\nmax_base_speed_m_s = 0.1\n',
            encoding="utf-8",
        )
        before = ledger_rows(out)
        line = error_line(*invoke(["study", "--config", str(config), "--out", str(out)]))
        assert line.startswith("microgait: error: --out: "), line
        assert f"pid {first.pid}" in line, line
        assert ledger_rows(out) >= before  # the first study goes on, untouched
        assert first.poll() is None
    finally:
        first.kill()
        first.wait()
    FIGURES["study folder: concurrent studies refused"] += 1

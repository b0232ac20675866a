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


def test_a_second_study_in_the_same_folder_is_refused_naming_the_first(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(  # should the second study start, it runs fake trials
        "microgait.study.runner.DEFAULT_TRIAL_FN", "reliability_support:fast_fake_trial"
    )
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


# -- item 14: the user's files -------------------------------------------------------------
USER_CONFIG = """\
# my experiment: does a slower base help rpp?  (comments matter to me)
[study]
name = "mine"
courses = "0:2"
robots = ["rpp"]
[conditions.baseline]
[conditions.speed-slow]
max_base_speed_m_s = 0.1
"""


@pytest.fixture()
def fake_cli_trials(monkeypatch: pytest.MonkeyPatch) -> None:
    """``microgait study`` in this process runs fast fake trials."""
    monkeypatch.setattr(
        "microgait.study.runner.DEFAULT_TRIAL_FN", "reliability_support:fast_fake_trial"
    )


def test_a_folder_that_is_not_a_study_is_not_overwritten(
    tmp_path: Path, fake_cli_trials: None
) -> None:
    out = tmp_path / "paper-draft"
    out.mkdir()
    mine = {"report.md": "# my notes\n", "trials.csv": "a,b\n1,2\n", "study.toml": "x = 1\n"}
    for name, text in mine.items():
        (out / name).write_text(text, encoding="utf-8")
    config = tmp_path / "study.toml"
    config.write_text(USER_CONFIG, encoding="utf-8")
    args = ["study", "--config", str(config), "--out", str(out), "--no-progress"]
    line = error_line(*invoke(args))
    assert line.startswith("microgait: error: --out: "), line
    assert "--force" in line, line
    assert {p.name: p.read_text() for p in out.iterdir()} == mine
    code, stderr = invoke([*args, "--force"])  # asked for: the study runs there
    assert code == 0, stderr
    assert (out / "trials.sqlite").is_file() and (out / "report.md").read_text() != mine["report.md"]
    FIGURES["study folder: user files kept"] += 1


def test_the_input_config_is_never_overwritten(tmp_path: Path, fake_cli_trials: None) -> None:
    exp = tmp_path / "exp"
    exp.mkdir()
    config = exp / "study.toml"
    config.write_text(USER_CONFIG, encoding="utf-8")
    args = ["study", "--config", str(config), "--out", str(exp), "--no-progress"]
    code, stderr = invoke(args)  # a folder holding only its own config is fine
    assert code == 0, stderr
    assert config.read_text(encoding="utf-8") == USER_CONFIG
    code, stderr = invoke([*args, "--courses", "0:3"])  # a resume with a change, too
    assert code == 0, stderr
    assert config.read_text(encoding="utf-8") == USER_CONFIG
    manifest = json.loads((exp / MANIFEST_FILE).read_text())
    assert manifest["n_trials"] == 6 and manifest["study"]["study"]["courses"] == "0:3"
    FIGURES["study folder: user files kept"] += 1


def test_a_study_folder_is_resumed_without_force(tmp_path: Path, fake_cli_trials: None) -> None:
    out = make_study(tmp_path / "study")
    config = tmp_path / "study.toml"
    config.write_text(USER_CONFIG, encoding="utf-8")
    code, stderr = invoke(["study", "--config", str(config), "--out", str(out), "--no-progress"])
    assert code == 0, stderr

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
    toml_dumps,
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
            "[conditions.speed-slow]\nmax_base_speed_m_s = 0.1\n",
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
    assert (out / "trials.sqlite").is_file() and (out / "report.md").read_text() != mine[
        "report.md"
    ]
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


# -- item 7: damaged ledgers and manifests ---------------------------------------------------
PAGE = 4096


def _flip_bytes(path: Path) -> None:
    data = bytearray(path.read_bytes())
    assert len(data) > 4 * PAGE, len(data)
    for i in range(PAGE + 16, PAGE + 400):  # the first b-tree page after the header page
        data[i] ^= 0xFF
    path.write_bytes(bytes(data))


def _zero_page(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[PAGE : 2 * PAGE] = bytes(PAGE)
    path.write_bytes(bytes(data))


def _zero_last_pages(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[-2 * PAGE :] = bytes(2 * PAGE)
    path.write_bytes(bytes(data))


def _garbage_header(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[:100] = b"x" * 100
    path.write_bytes(bytes(data))


def _wrong_columns(path: Path) -> None:
    path.unlink()
    conn = sqlite3.connect(path)
    conn.execute("CREATE TABLE trials (key TEXT PRIMARY KEY, robot TEXT)")
    conn.execute("INSERT INTO trials VALUES ('k', 'ypp')")
    conn.execute("PRAGMA user_version=2")
    conn.commit()
    conn.close()


def _bad_result_json(path: Path) -> None:
    conn = sqlite3.connect(path)
    with conn:
        conn.execute("UPDATE trials SET result_json = '{not json' WHERE rowid = 1")
        conn.execute("UPDATE trials SET result_json = '[1, 2]' WHERE rowid = 2")
    conn.close()


def _bad_cell_types(path: Path) -> None:
    conn = sqlite3.connect(path)
    with conn:
        conn.execute("UPDATE trials SET course_seed = 'seven', success = 'yes' WHERE rowid = 1")
    conn.close()


LEDGER_DAMAGE = {
    "flipped bytes": _flip_bytes,
    "zeroed page": _zero_page,
    "zeroed last pages": _zero_last_pages,
    "garbage header": _garbage_header,
    "wrong columns": _wrong_columns,
    "bad result_json": _bad_result_json,
    "bad cell types": _bad_cell_types,
}


@pytest.mark.parametrize("command", ["report", "study"])
@pytest.mark.parametrize("damage", sorted(LEDGER_DAMAGE))
def test_a_damaged_ledger_is_a_one_line_error_naming_it(
    tmp_path: Path, fake_cli_trials: None, damage: str, command: str
) -> None:
    data = {**SMALL, "study": {**SMALL["study"], "courses": "0:30"}}  # several pages of rows
    out = make_study(tmp_path / "study", report=False, data=data)
    ledger = ledger_path(out)
    LEDGER_DAMAGE[damage](ledger)
    if command == "report":
        args = ["report", str(out)]
    else:
        config = tmp_path / "study.toml"
        config.write_text(toml_dumps(data), encoding="utf-8")
        args = ["study", "--config", str(config), "--out", str(out), "--no-progress"]
    line = error_line(*invoke(args))
    assert line.startswith(f"microgait: error: {ledger}: "), line
    FIGURES["study folder: damaged ledgers"] += 1


MANIFEST_DAMAGE = {
    "trials a number": {"trials": 5},
    "trials rows too short": {"trials": [[1]]},
    "a string": "x",
    "a list": [1, 2],
    "null": None,
    "trials of wrong types": {"trials": [[1, 2, 3, "four"]]},
    "conditions a list": {"conditions": [1]},
    "study not a table": {"study": "paper"},
    "versions of numbers": {"versions": {"numpy": 2}},
}


@pytest.mark.parametrize("damage", sorted(MANIFEST_DAMAGE))
def test_a_manifest_of_the_wrong_shape_is_a_one_line_error_naming_it(
    tmp_path: Path, damage: str
) -> None:
    out = make_study(tmp_path / "study", report=False)
    path = out / MANIFEST_FILE
    value = MANIFEST_DAMAGE[damage]
    if isinstance(value, dict):
        value = {**json.loads(path.read_text()), **value}
    path.write_text(json.dumps(value))
    line = error_line(*invoke(["report", str(out)]))
    assert line.startswith(f"microgait: error: {path}: "), line
    FIGURES["study folder: damaged manifests"] += 1


def test_an_intact_study_still_reports(tmp_path: Path) -> None:
    out = make_study(tmp_path / "study", report=False)
    code, stderr = invoke(["report", str(out)])
    assert code == 0, stderr


# -- item 8: read-only and full storage ------------------------------------------------------
def _make_read_only(folder: Path) -> object:
    """Make ``folder`` read-only (a read-only bind mount for root, who ignores permission
    bits; chmod otherwise); returns an undo function. Skips where neither is possible."""
    if os.geteuid() != 0:
        modes = {p: p.stat().st_mode for p in [folder, *folder.iterdir()]}
        for p in modes:
            p.chmod(0o555 if p.is_dir() else 0o444)
        return lambda: [p.chmod(m) for p, m in modes.items()]
    mounted = subprocess.run(
        ["mount", "--bind", str(folder), str(folder)], check=False, capture_output=True
    )
    if mounted.returncode != 0:
        pytest.skip(f"cannot make a read-only folder as root: {mounted.stderr!r}")
    remount = ["mount", "-o", "remount,bind,ro", str(folder)]
    if subprocess.run(remount, check=False, capture_output=True).returncode != 0:
        subprocess.run(["umount", str(folder)], check=True)
        pytest.skip("cannot remount read-only")
    return lambda: subprocess.run(["umount", str(folder)], check=True)


def test_report_reads_a_read_only_study_folder(tmp_path: Path) -> None:
    out = make_study(tmp_path / "study", report=False)
    elsewhere = tmp_path / "report-copy"
    undo = _make_read_only(out)
    try:
        # the ledger opens; the report cannot go into the folder: one line, pointing at --out
        line = error_line(*invoke(["report", str(out)]))
        assert f"{out}" in line and "--out" in line, line
        code, stderr = invoke(["report", str(out), "--out", str(elsewhere)])
        assert code == 0, stderr
    finally:
        undo()
    assert (elsewhere / "report.md").is_file() and (elsewhere / "heatmap_ypp.png").is_file()
    assert not (out / "report.md").exists()
    FIGURES["study folder: read-only folders"] += 1


def test_an_unwritable_report_file_is_one_line_and_keeps_the_trials(
    tmp_path: Path, fake_cli_trials: None
) -> None:
    out = tmp_path / "study"
    out.mkdir()
    (out / "report.md").mkdir()  # a directory where a report file goes: cannot be written
    (out / "trials.sqlite").touch()  # ... in what is a study folder (an empty ledger)
    config = tmp_path / "study.toml"
    config.write_text(toml_dumps(SMALL), encoding="utf-8")
    line = error_line(
        *invoke(["study", "--config", str(config), "--out", str(out), "--no-progress"])
    )
    assert line.startswith(f"microgait: error: {out / 'report.md'}: "), line
    assert "16 of 16 trials are saved" in line, line
    assert ledger_rows(out) == 16
    line = error_line(*invoke(["report", str(out)]))
    assert line.startswith(f"microgait: error: {out / 'report.md'}: "), line


def test_a_full_disk_is_one_line_and_loses_no_finished_trial(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fake_cli_trials: None
) -> None:
    """SQLite's own 'database or disk is full' (SQLITE_FULL), made by a page limit."""
    from microgait.study import ledger as ledger_module

    opened = ledger_module.Ledger.__init__

    def small_disk(self, path, *, readonly=False):
        opened(self, path, readonly=readonly)
        pages = self._conn.execute("PRAGMA page_count").fetchone()[0]
        self._conn.execute(f"PRAGMA max_page_count={pages + 6}")

    monkeypatch.setattr(ledger_module.Ledger, "__init__", small_disk)
    data = {**SMALL, "study": {**SMALL["study"], "courses": "0:40"}}
    config = tmp_path / "study.toml"
    config.write_text(toml_dumps(data), encoding="utf-8")
    out = tmp_path / "study"
    line = error_line(
        *invoke(["study", "--config", str(config), "--out", str(out), "--no-progress"])
    )
    saved = ledger_rows(out)
    assert 0 < saved < 160
    assert line.startswith(f"microgait: error: {ledger_path(out)}: "), line
    assert "database or disk is full" in line and f"{saved} of 160 trials are saved" in line, line
    monkeypatch.setattr(ledger_module.Ledger, "__init__", opened)  # space again: resume
    code, stderr = invoke(["study", "--config", str(config), "--out", str(out), "--no-progress"])
    assert code == 0, stderr
    assert ledger_rows(out) == 160
    FIGURES["study folder: full disks"] += 1

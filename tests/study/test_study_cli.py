"""``microgait study`` and ``microgait report`` with ``--correction``, end to end on a ledger
of fake trials (the study command finds every trial done and only writes the report)."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib import image as mpimg
from study_fakes import fake_trial

from microgait.study.config import apply_overrides, quick_study
from microgait.study.executors import SerialExecutor
from microgait.study.figures import GREY
from microgait.study.runner import run_study

#: The CLI flags of the study (built the same way in Python below). overlap-50 is the fakes'
#: weakest effect (+5 %): on 6 courses some of its tests pass uncorrected but not Holm.
FLAGS = [
    "--quick",
    "--robots",
    "ypp,rpp",
    "--conditions",
    "baseline,amble,overlap-50",
    "--courses",
    "0:6",
]
N_TRIALS = 2 * 3 * 6


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "microgait.cli", *args],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A study directory whose ledger holds every trial of FLAGS (fake results)."""
    out = tmp_path_factory.mktemp("cli")
    study = apply_overrides(
        quick_study(), robots="ypp,rpp", conditions="baseline,amble,overlap-50", courses="0:6"
    )
    run_study(
        study, out, executor=SerialExecutor(), trial_fn=fake_trial, progress=False, report=False
    )
    return out


def read_stats(out: Path) -> list[dict[str, str]]:
    with (out / "stats.csv").open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def n_tests(out: Path) -> int:
    return sum(row["p"] != "nan" for row in read_stats(out))


def grey_share(path: Path) -> float:
    """Share of the image's pixels in the heatmaps' not-significant grey."""
    rgb = mpimg.imread(path)[..., :3].reshape(-1, 3)
    grey = np.array([int(GREY[i : i + 2], 16) / 255 for i in (1, 3, 5)])
    return float((np.abs(rgb - grey).max(axis=1) < 0.02).mean())


def test_study_with_correction(study_dir: Path) -> None:
    result = cli("study", *FLAGS, "--out", str(study_dir), "--no-progress", "--workers", "1",
                 "--correction", "holm")  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(f"{N_TRIALS} trials ({N_TRIALS} already done, 0 run)")
    text = (study_dir / "report.md").read_text()
    m = n_tests(study_dir)
    assert m > 0 and f"**Significance: Holm–Bonferroni p_holm ≤ 0.05 over {m} tests.**" in text
    assert "uncorrected)." not in text
    grey_holm = grey_share(study_dir / "heatmap_ypp.png")
    assert cli("report", str(study_dir)).returncode == 0  # the default: uncorrected
    grey_none = grey_share(study_dir / "heatmap_ypp.png")
    stats = read_stats(study_dir)
    ypp = [r for r in stats if r["robot"] == "ypp" and r["comparison"] == "gait"]
    lost = sum(float(r["p"]) <= 0.05 < float(r["p_holm"]) for r in ypp)
    assert lost > 0  # the fakes' weakest effects do not survive Holm
    assert grey_holm > grey_none  # ... and their cells turn grey


@pytest.mark.parametrize(
    "flags, rule",
    [
        ([], "**Significance: p ≤ 0.05 (paired t-test, uncorrected).**"),
        (["--correction", "none"], "**Significance: p ≤ 0.05 (paired t-test, uncorrected).**"),
        (
            ["--correction", "bh"],
            "**Significance: Benjamini–Hochberg q_bh ≤ 0.05 over {m} tests.**",
        ),
    ],
)
def test_report_with_correction(study_dir: Path, flags: list[str], rule: str) -> None:
    result = cli("report", str(study_dir), *flags)
    assert result.returncode == 0, result.stderr
    assert str(study_dir / "report.md") in result.stdout.splitlines()
    assert rule.format(m=n_tests(study_dir)) in (study_dir / "report.md").read_text()


@pytest.mark.parametrize("command", [["report", "{out}"], ["study", *FLAGS, "--out", "{out}"]])
def test_unknown_correction_is_a_one_line_error(study_dir: Path, command: list[str]) -> None:
    before = (study_dir / "trials.sqlite").stat().st_mtime_ns
    result = cli(*(a.format(out=study_dir) for a in command), "--correction", "sidak")
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "--correction" in lines[0] and "sidak" in lines[0]
    assert (study_dir / "trials.sqlite").stat().st_mtime_ns == before

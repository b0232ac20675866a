"""The report: every file, the paper's success table, stats rows, legible heatmap images."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from matplotlib import image as mpimg
from study_fakes import EFFECTS, fake_trial

from microgait.errors import ConfigError
from microgait.study.config import apply_overrides, default_study
from microgait.study.corrections import benjamini_hochberg, holm
from microgait.study.executors import SerialExecutor
from microgait.study.figures import GREY, clip_limit, write_heatmap
from microgait.study.ledger import Ledger, ledger_path
from microgait.study.report import write_report
from microgait.study.results import METRIC_NAMES
from microgait.study.runner import run_study
from microgait.study.stats import PairedComparison
from microgait.study.tables import STATS_COLUMNS

N_COURSES = 8
REPORT_FILES = {
    "success.csv",
    "success.md",
    "stats.csv",
    "heatmap_ypp.png",
    "heatmap_rpp.png",
    "heatmap_morphology.png",
    "margins.png",
    "trials.csv",
    "report.md",
}


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("study")
    study = apply_overrides(default_study(), courses=f"0:{N_COURSES}")
    summary = run_study(study, out, executor=SerialExecutor(), trial_fn=fake_trial, progress=False)
    assert {p.name for p in summary.report_files} >= REPORT_FILES
    return out


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def test_every_file_written(study_dir: Path) -> None:
    files = write_report(study_dir)
    names = {p.name for p in files}
    assert names >= REPORT_FILES
    for path in files:
        assert path.parent == study_dir and path.stat().st_size > 100, path.name


def test_success_table_matches_ledger(study_dir: Path) -> None:
    with Ledger(ledger_path(study_dir), readonly=True) as ledger:
        rows = ledger.rows()
    table = read_csv(study_dir / "success.csv")
    assert len(table) == 2 * 8
    assert [(r["robot"], r["condition"]) for r in table[:2]] == [
        ("ypp", "baseline"),
        ("ypp", "amble"),
    ]
    for entry in table:
        mine = [
            r for r in rows if (r["robot"], r["condition"]) == (entry["robot"], entry["condition"])
        ]
        assert int(entry["trials"]) == len(mine) == N_COURSES
        assert int(entry["succeeded"]) == sum(r["success"] for r in mine)
        reasons = {
            k.removeprefix("failed_"): int(v) for k, v in entry.items() if k.startswith("failed_")
        }
        assert sum(reasons.values()) == N_COURSES - int(entry["succeeded"])
        for reason, count in reasons.items():
            assert count == sum(r["failure_reason"] == reason for r in mine)
    md = (study_dir / "success.md").read_text()
    assert "| condition | ypp | rpp |" in md and "Failures by reason" in md


def test_stats_csv(study_dir: Path) -> None:
    table = read_csv(study_dir / "stats.csv")
    assert tuple(table[0]) == STATS_COLUMNS
    assert len(table) == (2 * 7 + 1) * len(METRIC_NAMES)
    morphology = [r for r in table if r["comparison"] == "morphology"]
    assert {(r["robot"], r["variant"], r["reference"]) for r in morphology} == {
        ("rpp", "rpp", "ypp")
    }
    for row in morphology:  # the fake's rpp is 25 % above ypp on every metric
        assert float(row["pct_change"]) == pytest.approx(25.0, abs=3.0) and float(row["p"]) < 0.05
    for row in table:
        if row["comparison"] == "gait" and EFFECTS[row["variant"]] != 0.0:
            assert float(row["pct_change"]) == pytest.approx(100 * EFFECTS[row["variant"]], abs=3.0)
            assert float(row["p"]) < 0.05
    # adjusted over the whole table as one family; the CI brackets the change
    p = np.array([float(r["p"]) for r in table])
    np.testing.assert_allclose([float(r["p_holm"]) for r in table], holm(p), rtol=1e-12)
    np.testing.assert_allclose([float(r["q_bh"]) for r in table], benjamini_hochberg(p), rtol=1e-12)
    for row in table:
        low, pct, high = (float(row[k]) for k in ("pct_ci_low", "pct_change", "pct_ci_high"))
        assert low < pct < high or np.isnan(float(row["p"])), row


def colour_classes(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Per pixel: grey (the not-significant colour), red-ish, blue-ish; and distinct colours."""
    rgb = mpimg.imread(path)[..., :3].reshape(-1, 3)
    grey = np.array([int(GREY[i : i + 2], 16) / 255 for i in (1, 3, 5)])
    is_grey = np.abs(rgb - grey).max(axis=1) < 0.02
    is_red = (rgb[:, 0] - rgb[:, 2]) > 0.15
    is_blue = (rgb[:, 2] - rgb[:, 0]) > 0.15
    packed = (np.round(rgb * 31).astype(np.int32) * np.array([1024, 32, 1])).sum(axis=1)
    return is_grey, is_red, is_blue, len(np.unique(packed))


def test_heatmaps_are_real_images(study_dir: Path) -> None:
    for name, rows in (
        ("heatmap_ypp.png", 7),
        ("heatmap_rpp.png", 7),
        ("heatmap_morphology.png", 1),
    ):
        height, width, channels = mpimg.imread(study_dir / name).shape
        assert channels in (3, 4) and width >= 1500 and height >= 300 + 60 * rows, name
        is_grey, is_red, is_blue, n_colours = colour_classes(study_dir / name)
        assert n_colours > 50, name  # text, shaded cells, colourbar
        assert is_red.mean() > 0.05, name  # the fake's positive effects
        if name != "heatmap_morphology.png":
            # the fake has negative effects (trot, speed-slow) and none (overlap-opt,
            # posture-low): blue cells and grey cells
            assert is_blue.mean() > 0.05 and is_grey.mean() > 0.05, name


def test_report_md(study_dir: Path) -> None:
    text = (study_dir / "report.md").read_text()
    for needle in (
        "![Robot ypp](heatmap_ypp.png)",
        "![Robot rpp](heatmap_rpp.png)",
        "![Morphology](heatmap_morphology.png)",
        "| mujoco |",
        "| speed-slow | `max_base_speed_m_s = 0.1` |",
        "Significant changes",
        "stats.csv",
        "trials.csv",
        "## Successful trials",
    ):
        assert needle in text, needle


def test_report_covers_the_current_study_only(study_dir: Path, tmp_path: Path) -> None:
    smaller = apply_overrides(default_study(), courses="0:3")
    for name in ("trials.sqlite", "manifest.json", "study.toml"):
        (tmp_path / name).write_bytes((study_dir / name).read_bytes())
    summary = run_study(
        smaller, tmp_path, executor=SerialExecutor(), trial_fn=fake_trial, progress=False
    )
    assert summary.ran == 0 and summary.total == 48
    assert len(read_csv(tmp_path / "trials.csv")) == 48
    assert (
        "(80 ledger rows of other study definitions not shown)"
        in (tmp_path / "report.md").read_text()
    )
    (tmp_path / "manifest.json").unlink()  # without a manifest: every row, newest per trial
    write_report(tmp_path)
    assert len(read_csv(tmp_path / "trials.csv")) == 2 * 8 * N_COURSES


def test_missing_or_empty_ledger(tmp_path: Path) -> None:
    with pytest.raises(ConfigError) as caught:
        write_report(tmp_path)
    assert caught.value.field == str(tmp_path) and "no trial ledger" in caught.value.message
    Ledger(ledger_path(tmp_path)).close()
    with pytest.raises(ConfigError) as caught:
        write_report(tmp_path)
    assert caught.value.field == str(tmp_path) and "no trials" in caught.value.message


def test_heatmap_greys_out_insignificant_and_nan(tmp_path: Path) -> None:
    def cell(metric: str, pct: float, p: float) -> PairedComparison:
        return PairedComparison(
            "gait", "ypp", "amble", "baseline", metric, 10, 1.0, 1 + pct / 100, pct, 2.0, p
        )

    comparisons = [
        cell("contact_score", 20.0, 0.001),
        cell("mechanical_work", 30.0, 0.4),
        cell("traversal_time", float("nan"), float("nan")),
    ]
    path = write_heatmap(
        comparisons,
        tmp_path / "h.png",
        "test",
        metrics=["contact_score", "mechanical_work", "traversal_time"],
    )
    is_grey, is_red, _, _ = colour_classes(path)
    # one red cell (significant +20 %), two grey cells (p = 0.4 and NaN)
    assert is_red.sum() > 1000
    assert 1.5 < is_grey.sum() / is_red.sum() < 2.5
    assert clip_limit(np.array([3.0, 42.0, 300.0]), np.array([True, True, False])) == 45.0
    assert clip_limit(np.array([500.0]), np.array([True])) == 100.0
    assert clip_limit(np.array([1.0]), np.array([False])) == 5.0

"""The report's stability view (plan modifications, wrench margins, margins.png), its gait
settings, the correction in force, and a report of a version-1 ledger."""

from __future__ import annotations

import csv
import math
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from matplotlib import image as mpimg
from study_fakes import fake_trial, old_fake_trial, write_v1_ledger

from microgait.planning.gait import GaitParams
from microgait.study.config import study_from_dict
from microgait.study.executors import SerialExecutor
from microgait.study.figures import write_heatmap, write_margins_plot
from microgait.study.jobs import expand_jobs
from microgait.study.ledger import Ledger, ledger_path
from microgait.study.report import write_report
from microgait.study.results import normalize_result
from microgait.study.runner import run_study
from microgait.study.stats import PairedComparison

N_COURSES = 6
#: A condition with its own stability threshold [N] (the fakes' margins reach -100 N).
TIGHT_THRESHOLD_N = 60.0
STUDY = {
    "study": {"name": "stability", "courses": f"0:{N_COURSES}"},
    "conditions": {
        "baseline": {},
        "amble": {"swing_order": "amble"},
        "tight": {"wrench_residual_threshold_n": TIGHT_THRESHOLD_N},
    },
}


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("stability")
    run_study(
        study_from_dict(STUDY), out, executor=SerialExecutor(), trial_fn=fake_trial, progress=False
    )
    return out


@pytest.fixture(scope="module")
def rows(study_dir: Path) -> list[dict]:
    with Ledger(ledger_path(study_dir), readonly=True) as ledger:
        return ledger.rows()


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def test_success_csv_stability_columns(study_dir: Path, rows: list[dict]) -> None:
    table = read_csv(study_dir / "success.csv")
    assert len(table) == 2 * 3
    below_somewhere = 0
    for entry in table:
        mine = [
            r for r in rows if (r["robot"], r["condition"]) == (entry["robot"], entry["condition"])
        ]
        margins = np.array([r["min_wrench_margin_n"] for r in mine])
        default = GaitParams().wrench_residual_threshold_n
        threshold = TIGHT_THRESHOLD_N if entry["condition"] == "tight" else default
        assert int(entry["modification_known"]) == len(mine) == N_COURSES
        assert int(entry["modified"]) == sum(r["n_modifications"] > 0 for r in mine)
        assert float(entry["modified_share"]) == pytest.approx(int(entry["modified"]) / N_COURSES)
        assert int(entry["margin_trials"]) == N_COURSES
        assert float(entry["margin_min_n"]) == margins.min()
        assert float(entry["margin_median_n"]) == pytest.approx(np.median(margins))
        assert float(entry["margin_max_n"]) == margins.max()
        assert float(entry["wrench_thresholds_n"]) == threshold
        assert int(entry["below_threshold"]) == int((margins < -threshold).sum())
        below_somewhere += int(entry["below_threshold"])
    assert below_somewhere > 0  # the tight threshold bites on some fake trials


def test_trials_csv_carries_the_stability_columns(study_dir: Path) -> None:
    trials = read_csv(study_dir / "trials.csv")
    assert len(trials) == 2 * 3 * N_COURSES
    jobs = {
        (j["robot_name"], j["condition"], j["course_seed"]): j
        for j in expand_jobs(study_from_dict(STUDY))
    }
    for entry in trials:
        job = jobs[(entry["robot"], entry["condition"], int(entry["course_seed"]))]
        expected = normalize_result(job, fake_trial(job))
        assert int(entry["n_modifications"]) == len(expected["modifications"])
        assert float(entry["min_wrench_margin_n"]) == expected["min_wrench_margin_n"]
        assert float(entry["wrench_threshold_n"]) == expected["wrench_threshold_n"]
        assert float(entry["time_outside_set_s"]) == expected["time_outside_set_s"]
        assert entry["nominal_failure"] == (expected["nominal_failure"] or "")


def test_stability_table_in_the_report(study_dir: Path, rows: list[dict]) -> None:
    text = (study_dir / "report.md").read_text()
    assert "### Plan modifications and wrench margins" in text
    for robot in ("ypp", "rpp"):
        mine = [r for r in rows if (r["robot"], r["condition"]) == (robot, "tight")]
        modified = sum(r["n_modifications"] > 0 for r in mine)
        margins = [r["min_wrench_margin_n"] for r in mine]
        below = sum(m < -TIGHT_THRESHOLD_N for m in margins)
        line = (
            f"| {robot} | tight | {modified}/{N_COURSES} ({100 * modified / N_COURSES:.0f} %) | "
            f"{np.median(margins):.1f} ({min(margins):.1f} … {max(margins):.1f}) | "
            f"{below}/{N_COURSES} | {TIGHT_THRESHOLD_N:g} |"
        )
        assert line in text, line
    # the margins figure sits with the success table, before the failures
    figure = text.index("![Minimum wrench margin per condition](margins.png)")
    assert text.index("### Successful trials") < figure < text.index("### Failures by reason")


def test_gait_settings_in_the_report(study_dir: Path) -> None:
    text = (study_dir / "report.md").read_text()
    settings = text[text.index("### Gait settings") : text.index("## Versions")]
    assert "| baseline | — (the defaults) |" in settings
    assert "| amble | `swing_order = amble` |" in settings
    assert f"| tight | `wrench_residual_threshold_n = {TIGHT_THRESHOLD_N}` |" in settings
    defaults = GaitParams().to_dict()
    for name, value in defaults.items():  # the full default set, once
        assert settings.count(f"| `{name}` | `{value}` |") == 1, name


def test_margins_plot_draws_the_failure_bound_below_zero(tmp_path: Path) -> None:
    trial_rows = [
        {"robot": "ypp", "condition": "baseline", "success": True, "min_wrench_margin_n": m}
        for m in (5.0, 8.0, 10.0, 12.0)
    ]
    path = write_margins_plot(
        trial_rows, ["ypp"], ["baseline"], tmp_path / "m.png", {("ypp", "baseline"): [50.0]}
    )
    rgb = mpimg.imread(path)[..., :3]
    red = (rgb[..., 0] > 0.6) & (rgb[..., 1] < 0.35) & (rgb[..., 2] < 0.35)
    blue = (rgb[..., 2] > 0.55) & (rgb[..., 0] < 0.45)
    legend_top = int(0.88 * rgb.shape[0])  # the legend (bottom strip) also holds both colours
    red_rows = np.flatnonzero(red[:legend_top].any(axis=1))
    blue_rows = np.flatnonzero(blue[:legend_top].any(axis=1))
    assert red_rows.size and blue_rows.size
    # image rows grow downwards: the bound at -50 N lies below every margin (5..12 N)
    assert red_rows.min() > blue_rows.max()
    assert write_margins_plot([], ["ypp"], ["baseline"], tmp_path / "none.png", {}) is None
    assert not (tmp_path / "none.png").exists()


def cell(p: float, p_holm: float, q_bh: float) -> PairedComparison:
    return PairedComparison("gait", "ypp", "amble", "baseline", "contact_score", 10, 1.0, 1.2,
                            20.0, 3.0, p, 10.0, 30.0, p_holm, q_bh)  # fmt: skip


@pytest.mark.parametrize("correction, red", [("none", True), ("holm", False), ("bh", True)])
def test_heatmap_masked_by_the_correction(tmp_path: Path, correction: str, red: bool) -> None:
    path = write_heatmap(
        [cell(0.01, 0.2, 0.03)],
        tmp_path / "h.png",
        "test",
        metrics=["contact_score"],
        correction=correction,
        n_tests=20,
    )
    rgb = mpimg.imread(path)[..., :3].reshape(-1, 3)
    is_red = (rgb[:, 0] - rgb[:, 2]) > 0.15
    # the colourbar alone is ~2 % red-ish; a coloured +20 % cell adds far more
    assert (is_red.mean() > 0.08) == red, is_red.mean()


@pytest.mark.parametrize("correction", ["none", "holm", "bh"])
def test_report_states_the_correction(study_dir: Path, correction: str) -> None:
    write_report(study_dir, correction)
    text = (study_dir / "report.md").read_text()
    stats = read_csv(study_dir / "stats.csv")
    m = sum(math.isfinite(float(r["p"])) for r in stats)
    hits = {k: sum(float(r[k]) <= 0.05 for r in stats) for k in ("p", "p_holm", "q_bh")}
    assert f"**{m} tests**" in text
    assert (
        f"Significant at 0.05: {hits['p']} of {m} tests uncorrected, {hits['p_holm']} after "
        f"Holm–Bonferroni, {hits['q_bh']} after Benjamini–Hochberg." in text
    )
    rule = {
        "none": "**Significance: p ≤ 0.05 (paired t-test, uncorrected).** This is the paper's test",
        "holm": f"**Significance: Holm–Bonferroni p_holm ≤ 0.05 over {m} tests.**",
        "bh": f"**Significance: Benjamini–Hochberg q_bh ≤ 0.05 over {m} tests.**",
    }[correction]
    assert rule in text
    column = {"none": "p", "holm": "p_holm", "bh": "q_bh"}[correction]
    ypp_amble = [r for r in stats if (r["robot"], r["variant"]) == ("ypp", "amble")]
    n_significant = sum(float(r[column]) <= 0.05 for r in ypp_amble)
    line = next(x for x in text.splitlines() if x.startswith("- **amble**"))
    assert (line.count(" %") == n_significant) or (n_significant == 0 and line.endswith("none"))
    write_report(study_dir)  # back to the default for the other tests


def test_report_of_a_version_1_ledger(tmp_path: Path) -> None:
    """A finished study of an older microgait: reported without touching its ledger."""
    study = study_from_dict(
        {"study": {"courses": "0:5", "robots": ["ypp"]}, "conditions": STUDY["conditions"]}
    )
    jobs = expand_jobs(study)
    write_v1_ledger(
        ledger_path(tmp_path), [(j, normalize_result(j, old_fake_trial(j))) for j in jobs]
    )
    names = {p.name for p in write_report(tmp_path)}
    assert "margins.png" not in names and {"report.md", "stats.csv", "success.csv"} <= names
    conn = sqlite3.connect(ledger_path(tmp_path))
    assert conn.execute("PRAGMA user_version").fetchone()[0] == 1
    conn.close()
    text = (tmp_path / "report.md").read_text()
    assert "| ypp | tight | – | – | – | – | – |" in text
    # without a manifest the gait settings come from the recorded parameters
    assert f"| tight | `wrench_residual_threshold_n = {TIGHT_THRESHOLD_N}` |" in text
    table = read_csv(tmp_path / "success.csv")
    assert {r["modification_known"] for r in table} == {"0"}
    assert {r["modified_share"] for r in table} == {"nan"}
    trials = read_csv(tmp_path / "trials.csv")
    assert len(trials) == len(jobs) and {r["n_modifications"] for r in trials} == {""}

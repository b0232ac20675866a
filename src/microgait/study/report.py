"""The study report: tables, statistics and heatmaps from a study directory's ledger.

``write_report(DIR)`` (also ``microgait report DIR``) reads ``DIR/trials.sqlite`` and
writes, next to it:

* ``success.csv``, ``success.md``: successful trials per condition and robot, and the
  failures broken down by reason;
* ``stats.csv``: every paired comparison (``stats.PairedComparison``);
* ``heatmap_<robot>.png`` per robot, ``heatmap_morphology.png``;
* ``trials.csv``: the flat trial table (also ``trials.parquet`` when pyarrow is installed);
* ``report.md``: all of it together, with the study definition and the versions.

When ``DIR/manifest.json`` exists (the runner writes it) the report covers exactly the
trials of the study last run in DIR; ledger rows of earlier definitions are counted, not
shown. Without it every ledger row is used, the newest one per (robot, condition, course).
"""

from __future__ import annotations

import datetime as dt
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from microgait.errors import ConfigError
from microgait.study.config import BASELINE
from microgait.study.ledger import Ledger, ledger_path
from microgait.study.runner import MANIFEST_FILE, STUDY_FILE
from microgait.study.stats import ALPHA, PairedComparison, gait_comparisons, morphology_comparisons
from microgait.study.tables import (
    success_markdown,
    write_stats_csv,
    write_success_csv,
    write_trials_table,
)

Row = dict[str, Any]


def write_report(out_dir: str | Path) -> list[Path]:
    """Write every report file of the study in ``out_dir``; return their paths.

    Raises:
        ConfigError: naming the directory, when it holds no ledger or an empty one.
    """
    out = Path(out_dir)
    path = ledger_path(out)
    if not path.is_file():
        raise ConfigError(str(out), f"no trial ledger ({path.name}) here: run a study first")
    with Ledger(path, readonly=True) as ledger:
        all_rows = ledger.rows()
        results = ledger.results()
    if not all_rows:
        raise ConfigError(str(out), f"the trial ledger {path.name} holds no trials")
    manifest = _read_manifest(out)
    rows, robots, conditions = _select(all_rows, manifest)
    if not rows:
        raise ConfigError(str(out), f"{path.name} holds no trial of the study in {MANIFEST_FILE}")
    hidden = len(all_rows) - len(rows)
    keys = {row["key"] for row in rows}
    versions = _versions(manifest, [r for r in results if r["key"] in keys])

    gait = gait_comparisons(rows, robots, conditions)
    morphology = morphology_comparisons(rows, robots)
    files = [
        write_success_csv(out / "success.csv", rows, robots, conditions),
        _write_text(out / "success.md", success_markdown(rows, robots, conditions)),
        write_stats_csv(out / "stats.csv", gait + morphology),
    ]
    heatmaps = _write_heatmaps(out, gait, morphology, robots)
    files += list(heatmaps.values())
    files += write_trials_table(out, rows)
    files.append(
        _write_text(
            out / "report.md",
            _report_markdown(
                out,
                manifest,
                rows,
                robots,
                conditions,
                versions,
                hidden,
                gait,
                morphology,
                heatmaps,
                [f.name for f in files],
            ),
        )
    )
    return files


def _write_heatmaps(
    out: Path,
    gait: Sequence[PairedComparison],
    morphology: Sequence[PairedComparison],
    robots: Sequence[str],
) -> dict[str, Path]:
    from microgait.study.figures import write_heatmap

    paths: dict[str, Path] = {}
    for robot in robots:
        mine = [c for c in gait if c.robot == robot]
        if mine:
            paths[robot] = write_heatmap(
                mine,
                out / f"heatmap_{robot}.png",
                f"{robot}: % change vs {BASELINE} (paired on courses where both succeeded)",
            )
    if morphology:
        reference = morphology[0].reference
        paths["morphology"] = write_heatmap(
            morphology,
            out / "heatmap_morphology.png",
            f"Morphology: {BASELINE} gait, % change vs {reference} (paired on courses where both succeeded)",
        )
    return paths


def _report_markdown(
    out: Path,
    manifest: Mapping[str, Any] | None,
    rows: Sequence[Row],
    robots: Sequence[str],
    conditions: Sequence[str],
    versions: list[Mapping[str, str]],
    hidden: int,
    gait: Sequence[PairedComparison],
    morphology: Sequence[PairedComparison],
    heatmaps: Mapping[str, Path],
    files: Sequence[str],
) -> str:
    study = (manifest or {}).get("study", {}).get("study", {})
    name = study.get("name", out.name)
    now = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    courses = sorted({int(row["course_seed"]) for row in rows})
    lines = [
        f"# Study report: {name}",
        "",
        f"Generated {now} from `trials.sqlite`: {len(rows)} trials"
        + (f" ({hidden} ledger rows of other study definitions not shown)" if hidden else "")
        + ".",
        "",
        "## Study definition",
        "",
    ]
    if study:
        lines += [
            f"- study seed: {study.get('seed')}",
            (
                f"- per-trial budgets: {study.get('wall_time_budget_s')} s wall clock, "
                f"{study.get('sim_time_budget_s')} s simulated"
            ),
        ]
    lines += [
        f"- robots: {', '.join(robots)}",
        f"- courses: {len(courses)} (seeds {_seed_summary(courses)})",
        f"- definition file: `{STUDY_FILE}`" if manifest else "- definition file: none",
        "",
        "| condition | changes from the baseline |",
        "|---|---|",
    ]
    changes = (manifest or {}).get("study", {}).get("conditions", {})
    for c in conditions:
        text = ", ".join(f"`{k} = {v}`" for k, v in changes.get(c, {}).items())
        lines.append(f"| {c} | {text or '—'} |")
    lines += ["", "## Versions", "", "| package | version |", "|---|---|"]
    for v in versions:
        lines += [f"| {k} | {v[k]} |" for k in sorted(v)]
    if len(versions) > 1:
        lines += ["", f"Warning: the trials ran under {len(versions)} different version sets."]
    lines += ["", success_markdown(rows, robots, conditions).replace("## ", "### ")]
    lines += [
        "## Paired comparisons",
        "",
        (
            f"Paired two-sided t-tests on the courses where both trials succeeded; % change "
            f"= 100 (variant − reference) / |reference|; grey cells: p > {ALPHA:g} or not "
            f"testable (n < 2, zero variance). All numbers: `stats.csv`."
        ),
        "",
    ]
    for key, path in heatmaps.items():
        chosen = morphology if key == "morphology" else [c for c in gait if c.robot == key]
        heading = "Morphology" if key == "morphology" else f"Robot {key}"
        lines += [f"### {heading}", "", f"![{heading}]({path.name})", ""]
        lines += _significant_table(chosen)
    lines += ["## Files", ""] + [f"- [`{f}`]({f})" for f in [*files, "report.md"]]
    return "\n".join(lines) + "\n"


def _significant_table(comparisons: Sequence[PairedComparison]) -> list[str]:
    """One line per variant: its significant changes, largest first."""
    from microgait.study.figures import METRIC_LABELS

    by_variant: dict[str, list[PairedComparison]] = {}
    for c in comparisons:
        by_variant.setdefault(c.variant, []).append(c)
    lines = [f"Significant changes (p ≤ {ALPHA:g}), largest first:", ""]
    for variant, group in by_variant.items():
        hits = sorted(
            (c for c in group if c.significant() and math.isfinite(c.pct_change)),
            key=lambda c: -abs(c.pct_change),
        )
        n = max((c.n for c in group), default=0)
        text = (
            ", ".join(
                f"{METRIC_LABELS.get(c.metric, c.metric)} {c.pct_change:+.1f} %" for c in hits
            )
            or "none"
        )
        label = variant if group[0].comparison == "gait" else f"{variant} vs {group[0].reference}"
        lines.append(f"- **{label}** (n = {n} pairs): {text}")
    return lines + [""]


def _select(
    rows: list[Row], manifest: Mapping[str, Any] | None
) -> tuple[list[Row], list[str], list[str]]:
    """Rows of the current study, and the robot and condition order."""
    if manifest and "trials" in manifest:
        trials = manifest["trials"]
        keys = {t[0] for t in trials}
        chosen = [row for row in rows if row["key"] in keys]
        robots = list(dict.fromkeys(t[1] for t in trials))
        conditions = list(dict.fromkeys(t[2] for t in trials))
        return chosen, robots, conditions
    newest: dict[tuple[str, str, int], Row] = {}
    for row in rows:  # insertion order: a later row supersedes an earlier one
        newest[(row["robot"], row["condition"], int(row["course_seed"]))] = row
    chosen = list(newest.values())
    robots = list(dict.fromkeys(row["robot"] for row in chosen))
    conditions = list(dict.fromkeys(row["condition"] for row in chosen))
    if BASELINE in conditions:
        conditions.remove(BASELINE)
        conditions.insert(0, BASELINE)
    return chosen, robots, conditions


def _read_manifest(out: Path) -> dict[str, Any] | None:
    path = out / MANIFEST_FILE
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        raise ConfigError(str(path), f"unreadable manifest: {error}") from None


def _versions(
    manifest: Mapping[str, Any] | None, results: Sequence[Mapping[str, Any]]
) -> list[dict[str, str]]:
    """The distinct version sets the trials report (else the manifest's)."""
    seen: dict[str, dict[str, str]] = {}
    for result in results:
        v = result.get("versions")
        if isinstance(v, dict) and v:
            seen.setdefault(json.dumps(v, sort_keys=True), v)
    if not seen and manifest and manifest.get("versions"):
        return [manifest["versions"]]
    return list(seen.values())


def _seed_summary(courses: Sequence[int]) -> str:
    if not courses:
        return "none"
    if courses == list(range(courses[0], courses[-1] + 1)):
        return f"{courses[0]}–{courses[-1]}"
    return ", ".join(map(str, courses[:10])) + (", …" if len(courses) > 10 else "")


def _write_text(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path

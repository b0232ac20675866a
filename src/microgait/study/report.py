"""The study report: tables, statistics and heatmaps from a study directory's ledger.

``write_report(DIR)`` (also ``microgait report DIR``) reads ``DIR/trials.sqlite`` and
writes, next to it:

* ``success.csv``, ``success.md``: successful trials per condition and robot, the
  failures broken down by reason, the share of trials that needed a plan modification and
  the distribution of the minimum wrench margin;
* ``margins.png``: the minimum wrench margins, a box per condition, a panel per robot
  (when any trial recorded a margin);
* ``stats.csv``: every paired comparison (``stats.PairedComparison``) with its CI and the
  Holm and Benjamini–Hochberg adjusted p-values over all comparisons of the report;
* ``heatmap_<robot>.png`` per robot, ``heatmap_morphology.png``, greyed out where a cell
  is not significant under the chosen correction (``corrections.Correction``);
* ``trials.csv``: the flat trial table (also ``trials.parquet`` when pyarrow is installed);
* ``robustness.csv``, ``robustness.png``: success rate and failure reasons against
  disturbance level, the curves of the conditions side by side (when the study has
  conditions that differ only in the size of one disturbance: ``study.robustness``);
* ``report.md``: all of it together, with the study definition and the versions.

When ``DIR/manifest.json`` exists (the runner writes it) the report covers exactly the
trials of the study last run in DIR; ledger rows of earlier definitions are counted, not
shown. Without it every ledger row is used, the newest one per (robot, condition, course).
"""

from __future__ import annotations

import datetime as dt
import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from microgait.errors import ConfigError
from microgait.study.config import BASELINE
from microgait.study.corrections import Correction
from microgait.study.ledger import Ledger, ledger_path
from microgait.study.manifest import MANIFEST_FILE, read_manifest
from microgait.study.paths import file_label, output_path, write_atomic
from microgait.study.report_comparisons import comparisons_markdown
from microgait.study.report_definition import definition_markdown
from microgait.study.stats import (
    PairedComparison,
    gait_comparisons,
    morphology_comparisons,
    n_tests,
    with_adjusted_p,
)
from microgait.study.tables import (
    success_markdown,
    write_stats_csv,
    write_success_csv,
    write_trials_table,
)

Row = dict[str, Any]


def write_report(
    out_dir: str | Path,
    correction: Correction | str = Correction.NONE,
    dest: str | Path | None = None,
) -> list[Path]:
    """Write every report file of the study in ``out_dir``; return their paths.

    The ledger and the manifest are only read (the ledger read-only): a study folder on
    read-only storage can be reported into another folder, ``dest``.

    Args:
        out_dir: the study directory (holds ``trials.sqlite``).
        correction: which p-value decides significance in ``report.md`` and masks the
            heatmaps: ``none`` (the paper's uncorrected paired t-test), ``holm`` or ``bh``.
        dest: where the report files go (created; default ``out_dir``).

    Raises:
        ConfigError: naming the directory, when it holds no ledger or an empty one; naming
            the ledger or the manifest when they are damaged; naming a report file that
            cannot be written.
    """
    correction = Correction(correction)
    study_dir = Path(out_dir)
    target = study_dir if dest is None else Path(dest)
    try:
        return _write_report(study_dir, correction, target)
    except ConfigError as error:
        read_only = ("Read-only file system", "Permission denied")
        if dest is None and any(text in error.message for text in read_only):
            raise ConfigError(
                error.field, f"{error.message} (write the report elsewhere with --out DIR)"
            ) from None
        raise


def _write_report(study_dir: Path, correction: Correction, out: Path) -> list[Path]:
    """:func:`write_report` from the study in ``study_dir`` into the folder ``out``."""
    path = ledger_path(study_dir)
    if not path.is_file():
        raise ConfigError(str(study_dir), f"no trial ledger ({path.name}) here: run a study first")
    with Ledger(path, readonly=True) as ledger:
        all_rows = ledger.rows()
        results = ledger.results()
    if not all_rows:
        raise ConfigError(str(study_dir), f"the trial ledger {path.name} holds no trials")
    manifest = _read_manifest(study_dir)
    rows, robots, conditions = _select(all_rows, manifest)
    if not rows:
        raise ConfigError(
            str(study_dir), f"{path.name} holds no trial of the study in {MANIFEST_FILE}"
        )
    if out != study_dir:
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise ConfigError(str(out), f"cannot create: {error.strerror or error}") from None
    keys = {row["key"] for row in rows}
    results = [r for r in results if r["key"] in keys]

    comparisons = with_adjusted_p(
        gait_comparisons(rows, robots, conditions) + morphology_comparisons(rows, robots)
    )
    margins = _write_margins(out, rows, robots, conditions, manifest)
    margins_name = margins.name if margins else None
    files = [
        _write(out, "success.csv", lambda tmp: write_success_csv(tmp, rows, robots, conditions)),
        _write_text(out, "success.md", success_markdown(rows, robots, conditions, margins_name)),
        _write(out, "stats.csv", lambda tmp: write_stats_csv(tmp, comparisons)),
        *([margins] if margins else []),
    ]
    heatmaps = _write_heatmaps(out, comparisons, robots, correction)
    files += list(heatmaps.values())
    robustness, robustness_files = _write_robustness(out, rows, manifest)
    files += robustness_files
    files += write_trials_table(out, rows)
    header = _header(study_dir, manifest, rows, len(all_rows) - len(rows))
    body = [
        *definition_markdown(manifest, rows, results, robots, conditions),
        *_versions_markdown(_versions(manifest, results)),
        success_markdown(rows, robots, conditions, margins_name).replace("## ", "### "),
        *comparisons_markdown(comparisons, heatmaps, correction),
        *robustness,
        "## Files",
        "",
        *(f"- [`{f}`]({f})" for f in [*(f.name for f in files), "report.md"]),
    ]
    files.append(_write_text(out, "report.md", "\n".join([*header, *body]) + "\n"))
    return files


def _write_margins(
    out: Path,
    rows: Sequence[Row],
    robots: Sequence[str],
    conditions: Sequence[str],
    manifest: Mapping[str, Any] | None,
) -> Path | None:
    """``margins.png`` (None when no trial recorded a margin). The thresholds drawn are the
    ones the trials report, else the condition's ``wrench_residual_threshold_n``."""
    from microgait.study.figures import write_margins_plot

    params = (manifest or {}).get("conditions") or {}
    thresholds: dict[tuple[str, str], list[float]] = {}
    for row in rows:
        value = row.get("wrench_threshold_n")
        cell = thresholds.setdefault((row["robot"], row["condition"]), [])
        if value is not None and math.isfinite(value) and value not in cell:
            cell.append(float(value))
    for (_robot, condition), cell in thresholds.items():
        fallback = (params.get(condition) or {}).get("wrench_residual_threshold_n")
        if not cell and isinstance(fallback, (int, float)):
            cell.append(float(fallback))
    return write_atomic(
        output_path(out, "margins.png"),
        lambda tmp: write_margins_plot(rows, robots, conditions, tmp, thresholds) is not None,
    )


def _write_robustness(
    out: Path, rows: Sequence[Row], manifest: Mapping[str, Any] | None
) -> tuple[list[str], list[Path]]:
    """The robustness section and files (none when the study has no curve)."""
    from microgait.study.robustness import (
        curves,
        curves_markdown,
        write_curves_csv,
        write_curves_plot,
    )

    found = curves(rows, manifest)
    if not found:
        return [], []
    files = [_write(out, "robustness.csv", lambda tmp: write_curves_csv(tmp, found))]
    plot = write_atomic(
        output_path(out, "robustness.png"),
        lambda tmp: write_curves_plot(tmp, found) is not None,
    )
    files += [plot] if plot else []
    return curves_markdown(found, plot.name if plot else None), files


def _write_heatmaps(
    out: Path,
    comparisons: Sequence[PairedComparison],
    robots: Sequence[str],
    correction: Correction,
) -> dict[str, Path]:
    from microgait.study.figures import write_heatmap

    m = n_tests(comparisons)
    gait = [c for c in comparisons if c.comparison == "gait"]
    morphology = [c for c in comparisons if c.comparison == "morphology"]
    paths: dict[str, Path] = {}
    for robot in robots:
        mine = [c for c in gait if c.robot == robot]
        if mine:
            title = f"{robot}: % change vs {BASELINE} (paired on courses where both succeeded)"

            def draw(tmp: Path, mine: list[Any] = mine, title: str = title) -> object:
                return write_heatmap(mine, tmp, title, correction=correction, n_tests=m)

            paths[robot] = _write(
                out,
                f"heatmap_{file_label(robot)}.png",  # a label from the ledger: untrusted
                draw,
            )
    if morphology:
        reference = morphology[0].reference
        title = (
            f"Morphology: {BASELINE} gait, % change vs {reference} "
            "(paired on courses where both succeeded)"
        )
        paths["morphology"] = _write(
            out,
            "heatmap_morphology.png",
            lambda tmp: write_heatmap(morphology, tmp, title, correction=correction, n_tests=m),
        )
    return paths


def _header(
    out: Path, manifest: Mapping[str, Any] | None, rows: Sequence[Row], hidden: int
) -> list[str]:
    study = (manifest or {}).get("study", {}).get("study", {})
    now = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    return [
        f"# Study report: {study.get('name', out.name)}",
        "",
        f"Generated {now} from `trials.sqlite`: {len(rows)} trials"
        + (f" ({hidden} ledger rows of other study definitions not shown)" if hidden else "")
        + ".",
        "",
    ]


def _versions_markdown(versions: Sequence[Mapping[str, str]]) -> list[str]:
    lines = ["## Versions", "", "| package | version |", "|---|---|"]
    for v in versions:
        lines += [f"| {k} | {v[k]} |" for k in sorted(v)]
    if len(versions) > 1:
        lines += ["", f"Warning: the trials ran under {len(versions)} different version sets."]
    return [*lines, ""]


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
    return read_manifest(out)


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


def _write(out: Path, name: str, write: Callable[[Path], object]) -> Path:
    """``out/name`` written atomically by ``write(tmp)`` (checked to lie inside ``out``)."""
    path = write_atomic(output_path(out, name), write)
    assert path is not None
    return path


def _write_text(out: Path, name: str, text: str) -> Path:
    return _write(out, name, lambda tmp: tmp.write_text(text, encoding="utf-8"))

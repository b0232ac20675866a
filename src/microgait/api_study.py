"""A design study through the API, as ``microgait study`` runs it (resumable, with its report)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from microgait.study.config import StudyDefinition
    from microgait.study.runner import StudySummary


def run_study(
    study: str | Path | StudyDefinition,
    out_dir: str | Path,
    *,
    robots: str | list[str] | None = None,
    conditions: str | list[str] | None = None,
    courses: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    correction: str = "none",
    force: bool = False,
) -> StudySummary:
    """Run a design study (resumable) and write its report, as ``microgait study`` does.

    Args:
        study: ``"quick"`` (2 courses, both robots, all conditions, 2 m), ``"paper"``
            (100 courses x 2 robots x 8 conditions, 10 m), a study TOML path, or a
            :class:`~microgait.study.config.StudyDefinition`.
        out_dir: the study folder: ``trials.sqlite`` (the ledger), ``trials.csv``,
            ``trials.parquet`` (with pyarrow, the ``[data]`` extra), ``report.md``, ...
            Run again into the same folder, only missing trials run.
        robots: only these robots (``"ypp,rpp"`` or a list).
        conditions: only these conditions (``"baseline,amble"`` or a list).
        courses: course seeds as a half-open range ``"A:B"``.
        workers: worker processes (default: all cores).
        progress: a progress bar on a terminal, a line now and then in a log.
        correction: the report's multiple-comparison correction: ``none``, ``holm``, ``bh``.
        force: write into a non-empty folder that is not a study.

    Returns:
        A :class:`~microgait.study.runner.StudySummary` (counts, failures by reason,
        report files). Read the trials with ``pandas.read_parquet(out_dir / "trials.parquet")``
        or ``pandas.read_csv(out_dir / "trials.csv")``.
    """
    from microgait.study.config import apply_overrides, default_study, load_study, quick_study
    from microgait.study.runner import run_study as run

    if isinstance(study, str) and study in ("quick", "paper"):
        definition = quick_study() if study == "quick" else default_study()
        config_path = None
    elif isinstance(study, (str, Path)):
        definition, config_path = load_study(study), Path(study)
    else:
        definition, config_path = study, None
    definition = apply_overrides(
        definition, robots=robots, conditions=conditions, courses=courses, workers=workers
    )
    return run(
        definition,
        out_dir,
        workers=workers,
        progress=progress,
        correction=correction,
        force=force,
        config_path=config_path,
    )

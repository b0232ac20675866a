"""Robustness curves: ``robustness``, success and failure reasons against disturbance level.

The command builds the study of :func:`~microgait.study.robustness.robustness_study`
(level 0 undisturbed, each other level a condition), runs it as any study, and prints
each curve found in its ledger.
"""

from __future__ import annotations

from pathlib import Path

import click

from microgait.cli._common import _condition_names, _LazyHelpOption, _seed, main, robot_option
from microgait.errors import ConfigError


@main.command()
@robot_option
@click.option(
    "--condition",
    default="baseline",
    show_default=True,
    cls=_LazyHelpOption,
    help_text=lambda: f"Gait condition: {_condition_names()}.",
)
@click.option("--courses", default="0:10", show_default=True, help="Course seeds A:B.")
@click.option(
    "--kind",
    type=click.Choice(["impulse", "constant", "payload", "noise"]),
    required=True,
    help="Disturbance kind; its level: impulse and constant [N], payload [kg], noise [mm].",
)
@click.option("--levels", required=True, help="Comma-separated levels, e.g. 0,50,100,200.")
@click.option(
    "--disturbance",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Template [disturbance] table of --kind whose size the level sets (default: "
    "docs/disturbances.md).",
)
@click.option(
    "--seed",
    "study_seed",
    callback=_seed,
    default="0",
    show_default=True,
    help="Study seed (the impacts' and noise's random streams).",
)
@click.option("--distance", type=float, default=None, help="Traversal distance [m] (10 m).")
@click.option("--workers", type=click.IntRange(min=1), default=None, help="Worker processes.")
@click.option(
    "--out",
    "out_dir",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Study folder (ledger, report, robustness.csv and robustness.png).",
)
@click.option("--no-progress", is_flag=True, help="No progress display.")
@click.option("--force", is_flag=True, help="Write into a non-empty folder that is no study.")
def robustness(
    robot_name: str,
    condition: str,
    courses: str,
    kind: str,
    levels: str,
    disturbance: Path | None,
    study_seed: int,
    distance: float | None,
    workers: int | None,
    out_dir: Path,
    no_progress: bool,
    force: bool,
) -> None:
    """Success rate and failure reasons of ROBOT's CONDITION against disturbance level
    (a study: level 0 undisturbed, each other level a condition)."""
    from microgait import api
    from microgait.cli.tools import _robot_option
    from microgait.planning.gait import check_condition
    from microgait.study.config import Condition, parse_course_range
    from microgait.study.robustness import parse_levels, robustness_study
    from microgait.study.runner import run_study

    spec = _robot_option("--robot", robot_name)
    try:
        check_condition(condition, len(spec.limbs), repr(spec.name))
    except ConfigError as error:
        raise ConfigError("--condition", error.message) from None
    template = None
    if disturbance is not None:
        from microgait.disturbances import load_disturbances

        specs = load_disturbances(disturbance).to_list()
        if len(specs) != 1:
            raise ConfigError("--disturbance", "a template holds exactly one disturbance")
        template = specs[0]
    if distance is not None and not (0.0 < distance <= 10.0):
        raise ConfigError("--distance", f"must be in (0, 10] m, got {distance:g}")
    definition = robustness_study(
        robot_name,
        Condition(condition, api.gait_params(condition)),
        parse_course_range(courses),
        kind,
        parse_levels(levels),
        template,
        seed=study_seed,
        traversal_m=distance,
        **({"workers": workers} if workers else {}),
    )
    summary = run_study(definition, out_dir, progress=not no_progress, force=force)
    from microgait.study.ledger import Ledger, ledger_path
    from microgait.study.manifest import read_manifest
    from microgait.study.robustness import curves

    with Ledger(ledger_path(out_dir), readonly=True) as ledger:
        rows = ledger.rows()
    keys = {t[0] for t in (read_manifest(out_dir) or {}).get("trials", [])}
    found = curves([r for r in rows if r["key"] in keys], read_manifest(out_dir))
    for curve in found:
        click.echo(f"{curve.robot} / {curve.name}: {curve.kind} level [{curve.unit}]")
        for p in curve.points:
            reasons = ", ".join(f"{r} {n}" for r, n in sorted(p.reasons.items()))
            click.echo(
                f"  {p.level:>8g}  {p.successes}/{p.trials} succeeded"
                + (f"  ({reasons})" if reasons else "")
            )
    click.echo(
        f"{summary.total} trials ({summary.skipped} already done, {summary.ran} run); "
        f"curves: {out_dir / 'robustness.csv'}, {out_dir / 'robustness.png'}; "
        f"report: {out_dir / 'report.md'}"
    )

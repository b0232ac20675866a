"""Design studies: ``study``, ``robustness``, ``search`` and ``report``."""

from __future__ import annotations

from pathlib import Path

import click

from microgait.cli._common import (
    _condition_names,
    _correction_option,
    _LazyHelpOption,
    _seed,
    main,
)
from microgait.errors import ConfigError


@main.command()
@click.option(
    "--config",
    "config_path",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Study TOML file (default: the paper's study).",
)
@click.option(
    "--quick",
    is_flag=True,
    help="A small study (2 courses, ypp and rpp unless --robots, every condition that "
    "applies to all its robots, 2 m).",
)
@click.option(
    "--robots",
    default=None,
    help="Comma-separated robots: built-ins (ypp, rpp, hex6, ypp7) or robot TOML files, "
    "e.g. ypp,rpp,hex6,ypp7. Without conditions of its own a study runs those that apply "
    "to every robot.",
)
@click.option(
    "--conditions",
    default=None,
    cls=_LazyHelpOption,
    help_text=lambda: (
        f"Comma-separated conditions, e.g. baseline,speed-slow (of {_condition_names()}; "
        "each must apply to every robot)."
    ),
)
@click.option("--courses", default=None, help="Half-open range of course seeds A:B, e.g. 0:100.")
@click.option(
    "--workers",
    type=click.IntRange(min=1, max=256),
    default=None,  # MAX_WORKERS
    help="Worker processes (default: all cores; at most 256).",
)
@click.option(
    "--out",
    "out_dir",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Study directory (ledger trials.sqlite, report).",
)
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@click.option(
    "--executor",
    "executor_kind",
    type=click.Choice(["local", "dask"]),
    default="local",
    show_default=True,
    help="Where trials run: a process pool here, or a Dask cluster (microgait[cluster]).",
)
@click.option(
    "--scheduler",
    default=None,
    metavar="ADDRESS",
    help="Dask scheduler to use, tcp://HOST:PORT or tls://HOST:PORT (default: a local cluster on loopback).",
)
@click.option(
    "--tls-ca",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="CA certificate (PEM) of a tls:// scheduler.",
)
@click.option(
    "--tls-cert",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Client certificate (PEM) for a tls:// scheduler.",
)
@click.option(
    "--tls-key",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Client private key (PEM) for a tls:// scheduler.",
)
@click.option(
    "--insecure",
    is_flag=True,
    help="Allow a plain tcp:// --scheduler on another machine (unencrypted, "
    "unauthenticated); refused otherwise.",
)
@click.option(
    "--paper",
    is_flag=True,
    help="The paper's study: 100 courses x 2 robots x 8 conditions (1600 trials, 10 m).",
)
@click.option(
    "--force",
    is_flag=True,
    help="Write into a non-empty folder that is not a study (its report.md, "
    "trials.csv, ... are overwritten).",
)
@_correction_option
def study(
    config_path: Path | None,
    quick: bool,
    robots: str | None,
    conditions: str | None,
    courses: str | None,
    workers: int | None,
    out_dir: Path,
    no_progress: bool,
    executor_kind: str,
    scheduler: str | None,
    tls_ca: Path | None,
    tls_cert: Path | None,
    tls_key: Path | None,
    insecure: bool,
    paper: bool,
    force: bool,
    correction: str,
) -> None:
    """Run a design study (resumable: finished trials are skipped) and write its report.

    Without --config or --quick it runs the paper's study (also --paper)."""
    from microgait.study.config import apply_overrides, default_study, load_study, quick_study
    from microgait.study.runner import run_study

    if config_path is not None and quick:
        raise ConfigError("--quick", "cannot be combined with --config")
    if paper and (config_path is not None or quick):
        raise ConfigError("--paper", "cannot be combined with --config or --quick")
    if insecure and executor_kind != "dask":
        raise ConfigError("--insecure", "needs --executor dask")
    if executor_kind == "local":
        dask_only = {
            "--scheduler": scheduler,
            "--tls-ca": tls_ca,
            "--tls-cert": tls_cert,
            "--tls-key": tls_key,
        }
        for flag, value in dask_only.items():
            if value is not None:
                raise ConfigError(flag, "needs --executor dask")
    elif scheduler is not None and workers is not None:
        raise ConfigError(
            "--workers", "sizes the local Dask cluster; a --scheduler has its own workers"
        )
    definition = (
        load_study(config_path) if config_path else (quick_study() if quick else default_study())
    )
    definition = apply_overrides(
        definition, robots=robots, conditions=conditions, courses=courses, workers=workers
    )
    if executor_kind == "local":
        summary = run_study(
            definition,
            out_dir,
            workers=workers,
            progress=not no_progress,
            correction=correction,
            force=force,
            config_path=config_path,
        )
    else:
        from microgait.study.dask_executor import (
            DaskExecutor,
            TLSFiles,
            check_scheduler_security,
            parse_scheduler_address,
        )

        tls = TLSFiles.from_options(tls_ca, tls_cert, tls_key)
        if scheduler is not None:  # before Dask is imported or anything is written
            check_scheduler_security(
                parse_scheduler_address(scheduler), tls=tls is not None, insecure=insecure
            )
        local_workers = None if scheduler else definition.workers
        with DaskExecutor(
            workers=local_workers, scheduler=scheduler, tls=tls, insecure=insecure
        ) as executor:
            summary = run_study(
                definition,
                out_dir,
                progress=not no_progress,
                executor=executor,
                correction=correction,
                force=force,
                config_path=config_path,
            )
    click.echo(
        f"{summary.total} trials ({summary.skipped} already done, {summary.ran} run) in "
        f"{summary.wall_time_s:.0f} s: {summary.succeeded} succeeded, {summary.failed} failed "
        f"{dict(summary.failure_reasons) if summary.failure_reasons else ''}".rstrip()
    )
    click.echo(f"report: {out_dir / 'report.md'}")


@main.command()
@click.option(
    "--robot",
    "robot_name",
    required=True,
    help="Built-in robot (ypp, rpp, hex6, ypp7) or a robot TOML file.",
)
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


@main.command()
@click.option(
    "--space",
    "space_path",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="The search space TOML (examples/search_space.toml).",
)
@click.option("--workers", type=click.IntRange(min=1), default=None, help="Worker processes.")
@click.option(
    "--out",
    "out_dir",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Search folder: trials.sqlite, points.csv, sensitivity.csv, pareto.csv and plots.",
)
@click.option("--force", is_flag=True, help="Write into a non-empty folder that is no study.")
def search(space_path: Path, workers: int | None, out_dir: Path, force: bool) -> None:
    """Design-space search: Sobol' sensitivity, a grid or a multi-objective Optuna search
    over gait parameters and robot spec fields (needs microgait[search]; docs/search.md)."""
    from microgait.search import load_space, run_search
    from microgait.search.run import check_extras

    space = load_space(space_path)
    check_extras()
    outcome = run_search(space, out_dir, workers=workers, force=force, keep=[space_path])
    feasible = sum(
        1 for r in outcome.results if r.successes and r.success_rate >= space.min_success_rate
    )
    click.echo(
        f"{space.strategy}: {len(outcome.results)} points ({feasible} feasible), "
        f"{outcome.trials_run} trials run; baseline success "
        f"{outcome.baseline.successes}/{outcome.baseline.trials}"
    )
    for path in outcome.files:
        click.echo(f"  {path}")


@main.command()
@click.argument("out_dir", type=click.Path(file_okay=False, path_type=Path))
@click.option(
    "--out",
    "dest",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Write the report files here (default: the study directory; use it for a "
    "study on read-only storage).",
)
@_correction_option
def report(out_dir: Path, dest: Path | None, correction: str) -> None:
    """(Re)write the report of a study directory: tables, statistics, heatmaps."""
    from microgait.study.report import write_report

    for path in write_report(out_dir, correction, dest=dest):
        click.echo(str(path))

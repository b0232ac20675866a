"""Design studies: ``study`` (on a process pool or a Dask cluster) and ``report``.

The other study commands have modules of their own, re-exported here:
``robustness`` (:mod:`microgait.cli.robustness`) and ``search`` (:mod:`microgait.cli.search`).
"""

from __future__ import annotations

from pathlib import Path

import click

from microgait.cli._common import (
    _condition_names,
    _correction_option,
    _LazyHelpOption,
    main,
)
from microgait.cli.robustness import robustness
from microgait.cli.search import search
from microgait.errors import ConfigError

__all__ = ["report", "robustness", "search", "study"]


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

"""Design-space search: ``search``, over gait parameters and robot spec fields."""

from __future__ import annotations

from pathlib import Path

import click

from microgait.cli._common import main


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

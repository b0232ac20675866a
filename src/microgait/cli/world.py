"""Commands about the world itself: a course, a scene, a robot export, a stance's wrench analysis."""

from __future__ import annotations

import json
import math
from pathlib import Path

import click

from microgait.cli._common import (
    _check_output_file,
    _seed,
    main,
    robot_option,
)
from microgait.errors import ConfigError, KinematicsError


@main.command()
@click.option("--seed", required=True, callback=_seed, help="Course seed (non-negative integer).")
@click.option("--json", "as_json", is_flag=True, help="Print the course as one JSON object.")
def course(seed: int, as_json: bool) -> None:
    """Print the randomized handrail course of SEED."""
    from microgait.courses import generate_course

    c = generate_course(seed)
    if as_json:
        click.echo(json.dumps(c.to_dict()))
        return
    click.echo(f"course seed {seed}: {c.n_pairs} handrail pairs, {len(c.anchors)} anchors")
    click.echo(
        f"{'id':>4} {'pair':>4} {'side':<5} {'x':>8} {'y':>8} {'z':>8}  quaternion (w x y z)"
    )
    for a in c.anchors:
        x, y, z = a.position
        q = " ".join(f"{v:+.4f}" for v in a.quaternion)
        click.echo(f"{a.id:>4} {a.pair:>4} {a.side:<5} {x:8.4f} {y:8.4f} {z:8.4f}  {q}")


@main.command()
@robot_option
@click.option("--course-seed", required=True, callback=_seed, help="Course seed.")
@click.option(
    "--base-height", type=float, default=0.8, show_default=True, help="Nominal base height [m]."
)
@click.option(
    "--out",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="MJCF file to write.",
)
def scene(robot_name: str, course_seed: int, base_height: float, out: Path) -> None:
    """Write a self-contained MJCF of a trial's world (open it with python -m mujoco.viewer)."""
    from microgait.courses import generate_course
    from microgait.execution.scene import build_scene
    from microgait.robots import load_robot

    if not (math.isfinite(base_height) and base_height > 0):
        raise ConfigError("--base-height", f"must be positive and finite, got {base_height}")
    try:
        world = build_scene(load_robot(robot_name), generate_course(course_seed), base_height)
    except KinematicsError as error:  # no start stance at this height (or for this robot)
        raise ConfigError("--base-height", f"{error} at base height {base_height} m") from None
    try:
        out.write_text(world.spec.to_xml(), encoding="utf-8")
    except OSError as error:
        raise ConfigError("--out", f"cannot write {out}: {error.strerror}") from None
    click.echo(f"wrote {out} ({world.model.nbody} bodies, {world.model.nu} actuators)")


@main.command()
@robot_option
@click.option(
    "--format",
    "fmt",
    required=True,
    type=click.Choice(["mjcf", "urdf"]),
    help="mjcf: the robot's MuJoCo model alone (no course); urdf: the same links, "
    "joints, limits and inertias with a floating root link 'base' (ROS, Pinocchio).",
)
@click.option("--out", required=True, type=click.Path(path_type=Path), help="File to write.")
def export(robot_name: str, fmt: str, out: Path) -> None:
    """Write a robot model for other tools (the world with a course: microgait scene)."""
    from microgait.robots import load_robot
    from microgait.robots.mjcf import robot_model_spec
    from microgait.robots.mjcf_text import spec_to_xml
    from microgait.robots.urdf import model_urdf

    try:
        robot = load_robot(robot_name)
    except ConfigError as error:  # name the option (a spec's own field stays in the message)
        message = error.message if error.field == "robot" else str(error)
        raise ConfigError("--robot", message) from None
    _check_output_file("--out", out)
    spec = robot_model_spec(robot)
    model = spec.compile()
    text = spec_to_xml(spec) if fmt == "mjcf" else model_urdf(model, robot)
    try:
        out.write_text(text, encoding="utf-8")
    except OSError as error:
        raise ConfigError("--out", f"cannot write {out}: {error.strerror or error}") from None
    click.echo(
        f"wrote {out} ({fmt}: {model.nbody - 1} bodies, {model.njnt - 1} joints, "
        f"{model.body_mass.sum():.3f} kg)"
    )


@main.command()
@click.option(
    "--input",
    "input_path",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Stance JSON: contacts, friction, push_force, grasp_force, optional directions/wrench/weights.",
)
@click.option("--json", "as_json", is_flag=True, help="Print the analysis as one JSON object.")
def wrench(input_path: Path, as_json: bool) -> None:
    """Analyse a stance by hand: support functions, wrench membership and margin, score."""
    from microgait.wrench import analyse_stance, format_stance_report, load_stance_file

    result = analyse_stance(load_stance_file(input_path))
    click.echo(json.dumps(result) if as_json else format_stance_report(result))

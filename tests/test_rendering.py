"""Watching (issue 16, part 4): the headless OpenGL back end, ``--view`` without a display,
and a trial's MP4 with its overlay, reference grid and gripper markers."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import mujoco
import numpy as np
import pytest
from click.testing import CliRunner
from scene_cache import cached_scene

from microgait import _gl
from microgait.cli import main
from microgait.execution.session import (
    OVERLAY_MARGIN_PX,
    VIDEO_FPS,
    VIDEO_SIZE,
    GripperShown,
    gripper_states,
    reference_geoms,
)

TRIAL = ["trial", "--robot", "ypp", "--course-seed", "0", "--strides", "1"]


def _headless_env(**extra: str) -> dict[str, str]:
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL", "PYOPENGL_PLATFORM")
    }
    return {**env, **extra}


def _python(code: str, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
        check=False,
    )


# -- the back end ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "environ, platform, libraries, expected",
    [
        ({}, "linux", {"libEGL.so.1", "libOSMesa.so.8"}, "egl"),
        ({}, "linux", {"libOSMesa.so.8"}, "osmesa"),
        ({}, "linux", {"libOSMesa.so.6"}, "osmesa"),
        ({}, "linux", set(), None),  # neither: left unset, the error says what to install
        ({"MUJOCO_GL": "osmesa"}, "linux", {"libEGL.so.1"}, None),  # the user's choice
        ({"DISPLAY": ":0"}, "linux", {"libEGL.so.1"}, None),  # GLFW with a display
        ({"WAYLAND_DISPLAY": "wayland-0"}, "linux", {"libEGL.so.1"}, None),
        ({}, "darwin", {"libEGL.so.1"}, None),  # macOS: MuJoCo picks CGL itself
    ],
)
def test_backend_choice(environ, platform, libraries, expected) -> None:
    assert _gl.choose_backend(environ, platform, loads=libraries.__contains__) == expected


def test_select_sets_only_an_unset_variable() -> None:
    environ: dict[str, str] = {"MUJOCO_GL": "glfw"}
    assert _gl.select(environ) is None and environ == {"MUJOCO_GL": "glfw"}


_RENDER = """
import json, os
import microgait
import mujoco
from microgait import _gl
xml = '<mujoco><worldbody><light pos="0 0 3"/><geom type="sphere" size=".5"/></worldbody></mujoco>'
model = mujoco.MjModel.from_xml_string(xml)
data = mujoco.MjData(model)
mujoco.mj_forward(model, data)
with mujoco.Renderer(model, 64, 64) as renderer:
    renderer.update_scene(data)
    brightest = int(renderer.render().max())
print(json.dumps({"gl": os.environ.get("MUJOCO_GL"), "expected": _gl.choose_backend(
    {}, loads=_gl._loads), "brightest": brightest}))
"""


def test_importing_microgait_makes_headless_rendering_work() -> None:
    """In a fresh process without a display or MUJOCO_GL, ``import microgait`` picks a back
    end that renders (EGL here; OSMesa where EGL is missing)."""
    probe = _python(
        "import json, microgait._gl as g; print(json.dumps(g.choose_backend({}, loads=g._loads)))",
        _headless_env(),
    )
    if json.loads(probe.stdout) is None:
        pytest.skip("neither libEGL nor libOSMesa loads on this machine")
    result = _python(_RENDER, _headless_env())
    assert result.returncode == 0, result.stderr
    seen = json.loads(result.stdout.splitlines()[-1])
    assert seen["gl"] == seen["expected"] in ("egl", "osmesa")
    assert seen["brightest"] > 0  # the sphere is lit: not a black frame


def test_mujoco_imported_first_is_left_alone_and_explained() -> None:
    code = (
        "import mujoco, os, microgait\nfrom microgait import _gl\n"
        "print(os.environ.get('MUJOCO_GL'), _gl.MUJOCO_IMPORTED_FIRST)\n"
        "print(_gl.missing_backend_message(RuntimeError('no context')))"
    )
    result = _python(code, _headless_env())
    first, message = result.stdout.splitlines()
    assert first == "None True"
    assert "imported before microgait" in message and "MUJOCO_GL=egl" in message


def test_missing_backend_message_says_what_to_install() -> None:
    message = _gl.missing_backend_message(RuntimeError("no context"))
    assert "libegl1" in message and "libosmesa6" in message and "\n" not in message


def test_video_without_a_working_backend_is_one_line(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    def no_gl(*args: object, **kwargs: object) -> None:
        raise mujoco.FatalError("gladLoadGL error")

    monkeypatch.setattr(mujoco, "Renderer", no_gl)
    monkeypatch.setattr(
        "microgait.execution.trial.TrialRunner.run",
        lambda self: pytest.fail("the trial ran although the video cannot be rendered"),
    )
    result = CliRunner().invoke(main, [*TRIAL, "--video", str(tmp_path / "t.mp4")])
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("microgait: error: --video: cannot render")
    assert "libosmesa6" in lines[0]


# -- --view ----------------------------------------------------------------------------------
@pytest.mark.parametrize("display", [None, ":99"])
def test_view_without_a_display_is_one_line(monkeypatch: pytest.MonkeyPatch, display) -> None:
    """No display, or a display that does not answer: one line, exit 2, no GLFW dump."""
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    if display is None:
        monkeypatch.delenv("DISPLAY", raising=False)
    else:
        monkeypatch.setenv("DISPLAY", display)
    monkeypatch.setattr("sys.platform", "linux")
    monkeypatch.setattr(
        "microgait.execution.session.run_cli_trial",
        lambda *a, **k: pytest.fail("the trial ran without a display"),
    )
    result = CliRunner().invoke(main, [*TRIAL, "--view"])
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("microgait: error: --view: "), result.stderr
    assert "GLFW" not in result.stderr.replace("(GLFW failed to start)", "")


# -- what the video shows --------------------------------------------------------------------
def test_gripper_states_follow_adhesion_and_touch() -> None:
    index = SimpleNamespace(n_limbs=4, adhesion=np.arange(4), touch_adr=np.arange(4))
    data = SimpleNamespace(
        ctrl=np.array([1.0, 1.0, 0.0, 0.0]), sensordata=np.array([3.0, 0.0, 2.0, 0.0])
    )
    assert gripper_states(data, index) == [
        GripperShown.HOLD,
        GripperShown.GRASP,
        GripperShown.RELEASE,
        GripperShown.SWING,
    ]


def test_reference_grid_lies_under_the_course_and_spans_it() -> None:
    scene = cached_scene("ypp", 0)
    model = scene.model
    rails = np.flatnonzero(model.geom_bodyid == 0)
    geoms = reference_geoms(model, np.zeros(3))
    bars = [g for g in geoms if g.type == mujoco.mjtGeom.mjGEOM_BOX]
    lowest_rail = (model.geom_pos[rails, 2] - model.geom_rbound[rails]).min()
    assert all(g.pos[2] + g.size[2] < lowest_rail for g in bars)
    along_x = [g for g in bars if g.size[0] > g.size[1]]
    span = along_x[0].pos[0] - along_x[0].size[0], along_x[0].pos[0] + along_x[0].size[0]
    assert span[0] <= model.geom_pos[rails, 0].min() and span[1] >= model.geom_pos[rails, 0].max()
    assert sum(g.type == mujoco.mjtGeom.mjGEOM_ARROW for g in geoms) == 1


def _frames(path: Path) -> list[np.ndarray]:
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    assert tuple(meta["size"]) == VIDEO_SIZE and meta["fps"] == VIDEO_FPS
    width, height = VIDEO_SIZE
    return [np.frombuffer(f, np.uint8).reshape(height, width, 3) for f in reader]


@pytest.mark.slow
def test_one_stride_video_shows_the_trial_and_keeps_the_physics(tmp_path: Path) -> None:
    pytest.importorskip("imageio_ffmpeg", reason="needs the video extra")
    from microgait.execution.session import run_cli_trial
    from microgait.planning.gait import condition_params
    from microgait.robots import load_robot

    robot, gait = load_robot("ypp"), condition_params("baseline", {})
    video = tmp_path / "stride.mp4"
    watched = run_cli_trial(robot, 0, gait, "baseline", strides=1, video=video, live=False)
    plain = run_cli_trial(robot, 0, gait, "baseline", strides=1, live=False)
    # the render-only geoms and the overlay leave the simulation bit-identical
    watched_dict, plain_dict = watched.to_dict(), plain.to_dict()
    watched_dict.pop("wall_time_s"), plain_dict.pop("wall_time_s")
    assert watched_dict == plain_dict
    frames = _frames(video)
    assert abs(len(frames) - watched.traversal_time_s * VIDEO_FPS) <= 3
    m = OVERLAY_MARGIN_PX
    for frame in frames:
        lit = (frame.max(axis=2) > 40).mean()
        assert lit > 0.05  # robot, rails and grid: not a black frame
        text = frame[m : m + 36, m : m + 200]
        assert (text.min(axis=2) > 180).sum() > 20  # white overlay text in the corner
    # the grid and the robot move in the frame (the follow camera tracks the robot)
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).mean() > 1.0
    # some gripper was shown swinging (its marker and overlay text in the swing colour)
    swing = np.array([89, 166, 255])
    assert any((np.abs(f.astype(int) - swing).max(axis=2) < 30).sum() > 10 for f in frames)

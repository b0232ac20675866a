"""The --plot figure from a synthetic runner-like object."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from microgait.errors import ConfigError
from microgait.execution.series import SeriesBuilder, TrialSeries
from microgait.metrics.plots import DPI, FIGSIZE_IN, plot_trial, stance_intervals

LIMBS = ("LF", "RF", "LH", "RH")
RECORD_DT_S = 0.01


def synthetic_series(duration_s: float = 6.0, limbs: tuple[str, ...] = LIMBS) -> TrialSeries:
    """A series as the trial records it, with one limb swinging at a time."""
    builder = SeriesBuilder(list(limbs))
    n = len(limbs)
    for k in range(1, round(duration_s / RECORD_DT_S) + 1):
        t = k * RECORD_DT_S
        wrench = (
            (20.0 * math.sin(2 * t), 5.0, 0.0, 0.0, 8.0 * math.cos(3 * t), 1.0)
            if t > 0.1
            else (0.0,) * 6
        )
        margin = 150.0 - 120.0 * math.sin(t) ** 2 if t >= 0.1 else float("nan")
        swinging = int(t // 1.5) % n
        in_swing = (t % 1.5) > 0.3
        stance = [0.0 if (i == swinging and in_swing) else 1.0 for i in range(n)]
        builder.append(
            time=t,
            stride=int(t // 6.0),
            distance=0.1 * t,
            speed=0.1 + 0.05 * math.sin(t),
            base_position=(0.1 * t, 0.0, 0.0),
            base_quaternion=(1.0, 0.0, 0.0, 0.0),
            base_linear_velocity=(0.1, 0.0, 0.0),
            base_angular_velocity=(0.0, 0.0, 0.0),
            joint_position=np.zeros(6 * n),
            joint_velocity=np.zeros(6 * n),
            joint_torque=np.zeros(6 * n),
            holding=stance,
            adhesion=stance,
            touch=np.array(stance) * 5.0,
            wholebody_wrench=wrench,
            swing_wrench=np.full(6, np.nan),
            margin=margin,
        )
    return builder.build()


def fake_runner(series: TrialSeries) -> SimpleNamespace:
    return SimpleNamespace(
        series=series,
        robot=SimpleNamespace(limb_names=LIMBS),
        gait=SimpleNamespace(wrench_residual_threshold_n=130.0),
    )


def rows(series: TrialSeries, sl: slice) -> TrialSeries:
    return TrialSeries({k: v[sl] for k, v in series.items()}, series.limb_names)


def fake_result(success: bool = True) -> SimpleNamespace:
    return SimpleNamespace(
        robot="ypp",
        condition="baseline",
        course_seed=3,
        success=success,
        failure_reason=None if success else "wrench_infeasible",
        distance_m=0.6,
        strides=2,
        sim_steps=6000,
    )


@pytest.mark.parametrize("success", [True, False])
def test_plot_writes_a_drawn_png_of_the_expected_size(tmp_path, success):
    from matplotlib.image import imread

    path = plot_trial(fake_runner(synthetic_series()), fake_result(success), tmp_path / "t.png")
    assert path.exists()
    image = imread(path)
    height, width = image.shape[:2]
    assert (width, height) == (round(FIGSIZE_IN[0] * DPI), round(FIGSIZE_IN[1] * DPI))
    rgb = image[..., :3]
    ink = (rgb < 0.9).any(axis=-1)  # anything darker than near-white
    assert ink.mean() > 0.05  # drawn, not blank: the strip bars alone cover more
    assert len(np.unique((rgb * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 20  # colours


def test_empty_series_is_a_one_line_config_error(tmp_path):
    with pytest.raises(ConfigError) as info:
        plot_trial(
            fake_runner(SeriesBuilder(list(LIMBS)).build()), fake_result(), tmp_path / "t.png"
        )
    assert info.value.field == "--plot"
    assert "\n" not in str(info.value)
    assert not (tmp_path / "t.png").exists()


def test_series_of_other_limbs_is_rejected(tmp_path):
    other = synthetic_series(1.0, limbs=("A", "B", "C"))  # not the robot's limbs
    with pytest.raises(ValueError, match="limbs"):
        plot_trial(fake_runner(other), fake_result(), tmp_path / "t.png")


def test_single_row_series_still_plots(tmp_path):
    path = plot_trial(
        fake_runner(rows(synthetic_series(), slice(50, 51))), fake_result(), tmp_path / "t.png"
    )
    assert path.exists()


def test_stance_intervals_are_runs_of_holding_samples():
    t = np.array([0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    holding = np.array([1, 1, 0, 0, 1, 0, 1])
    bars = stance_intervals(t, holding)
    starts, widths = zip(*bars)
    np.testing.assert_allclose(starts, [0.0, 0.4, 0.6])
    np.testing.assert_allclose(widths, [0.2, 0.1, 0.1])  # last sample: one median spacing


def test_stance_intervals_edge_cases():
    assert stance_intervals(np.array([]), np.array([])) == []
    assert stance_intervals(np.array([0.0, 1.0]), np.array([0, 0])) == []
    assert stance_intervals(np.array([2.0]), np.array([1])) == [(2.0, 0.0)]


def test_unwritable_path_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError) as info:
        plot_trial(fake_runner(synthetic_series(1.0)), fake_result(), tmp_path / "no" / "t.png")
    assert info.value.field == "--plot"

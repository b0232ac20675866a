"""Time-series figure of one trial (``microgait trial --plot FILE.png``).

Three panels share the time axis:

a. the whole-body motion-induced wrench (force and torque magnitudes, world frame, torque
   about the COM, 0.1 s moving average) against the wrench monitor's fast margin of the
   feasible contact wrench set, with the stability threshold at ``-threshold``;
b. a Hildebrand strip: one row per limb, filled while the limb holds a grasp;
c. the base speed, with the distance travelled on a second axis.

The data are ``TrialRunner.series``, a :class:`~microgait.execution.series.TrialSeries`
(recorded every ``record_every`` steps). matplotlib is
imported inside :func:`plot_trial` only, through its object API and the Agg canvas.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from microgait.errors import ConfigError
from microgait.metrics.accumulators import WB_FILTER_WINDOW_S

#: Rows at most this far past the 0.1 s window still precede the first filtered sample [s].
WINDOW_TOLERANCE_S = 1e-6
#: Shortest time axis [s] (a series of one row at t = 0 still gets a non-empty axis).
MIN_TIME_SPAN_S = 0.01
#: Figure size [in] and resolution [dots per inch]: 1500 x 1200 pixels.
FIGSIZE_IN = (10.0, 8.0)
DPI = 150
#: Relative heights of the wrench, contact and speed panels.
HEIGHT_RATIOS = (3.0, 1.6, 1.4)
#: Depth of the shaded infeasible band below the threshold, as a fraction of the panel.
INFEASIBLE_BAND = 0.06
#: Top of the wrench panel as a multiple of its largest value (room for the legend).
WRENCH_HEADROOM = 1.3

FORCE_COLOUR = "#1f77b4"
TORQUE_COLOUR = "#ff7f0e"
MARGIN_COLOUR = "#2ca02c"
THRESHOLD_COLOUR = "#d62728"
STANCE_COLOUR = "#4a4a4a"
SPEED_COLOUR = "#1f77b4"
DISTANCE_COLOUR = "#7f7f7f"


def stance_intervals(times_s: np.ndarray, holding: np.ndarray) -> list[tuple[float, float]]:
    """Runs of consecutive holding samples as ``(start [s], width [s])`` bars.

    Sample ``i`` stands for ``[t_i, t_{i+1})``; the last one is as long as the median
    sample spacing (a single sample: zero width).

    Args:
        times_s: (n,) increasing sample times [s].
        holding: (n,) bool or 0/1, whether the limb holds a grasp at each sample.
    """
    times_s = np.asarray(times_s, dtype=float)
    holding = np.asarray(holding).astype(bool)
    if times_s.size == 0:
        return []
    spacing = float(np.median(np.diff(times_s))) if times_s.size > 1 else 0.0
    ends = np.append(times_s[1:], times_s[-1] + spacing)
    edges = np.diff(np.concatenate([[0], holding.astype(int), [0]]))
    starts = np.flatnonzero(edges == 1)
    stops = np.flatnonzero(edges == -1) - 1  # last holding sample of each run
    return [(float(times_s[a]), float(ends[b] - times_s[a])) for a, b in zip(starts, stops)]


def _title(result: Any) -> str:
    status = "success" if result.success else f"FAILED ({result.failure_reason})"
    return (
        f"{result.robot} / {result.condition} / course {result.course_seed}: {status}"
        f" — {result.distance_m:.2f} m, {result.strides} strides"
    )


def plot_trial(runner: Any, result: Any, path: str | Path) -> Path:
    """Write the trial's time-series figure to a PNG.

    Args:
        runner: the :class:`~microgait.execution.trial.TrialRunner` after ``run()``; uses
            ``series``, ``robot.limb_names`` and ``gait.wrench_residual_threshold_n``.
        result: its :class:`~microgait.execution.trial.TrialResult` (for the title).
        path: PNG to write.

    Returns:
        the PNG path.

    Raises:
        ConfigError: nothing was recorded (``record_every`` was 0 or the trial ended
            within its first ``record_every`` steps), or ``path`` cannot be written.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    limbs = tuple(runner.robot.limb_names)
    series = runner.series
    if series.n_samples == 0:
        raise ConfigError(
            "--plot", f"no time series was recorded (the trial ran {result.sim_steps} steps)"
        )
    if tuple(series.limb_names) != limbs:
        raise ValueError(f"series limbs {series.limb_names} are not the robot's {list(limbs)}")
    t = series["time"]
    wrench = np.array(series["wholebody_wrench"], dtype=float)
    # no filtered wrench until the moving-average window has filled (zeros or NaN there)
    wrench[t <= WB_FILTER_WINDOW_S + WINDOW_TOLERANCE_S] = np.nan
    force = np.linalg.norm(wrench[:, :3], axis=1)
    torque = np.linalg.norm(wrench[:, 3:], axis=1)
    margin = series["margin"]
    threshold = float(runner.gait.wrench_residual_threshold_n)

    fig = Figure(figsize=FIGSIZE_IN, layout="constrained")
    FigureCanvasAgg(fig)
    ax_w, ax_c, ax_v = fig.subplots(3, 1, sharex=True, gridspec_kw={"height_ratios": HEIGHT_RATIOS})
    fig.suptitle(_title(result), fontsize=11)

    # (a) wrench against the feasible-set margin
    ax_w.plot(t, margin, color=MARGIN_COLOUR, lw=1.2, label="feasible-set margin [N]")
    ax_w.plot(t, force, color=FORCE_COLOUR, lw=1.0, label="|F| whole-body [N]")
    ax_w.axhline(0.0, color="black", lw=0.6)
    ax_w.axhline(
        -threshold,
        color=THRESHOLD_COLOUR,
        ls="--",
        lw=1.0,
        label=f"stability threshold −{threshold:g} N",
    )
    ax_w.set_ylabel("force, margin [N]")
    finite = margin[np.isfinite(margin)]
    high = max(
        float(np.nanmax(force)) if np.isfinite(force).any() else 0.0,
        float(finite.max()) if finite.size else 0.0,
        threshold,
    )
    top = WRENCH_HEADROOM * high
    deepest = min(-threshold, float(finite.min()) if finite.size else 0.0)
    low = deepest - INFEASIBLE_BAND * (top - deepest)
    ax_w.set_ylim(low, top)
    ax_w.axhspan(low, -threshold, color=THRESHOLD_COLOUR, alpha=0.15, lw=0)  # infeasible
    ax_t = ax_w.twinx()
    ax_t.plot(t, torque, color=TORQUE_COLOUR, lw=1.0, label="|τ| whole-body, about COM [N m]")
    ax_t.set_ylabel("torque [N m]", color=TORQUE_COLOUR)
    ax_t.tick_params(axis="y", colors=TORQUE_COLOUR)
    peak_torque = float(np.nanmax(torque)) if np.isfinite(torque).any() else 0.0
    # the torque axis shares the force axis's zero line and headroom
    t_top = WRENCH_HEADROOM * peak_torque if peak_torque > 0.0 else 1.0
    ax_t.set_ylim(t_top * low / top, t_top)
    lines, labels = ax_w.get_legend_handles_labels()
    t_lines, t_labels = ax_t.get_legend_handles_labels()
    ax_w.legend(
        lines + t_lines,
        labels + t_labels,
        loc="upper center",
        fontsize=8,
        ncols=4,
        framealpha=0.9,
    )
    ax_w.set_title(
        "(a) whole-body motion-induced wrench (0.1 s moving average) vs feasible wrench set",
        fontsize=9,
        loc="left",
    )

    # (b) Hildebrand strip of the grasps
    row_height = 0.7
    for row in range(len(limbs)):
        bars = stance_intervals(t, series["holding"][:, row])
        y = len(limbs) - 1 - row
        ax_c.broken_barh(bars, (y - row_height / 2, row_height), facecolors=STANCE_COLOUR)
    ax_c.set_yticks(range(len(limbs)), list(reversed(limbs)))
    ax_c.set_ylim(-0.6, len(limbs) - 0.4)
    ax_c.set_title("(b) grasps (filled: limb holds its anchor)", fontsize=9, loc="left")
    ax_c.grid(axis="x", alpha=0.3)

    # (c) base speed and distance
    ax_v.plot(t, series["speed"], color=SPEED_COLOUR, lw=1.0)
    ax_v.set_ylabel("base speed [m/s]", color=SPEED_COLOUR)
    ax_v.tick_params(axis="y", colors=SPEED_COLOUR)
    ax_v.set_ylim(bottom=0.0)
    ax_d = ax_v.twinx()
    ax_d.plot(t, series["distance"], color=DISTANCE_COLOUR, lw=1.0, ls=":")
    ax_d.set_ylabel("distance [m]", color=DISTANCE_COLOUR)
    ax_d.tick_params(axis="y", colors=DISTANCE_COLOUR)
    ax_v.set_title("(c) base speed (solid) and distance (dotted)", fontsize=9, loc="left")
    ax_v.set_xlabel("time [s]")
    ax_v.set_xlim(0.0, max(float(t[-1]), MIN_TIME_SPAN_S))
    for ax in (ax_w, ax_v):
        ax.grid(alpha=0.3)

    path = Path(path)
    try:
        fig.savefig(path, dpi=DPI)
    except OSError as error:
        raise ConfigError("--plot", f"cannot write {path}: {error.strerror or error}") from None
    return path

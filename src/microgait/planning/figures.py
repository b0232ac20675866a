"""Figures of a planned stride: a Hildebrand diagram and the planned base/gripper paths.

Imported only where used (matplotlib is loaded inside the functions).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from microgait.courses.anchors import Course
from microgait.planning.stride import StridePlan

_STAGE_COLOURS = ("#9e9e9e", "#64b5f6", "#1565c0", "#64b5f6", "#9e9e9e")
_STAGE_NAMES = ("release", "retreat", "transit", "approach", "grasp")


def plot_stride(plan: StridePlan, course: Course, path: str | Path, title: str = "") -> Path:
    """Hildebrand diagram (top) and planned paths in top and side view (bottom)."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch, Rectangle

    fig = Figure(figsize=(11, 7.5), constrained_layout=True)
    grid = fig.add_gridspec(2, 2, height_ratios=[1.0, 1.6])
    ax_h = fig.add_subplot(grid[0, :])
    order = plan.schedule.order
    for row, name in enumerate(order):
        start = plan.schedule.swing_window(name)[0]
        st = start + plan.swings[name].stage_times
        y = len(order) - 1 - row
        ax_h.add_patch(Rectangle((0, y - 0.35), plan.duration_s, 0.7, color="#e8f5e9", lw=0))
        for k in range(5):
            ax_h.add_patch(
                Rectangle((st[k], y - 0.35), st[k + 1] - st[k], 0.7, color=_STAGE_COLOURS[k], lw=0)
            )
        ax_h.text(st[0], y + 0.42, f"swing #{row + 1}", fontsize=8, va="bottom")
    ax_h.set_yticks(range(len(order)), [f"{n}" for n in reversed(order)])
    ax_h.set_xlim(0, plan.duration_s)
    ax_h.set_ylim(-0.6, len(order) - 0.2)
    ax_h.set_xlabel("time in stride [s]")
    ax_h.set_title(
        f"Hildebrand diagram: order {'-'.join(order)}, overlap {plan.schedule.overlap:.0%} "
        f"of the shorter swing, stride {plan.duration_s:.2f} s (green: grasping)"
    )
    handles = [Patch(color=c, label=n) for c, n in zip(_STAGE_COLOURS, _STAGE_NAMES)]
    handles.append(Patch(color="#e8f5e9", label="stance"))
    ax_h.legend(handles=handles, loc="upper right", ncols=6, fontsize=8)

    t = np.linspace(0.0, plan.duration_s, 400)
    base = plan.base.sample(t)
    x_lo = min(b[0] for b in base.positions) - 1.0
    x_hi = max(b[0] for b in base.positions) + 1.3
    near = [a for a in course.anchors if x_lo <= a.position[0] <= x_hi]
    for col, (i, j, label) in enumerate(((0, 1, "y [m]"), (0, 2, "z [m]"))):
        ax = fig.add_subplot(grid[1, col])
        ax.plot(base.positions[:, i], base.positions[:, j], "k-", lw=2, label="base origin")
        for a in near:
            ax.plot(a.position[i], a.position[j], "s", color="#8d6e63", ms=5)
        for name in order:
            swing = plan.swings[name]
            ts = np.linspace(0, swing.stage_times[-1], 300)
            p = swing.sample(ts).positions
            ax.plot(p[:, i], p[:, j], "-", lw=1.2, label=f"{name} gripper")
            tgt = plan.targets[name].position
            ax.plot(tgt[i], tgt[j], "o", mfc="none", mec="r", ms=8)
        ax.set_xlabel("x [m] (direction of travel)")
        ax.set_ylabel(label)
        ax.set_title("top view" if col == 0 else "side view (anchors: squares, targets: red)")
        if col == 0:
            ax.set_aspect("equal", adjustable="datalim")
            ax.legend(fontsize=7, loc="center right")
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path

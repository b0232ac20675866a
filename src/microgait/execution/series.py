"""A trial's time series: one array per named signal at the recording rate.

``TrialRunner(..., TrialOptions(record_every=N))`` samples the signals below every N
steps (at the end of a 10 ms monitoring chunk); ``runner.series`` and
``TrialResult.series`` hold them as a :class:`TrialSeries`, a read-only mapping from a
signal's name to its array (first axis: samples). The time-series figure
(:mod:`microgait.metrics.plots`), ``microgait trial --series FILE`` and the Python API
read this one structure.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

#: Every signal: (unit, per-sample shape given the limb count L, description).
SIGNALS: dict[str, tuple[str, str, str]] = {
    "time": ("s", "", "simulated time"),
    "stride": ("-", "", "index of the stride being executed (0-based)"),
    "distance": ("m", "", "base advance along the course (x) since the start"),
    "speed": ("m/s", "", "base linear speed"),
    "base_position": ("m", "3", "base origin, world frame"),
    "base_quaternion": ("-", "4", "base orientation, world frame (w, x, y, z)"),
    "base_linear_velocity": ("m/s", "3", "base linear velocity, world frame"),
    "base_angular_velocity": ("rad/s", "3", "base angular velocity, base frame"),
    "joint_position": ("rad", "6L", "limb joint positions, limbs in spec order"),
    "joint_velocity": ("rad/s", "6L", "limb joint velocities"),
    "joint_torque": ("N m", "6L", "applied limb joint torques (after saturation)"),
    "holding": ("-", "L", "1 while the limb is a stance limb holding its grasp"),
    "adhesion": ("-", "L", "gripper adhesion command (1 on, 0 off)"),
    "touch": ("N", "L", "gripper touch sensor (normal force)"),
    "wholebody_wrench": (
        "N, N m",
        "6",
        "motion-induced whole-body wrench (0.1 s moving average; world frame, force then "
        "torque about the COM); NaN before 0.1 s",
    ),
    "swing_wrench": (
        "N, N m",
        "6",
        "wrench of the freely swinging limbs on the base (base frame, torque about the base "
        "origin); NaN when no limb swings freely",
    ),
    "margin": (
        "N",
        "",
        "the wrench monitor's margin of Eq. (1) at its last check (negative: outside the "
        "feasible set); NaN before the first check",
    ),
}


class TrialSeries(Mapping[str, np.ndarray]):
    """The recorded signals of one trial (see :data:`SIGNALS` for names and units).

    Args:
        columns: per signal, its (n, ...) array.
        limb_names: the robot's limbs (the column order of the per-limb signals).
    """

    def __init__(
        self,
        columns: dict[str, np.ndarray],
        limb_names: Sequence[str],
        joints_per_limb: Sequence[int] | None = None,
    ) -> None:
        self._columns = {name: np.asarray(columns[name]) for name in SIGNALS}
        for array in self._columns.values():
            array.setflags(write=False)
        self.limb_names = list(limb_names)
        #: per limb, its joint count (the per-joint signals' columns, limb by limb)
        self.joints_per_limb = list(joints_per_limb or [6] * len(self.limb_names))

    def __getitem__(self, name: str) -> np.ndarray:
        return self._columns[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._columns)

    def __len__(self) -> int:
        return len(self._columns)

    @property
    def n_samples(self) -> int:
        return len(self._columns["time"])

    @property
    def units(self) -> dict[str, str]:
        """Per signal, its unit."""
        return {name: SIGNALS[name][0] for name in self._columns}

    def flat_columns(self) -> dict[str, np.ndarray]:
        """One 1-D column per scalar: ``joint_position.LF.1``, ``wholebody_wrench.fx``,
        ``holding.LF``, ... (the layout of the CSV, Parquet and DataFrame forms)."""
        out: dict[str, np.ndarray] = {}
        for name, array in self._columns.items():
            if array.ndim == 1:
                out[name] = array
                continue
            for j, label in enumerate(self._labels(name, array.shape[1])):
                out[f"{name}.{label}"] = array[:, j]
        return out

    def _labels(self, name: str, width: int) -> list[str]:
        shape = SIGNALS[name][1]
        if shape == "L":
            return list(self.limb_names)
        if shape == "6L":
            return [
                f"{limb}.{i}"
                for limb, n in zip(self.limb_names, self.joints_per_limb)
                for i in range(1, n + 1)
            ]
        if shape == "3":
            return ["x", "y", "z"]
        if shape == "4":
            return ["w", "x", "y", "z"]
        if width == 6:
            return ["fx", "fy", "fz", "tx", "ty", "tz"]
        return [str(j) for j in range(width)]

    def to_dataframe(self) -> Any:
        """A pandas DataFrame of :meth:`flat_columns` (pandas is the ``[data]`` extra)."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError(
                "TrialSeries.to_dataframe needs pandas: pip install 'microgait[data]'"
            ) from None
        return pd.DataFrame(self.flat_columns())

    def save(self, path: str | Path) -> Path:
        """Write the series as ``.npz`` (arrays as recorded), ``.csv`` or ``.parquet``
        (flat columns; Parquet needs pyarrow, the ``[data]`` extra), chosen by suffix."""
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix == ".npz":
            arrays: dict[str, Any] = {"limb_names": np.array(self.limb_names), **self._columns}
            np.savez(path, **arrays)
        elif suffix == ".csv":
            flat = self.flat_columns()
            table = np.column_stack([np.asarray(c, dtype=float) for c in flat.values()])
            np.savetxt(path, table, delimiter=",", header=",".join(flat), comments="")
        elif suffix == ".parquet":
            try:
                import pyarrow as pa
                import pyarrow.parquet as pq
            except ImportError:
                raise ImportError(
                    "writing .parquet needs pyarrow: pip install 'microgait[data]'"
                ) from None
            flat = self.flat_columns()
            pq.write_table(pa.table({k: np.asarray(v) for k, v in flat.items()}), path)
        else:
            raise ValueError(f"unknown series format {suffix!r} (use .npz, .csv or .parquet)")
        return path


class SeriesBuilder:
    """Collects samples during a trial; :meth:`build` turns them into a TrialSeries."""

    def __init__(
        self, limb_names: Sequence[str], joints_per_limb: Sequence[int] | None = None
    ) -> None:
        self.limb_names = list(limb_names)
        self.joints_per_limb = list(joints_per_limb or [6] * len(self.limb_names))
        self._rows: dict[str, list[Any]] = {name: [] for name in SIGNALS}

    def __len__(self) -> int:
        return len(self._rows["time"])

    def __bool__(self) -> bool:
        return len(self) > 0

    def append(self, **sample: Any) -> None:
        """One sample: a value for every signal of :data:`SIGNALS` (copied)."""
        for name, rows in self._rows.items():
            rows.append(np.array(sample[name], dtype=float, copy=True))

    def build(self) -> TrialSeries:
        n_limbs = len(self.limb_names)
        widths = {
            "": (),
            "3": (3,),
            "4": (4,),
            "6": (6,),
            "L": (n_limbs,),
            "6L": (sum(self.joints_per_limb),),
        }
        columns = {}
        for name, rows in self._rows.items():
            shape = widths[SIGNALS[name][1]]
            columns[name] = np.array(rows, dtype=float).reshape((len(rows), *shape))
        return TrialSeries(columns, self.limb_names, self.joints_per_limb)

"""Applying a trial's disturbances: wrenches at chunk boundaries, the payload, pose noise.

The 1 kHz loop never writes ``data.xfrc_applied``; :meth:`DisturbanceRun.update`, called
by the trial at the start of every 10 ms monitoring chunk (and once before the first
step), writes there the sum of the wrenches active from then until the next chunk. So an
impact is due at a Poisson time and pushes from the first chunk boundary at or after it
for whole chunks; what it delivered (onset, actual duration, impulse) is logged.

The wrench monitor's estimate of W_others (``disturbance_known``): the contacts must
supply ``W_motion + W_others`` where W_motion is the measured momentum rate and
``W_others = -W_ext``, the reaction to the external wrench. The trial's W_motion is the
momentum change over the monitor window divided by the window; the estimate of
``W_ext`` is the applied external wrench averaged over the same window (exact: the
wrench is constant between chunk boundaries, so its integral is piecewise linear), as
forces and torques about the robot's COM now.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from microgait.disturbances.sampling import (
    IMPULSE_STREAM,
    NOISE_STREAM,
    ImpactStream,
    PoseNoise,
    disturbance_rng,
)
from microgait.disturbances.spec import (
    ConstantSpec,
    Disturbances,
    ImpulseSpec,
    NoiseSpec,
    PayloadSpec,
)
from microgait.errors import ConfigError

#: Name of the payload body (a child of ``base`` without a joint).
PAYLOAD_BODY = "payload"


def add_payload(spec: mujoco.MjSpec, payload: PayloadSpec) -> None:
    """Weld ``payload`` to the robot's base in ``spec``: a body without a joint or geoms,
    of the payload's mass and principal inertia, at its offset (base frame)."""
    base = spec.body("base")
    body = base.add_body(name=PAYLOAD_BODY, pos=list(payload.offset_m))
    body.explicitinertial = True
    body.mass = payload.mass_kg
    body.ipos = [0.0, 0.0, 0.0]
    body.inertia = list(payload.inertia())


class _Wrench:
    """One wrench source: a body, a world-frame force and torque, while it is on."""

    __slots__ = ("body", "entry", "force", "torque", "until")

    def __init__(
        self,
        body: int,
        force: np.ndarray,
        torque: np.ndarray,
        until: float,
        entry: dict[str, Any],
    ) -> None:
        self.body, self.force, self.torque, self.until, self.entry = (
            body,
            force,
            torque,
            until,
            entry,
        )


class DisturbanceRun:
    """The disturbances of one running trial.

    Args:
        disturbances: what to apply.
        model, data: the trial's world (``data.xfrc_applied`` is written).
        study_seed, course_seed: the roots of the random streams (sampling.py).

    Attributes:
        log: every applied disturbance, in order: ``time_s``, ``kind``, ``body`` and
            its wrench (``force_n``, ``torque_nm``, world frame; ``duration_s`` and
            ``impulse_ns`` once it ends, None while on), or the pose error of a noisy
            estimate, or the payload.
    """

    def __init__(
        self,
        disturbances: Disturbances,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        study_seed: int,
        course_seed: int,
    ) -> None:
        self.disturbances = disturbances
        self.model = model
        self.data = data
        self.half_step = 0.5 * float(model.opt.timestep)
        self.log: list[dict[str, Any]] = []
        self._constants: list[tuple[int, int, ConstantSpec]] = []  # (index, body, spec)
        self._streams: list[tuple[int, int, ImpactStream]] = []
        self._noise: list[PoseNoise] = []
        for i, spec in enumerate(disturbances.specs):
            if isinstance(spec, ConstantSpec):
                self._constants.append((i, self._body(spec.body, i), spec))
            elif isinstance(spec, ImpulseSpec):
                rng = disturbance_rng(study_seed, course_seed, IMPULSE_STREAM, i)
                self._streams.append((i, self._body(spec.body, i), ImpactStream(spec, rng)))
            elif isinstance(spec, NoiseSpec):
                rng = disturbance_rng(study_seed, course_seed, NOISE_STREAM, i)
                self._noise.append(PoseNoise(spec, rng))
            elif isinstance(spec, PayloadSpec):
                self.log.append(
                    {
                        "time_s": 0.0,
                        "kind": "payload",
                        "body": PAYLOAD_BODY,
                        "mass_kg": spec.mass_kg,
                        "offset_m": list(spec.offset_m),
                        "inertia_kg_m2": list(spec.inertia()),
                        "known": spec.known,
                    }
                )
        self._known = {
            i
            for i, s in enumerate(disturbances.specs)
            if s.disturbance_known and s.kind != "payload"
        }
        self._on: list[tuple[_Wrench, bool]] = []  # (wrench, known)
        self._started_constants: set[int] = set()
        self._bodies = sorted({b for _, b, _ in self._constants} | {b for _, b, _ in self._streams})
        # integral of the known external wrench (force, torque about the world origin)
        self._t = float(data.time)
        self._impulse = np.zeros(6)
        self._rate = np.zeros(6)  # the known wrench now (force, torque about the origin)
        self._history: deque[tuple[float, np.ndarray]] = deque([(self._t, self._impulse.copy())])

    def _body(self, name: str, i: int) -> int:
        body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name)
        if body < 0:
            where = (
                "disturbance.body" if len(self.disturbances.specs) == 1 else f"disturbance.{i}.body"
            )
            raise ConfigError(where, f"no body {name!r} in the model (e.g. base, LF_link3)")
        return int(body)

    @property
    def applies_wrenches(self) -> bool:
        return bool(self._bodies)

    @property
    def has_noise(self) -> bool:
        return bool(self._noise)

    @property
    def known(self) -> bool:
        """Whether any wrench disturbance is known to the monitor."""
        return bool(self._known)

    # -- wrenches ----------------------------------------------------------------------
    def update(self) -> None:
        """Account for the wrench applied since the last call and set the next one."""
        data = self.data
        t = float(data.time)
        if t > self._t:
            self._impulse = self._impulse + self._rate * (t - self._t)
            self._history.append((t, self._impulse.copy()))
        self._t = t
        kept: list[tuple[_Wrench, bool]] = []
        for wrench, known in self._on:
            if wrench.until - self.half_step <= t:
                self._finish(wrench, t)
            else:
                kept.append((wrench, known))
        self._on = kept
        for i, body, spec in self._constants:
            if i not in self._started_constants and t >= spec.start_s - self.half_step:
                self._started_constants.add(i)
                force, torque = np.array(spec.force_n), np.array(spec.torque_nm)
                entry = self._entry(t, "constant", spec.body, force, torque)
                self._on.append((_Wrench(body, force, torque, np.inf, entry), i in self._known))
        for i, body, stream in self._streams:
            for impact in stream.due(t):
                entry = self._entry(t, "impulse", stream.spec.body, impact.force_n, np.zeros(3))
                entry["due_s"] = impact.time_s
                until = t + stream.spec.duration_s
                wrench = _Wrench(body, impact.force_n, np.zeros(3), until, entry)
                self._on.append((wrench, i in self._known))
        xfrc = data.xfrc_applied
        for body in self._bodies:
            xfrc[body] = 0.0
        rate = np.zeros(6)
        for wrench, known in self._on:
            xfrc[wrench.body, :3] += wrench.force
            xfrc[wrench.body, 3:] += wrench.torque
            if known:
                point = data.xipos[wrench.body]
                rate[:3] += wrench.force
                rate[3:] += wrench.torque + np.cross(point, wrench.force)
        self._rate = rate

    def _entry(
        self, t: float, kind: str, body: str, force: np.ndarray, torque: np.ndarray
    ) -> dict[str, Any]:
        entry: dict[str, Any] = {
            "time_s": t,
            "kind": kind,
            "body": body,
            "force_n": [float(v) for v in force],
            "torque_nm": [float(v) for v in torque],
            "duration_s": None,
            "impulse_ns": None,
        }
        self.log.append(entry)
        return entry

    @staticmethod
    def _finish(wrench: _Wrench, t: float) -> None:
        duration = t - wrench.entry["time_s"]
        wrench.entry["duration_s"] = duration
        wrench.entry["impulse_ns"] = float(np.linalg.norm(wrench.force)) * duration

    def close(self) -> None:
        """The trial ended: the wrenches still on end now (their actual duration)."""
        t = float(self.data.time)
        for wrench, _ in self._on:
            self._finish(wrench, t)
        self._on = []

    def others(self, com: np.ndarray, window_s: float) -> np.ndarray | None:
        """The estimated W_others [N, N m]: minus the known external wrench averaged over
        the last ``window_s`` (world frame, torque about ``com``); None before the window
        is covered or when no wrench disturbance is known."""
        if not self._known:
            return None
        now = self._t
        then = now - window_s
        history = self._history
        while len(history) > 2 and history[1][0] <= then:
            history.popleft()
        if history[0][0] > then + self.half_step:
            return None
        (t0, j0), (t1, j1) = history[0], history[1] if len(history) > 1 else history[0]
        if t1 > t0:
            past = j0 + (j1 - j0) * min(max((then - t0) / (t1 - t0), 0.0), 1.0)
        else:
            past = j0
        mean = (self._impulse - past) / window_s
        out = -mean
        out[3:] = -(mean[3:] - np.cross(com, mean[:3]))
        return out

    # -- pose noise --------------------------------------------------------------------
    def base_pose(
        self, position: np.ndarray, rotation: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The base-pose estimate: the measured pose with every noise's error added
        (position error in the world frame, rotation error as a world-frame rotation
        vector applied on the left); each draw is logged."""
        if not self._noise:
            return position, rotation
        position = np.array(position, dtype=float)
        rotation = np.array(rotation, dtype=float)
        t = float(self.data.time)
        for noise in self._noise:
            dp, dr = noise.draw()
            position = position + dp
            rotation = Rotation.from_rotvec(dr).as_matrix() @ rotation
            self.log.append(
                {
                    "time_s": t,
                    "kind": "noise",
                    "body": "base",
                    "position_error_m": [float(v) for v in dp],
                    "rotation_error_rad": [float(v) for v in dr],
                }
            )
        return position, rotation

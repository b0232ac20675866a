"""The 1 kHz inner loop compiled with numba: step, computed torque, record, in one call.

Per simulated step the trial does the same few things: the command ``q_des + correction``,
``mj_step1``, the computed-torque law (:mod:`microgait.control.computed_torque`),
``mj_step2``, MuJoCo's bad-state counters, and a copy of the sensors, motor torques and
limb state into the stride's buffers. In Python that is ~14 calls per step beside
MuJoCo's own ~38 us. :meth:`StepLoop.run` does the steps between two events (a gripper
event, the end of a monitoring chunk it cannot prove quiet) in one call, the swing
feedback due on the way included (:func:`~microgait.execution._jit_loop.swing_feedback`): a
numba-compiled loop (:mod:`microgait.execution._jit_loop`) that calls MuJoCo's C functions
(``mj_step1``, ``mj_mulM``, ``mj_step2`` of the same ``libmujoco`` the ``mujoco`` package
loaded) on the raw model and data pointers.

It computes exactly what the Python loop computes: the same IEEE operations in the same
order (numba without ``fastmath`` does not contract or reorder them), so the two give
bitwise-identical trials (tested). The Python loop stays the reference and the fallback:
it runs where numba is missing or cannot load MuJoCo's library, or when
``MICROGAIT_NO_JIT=1`` is set.
"""

from __future__ import annotations

import ctypes
import logging
import os
from typing import Any

import mujoco
import numpy as np

from microgait.execution import _quiet_layout
from microgait.execution.mj_layout import (
    libmujoco,
    warning_offset,
)

log = logging.getLogger(__name__)

#: MuJoCo's counters of a bad state or control: any rise ends the trial as diverged
#: (auto-reset is disabled), in the compiled loop and in the Python loop alike.
BAD_STATE_WARNINGS = tuple(
    int(w)
    for w in (
        mujoco.mjtWarning.mjWARN_BADQACC,
        mujoco.mjtWarning.mjWARN_BADCTRL,
        mujoco.mjtWarning.mjWARN_BADQVEL,
        mujoco.mjtWarning.mjWARN_BADQPOS,
    )
)

_KERNEL: Any = None
_LOAD_ERROR: str | None = None


def idle_quiet() -> tuple:
    """A tuple of the loop's ``quiet`` types with the fast path off (``F_WATCH`` 0), for
    callers that step without monitors (the environments, the warm-up)."""
    f64, i64 = np.zeros(1), np.zeros(1, dtype=np.int64)
    flags = np.zeros(_quiet_layout.N_FLAGS, dtype=np.int64)
    flags[_quiet_layout.F_CHUNK] = 1
    return (
        flags,
        np.zeros(_quiet_layout.N_PARAMS),
        i64,
        np.zeros(1, dtype=bool),
        i64,
        np.zeros(_quiet_layout.N_BOUND),
        i64,
        i64,
        np.zeros((1, 1), dtype=bool),
        f64,
        np.zeros(1, dtype=np.int32),
        i64,
        np.zeros(1, dtype=np.int32),
        0,
        f64,
        f64,
        f64,
        f64,
        f64,
        i64,
        np.zeros((1, 6)),
    )


def idle_feedback() -> tuple:
    """A tuple of the loop's ``feedback`` types with nothing due (the trial runs the swing
    feedback in Python, or there is none)."""
    f64, i64 = np.zeros(3), np.zeros(1, dtype=np.int64)
    return (
        1,
        np.zeros((0, 1), dtype=bool),
        np.zeros((1, 1)),
        np.zeros((1, 1), dtype=np.int64),
        np.zeros((1, 1, 3)),
        np.zeros((1, 1, 3, 3)),
        np.zeros((1, 2)),
        i64,
        np.zeros((1, 1)),
        np.zeros((1, 3), dtype=np.int64),
        i64,
        f64,
        np.zeros(9),
    )


def _build() -> Any:
    """The compiled loop (numba caches its machine code on disk for later processes) and
    the addresses of the MuJoCo functions it calls."""
    from microgait.execution import _jit_loop

    lib = libmujoco()
    addresses = tuple(
        ctypes.cast(f, ctypes.c_void_p).value for f in (lib.mj_step1, lib.mj_step2, lib.mj_mulM)
    )
    warning_offset()  # fails here, not in a trial, if the layout is not as expected
    fn = _jit_loop.step_loop
    try:
        _warm(fn)
    except Exception as exc:  # noqa: BLE001 (e.g. no writable cache location: compile in memory)
        import numba

        log.debug("numba cache unusable (%s): compiling the loop without it", exc)
        fn = numba.njit(nogil=True)(_jit_loop.step_loop.py_func)
        _warm(fn)
    return fn, addresses


def _warm(fn: Any) -> None:
    """Compile (or load from numba's cache) the loop for the argument types of a trial,
    with an empty step range: the first trial does not pay for it."""
    v, m = np.zeros(4), np.zeros((2, 4))
    fn(
        0,
        0,
        (m, m, m),
        (m, m, m, m, np.zeros((0, 4))),
        (0, 0, 0, 0, 0),
        (1.0, 1.0, v, v, v, v, v, v, v, 0, 0),
        (np.zeros(4, dtype=np.intc), np.zeros(1, dtype=np.int64), v, v, v),
        idle_quiet(),
        idle_feedback(),
    )


def _load() -> Any:
    global _KERNEL, _LOAD_ERROR
    if _KERNEL is None and _LOAD_ERROR is None:
        if os.environ.get("MICROGAIT_NO_JIT", "") not in ("", "0"):
            _LOAD_ERROR = "disabled by MICROGAIT_NO_JIT"
        else:
            try:
                _KERNEL = _build()
            except Exception as exc:  # noqa: BLE001 (numba missing, no library, layout mismatch)
                _LOAD_ERROR = f"{type(exc).__name__}: {exc}"
        if _LOAD_ERROR:
            log.debug("compiled step loop unavailable (%s): Python loop", _LOAD_ERROR)
    return _KERNEL


def available() -> bool:
    """Whether the compiled loop can run here (else the trial uses the Python loop)."""
    return _load() is not None


def unavailable_reason() -> str | None:
    _load()
    return _LOAD_ERROR


class StepLoop:
    """The compiled loop bound to one trial's model, data, controller and buffers.

    Args:
        model, data: the trial's MuJoCo world (kept alive while the loop holds their raw
            addresses).
        controller: its computed-torque controller (gains, index and the cached views of
            ``data`` its law works on).
        motor_force: the view of ``data.actuator_force`` the trial records each step.
        correction: the trial's swing-feedback correction of the joint command (read at
            every step; the trial updates it in place between calls).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        controller: Any,
        motor_force: np.ndarray,
        correction: np.ndarray,
    ) -> None:
        kernel = _load()
        if kernel is None:
            raise RuntimeError(f"compiled step loop unavailable: {_LOAD_ERROR}")
        fn, addresses = kernel
        law = controller.views(data)
        warning = np.ctypeslib.as_array(
            (ctypes.c_int * (2 * len(data.warning))).from_address(data._address + warning_offset())
        )
        bad = np.array([2 * b + 1 for b in BAD_STATE_WARNINGS], dtype=np.int64)  # .number
        self._fn = fn
        step1, step2, mulm = addresses
        self._mj = (step1, step2, mulm, model._address, data._address)
        gains = controller.gains
        self._law = (
            gains.kp_per_s2,
            gains.kd_per_s,
            correction,
            law.q,
            law.qd,
            law.bias,
            law.ctrl,
            law.acc_limb,
            law.tau_limb,
            law.acc.ctypes.data,
            law.tau.ctypes.data,
        )
        self._watch = (warning, bad, data.sensordata, motor_force, data.ctrl)
        self._owners = (model, data, controller, law)  # the raw addresses' owners stay alive
        self._no_ctrl = np.zeros((0, model.nu))
        self._idle = idle_quiet()
        self._no_feedback = idle_feedback()

    def run(
        self,
        s0: int,
        s1: int,
        q_des: np.ndarray,
        qd_des: np.ndarray,
        qdd_des: np.ndarray,
        sens: np.ndarray,
        tau_buf: np.ndarray,
        qvel_buf: np.ndarray,
        q_buf: np.ndarray,
        ctrl_rec: np.ndarray | None = None,
    ) -> int:
        """Steps ``s0 .. s1-1``; returns ``s1``, or the step whose state went bad."""
        step, _ = self.run_watched(
            s0, s1, q_des, qd_des, qdd_des, sens, tau_buf, qvel_buf, q_buf, ctrl_rec, self._idle
        )
        return step

    #: the compiled loop can run the swing feedback itself (``feedback`` of :meth:`run_watched`)
    runs_feedback = True

    def run_watched(
        self,
        s0: int,
        s1: int,
        q_des: np.ndarray,
        qd_des: np.ndarray,
        qdd_des: np.ndarray,
        sens: np.ndarray,
        tau_buf: np.ndarray,
        qvel_buf: np.ndarray,
        q_buf: np.ndarray,
        ctrl_rec: np.ndarray | None,
        quiet: tuple,
        feedback: tuple | None = None,
    ) -> tuple[int, int]:
        """Steps ``s0 .. s1-1``, settling the quiet monitoring chunks on the way
        (:mod:`microgait.execution.quiet_chunks`) and running the swing feedback due on
        the way where ``feedback`` is given
        (:meth:`~microgait.execution.feedback.SwingFeedback.loop_inputs`); returns
        ``(step, status)``: ``(s1, 0)``, ``(s, 1)`` for a step whose state went bad,
        ``(b, 2)`` for a chunk end the trial's monitors must look at; every other chunk
        end up to ``step`` was proven quiet."""
        step, status = self._fn(
            s0,
            s1,
            (q_des, qd_des, qdd_des),
            (sens, tau_buf, qvel_buf, q_buf, self._no_ctrl if ctrl_rec is None else ctrl_rec),
            self._mj,
            self._law,
            self._watch,
            quiet,
            self._no_feedback if feedback is None else feedback,
        )
        return int(step), int(status)


class PythonStepLoop:
    """The 1 kHz loop in Python: the reference of :class:`StepLoop` and its fallback (numba
    missing, ``MICROGAIT_NO_JIT=1``, ``TrialOptions(compiled_loop=False)``), with the same
    constructor and :meth:`run`. Per step: the command ``q_des + correction``,
    ``mj_step1``, the controller's law, ``mj_step2``, MuJoCo's bad-state counters, the rows
    of the stride's buffers.
    """

    #: the swing feedback runs in the trial, between calls
    runs_feedback = False

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        controller: Any,
        motor_force: np.ndarray,
        correction: np.ndarray,
    ) -> None:
        idx = controller.index
        self.model, self.data, self.controller = model, data, controller
        self._motor_force = motor_force
        self._correction = correction
        self._q_cmd = np.zeros(len(correction))
        self._qvel = data.qvel[idx.dof_slice]
        self._qpos = data.qpos[idx.qpos_slice]
        self._bad = tuple(data.warning[w] for w in BAD_STATE_WARNINGS)  # live views

    def run(
        self,
        s0: int,
        s1: int,
        q_des: np.ndarray,
        qd_des: np.ndarray,
        qdd_des: np.ndarray,
        sens: np.ndarray,
        tau_buf: np.ndarray,
        qvel_buf: np.ndarray,
        q_buf: np.ndarray,
        ctrl_rec: np.ndarray | None = None,
    ) -> int:
        """Steps ``s0 .. s1-1``; returns ``s1``, or the step whose state went bad."""
        model, data, controller = self.model, self.data, self.controller
        step1, step2 = mujoco.mj_step1, mujoco.mj_step2
        correction, q_cmd = self._correction, self._q_cmd
        sensordata, motor_force = data.sensordata, self._motor_force
        qvel_limb, qpos_limb = self._qvel, self._qpos
        bad_qacc, bad_ctrl, bad_qvel, bad_qpos = self._bad
        for step in range(s0, s1):
            np.add(q_des[step], correction, out=q_cmd)
            step1(model, data)
            controller.apply(data, q_cmd, qd_des[step], qdd_des[step])
            step2(model, data)
            if bad_qacc.number or bad_ctrl.number or bad_qvel.number or bad_qpos.number:
                return step
            sens[step] = sensordata
            tau_buf[step] = motor_force
            qvel_buf[step] = qvel_limb
            q_buf[step] = qpos_limb
            if ctrl_rec is not None:
                ctrl_rec[step] = data.ctrl
        return s1

    def run_watched(
        self,
        s0: int,
        s1: int,
        q_des: np.ndarray,
        qd_des: np.ndarray,
        qdd_des: np.ndarray,
        sens: np.ndarray,
        tau_buf: np.ndarray,
        qvel_buf: np.ndarray,
        q_buf: np.ndarray,
        ctrl_rec: np.ndarray | None,
        quiet: tuple,
        feedback: tuple | None = None,
    ) -> tuple[int, int]:
        """As :meth:`StepLoop.run_watched`, proving no chunk quiet: it stops at the first
        chunk end up to ``s1`` with status 2 (the reference the fast path is tested
        against). It runs no swing feedback (``feedback`` must be None: the trial runs
        it between calls)."""
        if feedback is not None:
            raise ValueError("the Python loop runs no swing feedback; the trial does")
        chunk = int(quiet[0][_quiet_layout.F_CHUNK])
        end = min(s1, (s0 // chunk + 1) * chunk)
        reached = self.run(
            s0, end, q_des, qd_des, qdd_des, sens, tau_buf, qvel_buf, q_buf, ctrl_rec
        )
        if reached < end:
            return reached, 1
        return end, 2 if end % chunk == 0 else 0

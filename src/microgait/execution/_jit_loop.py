"""The numba-compiled 1 kHz loop (imported only where numba is installed; see
:mod:`microgait.execution.kernel`, which finds the MuJoCo functions it calls).

MuJoCo's C functions are called through their addresses, passed in as integers: the
intrinsics below turn an address into a call (pointers cross as pointer-sized integers,
the calling convention of the C prototypes' pointer arguments). Nothing process-specific
is baked into the machine code, so numba can cache it on disk.
"""

from __future__ import annotations

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from microgait.control.computed_torque import commanded_acceleration, joint_torque


@intrinsic
def _call2(typingctx, fn, a, b):
    """``(*fn)(a, b)`` for ``void f(T*, U*)`` (``mj_step1``, ``mj_step2``)."""
    sig = types.void(types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        word = context.get_value_type(types.intp)
        fnty = ir.FunctionType(ir.VoidType(), [word, word])
        builder.call(builder.inttoptr(args[0], fnty.as_pointer()), list(args[1:]))
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _call4(typingctx, fn, a, b, c, d):
    """``(*fn)(a, b, c, d)`` for ``void f(T*, U*, V*, W*)`` (``mj_mulM``)."""
    sig = types.void(types.intp, types.intp, types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        word = context.get_value_type(types.intp)
        fnty = ir.FunctionType(ir.VoidType(), [word] * 4)
        builder.call(builder.inttoptr(args[0], fnty.as_pointer()), list(args[1:]))
        return context.get_dummy_value()

    return sig, codegen


_acceleration = numba.njit(commanded_acceleration)
_torque = numba.njit(joint_torque)


@numba.njit(nogil=True, cache=True)
def step_loop(s0, s1, stride, records, mj, law, watch):
    """Steps ``s0 .. s1-1`` of a stride; returns ``s1``, or the step whose state went bad
    (MuJoCo raised one of the ``bad`` counters in ``warning``; that step is not recorded).

    Per step, as the Python loop of :meth:`TrialRunner._execute` does it: the command
    ``q_des[s] + correction``, ``mj_step1``, the computed-torque law of
    :mod:`microgait.control.computed_torque` (its own two functions, compiled), ``mj_step2``,
    the counters, the rows of the stride's buffers.

    Args (tuples, unpacked in this order):
        stride: ``q_des, qd_des, qdd_des``, the stride's (n_steps, n) joint targets.
        records: ``sens, tau, qvel, q, ctrl``, the stride's per-step buffers (``ctrl`` with
            no rows: not recorded).
        mj: addresses of ``mj_step1``, ``mj_step2``, ``mj_mulM``, the model, the data.
        law: ``kp, kd, correction`` and the controller's views (``LawViews``): ``q, qd,
            bias, ctrl, acc, tau, acc_limb, tau_limb``, with the addresses of ``acc`` and
            ``tau``.
        watch: ``warning`` (mjData.warning as ints), ``bad`` (indices of the counters that
            end the trial), ``sensordata``, the motors' ``actuator_force``, ``data.ctrl``.
    """
    q_des, qd_des, qdd_des = stride
    sens, tau_buf, qvel_buf, q_buf, ctrl_rec = records
    step1, step2, mulm, m_ptr, d_ptr = mj
    kp, kd, correction, q, qd, bias, ctrl, acc_limb, tau_limb, acc_ptr, tau_ptr = law
    warning, bad, sensordata, motor_force, ctrl_all = watch
    q_cmd = np.empty(q.shape[0])
    record_ctrl = ctrl_rec.shape[0] > 0
    for s in range(s0, s1):
        q_cmd[:] = q_des[s] + correction
        _call2(step1, m_ptr, d_ptr)
        _acceleration(q_cmd, q, qd_des[s], qd, qdd_des[s], kp, kd, acc_limb)
        _call4(mulm, m_ptr, d_ptr, tau_ptr, acc_ptr)
        _torque(tau_limb, bias, ctrl)
        _call2(step2, m_ptr, d_ptr)
        for b in bad:
            if warning[b] != 0:
                return s
        sens[s, :] = sensordata
        tau_buf[s, :] = motor_force
        qvel_buf[s, :] = qd
        q_buf[s, :] = q
        if record_ctrl:
            ctrl_rec[s, :] = ctrl_all
    return s1

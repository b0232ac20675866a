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
from microgait.execution._quiet_layout import (
    B_INV_L,
    B_MARGIN,
    B_MIN,
    B_REF,
    B_THRESHOLD,
    B_VALID,
    B_W0,
    F_ANGMOM,
    F_ARENA_BYTES,
    F_BASE_STEPS,
    F_CHUNK,
    F_COLLISIONS,
    F_COM_VEL,
    F_CONTACT_DIST,
    F_CONTACT_GEOM,
    F_CONTACT_SIZE,
    F_GRASP_CLEAR,
    F_HISTORY,
    F_OTHER,
    F_RAIL,
    F_STOP_EVERY,
    F_WATCH,
    F_WINDOW,
    P_DT,
    P_MASS,
    P_SIM_BUDGET,
    P_TRAVERSAL,
    P_X_START,
)
from microgait.execution.feedback_kernels import limb_feedback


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
def forbidden_contact(quiet):
    """Whether MuJoCo's contact list (read in place) holds a touching contact the
    collision watch forbids (:meth:`~microgait.execution.collisions.CollisionWatch.check`'s
    rule), or cannot be read where its layout says."""
    flags, owner, rail_anchor, allowed = quiet[0], quiet[6], quiet[7], quiet[8]
    arena_f64, arena_i32, contact_ptr, ncon, arena0 = quiet[9:14]
    n = ncon[0]
    start = contact_ptr[0] - arena0
    size = flags[F_CONTACT_SIZE]
    if n > 0 and (start < 0 or start + n * size > flags[F_ARENA_BYTES]):
        return True
    rail, other = flags[F_RAIL], flags[F_OTHER]
    for i in range(n):
        at = start + i * size
        if arena_f64[(at + flags[F_CONTACT_DIST]) // 8] > 0.0:
            continue
        g = (at + flags[F_CONTACT_GEOM]) // 4
        g1, g2 = arena_i32[g], arena_i32[g + 1]
        o1, o2 = owner[g1], owner[g2]
        if o1 == rail or o2 == rail:
            rail_geom, limb = (g1, o2) if o1 == rail else (g2, o1)
            if limb >= 0 and allowed[limb, rail_anchor[rail_geom]]:
                continue
            return True
        if o1 != o2 and o1 != other and o2 != other:
            return True
    return False


@numba.njit(nogil=True, cache=True)
def chunk_is_quiet(b, sens, quiet):
    """Whether the monitoring chunk that ends at stride step ``b`` provably does nothing:
    the trial's Python chunk (:func:`~microgait.execution.chunk_check.check_chunk`) would change no state and raise
    nothing, so the loop may go on without it. Each test mirrors one of that chunk's
    checks and answers False (let Python look) whenever it cannot prove the outcome:

    * the accelerations are finite (else ``diverged``);
    * the chunk is not one where the trial reports progress or checks its budgets, and
      the simulated-time budget is not exceeded;
    * the base has not traversed the course yet;
    * every stance gripper touched at every step of the chunk, with no no-touch run
      carried in (the grasp monitor then resets and reports nothing);
    * no touching contact is forbidden (the collision watch's rule, on MuJoCo's contact
      list read in place);
    * the stance key is the one the wrench monitor's set was built for and the
      monitor's Lipschitz bound proves the margin sets no new minimum and fails nothing
      (:meth:`~microgait.execution.monitor.WrenchMonitor.lower_bound`, the same operations).
    """
    flags, params, touch_adr, stance, key_code, bound = quiet[:6]
    qacc, qpos, com, time, ctrl, adhesion, history = quiet[14:]
    for v in qacc:
        if not np.isfinite(v):
            return False
    stop_every = flags[F_STOP_EVERY]
    if stop_every > 0 and (flags[F_BASE_STEPS] + b) % stop_every < flags[F_CHUNK]:
        return False
    if time[0] > params[P_SIM_BUDGET]:
        return False
    if qpos[0] - params[P_X_START] >= params[P_TRAVERSAL]:
        return False
    # the grasp monitor
    if flags[F_GRASP_CLEAR] == 0:
        return False
    n_limbs = stance.shape[0]
    any_stance = False
    for k in range(n_limbs):
        if stance[k]:
            any_stance = True
            for r in range(b - flags[F_CHUNK], b):
                if not sens[r, touch_adr[k]] > 0.0:
                    return False
    if not any_stance:
        return False
    # the collision watch
    if flags[F_COLLISIONS] != 0 and forbidden_contact(quiet):
        return False
    # the wrench monitor: the filtered wrench of the chunk's last step
    window = flags[F_WINDOW]
    s = b - 1
    back = s - window
    n_history = flags[F_HISTORY]
    if back < 0 and n_history < -back:
        return False
    for k in range(n_limbs):
        if stance[k]:
            code = 2
        elif sens[s, touch_adr[k]] > 0.0:
            code = 2 if ctrl[adhesion[k]] > 0.0 else 1
        else:
            code = 0
        if code != key_code[k]:
            return False
    if bound[B_VALID] == 0.0:
        return False
    mass, span = params[P_MASS], window * params[P_DT]
    i, j = flags[F_COM_VEL], flags[F_ANGMOM]
    w = np.empty(6)
    for c in range(3):  # the momenta then: this stride's or the earlier strides' tail
        if back >= 0:
            then_p, then_l = sens[back, i + c] * mass, sens[back, j + c]
        else:
            then_p, then_l = history[n_history + back, c], history[n_history + back, 3 + c]
        w[c] = (sens[s, i + c] * mass - then_p) / span
        w[3 + c] = (sens[s, j + c] - then_l) / span
    # the torque moved from the COM to the set's reference point, as the monitor does
    rx, ry, rz = com[0] - bound[B_REF], com[1] - bound[B_REF + 1], com[2] - bound[B_REF + 2]
    fx, fy, fz = w[0], w[1], w[2]
    w[3] = w[3] + (ry * fz - rz * fy)
    w[4] = w[4] + (rz * fx - rx * fz)
    w[5] = w[5] + (rx * fy - ry * fx)
    inv_l = bound[B_INV_L]
    d_force = 0.0
    d_torque = 0.0
    for c in range(3):
        d_force += (w[c] - bound[B_W0 + c]) ** 2
        d_torque += ((w[3 + c] - bound[B_W0 + 3 + c]) * inv_l) ** 2
    lower = bound[B_MARGIN] - np.sqrt(d_force + d_torque) - 1e-6
    return lower >= bound[B_MIN] and lower >= -bound[B_THRESHOLD] and lower >= 0.0


@numba.njit(nogil=True, cache=True)
def swing_feedback(s, q_des, correction, sensordata, feedback):
    """The swing feedback due at step ``s``, as
    :meth:`~microgait.execution.feedback.SwingFeedback.update` runs it (the same kernel
    per limb, limbs in spec order), from the live base pose and touch sensors."""
    fine, due, times, stages, positions, rotations, windows = feedback[:7]
    col0, constants, wrist, touch_adr, base_p, base_R = feedback[7:]
    if due.shape[0] == 0 or s % fine != 0:
        return
    i = s // fine
    if i >= due.shape[0]:
        return
    for k in range(due.shape[1]):
        if due[i, k]:
            limb_feedback(
                i,
                s,
                col0[k],
                q_des,
                correction,
                base_p,
                base_R,
                sensordata[touch_adr[k]] > 0.0,
                times[k],
                stages[k],
                positions[k],
                rotations[k],
                windows[k],
                constants[k],
                wrist[k],
            )


@numba.njit(nogil=True, cache=True)
def step_loop(s0, s1, stride, records, mj, law, watch, quiet, feedback):
    """Steps ``s0 .. s1-1`` of a stride; returns ``(step, status)``: ``(s1, 0)`` when all
    ran, ``(s, 1)`` for the step whose state went bad (MuJoCo raised one of the ``bad``
    counters in ``warning``; that step is not recorded), ``(b, 2)`` for a chunk end ``b``
    that :func:`chunk_is_quiet` could not prove quiet (the trial's monitors look at it).
    Every other chunk end up to the returned step was proven quiet. Without ``quiet``'s
    ``F_WATCH`` flag the loop does not look: it runs to ``s1`` and returns status 2 when
    ``s1`` ends a chunk (the caller then stops at every chunk end).

    Per step, as the Python loop of :func:`~microgait.execution.stride_run.execute_stride` does it: the
    swing feedback due then (:func:`swing_feedback`; with no rows in ``feedback``'s due
    table the trial runs it in Python between calls), the command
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
        quiet: what :func:`chunk_is_quiet` reads.
        feedback: what :func:`swing_feedback` reads
            (:meth:`~microgait.execution.feedback.SwingFeedback.loop_inputs`).
    """
    q_des, qd_des, qdd_des = stride
    sens, tau_buf, qvel_buf, q_buf, ctrl_rec = records
    step1, step2, mulm, m_ptr, d_ptr = mj
    kp, kd, correction, q, qd, bias, ctrl, acc_limb, tau_limb, acc_ptr, tau_ptr = law
    warning, bad, sensordata, motor_force, ctrl_all = watch
    flags = quiet[0]
    watched = flags[F_WATCH] != 0
    chunk = flags[F_CHUNK]
    q_cmd = np.empty(q.shape[0])
    record_ctrl = ctrl_rec.shape[0] > 0
    for s in range(s0, s1):
        swing_feedback(s, q_des, correction, sensordata, feedback)
        q_cmd[:] = q_des[s] + correction
        _call2(step1, m_ptr, d_ptr)
        _acceleration(q_cmd, q, qd_des[s], qd, qdd_des[s], kp, kd, acc_limb)
        _call4(mulm, m_ptr, d_ptr, tau_ptr, acc_ptr)
        _torque(tau_limb, bias, ctrl)
        _call2(step2, m_ptr, d_ptr)
        for b in bad:
            if warning[b] != 0:
                return s, 1
        sens[s, :] = sensordata
        tau_buf[s, :] = motor_force
        qvel_buf[s, :] = qd
        q_buf[s, :] = q
        if record_ctrl:
            ctrl_rec[s, :] = ctrl_all
        done = s + 1
        if watched and done % chunk == 0 and not chunk_is_quiet(done, sens, quiet):
            return done, 2
    if not watched and s1 % chunk == 0:
        return s1, 2  # a chunk end nobody looked at
    return s1, 0

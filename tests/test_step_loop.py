"""The compiled 1 kHz loop (numba) against the Python loop it replaces.

The two must give the same trial to the last bit: the same torques at every step, the same
metrics, the same step counts; the compiled loop finds MuJoCo's bad-state counters where
MuJoCo's own introspection says they are; with ``MICROGAIT_NO_JIT=1`` the Python loop runs.
"""

from __future__ import annotations

import ctypes
import math
import os
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from microgait.execution import kernel, mj_layout
from microgait.execution.trial import TrialOptions, TrialRunner
from microgait.planning.gait import condition_params
from microgait.robots import load_robot


def test_the_compiled_loop_loads_here() -> None:
    # numba is a dependency: where it installs, the fast path must be on
    assert kernel.available(), kernel.unavailable_reason()


def test_warning_counters_read_through_the_offset() -> None:
    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><freejoint/><geom size='0.1'/></body></worldbody></mujoco>"
    )
    data = mujoco.MjData(model)
    raw = (ctypes.c_int * (2 * len(data.warning))).from_address(
        data._address + mj_layout.warning_offset()
    )
    assert all(v == 0 for v in raw)
    data.qvel[0] = math.nan  # MuJoCo itself counts the bad state
    mujoco.mj_step(model, data)
    bad = int(mujoco.mjtWarning.mjWARN_BADQVEL)
    assert data.warning[bad].number > 0
    assert raw[2 * bad + 1] == data.warning[bad].number


def _run(robot: str, condition: str, course: int, compiled: bool):
    log: list = []
    runner = TrialRunner(
        load_robot(robot),
        course,
        condition_params(condition),
        condition,
        TrialOptions(traversal_m=0.6, compiled_loop=compiled, ctrl_log=log),
    )
    assert isinstance(runner.loop, kernel.StepLoop) == compiled
    return runner.run(), np.array(log)


@pytest.mark.slow
@pytest.mark.parametrize("robot, condition, course", [("ypp", "baseline", 3), ("rpp", "trot", 11)])
def test_compiled_and_python_loops_give_the_same_trial_bitwise(robot, condition, course) -> None:
    fast, fast_ctrl = _run(robot, condition, course, compiled=True)
    slow, slow_ctrl = _run(robot, condition, course, compiled=False)
    assert fast.success and slow.success, (fast.failure_detail, slow.failure_detail)
    assert fast.sim_steps == slow.sim_steps > 3000
    assert fast_ctrl.shape == slow_ctrl.shape == (fast.sim_steps, fast_ctrl.shape[1])
    assert np.array_equal(fast_ctrl, slow_ctrl)  # every torque of every step, bit for bit
    assert fast.metrics == slow.metrics
    assert fast.min_wrench_margin_n == slow.min_wrench_margin_n
    assert fast.traversal_time_s == slow.traversal_time_s
    # the loop was compiled once, for the argument types of every trial (no recompiles)
    from microgait.execution._jit_loop import step_loop

    assert len(step_loop.signatures) == 1


def test_no_jit_environment_variable_selects_the_python_loop() -> None:
    code = (
        "from microgait.execution import kernel;"
        "from microgait.execution.trial import TrialOptions, TrialRunner;"
        "from microgait.planning.gait import condition_params;"
        "from microgait.robots import load_robot;"
        "print(kernel.available(), kernel.unavailable_reason());"
        "r = TrialRunner(load_robot('ypp'), 0, condition_params('baseline'), 'baseline',"
        " TrialOptions(max_strides=1));"
        "print(type(r.loop).__name__, r.run().outcome)"
    )
    env = dict(os.environ, MICROGAIT_NO_JIT="1")
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    ).stdout.split("\n")
    assert out[0] == "False disabled by MICROGAIT_NO_JIT"
    assert out[1] == "PythonStepLoop completed_strides"


def test_an_unusable_numba_cache_still_gives_the_compiled_loop(monkeypatch) -> None:
    """Where numba cannot cache (no writable location) the loop is compiled in memory."""
    from microgait.execution import _jit_loop

    calls = {"n": 0}
    warm = kernel._warm

    def failing_first(fn):
        calls["n"] += 1
        if calls["n"] == 1:
            raise RuntimeError("cannot cache function 'step_loop': no locator available")
        warm(fn)

    monkeypatch.setattr(kernel, "_warm", failing_first)
    fn, addresses = kernel._build()
    assert calls["n"] == 2 and fn is not _jit_loop.step_loop
    assert fn.py_func is _jit_loop.step_loop.py_func and len(addresses) == 3

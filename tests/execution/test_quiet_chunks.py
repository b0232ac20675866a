"""Quiet chunks settled inside the compiled loop (execution/quiet_chunks.py).

The fast path must not change a trial: with it and without it (every chunk handed to the
Python monitors) the results agree to the bit, for traversals, failures and budgets. Its
collision scan reads MuJoCo's contact list in place and must see what the Python watch
sees; its mjData views must read what the bindings read.
"""

from __future__ import annotations

import ctypes

import mujoco
import pytest

from microgait.execution import chunk_check, kernel, mj_layout
from microgait.execution._jit_loop import forbidden_contact
from microgait.execution.trial import TrialOptions, TrialRunner
from microgait.planning.gait import condition_params
from microgait.robots import load_robot

pytestmark = pytest.mark.skipif(not kernel.available(), reason="compiled loop unavailable")


def _result(runner: TrialRunner, fast: bool) -> dict:
    runner.quiet.fast_path = fast
    chunks = 0
    check = chunk_check.check_chunk

    def counted(*args):
        nonlocal chunks
        chunks += 1
        return check(*args)

    chunk_check.check_chunk = counted
    try:
        out = runner.run().to_dict()
    finally:
        chunk_check.check_chunk = check
    out.pop("wall_time_s")
    out["python_chunks"] = chunks
    return out


def _pair(make) -> tuple[dict, dict]:
    return _result(make(), True), _result(make(), False)


def _same(fast: dict, slow: dict) -> None:
    chunks_fast, chunks_slow = fast.pop("python_chunks"), slow.pop("python_chunks")
    assert fast == slow
    assert chunks_fast < chunks_slow  # the fast path did settle chunks


@pytest.mark.slow
@pytest.mark.parametrize(
    ("robot", "condition", "course"),
    [("ypp", "baseline", 0), ("rpp", "trot", 1), ("ypp", "amble", 7)],
)
def test_the_fast_path_gives_the_same_trial(robot: str, condition: str, course: int) -> None:
    def make() -> TrialRunner:
        return TrialRunner(
            load_robot(robot),
            course,
            condition_params(condition),
            condition,
            TrialOptions(traversal_m=1.8),
        )

    fast, slow = _pair(make)
    assert fast["outcome"] == "traversed"
    assert fast["strides"] >= 2  # the momentum history of an earlier stride was read
    _same(fast, slow)


@pytest.mark.slow
def test_the_same_failure_at_the_same_step() -> None:
    # a gripper of a third of the paper's force cannot hold the stance's wrench: Eq. (1)
    # fails in a chunk the compiled loop must hand to the monitors
    robot = load_robot("ypp")
    weak = robot.model_copy(
        update={"gripper": robot.gripper.model_copy(update={"grasp_force_n": 80.0})}
    )

    def make() -> TrialRunner:
        return TrialRunner(
            weak, 0, condition_params("baseline"), "baseline", TrialOptions(traversal_m=1.2)
        )

    fast, slow = _pair(make)
    assert fast["outcome"] == "failed"
    _same(fast, slow)


def test_the_simulated_time_budget_ends_both_at_the_same_step() -> None:
    def make() -> TrialRunner:
        return TrialRunner(
            load_robot("ypp"),
            1,
            condition_params("baseline"),
            "baseline",
            TrialOptions(traversal_m=5.0, sim_time_budget_s=1.234),
        )

    fast, slow = _pair(make)
    assert fast["failure_reason"] == "timeout"
    _same(fast, slow)


def _stepped_runner() -> TrialRunner:
    runner = TrialRunner(
        load_robot("ypp"), 0, condition_params("baseline"), "baseline", TrialOptions()
    )
    mujoco.mj_forward(runner.model, runner.data)
    return runner


def test_the_views_read_what_the_bindings_read() -> None:
    runner = _stepped_runner()
    q = runner.quiet.tuple
    data = runner.data
    for _ in range(3):
        mujoco.mj_step(runner.model, data)
    contact_ptr, ncon, arena0, time = q[11][0], q[12][0], q[13], q[17][0]
    assert ncon == data.ncon > 0
    assert time == data.time
    size, dist_at, geom_at = mj_layout.contact_layout()
    start = contact_ptr - arena0
    for i in range(data.ncon):
        at = start + i * size
        assert q[9][(at + dist_at) // 8] == data.contact.dist[i]
        g = (at + geom_at) // 4
        assert [q[10][g], q[10][g + 1]] == list(data.contact.geom[i])
    view = mj_layout.data_view(data, "time", ctypes.c_double)
    data.time = 12.5
    assert view[0] == 12.5


def test_the_contact_scan_forbids_what_the_watch_forbids() -> None:
    # the standing robot: its grippers touch their own anchors' rails; with the anchors
    # disallowed the same contacts are rail collisions, for both checks
    runner = _stepped_runner()
    data = runner.data
    for _ in range(20):
        mujoco.mj_step(runner.model, data)
    quiet = runner.quiet.tuple
    assert runner.collisions.enabled
    assert (data.contact.dist[: data.ncon] <= 0.0).any()
    for k, name in enumerate(runner.limb_names):
        runner.collisions.allow(k, {runner.scene.start_anchors[name].id})
    assert runner.collisions.check(data) is None
    assert not forbidden_contact(quiet)
    runner.collisions.allow(2, set())
    found = runner.collisions.check(data)
    assert found is not None and found.reason.value == "rail_collision"
    assert forbidden_contact(quiet)
    assert forbidden_contact.py_func(quiet)


def test_options_set_after_the_trial_is_built_still_see_every_chunk() -> None:
    # the CLI sets its frame callback (video, viewer) on the options of a built trial:
    # the fast path must notice it at the stride start and hand every chunk to Python
    def frames(late: bool) -> int:
        count = 0

        def frame(model, data) -> None:
            nonlocal count
            count += 1

        options = TrialOptions(max_strides=1, frame_rate_hz=30.0)
        if not late:
            options.frame_callback = frame
        runner = TrialRunner(
            load_robot("ypp"), 0, condition_params("baseline"), "baseline", options
        )
        if late:
            runner.options.frame_callback = frame
        result = runner.run()
        assert result.sim_steps > 1000
        return count

    early = frames(late=False)
    assert early > 30
    assert frames(late=True) == early

"""The gripper event machine: events from a real plan, in cycle order, and its states."""

from __future__ import annotations

import numpy as np
import pytest

from microgait.execution.grippers import (
    TRANSITIONS,
    GripperCycle,
    GripperEvent,
    GripperState,
    stride_events,
)
from microgait.execution.trial import TrialRunner
from microgait.planning.gait import condition_params
from microgait.robots import load_robot


@pytest.fixture(scope="module")
def planned():
    runner = TrialRunner(load_robot("ypp"), 4, condition_params("baseline"), "baseline")
    plan = runner.planner.plan(runner.stance)
    return runner, plan


def test_events_follow_the_swing_stages_of_the_plan(planned) -> None:
    runner, plan = planned
    n_steps = int(round(plan.duration_s / runner.dt)) + 1
    events = stride_events(plan, runner.limb_names, runner.dt, n_steps)
    assert len(events) == 4 * len(runner.limb_names)
    assert events == sorted(events)
    for k, name in enumerate(runner.limb_names):
        mine = [e for e in events if e.limb == k]
        assert [e.kind for e in mine] == list(GripperEvent)  # release, free, grasp, done
        start = plan.schedule.swing_window(name)[0]
        st = start + plan.swings[name].stage_times
        expected = [st[0], st[1], st[4], st[5]]
        for event, t in zip(mine, expected):
            assert event.step == int(round(t / runner.dt))
        assert mine[-1].step <= n_steps - 1


def test_a_cycle_of_events_returns_every_gripper_to_holding(planned) -> None:
    runner, plan = planned
    n_steps = int(round(plan.duration_s / runner.dt)) + 1
    cycle = GripperCycle(len(runner.limb_names))
    swinging_at_once = 0
    for event in stride_events(plan, runner.limb_names, runner.dt, n_steps):
        cycle.apply(event.kind, event.limb)
        assert cycle.stance[event.limb] == (cycle.states[event.limb] is GripperState.HOLDING)
        assert cycle.free[event.limb] == (cycle.states[event.limb] is GripperState.SWINGING)
        swinging_at_once = max(swinging_at_once, int((~cycle.stance).sum()))
    assert cycle.states == [GripperState.HOLDING] * len(runner.limb_names)
    assert cycle.stance.all() and not cycle.free.any()
    assert swinging_at_once >= 1


def test_an_event_out_of_cycle_order_is_refused() -> None:
    cycle = GripperCycle(4)
    with pytest.raises(RuntimeError, match="GRASP in state HOLDING"):
        cycle.apply(GripperEvent.GRASP, 2)
    cycle.apply(GripperEvent.RELEASE, 2)
    assert list(cycle.stance) == [True, True, False, True]
    with pytest.raises(RuntimeError, match="RELEASE in state RELEASING"):
        cycle.apply(GripperEvent.RELEASE, 2)


def test_transitions_form_one_cycle() -> None:
    state = GripperState.HOLDING
    for event in GripperEvent:
        before, after = TRANSITIONS[event]
        assert before is state
        state = after
    assert state is GripperState.HOLDING
    assert np.unique([after for _, after in TRANSITIONS.values()]).size == len(GripperState)

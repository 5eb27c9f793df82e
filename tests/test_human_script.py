"""The human's timeline (``cobot_fill/sim/human/script.py``) on its own, without MuJoCo: a made-up sequence
of robot statuses, one a 1 ms tick, drives the scheduler as the human does (an action is asked for only
when the previous one has ended; it waits ``delay_s`` and for ``during``, then takes a few ticks)."""

from __future__ import annotations

import sys

import pytest

from cobot_fill.config.human import HumanActionConfig
from cobot_fill.sim.human.script import AT_START, RobotStatus, Script, await_activity, prelude

DT = 0.001
#: Ticks a made-up action takes once it has started.
ACTION_TICKS = 3


def act(action: str = "reach_into_box", **keys) -> HumanActionConfig:
    return HumanActionConfig(action=action, **keys)


def statuses(length: int, *changes: tuple[int, str | None, int | None]) -> list[RobotStatus]:
    """``length`` ticks of statuses from AT_START; each change (tick, activity or None, placed or None) holds
    from its tick on."""
    sequence, status = [], AT_START
    pending = sorted(changes, key=lambda change: change[0])
    for k in range(length):
        while pending and pending[0][0] == k:
            _, activity, placed = pending.pop(0)
            status = RobotStatus(status.activity if activity is None else activity,
                                 status.placed if placed is None else placed)
        sequence.append(status)
    return sequence


def timeline(actions, sequence, script_class=Script) -> list[tuple[str, int, bool]]:
    """Run the actions against the statuses, a tick each, as the human agent does; (action, tick it started
    at — after its prelude —, whether the wait for the robot's activity timed out) of each action begun."""
    script = script_class(actions)
    now, seen = [0.0], [AT_START]
    started: list[tuple[str, int, bool]] = []

    def wait(duration_s):  # the hand's wait: a tick per yield
        for _ in range(int(round(duration_s / DT))):
            yield

    def run(action):
        timed_out = yield from prelude(action, wait, lambda: now[0], lambda: seen[0])
        started.append((action.action, round(now[0] / DT), timed_out))
        for _ in range(ACTION_TICKS):
            yield

    running = None
    for k, status in enumerate(sequence):
        now[0], seen[0] = k * DT, status
        if running is None:
            action = script.due(now[0], status)
            if action is not None:
                running = run(action)
        if running is not None:
            try:
                next(running)
            except StopIteration:
                running = None
    return started


def check_placed_triggers(script_class) -> None:
    """The first action waits for one item placed, the second for three: they start on the ticks the robot
    places them, whatever the clock."""
    actions = [act("add_item", after_robot_placed=1), act("remove_item", after_robot_placed=3)]
    started = timeline(actions, statuses(100, (10, None, 1), (30, None, 2), (50, None, 3)), script_class)
    assert started == [("add_item", 10, False), ("remove_item", 50, False)], started


def test_an_action_waits_for_the_items_the_robot_has_placed():
    check_placed_triggers(Script)


def test_the_check_of_placed_items_fails_on_a_scheduler_that_ignores_them():
    """The check of the check: a scheduler that looks at the clock only starts both actions too early."""

    class IgnoresPlaced(Script):
        def due(self, now_s, status):
            return super().due(now_s, RobotStatus(status.activity, sys.maxsize))

    with pytest.raises(AssertionError):
        check_placed_triggers(IgnoresPlaced)


def test_an_action_waits_for_its_time_and_the_order_of_the_file_holds():
    """``at_s`` holds an action back; one due earlier but listed later waits for it, and starts the tick
    after it has ended (an action ends the tick its program returns; the next is asked for on the next)."""
    actions = [act(at_s=0.020), act("add_item"), act("move_box", to_xy_m=(0.5, 0.0), at_s=0.010)]
    started = timeline(actions, statuses(100))
    assert started == [("reach_into_box", 20, False), ("add_item", 24, False), ("move_box", 28, False)]


def test_delay_counts_from_the_trigger_and_during_waits_for_the_robots_activity():
    actions = [act(after_robot_placed=1, delay_s=0.005),
               act("add_item", during="slide", during_timeout_s=1.0)]
    sequence = statuses(200, (10, "free_motion", 1), (60, "slide", None))
    assert timeline(actions, sequence) == [("reach_into_box", 15, False), ("add_item", 60, False)]
    # Sliding already: the action does not wait.
    assert timeline(actions, statuses(200, (10, "slide", 1))) == [("reach_into_box", 15, False),
                                                                   ("add_item", 19, False)]


def test_waiting_for_an_activity_that_never_comes_times_out():
    actions = [act(during="contact", during_timeout_s=0.040)]
    assert timeline(actions, statuses(100, (0, "free_motion", None))) == [("reach_into_box", 40, True)]
    # And await_activity alone: ``any`` never waits, nor reads the robot.
    never = iter(())
    assert list(await_activity(act(), lambda: 0.0, lambda: next(never))) == []


def test_the_script_hands_out_each_action_once_in_order():
    actions = [act(), act("add_item", after_robot_placed=2)]
    script = Script(actions)
    assert script.pending == tuple(actions) and not script.finished
    assert script.due(0.0, RobotStatus("hold", 1)) is actions[0]
    assert script.due(0.0, RobotStatus("hold", 1)) is None  # the second needs two items
    assert script.due(5.0, RobotStatus("slide", 2)) is actions[1]
    assert script.finished and script.due(9.0, RobotStatus("hold", 9)) is None
    script.reset()
    assert script.pending == tuple(actions)


def test_a_robot_status_is_checked():
    assert AT_START == RobotStatus("hold", 0)
    with pytest.raises(ValueError, match="placed -1"):
        RobotStatus("hold", -1)
    with pytest.raises(AttributeError):
        AT_START.placed = 3  # frozen: the world hands out a new one

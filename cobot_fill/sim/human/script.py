"""The human's timeline: which of the scenario's actions (``[[human.actions]]``) he does next, and when.

The actions are done one after the other in the order of the file. The next one is due once its triggers
hold — the robot has placed ``after_robot_placed`` items and the sim time is at least ``at_s``
(:meth:`Script.due`); it then waits ``delay_s`` and, with ``during``, until the robot does that (at most
``during_timeout_s``: :func:`prelude`) before it starts. What the robot does and has placed is the
:class:`RobotStatus` the world passes on to the human (``HumanAgent.see_robot``): he learns it as he
would by looking.

Pure: no MuJoCo, no hand. ``tests/test_human_script.py`` drives it with a made-up sequence of statuses.
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Iterator, Sequence
from dataclasses import dataclass

from cobot_fill.config.human import HumanActionConfig


@dataclass(frozen=True)
class RobotStatus:
    """What the human sees of the robot: what its arm is doing (``CellRunner.activity``: ``"hold"``,
    ``"free_motion"``, ``"contact"``, ``"slide"``, ``"paused"`` ...) and how many items it has placed."""

    activity: str
    placed: int

    def __post_init__(self) -> None:
        if self.placed < 0:
            raise ValueError(f"the robot cannot have placed {self.placed} items")


#: Before the robot has done anything: holding, nothing placed.
AT_START = RobotStatus("hold", 0)


class Script:
    """The actions not yet begun, in order; :meth:`due` hands out the next once its triggers hold."""

    def __init__(self, actions: Sequence[HumanActionConfig]) -> None:
        self.actions = tuple(actions)
        self.reset()

    def reset(self) -> None:
        self._queue = list(self.actions)

    @property
    def pending(self) -> tuple[HumanActionConfig, ...]:
        """The actions not yet begun."""
        return tuple(self._queue)

    @property
    def finished(self) -> bool:
        """Every action has begun."""
        return not self._queue

    def due(self, now_s: float, status: RobotStatus) -> HumanActionConfig | None:
        """The next action, taken off the list, if its triggers hold at ``now_s`` [s] with the robot at
        ``status`` (ask only when the human is free: the previous action has ended); else None."""
        if not self._queue:
            return None
        action = self._queue[0]
        if status.placed >= action.after_robot_placed and now_s >= action.at_s:
            return self._queue.pop(0)
        return None


def await_activity(action: HumanActionConfig, clock: Callable[[], float],
                   status: Callable[[], RobotStatus]) -> Generator[None, None, bool]:
    """Wait, a tick per yield, until the robot does the action's ``during`` (``"any"``: at once), at most
    ``during_timeout_s`` of ``clock`` [s]. Returns whether it timed out (the human then starts anyway)."""
    if action.during == "any":
        return False
    since = clock()
    while status().activity != action.during:
        if clock() - since >= action.during_timeout_s:
            return True
        yield
    return False


def prelude(action: HumanActionConfig, wait: Callable[[float], Iterator[None]], clock: Callable[[], float],
            status: Callable[[], RobotStatus]) -> Generator[None, None, bool]:
    """What comes before an action that is due: ``wait(delay_s)`` (the hand's: a touch meanwhile is reacted
    to), then :func:`await_activity`. Returns whether the wait for the robot's activity timed out."""
    yield from wait(action.delay_s)
    timed_out = yield from await_activity(action, clock, status)
    return timed_out


__all__ = ["AT_START", "RobotStatus", "Script", "await_activity", "prelude"]

"""A scenario's cell put together (``docs/architecture.md``): the simulated world, the control loop, the
FSM, and what only a simulation has — the ground-truth judges and the scripted co-worker's view of the
robot — attached from outside the FSM.

The FSM (:class:`~cobot_fill.task.box_filling.BoxFillingTask`) decides from perception, the robot's own
state and its clock; it never sees the simulator. This module is where the two meet, and the only one that
builds a :class:`~cobot_fill.sim.World` for a run: the CLI, the scenario runs, the sweeps, the tools and the
tests build a run as a :class:`Cell` (or a bare control loop with :func:`new_runner`).
"""

from __future__ import annotations

import gc
from collections.abc import Callable

import mujoco

from cobot_fill.config.models import ScenarioConfig
from cobot_fill.sim import World
from cobot_fill.sim.human import RobotStatus
from cobot_fill.task.box_filling import BoxFillingTask
from cobot_fill.task.events import PlacedEvent
from cobot_fill.task.feasibility import check_scenario
from cobot_fill.task.ledger import ItemLedgerWatch
from cobot_fill.task.place_force_judge import PlaceForceJudge
from cobot_fill.task.record import TaskRecord
from cobot_fill.task.report import PlacementJudge
from cobot_fill.task.runner import CellRunner
from cobot_fill.task.safety_judge import SafetyJudge


def new_runner(config: ScenarioConfig, *, seed: int | None = None,
               customize: Callable[[mujoco.MjSpec], None] | None = None) -> CellRunner:
    """The cell of ``config`` (reset with ``seed``, default the config's) and its control loop, holding the
    arm where it starts. ``customize`` may add to the cell's MjSpec before it is compiled (a test's
    obstacle)."""
    return CellRunner(config, World(config, seed=seed, customize=customize))


class Cell:
    """One run of a scenario: :attr:`task` (the FSM) on :attr:`runner` (the control loop) in :attr:`world`
    (the simulated cell), with the ground-truth :attr:`judge` of every placement and, with a co-worker,
    :attr:`safety_judge` and the feed of what the robot is doing to his script.

    ``Cell(config)`` raises :class:`~cobot_fill.config.ConfigError` if the scenario cannot work
    (:func:`~cobot_fill.task.feasibility.check_scenario`), before building anything."""

    def __init__(self, config: ScenarioConfig, *, seed: int | None = None, runner: CellRunner | None = None,
                 customize: Callable[[mujoco.MjSpec], None] | None = None) -> None:
        self.config = check_scenario(config)
        self.runner = runner if runner is not None else new_runner(config, seed=seed, customize=customize)
        self.world: World = self.runner.world
        self.task = BoxFillingTask(config, self.runner, seed=seed)
        self.human = self.world.human
        """The scripted co-worker (None without one): ground truth, for the judges and the report."""
        self.judge = PlacementJudge(self.world, config)
        self.task.observers.append(self.judge)
        self.force_judge = PlaceForceJudge(self.world, self.task)
        """The held item's contact force while placing (ground truth, for the report)."""
        self.runner.tick_hooks.append(self.force_judge)
        self.task.observers.append(self.force_judge.observe)
        self.ledger = ItemLedgerWatch(self.world, config)
        """Who held every item and where it went (ground truth, for the report's ``items``)."""
        self.runner.tick_hooks.append(self.ledger)
        self.task.observers.append(self.ledger.observe)
        self.safety_judge: SafetyJudge | None = None
        """When the human was in the monitored volume (ground truth, for the report)."""
        if self.human is not None:
            self._status = RobotStatus(self.runner.activity, 0)
            self.human.see_robot(self._status)
            self.runner.tick_hooks.append(self._tell_human)
            self.safety_judge = SafetyJudge(self.world, config, self.runner.controller, self.task.monitor)
            self.runner.tick_hooks.append(self.safety_judge)
            self.task.observers.append(self._on_event)

    def _tell_human(self) -> None:
        """Every tick: what the arm is doing and how many items it has placed, as the co-worker sees it (a
        new status only when either changed)."""
        activity, placed = self.runner.activity, self.task.record.placed
        if activity != self._status.activity or placed != self._status.placed:
            self._status = RobotStatus(activity, placed)
            self.human.see_robot(self._status)

    def _on_event(self, task: BoxFillingTask, event) -> None:
        """A placement is seen by the co-worker at once (his script may wait for it), before the next tick."""
        if isinstance(event, PlacedEvent):
            self._status = RobotStatus(self._status.activity, task.record.placed)
            self.human.see_robot(self._status)

    def run(self, *, max_sim_s: float = 3600.0, progress=None) -> TaskRecord:
        """Run the FSM to its end (:meth:`BoxFillingTask.run`)."""
        return self.task.run(max_sim_s=max_sim_s, progress=progress)

    def close(self) -> None:
        """Stop the world's render threads."""
        self.world.close()

    # What the report, the recording and the tools read of the run, the FSM's own record included.

    @property
    def record(self) -> TaskRecord:
        return self.task.record

    @property
    def state(self) -> str:
        return self.task.state

    @property
    def now(self) -> float:
        return self.task.now

    @property
    def observers(self) -> list:
        return self.task.observers

    @property
    def reorganizing(self) -> bool:
        return self.task.reorganizing

    @property
    def monitor(self):
        return self.task.monitor

    @property
    def perception(self):
        return self.task.perception

    @property
    def home_position(self):
        return self.task.home_position

    @property
    def wall_time_s(self) -> float:
        return self.task.wall_time_s

    @property
    def perception_time_s(self) -> float:
        return self.task.perception_time_s

    @property
    def strategy_time_s(self) -> float:
        return self.task.strategy_time_s

    @property
    def max_sim_s(self) -> float | None:
        return self.task.max_sim_s


def freeze_allocations() -> None:
    """Like a real-time loop: move everything allocated so far (the model, the controller, the scene) out of
    the garbage collector's way, so that collections during the 1 kHz loop only look at the few objects
    created per tick (a process-wide switch: call it once, where a process starts its run — the CLI, a
    sweep's worker, a benchmark — after building the cell)."""
    gc.collect()
    gc.freeze()


__all__ = ["Cell", "freeze_allocations", "new_runner"]

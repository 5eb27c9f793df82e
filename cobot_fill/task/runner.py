"""The control loop in sim time: the World (simulated Panda) and the ControlLoop (controller) joined."""

from __future__ import annotations

import gc
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cobot_fill.config.models import ScenarioConfig
from cobot_fill.control import CartesianTarget, ControlLoop
from cobot_fill.planning import Motion, MotionEvent, MotionFeedback
from cobot_fill.sim import World


@dataclass(frozen=True, slots=True)
class TickRecord:
    """What one tick saw: sim time [s], desired and measured TCP position [m] and the applied torque [N m]."""

    time_s: float
    desired_position: NDArray[np.float64]
    measured_position: NDArray[np.float64]
    torque: NDArray[np.float64]


class CellRunner:
    """A World and its controller, advanced together one 1 ms tick at a time.

    The controller's TCP position (Pinocchio, from measured joints) is what ``measured_position`` means;
    ground truth stays in ``world`` for tests.
    """

    def __init__(self, config: ScenarioConfig, *, seed: int | None = None, customize=None) -> None:
        """``customize`` is handed to :class:`World` (adds to the cell's MjSpec before compiling)."""
        self.config = config
        self.world = World(config, seed=seed, customize=customize)
        self.controller = ControlLoop(config, dt_s=self.world.timestep_s)
        state = self.world.robot.read_state()
        self.controller.reset(state.q, state.dq, state.tau_measured)
        self.target: CartesianTarget = self.controller.hold_target()
        # Like a real-time loop: move everything allocated so far out of the collector's way, so that
        # collections during the 1 kHz loop only look at the few objects created per tick.
        gc.collect()
        gc.freeze()
        self._stiffness_direction: NDArray[np.float64] | None = None
        self.tick_hooks: list[Callable[[], None]] = []
        """Called after every tick (metrics, scripted events); keep them cheap."""
        self.controller_time_s = 0.0
        """Wall time spent in the controller (read state -> torque), summed over ticks [s]."""
        self.ticks = 0

    def tick(self, target: CartesianTarget | None = None) -> NDArray[np.float64]:
        """One tick towards ``target`` (default: the last one). Returns the applied torque."""
        if target is not None:
            self.target = target
        start = time.perf_counter()
        state = self.world.robot.read_state()
        tau = self.controller.tick(state.q, state.dq, state.tau_measured, self.target)
        self.controller_time_s += time.perf_counter() - start
        applied = self.world.robot.command_torque(tau)
        self.world.step()
        self.ticks += 1
        for hook in self.tick_hooks:
            hook()
        return applied

    def run(self, target_at: Callable[[float], CartesianTarget], duration_s: float, *,
            record: list[TickRecord] | None = None) -> None:
        """Follow ``target_at(t)`` (t from 0 at the call) for ``duration_s`` of sim time."""
        n = int(round(duration_s / self.world.timestep_s))
        dt = self.world.timestep_s
        for k in range(n):
            target = target_at(k * dt)
            applied = self.tick(target)
            if record is not None:
                record.append(TickRecord(self.world.time_s, target.position.copy(),
                                         self.controller.dynamics.tcp_position.copy(), applied))

    def hold(self, duration_s: float, *, record: list[TickRecord] | None = None) -> None:
        """Keep the current target for ``duration_s`` of sim time."""
        target = self.target
        self.run(lambda _t: target, duration_s, record=record)

    # ----- motions -----

    def feedback(self) -> MotionFeedback:
        """What motions see: sim time, the controller's TCP pose and the observer's F_ext (no ground truth)."""
        dynamics = self.controller.dynamics
        # The controller replaces (never mutates) these arrays each tick, so no copies are needed.
        return MotionFeedback(self.world.time_s, dynamics.tcp_position, dynamics.tcp_rotation,
                              self.controller.external_wrench())

    def _apply_stiffness_direction(self, direction: NDArray[np.float64] | None) -> None:
        """Adapt the stiffness when the motion's direction object changes (motions keep one object per
        direction, so identity is the test)."""
        if direction is self._stiffness_direction:
            return
        self._stiffness_direction = direction
        self.controller.stiffness.set_motion_direction(direction)

    def start_motion(self, motion: Motion) -> None:
        motion.start(self.feedback())
        self._apply_stiffness_direction(motion.stiffness_direction)

    def step_motion(self, motion: Motion, *, record: list[TickRecord] | None = None) -> MotionEvent | None:
        """One tick of a started motion; returns its event once it has ended."""
        target = motion.update(self.feedback())
        self._apply_stiffness_direction(motion.stiffness_direction)
        applied = self.tick(target)
        if record is not None:
            record.append(TickRecord(self.world.time_s, target.position.copy(),
                                     self.controller.dynamics.tcp_position.copy(), applied))
        return motion.event

    def execute(self, motion: Motion, *, record: list[TickRecord] | None = None,
                on_tick: Callable[[], None] | None = None) -> MotionEvent:
        """Run a motion to its end (sim time) and return its acknowledgement event."""
        self.start_motion(motion)
        while (event := self.step_motion(motion, record=record)) is None:
            if on_tick is not None:
                on_tick()
        if on_tick is not None:
            on_tick()
        return event

    def wait_until(self, predicate: Callable[[], bool], timeout_s: float) -> bool:
        """Hold the target until ``predicate()`` is true or ``timeout_s`` of sim time passed."""
        deadline = self.world.time_s + timeout_s
        while not predicate():
            if self.world.time_s >= deadline:
                return False
            self.tick()
        return True

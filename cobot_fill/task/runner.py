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
from cobot_fill.planning import ContactDetectionMotion, Motion, MotionEvent, MotionFeedback, MotionOutcome
from cobot_fill.sim import World
from cobot_fill.task.events import ReflexEvent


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
        self.pause_check: Callable[[], bool] | None = None
        """Asked every tick of a motion: True pauses it (the motion slows to rest on its own time law and
        waits), False lets it go on (the task's presence monitor)."""
        self.paused_s = 0.0
        """Sim time motions spent paused (at scale 0), summed [s]."""
        self.reflexes: list[ReflexEvent] = []
        self.reflex_hooks: list[Callable[[ReflexEvent], None]] = []
        """Called when a collision reflex triggers and when it ends."""
        self.motion: Motion | None = None
        """The motion being executed (None between motions)."""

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

    def feedback(self, time_s: float | None = None) -> MotionFeedback:
        """What motions see: sim time (or the motion's own clock ``time_s``), the controller's TCP pose and
        the observer's F_ext (no ground truth)."""
        dynamics = self.controller.dynamics
        # The controller replaces (never mutates) these arrays each tick, so no copies are needed.
        return MotionFeedback(self.world.time_s if time_s is None else time_s, dynamics.tcp_position,
                              dynamics.tcp_rotation, self.controller.external_wrench(), self.target.position,
                              self.target.rotation)

    def _apply_stiffness_direction(self, direction: NDArray[np.float64] | None) -> None:
        """Adapt the stiffness when the motion's direction object changes (motions keep one object per
        direction, so identity is the test)."""
        if direction is self._stiffness_direction:
            return
        self._stiffness_direction = direction
        self.controller.stiffness.set_motion_direction(direction)

    def start_motion(self, motion: Motion) -> None:
        self.motion = motion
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
        """Run a motion to its end (sim time) and return its acknowledgement event.

        Supervised (``safety``, ``docs/human.md``): while :attr:`pause_check` says so the motion runs on its
        own clock, slowed to rest over ``pause_ramp_s`` and back to speed after; outside contact-detection
        motions a collision reflex (:meth:`_reflex`) stops it compliantly and resumes it."""
        safety = self.config.safety
        guarded = (safety.reflex and self.controller.reflex_observer is not None
                   and not isinstance(motion, ContactDetectionMotion))
        if self.pause_check is None and not guarded:
            self.start_motion(motion)
            while (event := self.step_motion(motion, record=record)) is None:
                if on_tick is not None:
                    on_tick()
            if on_tick is not None:
                on_tick()
            self.motion = None
            return event
        dt = self.world.timestep_s
        ramp = dt / safety.pause_ramp_s
        clock = self.world.time_s
        self.start_motion(motion)
        scale = 0.0 if self.pause_check is not None and self.pause_check() else 1.0
        paused_for = 0.0
        reflexes = 0
        while True:
            target = motion.update(self.feedback(clock))
            self._apply_stiffness_direction(motion.stiffness_direction)
            if scale < 1.0:
                target = CartesianTarget(target.position, target.rotation, target.twist * scale)
            applied = self.tick(target)
            if record is not None:
                record.append(TickRecord(self.world.time_s, target.position.copy(),
                                         self.controller.dynamics.tcp_position.copy(), applied))
            if motion.event is not None:
                break
            if on_tick is not None:
                on_tick()
            if guarded and self.controller.reflex_level() >= 1.0:
                reflexes += 1
                if not self._reflex(motion, last=reflexes >= safety.reflex_max_per_motion):
                    break
                clock = self.world.time_s
                motion.start(self.feedback(clock))
                continue
            if self.pause_check is not None:
                scale = max(scale - ramp, 0.0) if self.pause_check() else min(scale + ramp, 1.0)
                if scale == 0.0:
                    self.paused_s += dt
                    paused_for += dt
                    if paused_for >= safety.pause_timeout_s:
                        now = self.world.time_s
                        motion.event = MotionEvent(motion.name, MotionOutcome.FAILED, now, 0.0, 0.0,
                                                   reason=f"paused for {safety.pause_timeout_s:.0f} s")
                        break
                else:
                    paused_for = 0.0
            clock += scale * dt
        if on_tick is not None:
            on_tick()
        self.motion = None
        return motion.event

    def _reflex(self, motion: Motion, *, last: bool = False) -> bool:
        """The collision reflex: follow the measured pose (the arm yields to the push, damped) until the
        external force has stayed below half the thresholds for ``reflex_clear_s``; True to resume the
        motion, False when it did not clear within ``reflex_timeout_s`` or this was the motion's ``last``
        allowed reflex (``safety.reflex_max_per_motion``): the motion then fails."""
        safety = self.config.safety
        start = self.world.time_s
        event = ReflexEvent(start, motion.name, self.controller.reflex_level())
        self.reflexes.append(event)
        for hook in self.reflex_hooks:
            hook(event)
        clear_since: float | None = None
        dynamics = self.controller.dynamics
        while True:
            self.tick(CartesianTarget(dynamics.tcp_position.copy(), dynamics.tcp_rotation.copy()))
            now = self.world.time_s
            if self.controller.reflex_level() < 0.5:
                clear_since = now if clear_since is None else clear_since
                if now - clear_since >= safety.reflex_clear_s:
                    outcome, ok = "resumed", True
                    if last:
                        outcome, ok = "gave up", False
                        motion.event = MotionEvent(
                            motion.name, MotionOutcome.FAILED, now, now - start, 0.0,
                            reason=f"collision reflex {safety.reflex_max_per_motion} times in one motion")
                    break
            else:
                clear_since = None
            if now - start >= safety.reflex_timeout_s:
                outcome, ok = "gave up", False
                motion.event = MotionEvent(motion.name, MotionOutcome.FAILED, now, now - start, 0.0,
                                           reason=f"collision reflex: the contact did not clear within "
                                                  f"{safety.reflex_timeout_s:.0f} s")
                break
        self.target = CartesianTarget(dynamics.tcp_position.copy(), dynamics.tcp_rotation.copy())
        done = ReflexEvent(event.time_s, event.motion, event.level, outcome, self.world.time_s - start)
        self.reflexes[-1] = done
        for hook in self.reflex_hooks:
            hook(done)
        return ok

    def wait_until(self, predicate: Callable[[], bool], timeout_s: float) -> bool:
        """Hold the target until ``predicate()`` is true or ``timeout_s`` of sim time passed."""
        deadline = self.world.time_s + timeout_s
        while not predicate():
            if self.world.time_s >= deadline:
                return False
            self.tick()
        return True

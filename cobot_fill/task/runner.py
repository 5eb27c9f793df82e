"""The control loop in sim time: a simulated cell (``cobot_fill.sim.World``, built by whoever runs the
scenario: ``cobot_fill.cell``) and the ControlLoop (controller) joined. This module does not import the
simulator: it drives whatever has the :class:`SimulatedCell` interface."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from cobot_fill import franka
from cobot_fill.config.models import ScenarioConfig
from cobot_fill.control import CartesianTarget, ControlLoop
from cobot_fill.control.torque_demand import TorqueDemand
from cobot_fill.planning import (
    ContactDetectionMotion,
    Motion,
    MotionEvent,
    MotionFeedback,
    MotionOutcome,
    PointToPointMotion,
    contact_motion_from_config,
)
from cobot_fill.planning.joint_path import ArmKinematics
from cobot_fill.task.events import ReflexEvent
from cobot_fill.task.phases import PhaseClock


class SimulatedCell(Protocol):
    """What the runner and the FSM use of the cell: the arm's joint interface, the gripper, the belt's
    item sensor, the camera, the clock and one step of physics."""

    robot: object
    gripper: object
    conveyor: object
    camera: object
    timestep_s: float

    @property
    def time_s(self) -> float: ...

    def step(self) -> None: ...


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

    def __init__(self, config: ScenarioConfig, world: SimulatedCell) -> None:
        """``world``: the cell, reset (``cobot_fill.cell.new_runner`` builds one from the config)."""
        self.config = config
        self.world = world
        self.controller = ControlLoop(config, dt_s=self.world.timestep_s)
        state = self.world.robot.read_state()
        self.controller.reset(state.q, state.dq, state.tau_measured)
        self.target: CartesianTarget = self.controller.hold_target()
        self.kinematics = ArmKinematics.of(self.controller.dynamics)
        """The arm's kinematics for motions that time themselves by the joints' limits."""
        self._stiffness_direction: NDArray[np.float64] | None = None
        self.tick_hooks: list[Callable[[], None]] = []
        """Called after every tick (metrics, scripted events); keep them cheap."""
        self.controller_time_s = 0.0
        """Wall time spent in the controller (read state -> torque), summed over ticks [s]."""
        self.ticks = 0
        self.speed_check: Callable[[], float] | None = None
        """Asked every tick of a motion: the speed it may go at, 0 to 1 of its own (the task's presence
        monitor: 0 while someone is in the box area, speed and separation monitoring around it). The motion
        runs on its own clock, ramped to that scale over ``safety.pause_ramp_s``."""
        self.paused_s = 0.0
        """Sim time motions spent stopped (at scale 0), summed [s]."""
        self.slowed_s = 0.0
        """Sim time motions spent slowed (scale between 0 and 1), summed [s]."""
        self.stops: list[tuple[float, float | None, str]] = []
        """Each time a motion came to a stop for the monitor: (start, end or None, outcome: ``resumed``,
        ``timed out``, ``ended`` — the motion ended otherwise while stopped —, ``reflex`` — a push on the
        stopped arm tripped the reflex; the motion after it is stopped anew) [s of sim time]."""
        self.reflexes: list[ReflexEvent] = []
        self.reflex_hooks: list[Callable[[ReflexEvent], None]] = []
        """Called when a collision reflex triggers and when it ends."""
        self.reflex_watch = config.safety.reflex and self.controller.reflex_observer is not None
        """The collision reflex watches every tick of motions, holds and waits (``safety.reflex``)."""
        self.reflex_demand = TorqueDemand(franka.TAU_MAX, self.controller.impedance.max_torque_delta)
        """What the law asked for during reflexes: a part of the whole run's :attr:`demand <cobot_fill.
        control.impedance.CartesianImpedanceController.demand>`, which counts them too."""
        self._in_reflex = False
        self._watching: tuple[Motion | None, bool] | None = None  # what the tick's reflex test sees
        if self.reflex_watch:
            self.controller.trip = self._trip_now
        self.scale = 1.0
        """The speed scale of the motion running now (1 between motions)."""
        self.motion: Motion | None = None
        """The motion being executed (None between motions)."""
        self.phase = PhaseClock(lambda: self.world.time_s)
        """``with runner.phase(name):`` books the sim time inside to that phase of the cycle."""

    @property
    def now(self) -> float:
        """Sim time [s]: the robot's clock."""
        return self.world.time_s

    @property
    def timestep_s(self) -> float:
        return self.world.timestep_s

    @property
    def tcp_position(self) -> NDArray[np.float64]:
        """The TCP's position in R [m], from the measured joints (the controller's kinematics)."""
        return self.controller.dynamics.tcp_position

    @property
    def tcp_rotation(self) -> NDArray[np.float64]:
        """The TCP's rotation in R, from the measured joints."""
        return self.controller.dynamics.tcp_rotation

    def tick(self, target: CartesianTarget | None = None, *,
             watch: tuple[Motion | None, bool] | None = None) -> NDArray[np.float64]:
        """One tick towards ``target`` (default: the last one). Returns the applied torque. ``watch``: the
        collision reflex watches this tick, for (the motion running, whether it moves): the controller
        tests the reflex observer after reading the state and, over its thresholds, starts the reflex in
        this very tick (``controller.tripped``; :meth:`_reflex` takes it from there)."""
        if target is not None:
            self.target = target
        self._watching = watch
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
        """Keep the current target for ``duration_s`` of sim time; pushed meanwhile, the reflex yields and
        the arm comes back to the held pose (:meth:`_reflex_then_return`)."""
        target = self.target
        for _ in range(int(round(duration_s / self.world.timestep_s))):
            applied = self.tick(target, watch=(None, True))
            if record is not None:
                record.append(TickRecord(self.world.time_s, target.position.copy(),
                                         self.controller.dynamics.tcp_position.copy(), applied))
            if self.controller.tripped:
                self._reflex_then_return(target)

    def _reflex_then_return(self, target: CartesianTarget) -> None:
        """A reflex while holding ``target`` (between motions, waiting on the gripper): yield until the
        contact has cleared, then back to the held pose (:meth:`_return_to`)."""
        self._reflex(None, "hold")
        self.execute(PointToPointMotion(target.position, target.rotation, self.config.planning,
                                        max_speed_m_per_s=RETURN_SPEED_M_PER_S))
        self.target = target

    def _back_on_line(self, motion: ContactDetectionMotion) -> None:
        """After a reflex, before a contact motion starts again (each way back itself watched):

        - ``keep_line``: a descent pushed off its line goes back onto it (a slow point-to-point): pushed
          aside, a pick would close its fingers beside the item;
        - ``keep_height``: a slide pushed up goes back down to the height it began at — feeling its way,
          at the contact speed down to ``planning.down_threshold_n``, as the item may now stand over a
          neighbour's rim."""
        tcp = self.controller.dynamics.tcp_position
        if motion.keep_line:
            position, rotation = motion.back_on_line(tcp)
            if np.linalg.norm(position - tcp) > BACK_ON_LINE_M:
                self.execute(PointToPointMotion(position, rotation, self.config.planning,
                                                max_speed_m_per_s=RETURN_SPEED_M_PER_S))
                self.motion = motion
        elif motion.keep_height and (height := motion.height_above_start(tcp)) > BACK_ON_LINE_M:
            planning = self.config.planning
            self.execute(contact_motion_from_config(np.array([0.0, 0.0, -1.0]), planning,
                                                    threshold_n=planning.down_threshold_n, name="back_down",
                                                    max_travel_m=height + BACK_ON_LINE_M))
            self.motion = motion

    @property
    def activity(self) -> str:
        """What the arm is doing now: ``reflex``, ``hold`` (between motions), ``paused`` (a motion at scale
        0), ``slide`` (a slide, its second pass or the seat), ``contact`` (another contact-detection motion)
        or ``free_motion``."""
        motion = self.motion
        if self._in_reflex:
            return "reflex"
        if motion is None:
            return "hold"
        if self.scale == 0.0:
            return "paused"
        if isinstance(motion, ContactDetectionMotion):
            return "slide" if motion.name.startswith(("slide", "seat")) else "contact"
        return "free_motion"

    def _trip_now(self) -> bool:
        """The controller's reflex test of this tick (:meth:`tick`'s ``watch``)."""
        if self._watching is None:
            return False
        motion, moving = self._watching
        return self._reflex_tripped(motion, moving=moving)

    def _reflex_tripped(self, motion: Motion | None = None, *, moving: bool = True) -> bool:
        """The reflex observer is over its thresholds (what a contact-detection ``motion`` that is
        ``moving`` expects aside: stopped by the monitor, it expects nothing new)."""
        if not self.reflex_watch or self._in_reflex or (motion is not None and motion.event is not None):
            return False
        if moving and isinstance(motion, ContactDetectionMotion) and motion.event is None:
            level = self.controller.reflex_level(motion.expected_force_directions(),
                                                 motion.threshold_n + self.config.safety.reflex_contact_margin_n)
        else:
            level = self.controller.reflex_level()
        return level >= 1.0

    # ----- motions -----

    def feedback(self, time_s: float | None = None) -> MotionFeedback:
        """What motions see: sim time (or the motion's own clock ``time_s``), the controller's TCP pose and
        the observer's F_ext (no ground truth)."""
        dynamics = self.controller.dynamics
        # The controller replaces (never mutates) these arrays each tick, so no copies are needed.
        return MotionFeedback(self.world.time_s if time_s is None else time_s, dynamics.tcp_position,
                              dynamics.tcp_rotation, self.controller.external_wrench(), self.target.position,
                              self.target.rotation, self.kinematics)

    def _apply_stiffness_direction(self, direction: NDArray[np.float64] | None) -> None:
        """Adapt the stiffness when the motion's direction object changes (motions keep one object per
        direction, so identity is the test)."""
        if direction is self._stiffness_direction:
            return
        self._stiffness_direction = direction
        self.controller.stiffness.set_motion_direction(direction)

    def start_motion(self, motion: Motion) -> None:
        self.motion = motion
        self.controller.stiffness.stiff_vertical = bool(getattr(motion, "stiff_vertical", False))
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

        Supervised (``safety``, ``docs/human.md``): the motion runs on its own clock at the scale
        :attr:`speed_check` asks for (ramped over ``pause_ramp_s``; stopped for longer than
        ``pause_timeout_s`` it fails), and a collision reflex (:meth:`_reflex`) stops it compliantly and
        starts it again from where the arm is."""
        if self.speed_check is None and not self.reflex_watch:
            return self._execute_unsupervised(motion, record, on_tick)
        safety = self.config.safety
        dt = self.world.timestep_s
        clock = self.world.time_s
        self.start_motion(motion)
        scale = self.scale = 1.0 if self.speed_check is None else self.speed_check()
        stopped_for = 0.0
        reflexes = 0
        while True:
            target = motion.update(self.feedback(clock))
            self._apply_stiffness_direction(motion.stiffness_direction)
            if scale < 1.0:
                target = target.time_scaled(scale)
            applied = self.tick(target, watch=(motion, scale > 0.0))
            if record is not None:
                record.append(TickRecord(self.world.time_s, target.position.copy(),
                                         self.controller.dynamics.tcp_position.copy(), applied))
            if motion.event is not None and not self.controller.tripped:
                break
            if on_tick is not None:
                on_tick()
            if self.controller.tripped:
                # Only a motion that moves can keep running into something; pushed while stopped, it was
                # someone else's doing.
                reflexes += scale > 0.0
                if not self._reflex(motion, motion.name, last=reflexes >= safety.reflex_max_per_motion):
                    break
                if stopped_for > 0.0:  # the stop ended in the reflex; the motion after it is stopped anew
                    self._end_stop("reflex")
                    stopped_for = 0.0
                if isinstance(motion, ContactDetectionMotion):
                    self._back_on_line(motion)
                clock = self.world.time_s
                motion.start(self.feedback(clock))
                continue
            if self.speed_check is not None:
                scale, stopped_for = self._rescale(motion, scale, stopped_for)
                if motion.event is not None:
                    break
            self.scale = scale
            clock += scale * dt
        self.scale = 1.0
        if stopped_for > 0.0:
            self._end_stop("ended")
        if on_tick is not None:
            on_tick()
        self.motion = self._watching = None  # nothing keeps the motion (and its Ruckig trajectory) alive
        return motion.event

    def _execute_unsupervised(self, motion: Motion, record: list[TickRecord] | None,
                              on_tick: Callable[[], None] | None) -> MotionEvent:
        """:meth:`execute` without the monitor and the reflex: the motion on the sim clock to its end."""
        self.start_motion(motion)
        while (event := self.step_motion(motion, record=record)) is None:
            if on_tick is not None:
                on_tick()
        if on_tick is not None:
            on_tick()
        self.motion = None
        return event

    def _rescale(self, motion: Motion, scale: float, stopped_for: float) -> tuple[float, float]:
        """One tick of the monitor's speed scale: ramped towards what :attr:`speed_check` asks, over
        ``safety.pause_ramp_s``; at 0 the stop is booked (and after ``pause_timeout_s`` the motion fails:
        its event is set), above 0 a stop ends. (the new scale, the time stopped so far [s])."""
        safety = self.config.safety
        dt = self.world.timestep_s
        ramp = dt / max(safety.pause_ramp_s, motion.peak_speed_m_per_s / safety.stop_deceleration_m_per_s2)
        wanted = self.speed_check()
        scale = max(scale - ramp, wanted) if scale > wanted else min(scale + ramp, wanted)
        if scale == 0.0:
            if stopped_for == 0.0:
                self.stops.append((self.world.time_s, None, ""))
            self.paused_s += dt
            stopped_for += dt
            if stopped_for >= safety.pause_timeout_s:
                now = self.world.time_s
                self._end_stop("timed out")
                motion.event = MotionEvent(motion.name, MotionOutcome.FAILED, now, 0.0, 0.0,
                                           reason=f"paused for {safety.pause_timeout_s:.0f} s")
                return scale, 0.0
        else:
            if stopped_for > 0.0:
                self._end_stop("resumed")
            stopped_for = 0.0
            if scale < 1.0:
                self.slowed_s += dt
        return scale, stopped_for

    def _end_stop(self, outcome: str) -> None:
        start, _, _ = self.stops[-1]
        self.stops[-1] = (start, self.world.time_s, outcome)

    def _reflex(self, motion: Motion | None, name: str, *, last: bool = False) -> bool:
        """The collision reflex: zero Cartesian stiffness — the target follows the measured pose, damping
        and gravity kept, so the arm gives way to the push — until the external force has stayed below half
        the thresholds for ``reflex_clear_s``; True to go on, False when it did not clear within
        ``reflex_timeout_s`` or this was the motion's ``last`` allowed reflex
        (``safety.reflex_max_per_motion``): the motion (if any) then fails. ``name``: what was running."""
        safety = self.config.safety
        start = self.world.time_s
        event = ReflexEvent(start, name, self.controller.reflex_level())  # the level of the tick that tripped
        self.reflexes.append(event)
        for hook in self.reflex_hooks:
            hook(event)
        clear_since: float | None = None
        dynamics = self.controller.dynamics
        impedance = self.controller.impedance
        release = self.controller.release  # started in the tick that tripped (ControlLoop.tick)
        impedance.window_demand = self.reflex_demand
        self._in_reflex = True
        released_after = None
        try:
            while True:
                self.tick()  # the release's own target (ControlLoop.yield_to_contact)
                now = self.world.time_s
                if released_after is None and release.released:
                    released_after = now - start
                if self.controller.reflex_level() < 0.5:
                    clear_since = now if clear_since is None else clear_since
                    if now - clear_since >= safety.reflex_clear_s:
                        outcome, ok = "resumed", True
                        if last:
                            outcome, ok = "gave up", False
                            reason = f"collision reflex {safety.reflex_max_per_motion} times in one motion"
                        break
                else:
                    clear_since = None
                if now - start >= safety.reflex_timeout_s:
                    outcome, ok = "gave up", False
                    reason = f"collision reflex: the contact did not clear within {safety.reflex_timeout_s:.0f} s"
                    break
        finally:
            self._in_reflex = False
            impedance.window_demand = None
            self.controller.stop_yielding()
        if not ok and motion is not None:
            motion.event = MotionEvent(motion.name, MotionOutcome.FAILED, now, now - start, 0.0, reason=reason)
        self.target = CartesianTarget(dynamics.tcp_position.copy(), dynamics.tcp_rotation.copy())
        done = ReflexEvent(event.time_s, event.motion, event.level, outcome, self.world.time_s - start,
                           released_after_s=released_after if released_after is not None else now - start,
                           release_peak_nm=release.peak_torque_nm)
        self.reflexes[-1] = done
        for hook in self.reflex_hooks:
            hook(done)
        return ok

    def wait_until(self, predicate: Callable[[], bool], timeout_s: float) -> bool:
        """Hold the target until ``predicate()`` is true or ``timeout_s`` of sim time passed (a reflex
        meanwhile as in :meth:`hold`)."""
        deadline = self.world.time_s + timeout_s
        target = self.target
        while not predicate():
            if self.world.time_s >= deadline:
                return False
            self.tick(target, watch=(None, True))
            if self.controller.tripped:
                self._reflex_then_return(target)
        return True


#: Speed of the way back to a held pose after a reflex [m/s]; a descent farther than BACK_ON_LINE_M [m] off
#: its line goes back onto it.
RETURN_SPEED_M_PER_S = 0.05
BACK_ON_LINE_M = 0.002

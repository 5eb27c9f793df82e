"""Looking at the belt and at the box (``docs/fsm.md``): the camera's frames on request, what perception
makes of them, and the early look at the box taken while the gripper closes on the belt.

The FSM asks; this module renders nothing itself (the camera does, on request) and decides nothing about
what to do next. The early look (``additions.plan_during_pick``) is a frozen :class:`BoxLook` that knows
when it has gone stale from what the robot itself saw or did since (:class:`Disturbances`): its motions'
stops for the presence monitor, its collision reflexes, the monitor's pauses. The simulated co-worker's
script is not one of them: a real robot cannot read it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from cobot_fill.perception import Perception
from cobot_fill.perception.box_detection import BoxDetection
from cobot_fill.perception.camera import RGBDFrame
from cobot_fill.perception.frame_check import FrameCheck, without_nan
from cobot_fill.strategy import BoxGeometry
from cobot_fill.task.events import PerceptionEvent
from cobot_fill.task.poses import box_under_arm, observe_position


@dataclass(frozen=True)
class Disturbances:
    """Counts, from the robot's own record, that grow whenever someone may have changed the box since a
    look: its motions' stops for the presence monitor, its collision reflexes, the monitor's pauses."""

    stops: int
    reflexes: int
    pauses: int


def disturbances_now(runner, monitor) -> Disturbances:
    """The counts of :class:`Disturbances` now (``monitor`` None: no presence monitor)."""
    return Disturbances(len(runner.stops), len(runner.reflexes), 0 if monitor is None else len(monitor.pauses))


def last_disturbance_s(runner, monitor) -> float:
    """When the robot last saw someone at work [s of sim time]: the latest start or end of a stop for the
    monitor, of a collision reflex or of a monitor pause (0 if none); now while the monitor pauses."""
    times = [0.0]
    times += [t for start, end, _ in runner.stops for t in (start, end) if t is not None]
    times += [e.time_s + e.cleared_after_s for e in runner.reflexes]
    if monitor is not None:
        times += [t for p in monitor.pauses for t in (p.start_s, p.end_s) if t is not None]
        if monitor.paused:
            times.append(runner.now)
    return max(times)


@dataclass(frozen=True)
class BoxLook:
    """One look at the box: the frame the box was detected in, the detection, the fused frames and the
    grid's update from them, and the robot's :class:`Disturbances` when it was taken."""

    frame: RGBDFrame
    box: BoxDetection
    frames: tuple[RGBDFrame, ...]
    update: Any
    """The occupancy grid's update (:meth:`Perception.update_grid`): its ``static`` says whether the box
    looked still."""
    taken: Disturbances

    def still_valid(self, now: Disturbances, *, monitor_paused: bool) -> bool:
        """Whether nothing the robot saw or did since the look may have changed the box: no stop, reflex or
        monitor pause since, and the monitor not pausing now."""
        return self.taken == now and not monitor_paused


#: The looks that found no box a run keeps, with what the camera saw.
MAX_BOX_MISSES = 50


class Looking:
    """The camera and perception as the FSM uses them, with the wall time perception takes.

    ``runner`` holds the arm between frames (and gives the sim clock), ``camera`` renders on request,
    ``notify(event)`` passes each :class:`PerceptionEvent` to the task's observers."""

    def __init__(self, perception: Perception, runner, camera, *, rgb_for_items: bool,
                 notify: Callable[[Any], None], max_invalid_fraction: float = 0.2, look_again_s: float = 10.0) -> None:
        """``max_invalid_fraction``, ``look_again_s``: ``perception``'s keys of the same names."""
        self.perception = perception
        self.runner = runner
        self.camera = camera
        self.rgb_for_items = rgb_for_items
        """Whether the last fused frame's RGB is read too (reorganizing: Alg. 2's items' detection)."""
        self.notify = notify
        self.time_s = 0.0
        """Wall time in perception (frames already rendered), summed [s]."""
        self.last_box: BoxDetection | None = None
        """The last box seen from the observe position: it chooses where the arm waits to look."""
        self.early: BoxLook | None = None
        """The look at the box taken during the last pick (``additions.plan_during_pick``)."""
        noise = camera.config.noise
        self.check = FrameCheck(camera.period_s, noise.latency_frames,
                                max_invalid_fraction=max_invalid_fraction)
        """Every frame's check before perception reads it (stale, frozen, holed: look again)."""
        self.look_again_s = look_again_s
        self.last_station = None
        """The last marker detection (the pick station: where the belt is), and the frame it was seen in."""
        self.last_frame: RGBDFrame | None = None
        self.unfit_used = 0
        """Frames used although unfit: none fit came within ``perception.look_again_s``."""
        self.waited_s = 0.0
        """Sim time spent looking again for a fit frame [s]."""
        self.box_misses: list[tuple[float, str]] = []
        """Each look that found no box: when [s], and why (the detector's :attr:`miss`), the first
        :data:`MAX_BOX_MISSES`."""
        self.marker_waits_s: list[float] = []
        """Each look again from home for the marker: how long until it was seen (or given up) [s]."""

    def perceive(self, method, *args):
        """``method(*args)`` with its wall time counted in :attr:`time_s`."""
        start = time.perf_counter()
        try:
            return method(*args)
        finally:
            self.time_s += time.perf_counter() - start

    def frame(self, *, rgb: bool = True) -> RGBDFrame:
        """The camera's newest frame fit to use (``rgb`` False: its depth image alone, for the box and the grid):
        one that :class:`~cobot_fill.perception.frame_check.FrameCheck` finds unfit is looked at again a frame
        period later, for up to ``perception.look_again_s`` (then the last one is used, counted in
        :attr:`unfit_used`). Its NaN depth pixels read 0 (invalid)."""
        runner = self.runner
        start = runner.now
        while True:
            frame = self.camera.capture(rgb=rgb)
            fit = self.check.verdict(frame, runner.now) is None
            if fit or runner.now >= start + self.look_again_s:
                self.unfit_used += not fit
                self.waited_s += runner.now - start
                return without_nan(frame)
            runner.hold(self._frame_period_s())  # the next frame

    def _frame_period_s(self) -> float:
        """The camera's frame period in whole ticks (a hold that long reaches the next frame)."""
        return math.ceil(self.camera.period_s / self.runner.timestep_s) * self.runner.timestep_s

    def frames(self, count: int) -> list[RGBDFrame]:
        """``count`` consecutive frames, holding the robot between them (frames at the camera's rate); the
        grid reads their depth, and only the last has its RGB too, when read (Alg. 2's items' detection)."""
        frames = []
        camera, runner = self.camera, self.runner
        period = camera.period_s
        hold_s = round(period / runner.timestep_s) * runner.timestep_s
        for k in range(count):
            # The frame's depth renders while the robot holds (the render thread).
            camera.prefetch_depth(camera.config.width_px, camera.config.height_px, runner.now + hold_s)
            runner.hold(period)
            frame = self.frame(rgb=self.rgb_for_items and k == count - 1)
            while frames and frame.time_s <= frames[-1].time_s and runner.now < frames[-1].time_s + self.look_again_s:
                runner.hold(runner.timestep_s)  # the last one handed out again (a dropped frame): the next
                frame = self.frame(rgb=self.rgb_for_items and k == count - 1)
            frames.append(frame)
        return frames

    def detect_box(self, frame: RGBDFrame) -> BoxDetection | None:
        """The box in ``frame`` (perception's), or None with what the camera saw instead kept in
        :attr:`box_misses`."""
        box = self.perceive(self.perception.detect_box, frame)
        if box is None and len(self.box_misses) < MAX_BOX_MISSES:
            self.box_misses.append((self.runner.now, self.perception.box_detector.miss))
        return box

    def belt(self, *, keep_looking: bool = False, wait_s: float = 0.5, since_s: float | None = None):
        """(the pick station from the ArUco marker, the item measured there) in one frame; either None when
        not seen. ``keep_looking``: look again every ``wait_s`` while the marker is not seen, for up to
        ``perception.look_again_s`` (the arm out of the way: something else covers it). ``since_s``: when the
        belt stopped the item; a frame that shows the scene before then (the camera's latency: the item still
        moving, up to 10 mm short of the station at 0.15 m/s) is looked at again a frame period later."""
        start = self.runner.now
        while True:
            frame = self.frame()
            while since_s is not None and frame.time_s < since_s and self.runner.now < start + self.look_again_s:
                self.runner.hold(self._frame_period_s())
                frame = self.frame()
            detection = self.perceive(self.perception.locate_conveyor, frame)
            if detection is not None:
                self.last_station, self.last_frame = detection, frame
                if keep_looking:
                    self.marker_waits_s.append(self.runner.now - start)
                return detection, self.perceive(self.perception.measure_belt_item, frame, detection)
            if not keep_looking or self.runner.now >= start + self.look_again_s:
                if keep_looking:
                    self.marker_waits_s.append(self.runner.now - start)
                return None, None
            self.runner.hold(wait_s)

    def fuse(self, frame: RGBDFrame, box: BoxDetection, disturbances: Callable[[], Disturbances]) -> BoxLook:
        """The grid updated from fused frames in the box ``box`` was detected in (``frame``), stamped with
        the robot's ``disturbances()`` once the frames are in."""
        frames = self.frames(self.perception.frames_per_request)
        update = self.perceive(self.perception.update_grid, frames, box)
        self.notify(PerceptionEvent(self.runner.now, frames[-1], box, update.static))
        return BoxLook(frame, box, tuple(frames), update, disturbances())

    def while_grasping(self, box_geometry: BoxGeometry, taken: Callable[[], Disturbances]) -> None:
        """``additions.plan_during_pick``: look at the box from the pick (unless the arm there is over the box
        as the camera sees it), kept in :attr:`early` for the next *Move to start pose*."""
        box = self.perception.last_box
        if box is None or box_under_arm(box.box_in_robot, box_geometry, self.runner.tcp_position[:2]):
            return
        frame = self.frame(rgb=False)
        box = self.detect_box(frame)
        if box is None:
            return  # looked for again from the observe position
        self.early = self.fuse(frame, box, taken)

    def take_early(self, now: Disturbances, *, monitor_paused: bool) -> BoxLook | None:
        """The look from the pick if nothing the robot saw or did since may have changed the box (else None);
        it is used once."""
        look, self.early = self.early, None
        return look if look is not None and look.still_valid(now, monitor_paused=monitor_paused) else None

    def observe_position(self, home: np.ndarray, box_geometry: BoxGeometry) -> np.ndarray:
        """Where the arm waits while the camera looks at the box (:func:`~cobot_fill.task.poses.
        observe_position` from the last box seen)."""
        return observe_position(home, None if self.last_box is None else self.last_box.box_in_robot, box_geometry)

    def box_from_observe(self, go_to: Callable[[np.ndarray], None], home: np.ndarray,
                         box_geometry: BoxGeometry, seen: Callable[[], None]):
        """(frame, box detection) seen from out of the camera's view of the box (``go_to`` takes the arm
        there, the hand at its default yaw), or None; ``seen()`` is called each time the box is detected.
        When the detection puts the box under the arm where it looked from, look again from the other
        observe position."""
        for _ in range(2):
            go_to(self.observe_position(home, box_geometry))
            frame = self.frame(rgb=False)
            box = self.detect_box(frame)
            if box is None:
                return None
            seen()
            self.last_box = box
            if np.linalg.norm(self.observe_position(home, box_geometry) - self.runner.tcp_position) <= 0.005:
                break
        return frame, box


__all__ = ["BoxLook", "Disturbances", "Looking", "disturbances_now", "last_disturbance_s"]

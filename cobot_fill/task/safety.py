"""Working beside a human (``docs/human.md``): the presence monitor that pauses the robot's motions
while someone is in the box area, from the camera's depth stream and the robot's own kinematics.

While a motion runs, the runner asks :meth:`PresenceMonitor.__call__` every tick; at ``monitor_rate_hz``
of sim time it looks at a low-resolution depth frame (the camera's stream, downscaled) and counts the
pixels over the box area (the last detected box, grown by ``monitor_margin_m``) that rise above the items
and are not the robot (:func:`~cobot_fill.perception.presence.presence_pixels`). Seen: pause; seen clear
for ``monitor_clear_s``: resume. Between motions the robot holds still and nothing is rendered.
"""

from __future__ import annotations

from dataclasses import dataclass

from cobot_fill.config.models import ScenarioConfig
from cobot_fill.perception.presence import presence_pixels

#: Above the box floor, what rises higher than the items by this much is not an item [m] (6 cm: an
#: item waiting on the conveyor, whose top is 5 cm higher than an item's in the box, stays below it when
#: the watched zone reaches the conveyor).
ABOVE_ITEMS_M = 0.06


@dataclass
class Pause:
    """One pause: when it began and ended [s of sim time] (end None while it lasts)."""

    start_s: float
    end_s: float | None = None


class PresenceMonitor:
    """Pause requests from what the camera sees in the box area (see the module docstring)."""

    def __init__(self, config: ScenarioConfig, world, controller, perception) -> None:
        self.config = config
        self.safety = config.safety
        self.world = world
        self.controller = controller
        self.perception = perception
        self.period_s = 1.0 / self.safety.monitor_rate_hz
        self.paused = False
        self.pauses: list[Pause] = []
        self.frames = 0
        self._next_check_s = -1.0
        self._last_seen_s = -1e9
        box = config.scene.box
        self._inner = (box.inner_length_m, box.inner_width_m)
        self._min_height = config.scene.items.height_m + ABOVE_ITEMS_M

    def __call__(self) -> bool:
        now = self.world.time_s
        if now < self._next_check_s:
            return self.paused
        self._next_check_s = now + self.period_s - 1e-9
        box = self.perception.last_box
        if box is None:
            return self.paused  # no box known yet: nothing to watch
        width, height = self.safety.monitor_resolution_px
        frame = self.world.camera.capture_depth(width, height)
        self.frames += 1
        pixels = presence_pixels(frame, box.box_in_robot, self._inner, min_height_m=self._min_height,
                                 margin_m=self.safety.monitor_margin_m,
                                 robot_skeleton=self.controller.dynamics.skeleton())
        if pixels >= self.safety.monitor_min_pixels:
            self._last_seen_s = now
            if not self.paused:
                self.paused = True
                self.pauses.append(Pause(now))
        elif self.paused and now - self._last_seen_s >= self.safety.monitor_clear_s:
            self.paused = False
            self.pauses[-1].end_s = now
        return self.paused

    @property
    def paused_s(self) -> float:
        """Sim time spent in pauses so far [s]."""
        now = self.world.time_s
        return sum((p.end_s if p.end_s is not None else now) - p.start_s for p in self.pauses)


__all__ = ["Pause", "PresenceMonitor"]

"""Working beside a human (``docs/human.md``): the presence monitor that stops the robot's motions while
someone is in the box area and slows them as he comes near the arm (speed and separation monitoring), from
the camera's depth stream and the robot's own kinematics.

While a motion runs, the runner asks :meth:`PresenceMonitor.__call__` every tick for a speed scale; at
``monitor_rate_hz`` of sim time it looks at a low-resolution depth frame (the camera's stream, downscaled)
for what rises above the items and is not the robot (:func:`~cobot_fill.perception.presence.
non_robot_points`):

- *presence*: ``monitor_min_pixels`` of those over the box area (the last detected box, grown by
  ``monitor_margin_m``) stop the motion; seen clear for ``monitor_clear_s``, it may go on;
- *separation* (``safety.ssm``): the distance from the arm's surface to the nearest of them anywhere in the
  view scales the speed — 1 above ``ssm_full_speed_m``, 0 below ``ssm_stop_m``, linear between.

Between motions the robot holds still and nothing is rendered.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cobot_fill.config.models import ScenarioConfig
from cobot_fill.perception.presence import in_zone, non_robot_points, separation_m

#: Above the box floor, what rises higher than the items by this much is not an item [m] (6 cm: an
#: item waiting on the conveyor, whose top is 5 cm higher than an item's in the box, stays below it).
ABOVE_ITEMS_M = 0.06
#: The robot's self-filter: points within this of its skeleton are the robot [m].
ROBOT_FILTER_RADIUS_M = 0.13


@dataclass
class Pause:
    """One pause: when it began and ended [s of sim time] (end None while it lasts)."""

    start_s: float
    end_s: float | None = None


class PresenceMonitor:
    """Speed scales from what the camera sees around the box and the arm (see the module docstring)."""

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
        self.scale = 1.0
        """The speed scale of the last look (0: stopped)."""
        self.separation_m = math.inf
        """The separation of the last look [m] (inf: nobody in view)."""
        self.min_separation_m = math.inf
        self._next_check_s = -1.0
        self._last_seen_s = -1e9
        box = config.scene.box
        self._inner = (box.inner_length_m, box.inner_width_m)
        self._min_height = config.stack_height_m + ABOVE_ITEMS_M

    def __call__(self) -> float:
        now = self.world.time_s
        if now < self._next_check_s:
            return self.scale
        self._next_check_s = now + self.period_s - 1e-9
        box = self.perception.last_box
        if box is None:
            return self.scale  # no box known yet: nothing to watch
        safety = self.safety
        width, height = safety.monitor_resolution_px
        camera = self.world.camera
        frame = camera.capture_depth(width, height)
        camera.prefetch_depth(width, height, now + self.period_s)  # the next look's frame, rendered meanwhile
        self.frames += 1
        skeleton = self.controller.dynamics.skeleton()
        points = non_robot_points(frame, float(box.box_in_robot[2, 3]), min_height_m=self._min_height,
                                  robot_skeleton=skeleton, robot_radius_m=ROBOT_FILTER_RADIUS_M)
        zone = in_zone(points, box.box_in_robot, self._inner, safety.monitor_margin_m)
        pixels = int(zone.sum()) if len(points) else 0
        if pixels >= safety.monitor_min_pixels:
            self._last_seen_s = now
            if not self.paused:
                self.paused = True
                self.pauses.append(Pause(now))
        elif self.paused and now - self._last_seen_s >= safety.monitor_clear_s:
            self.paused = False
            self.pauses[-1].end_s = now
        scale = 1.0
        if safety.ssm:
            self.separation_m = separation_m(points, skeleton, surface_radius_m=safety.ssm_robot_radius_m,
                                             min_points=safety.monitor_min_pixels)
            self.min_separation_m = min(self.min_separation_m, self.separation_m)
            scale = ssm_scale(self.separation_m, safety.ssm_stop_m, safety.ssm_full_speed_m)
        self.scale = 0.0 if self.paused else scale
        return self.scale

    @property
    def paused_s(self) -> float:
        """Sim time spent in pauses so far [s]."""
        now = self.world.time_s
        return sum((p.end_s if p.end_s is not None else now) - p.start_s for p in self.pauses)


def ssm_scale(separation_m: float, stop_m: float, full_m: float) -> float:
    """Speed scale for a separation: 0 below ``stop_m``, 1 above ``full_m``, linear between."""
    return min(max((separation_m - stop_m) / (full_m - stop_m), 0.0), 1.0)


__all__ = ["Pause", "PresenceMonitor", "ssm_scale"]

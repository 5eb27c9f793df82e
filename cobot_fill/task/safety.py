"""Working beside a human (``docs/human.md``): the presence monitor that stops the robot's motions while
someone is in the box area and slows them as he comes near the arm (speed and separation monitoring), from
the camera's depth stream and the robot's own kinematics.

While a motion runs, the runner asks :meth:`PresenceMonitor.__call__` every tick for a speed scale; at
``monitor_rate_hz`` of sim time it looks at a low-resolution depth frame (the camera's stream, downscaled)
for what rises above the items and is not the robot (:func:`~cobot_fill.perception.presence.
non_robot_points`):

- *presence*: ``monitor_min_pixels`` of those over the box area (the last detected box, grown by
  ``monitor_margin_m``) stop the motion; seen clear for ``monitor_clear_s``, it may go on;
- *separation* (``safety.ssm``, ISO/TS 15066 5.5.4): the distance S from the arm's surface to the nearest of
  them, in that frame and in the safety camera's over the whole cell (``scene.safety_camera``: the top
  camera does not see a person standing at the bench), bounds the motion's speed to the one whose
  protective separation distance S_p is at most S (:func:`separation_model`), capped by power and force
  limiting near him (:func:`pfl_speed_m_per_s`); the motion's clock is scaled to keep its peak speed under it.

Between motions the robot holds still and nothing is rendered.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from cobot_fill import iso_ts_15066 as iso
from cobot_fill.config.models import ScenarioConfig
from cobot_fill.perception.frame_check import FrameCheck
from cobot_fill.perception.presence import in_zone, non_robot_points, separation_m

#: Above the box floor, what rises higher than the items by this much is not an item [m] (6 cm: an
#: item waiting on the conveyor, whose top is 5 cm higher than an item's in the box, stays below it).
ABOVE_ITEMS_M = 0.06
#: The robot's self-filter: points within this of its skeleton are the robot [m].
ROBOT_FILTER_RADIUS_M = 0.13


def separation_model(config: ScenarioConfig) -> iso.SeparationModel:
    """S_p's terms for this cell: the reaction time T_r is the monitor's period and the camera's latency
    (someone who steps in just after a look is seen at the next, a frame late), the stopping time T_s the
    pause ramp (longer from a speed above ``stop_deceleration_m_per_s2`` times it) and the arm's lag. The
    latency is the larger of the two cameras'."""
    safety, scene = config.safety, config.scene
    cameras = [scene.camera, *([scene.safety_camera] if scene.safety_camera.enabled else [])]
    reaction = 1.0 / safety.monitor_rate_hz + max(camera.noise.latency_frames / camera.rate_hz for camera in cameras)
    return iso.SeparationModel(reaction_s=reaction, stop_ramp_s=safety.pause_ramp_s,
                               stop_deceleration_m_per_s2=safety.stop_deceleration_m_per_s2,
                               stop_lag_s=safety.ssm_stop_lag_s, intrusion_m=safety.ssm_intrusion_m,
                               uncertainty_m=safety.ssm_uncertainty_m)


def pfl_speed_m_per_s(config: ScenarioConfig, moving_mass_kg: float) -> float:
    """The transient contact speed of ISO/TS 15066 Annex A for the hand and the lower arm, the lower of the
    two, for the arm's moving mass [kg] carrying the heaviest item of the catalogue [m/s]."""
    payload = max(kind.mass_kg for kind in config.scene.items.item_kinds)
    robot = iso.robot_effective_mass_kg(moving_mass_kg, payload)
    return min(iso.transient_speed_limit_m_per_s(region, robot) for region in (iso.HAND, iso.LOWER_ARM))


@dataclass(frozen=True)
class SeparationLook:
    """One look of speed and separation monitoring: when [s], the separation S [m], the speed it allowed
    [m/s] and the motion's speed at the scale chosen [m/s]."""

    time_s: float
    separation_m: float
    allowed_m_per_s: float
    speed_m_per_s: float


@dataclass
class Pause:
    """One pause: when it began and ended [s of sim time] (end None while it lasts)."""

    start_s: float
    end_s: float | None = None


class PresenceMonitor:
    """Speed scales from what the camera sees around the box and the arm (see the module docstring)."""

    def __init__(self, config: ScenarioConfig, world, controller, perception, *,
                 motion_speed: Callable[[], float] = lambda: 0.0) -> None:
        """``motion_speed()``: the running motion's peak speed at its own pace [m/s] (the scale keeps it
        under what the separation allows)."""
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
        self.motion_speed = motion_speed
        self.ssm = separation_model(config)
        self.pfl_speed_m_per_s = (pfl_speed_m_per_s(config, controller.dynamics.moving_mass_kg) if self.safety.pfl
                                  else math.inf)
        """Power and force limiting's cap near the person [m/s] (inf: off)."""
        self.look_count = 0
        """Looks so far (with someone seen or not)."""
        self.frame_time_s = -math.inf
        """The sim time the last look's frames show (a frame of latency before the look) [s]."""
        self.commanded_m_per_s = math.inf
        """The most the last look let the motion run [m/s] (its scale times its peak; 0 paused; inf: not
        separation monitoring)."""
        self.looks: list[SeparationLook] = []
        camera = world.camera
        self.frame_check = FrameCheck(camera.period_s, camera.config.noise.latency_frames,
                                      max_invalid_fraction=config.perception.max_invalid_fraction)
        """The top camera's frames checked before the monitor reads them (stale, frozen, holed)."""
        self._unfit: str | None = None
        self._fresh_s = 0.0
        self.blind_looks = 0
        """Looks whose top-camera frame was unfit (:meth:`_blind`)."""
        """The looks that saw someone (S finite), for the report."""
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
        self.look_count += 1
        skeleton = self.controller.dynamics.skeleton()
        points, self.frame_time_s = self._look(self.world.camera, safety.monitor_resolution_px, box, skeleton, now)
        if self._unfit is not None:
            return self._blind(now)
        self._fresh_s = now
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
            self.separation_m = self._separation(points, skeleton)
            cell = self.world.safety_camera
            if cell is not None:  # over the whole cell: the co-worker at the bench, out of the top camera's view
                cell_points, _ = self._look(cell, (cell.config.width_px, cell.config.height_px), box, skeleton, now)
                self.separation_m = min(self.separation_m, self._separation(cell_points, skeleton))
            self.min_separation_m = min(self.min_separation_m, self.separation_m)
            allowed = self.ssm.allowed_speed_m_per_s(self.separation_m)
            if math.isfinite(allowed):
                allowed = min(allowed, self.pfl_speed_m_per_s)
            peak = self.motion_speed()
            scale = ssm_scale(allowed, peak)
            self.commanded_m_per_s = 0.0 if self.paused else scale * peak
            if math.isfinite(self.separation_m):
                self.looks.append(SeparationLook(now, self.separation_m, allowed, self.commanded_m_per_s))
        self.scale = 0.0 if self.paused else scale
        return self.scale

    def _blind(self, now: float) -> float:
        """A look whose frame is unfit (``perception/frame_check.py``): the arm stops once the monitor has been
        blind for ``safety.monitor_blind_stop_s``; until then it runs at most as fast as the last fresh look's
        separation allows, less what the person (v_h) and the arm may have closed since."""
        self.blind_looks += 1
        blind_s = now - self._fresh_s
        if self.paused or blind_s > self.safety.monitor_blind_stop_s:
            self.scale = 0.0
            return 0.0
        if self.safety.ssm and math.isfinite(self.separation_m):
            closed = (self.ssm.human_speed_m_per_s + max(self.commanded_m_per_s, 0.0)) * blind_s
            allowed = min(self.ssm.allowed_speed_m_per_s(self.separation_m - closed), self.pfl_speed_m_per_s)
            self.scale = min(self.scale, ssm_scale(allowed, self.motion_speed()))
        return self.scale

    def _separation(self, points, skeleton) -> float:
        return separation_m(points, skeleton, surface_radius_m=self.safety.ssm_robot_radius_m,
                            min_points=self.safety.monitor_min_pixels)

    def _look(self, camera, size: tuple[int, int], box, skeleton, now: float):
        """What ``camera``'s depth frame of ``size`` shows rising above the items that is not the robot (N x 3,
        in R), and the sim time the frame shows [s]; the next look's frame is rendered meanwhile."""
        frame = camera.capture_depth(*size)
        camera.prefetch_depth(*size, now + self.period_s)
        self.frames += 1
        if camera is self.world.camera:
            self._unfit = self.frame_check.verdict(frame, now)
        points = non_robot_points(frame, float(box.box_in_robot[2, 3]), min_height_m=self._min_height,
                                  robot_skeleton=skeleton, robot_radius_m=ROBOT_FILTER_RADIUS_M)
        return points, frame.time_s

    @property
    def paused_s(self) -> float:
        """Sim time spent in pauses so far [s]."""
        now = self.world.time_s
        return sum((p.end_s if p.end_s is not None else now) - p.start_s for p in self.pauses)


def ssm_scale(allowed_m_per_s: float, peak_m_per_s: float) -> float:
    """The scale of a motion's clock that keeps its peak speed under the allowed one (1: no slower; 0: none
    allowed, stopped whatever it is)."""
    if allowed_m_per_s <= 0.0:
        return 0.0
    if peak_m_per_s <= 0.0 or allowed_m_per_s >= peak_m_per_s:
        return 1.0
    return allowed_m_per_s / peak_m_per_s


__all__ = ["Pause", "PresenceMonitor", "SeparationLook", "pfl_speed_m_per_s", "separation_model", "ssm_scale"]

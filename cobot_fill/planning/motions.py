"""Motions as the FSM sees them (paper 3.4; ``docs/motions.md``): each runs tick by tick on what the
controller knows (TCP pose from the measured joints, the observer's external wrench, sim time) and ends
with one :class:`MotionEvent`, the acknowledgement the FSM consumes.

- :class:`PointToPointMotion`: quintic (paper) or Ruckig time law between the current and a goal pose.
- :class:`ContactDetectionMotion`: move from the current pose along a unit vector u until the force
  along the motion exceeds a threshold added to the bias sampled when the motion starts. With several
  axes (a diagonal slide), the threshold is projected on each axis (10 N -> about 7 N each) and each axis
  stops on its own contact while the others go on, the stiffness adapting to the remaining direction
  and the threshold projected on it again (the paper's iteration 6: once one axis is left, its threshold
  rises to the full 10 N). The axes are R's by default; ``axes`` gives another frame (the box's, so
  that each axis stops at its own wall in a box at any yaw). Travel and duration are bounded: no
  contact within them is a failure. A guarded approach (``approach_m``): the first part of the travel
  at a higher speed, braking to the contact speed where it ends — a few cm above the surface perception
  expects — the contact test on all the way. A travel bound (``bound_point``, ``bound_overrun_m``): an
  axis also stops once the measured TCP has passed that point by the overrun along it (the slide goes no
  further than where perception expects its contact: a neighbour lighter than the threshold would be
  pushed along instead of stopping it).

Sign: the wrench is Franka's ``O_F_ext_hat_K``, the force the robot applies to the environment, so a
contact while moving along u reads (F - F_bias) . u > 0 (per axis: (F_i - F_bias,i) sign(u_i)).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from cobot_fill.config.models import PlanningConfig
from cobot_fill.control.impedance import CartesianTarget
from cobot_fill.planning.point_to_point import PointToPoint
from cobot_fill.planning.ruckig_profile import CartesianLimits, RuckigPointToPoint

AXIS_NAMES = ("x", "y", "z")


class MotionOutcome(StrEnum):
    REACHED = "reached"
    """A point-to-point motion arrived (after its settle time)."""
    CONTACT = "contact"
    """A contact-detection motion met contact on all its axes (or on some, the others at its bound)."""
    BOUNDED = "bounded"
    """A contact-detection motion stopped at its travel bound (``bound_point``) on every axis, without
    contact."""
    FAILED = "failed"
    """The motion ended without doing its job (see ``reason``)."""


@dataclass(frozen=True)
class MotionEvent:
    """The acknowledgement a motion ends with."""

    motion: str
    outcome: MotionOutcome
    time_s: float
    """Sim time at the end [s]."""
    duration_s: float
    travel_m: float
    """Distance the TCP target travelled [m]."""
    contact_axes: tuple[str, ...] = ()
    """Axes (of R, or of the motion's ``axes`` frame) that met contact, in order."""
    reason: str = ""
    force_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """F_ext - bias at the end [N] (contact-detection motions)."""
    bounded_axes: tuple[str, ...] = ()
    """Axes that stopped at the motion's travel bound, not on a contact, in order."""


@dataclass(slots=True)  # made every tick: not frozen (a frozen __init__ costs 4x); do not mutate
class MotionFeedback:
    """What a motion sees each tick (controller-side, no ground truth)."""

    time_s: float
    tcp_position: NDArray[np.float64]
    tcp_rotation: NDArray[np.float64]
    external_wrench: NDArray[np.float64]
    """F_ext [N, N m], Franka sign, in R."""
    target_position: NDArray[np.float64] | None = None
    """The pose the controller holds now (the last target), if known: motions start from it, so that the
    target — and with it the impedance law's torque — never jumps when one motion follows another."""
    target_rotation: NDArray[np.float64] | None = None

    def start_pose(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(position, rotation) a motion starts from: the held target, or the measured TCP pose."""
        if self.target_position is None or self.target_rotation is None:
            return self.tcp_position.copy(), self.tcp_rotation.copy()
        return self.target_position.copy(), self.target_rotation.copy()


class Motion(ABC):
    """A motion: :meth:`start` once, then :meth:`update` every tick until :attr:`event` is set."""

    name = "motion"

    def __init__(self) -> None:
        self.event: MotionEvent | None = None
        self.stiffness_direction: NDArray[np.float64] | None = None
        """Direction the stiffness should adapt to now (None: the base stiffness)."""
        self._t0 = 0.0

    @property
    def done(self) -> bool:
        return self.event is not None

    @abstractmethod
    def start(self, feedback: MotionFeedback) -> None: ...

    @abstractmethod
    def update(self, feedback: MotionFeedback) -> CartesianTarget: ...


class PointToPointMotion(Motion):
    """From the current TCP pose to a goal pose; ends 'reached' ``settle_s`` after the time law ends."""

    name = "point_to_point"

    def __init__(self, goal_position: NDArray[np.float64], goal_rotation: NDArray[np.float64], config: PlanningConfig,
                 *, max_speed_m_per_s: float | None = None) -> None:
        super().__init__()
        self.goal_position = np.array(goal_position, dtype=float)
        self.goal_rotation = np.array(goal_rotation, dtype=float)
        self.config = config
        self.max_speed = config.max_speed_m_per_s if max_speed_m_per_s is None else max_speed_m_per_s
        self.trajectory: PointToPoint | RuckigPointToPoint | None = None

    def start(self, feedback: MotionFeedback) -> None:
        c = self.config
        self._t0 = feedback.time_s
        p0, r0 = feedback.start_pose()
        if c.profile == "ruckig":
            limits = CartesianLimits(self.max_speed, c.max_acceleration_m_per_s2, c.max_jerk_m_per_s3,
                                     c.max_angular_speed_rad_per_s, c.max_acceleration_m_per_s2, c.max_jerk_m_per_s3)
            self.trajectory = RuckigPointToPoint(p0, r0, self.goal_position, self.goal_rotation, limits)
        else:
            self.trajectory = PointToPoint.between(p0, r0, self.goal_position, self.goal_rotation,
                                                   max_speed_m_per_s=self.max_speed,
                                                   max_angular_speed_rad_per_s=c.max_angular_speed_rad_per_s)
        self._travel = float(np.linalg.norm(self.goal_position - p0))

    def update(self, feedback: MotionFeedback) -> CartesianTarget:
        assert self.trajectory is not None, "start() first"
        t = feedback.time_s - self._t0
        target = self.trajectory.sample(t)
        if self.event is None and t >= self.trajectory.duration_s + self.config.settle_s - 1e-9:
            self.event = MotionEvent(self.name, MotionOutcome.REACHED, feedback.time_s, t, self._travel)
        return target


@dataclass
class _Axis:
    index: int
    sign: float
    threshold_n: float
    stopped: bool = False


class ContactDetectionMotion(Motion):
    """Move along ``direction`` until contact (paper 3.4); see the module docstring.

    The target accelerates to ``speed_m_per_s`` at ``acceleration_m_per_s2`` and, on an axis that met
    contact (or on every axis when the motion fails), decelerates to rest at ``stop_deceleration_m_per_s2``
    (``planning.contact_stop_deceleration_m_per_s2``: 0.03 m/s stops in 20 ms and 0.3 mm at 1.5 m/s^2),
    so the damping's feed-forward never jumps. The event is emitted when the target is at rest.
    ``adapt_stiffness``: ask for the stiffness ellipsoid along the (remaining) motion direction.
    ``raise_threshold``: when an axis stops, project ``threshold_n`` on the remaining direction again (the
    paper's iteration 6; False keeps each axis at its first projection, about 7 N on a diagonal).
    """

    name = "contact_detection"

    def __init__(self, direction: NDArray[np.float64], *, threshold_n: float, speed_m_per_s: float,
                 max_travel_m: float, max_duration_s: float, acceleration_m_per_s2: float = 0.5,
                 stop_deceleration_m_per_s2: float = 1.5, per_axis: bool = True, adapt_stiffness: bool = False,
                 raise_threshold: bool = True, axes: NDArray[np.float64] | None = None,
                 name: str | None = None, approach_m: float = 0.0, approach_speed_m_per_s: float | None = None,
                 approach_acceleration_m_per_s2: float | None = None,
                 bound_point: NDArray[np.float64] | None = None, bound_overrun_m: float = 0.0) -> None:
        super().__init__()
        u = np.asarray(direction, dtype=float)
        norm = float(np.linalg.norm(u))
        if not math.isfinite(norm) or norm < 1e-9:
            raise ValueError(f"direction must be a finite non-zero vector, got {direction}")
        axes = np.eye(3) if axes is None else np.asarray(axes, dtype=float)
        if axes.shape != (3, 3) or not np.all(np.isfinite(axes)) or not np.allclose(axes.T @ axes, np.eye(3),
                                                                                    atol=1e-6):
            raise ValueError("axes must be a 3 x 3 rotation matrix (its columns the axes in R)")
        for label, value in (("threshold_n", threshold_n), ("speed_m_per_s", speed_m_per_s),
                             ("max_travel_m", max_travel_m), ("max_duration_s", max_duration_s),
                             ("acceleration_m_per_s2", acceleration_m_per_s2),
                             ("stop_deceleration_m_per_s2", stop_deceleration_m_per_s2)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{label} must be > 0, got {value}")
        approach_speed = speed_m_per_s if approach_speed_m_per_s is None else approach_speed_m_per_s
        approach_acceleration = (acceleration_m_per_s2 if approach_acceleration_m_per_s2 is None
                                 else approach_acceleration_m_per_s2)
        if not (math.isfinite(approach_m) and approach_m >= 0):
            raise ValueError(f"approach_m must be >= 0, got {approach_m}")
        if not (math.isfinite(approach_speed) and approach_speed >= speed_m_per_s):
            raise ValueError(f"approach_speed_m_per_s must be >= speed_m_per_s, got {approach_speed}")
        if not (math.isfinite(approach_acceleration) and approach_acceleration > 0):
            raise ValueError(f"approach_acceleration_m_per_s2 must be > 0, got {approach_acceleration}")
        if bound_point is not None:
            bound_point = np.asarray(bound_point, dtype=float)
            if bound_point.shape != (3,) or not np.all(np.isfinite(bound_point)):
                raise ValueError(f"bound_point must be a finite 3-vector, got {bound_point}")
        if not (math.isfinite(bound_overrun_m) and bound_overrun_m >= 0):
            raise ValueError(f"bound_overrun_m must be >= 0, got {bound_overrun_m}")
        self.bound_point = bound_point
        """The travel bound (in R): an axis stops once the TCP is ``bound_overrun_m`` past it (None: none)."""
        self.bound_overrun_m = bound_overrun_m
        self.direction = u / norm
        self.axes = axes
        """Columns: the per-axis test directions in R."""
        self._axes_rows = tuple(tuple(row) for row in axes.tolist())
        self._direction_axes = axes.T @ self.direction
        self.threshold_n = threshold_n
        self.speed = speed_m_per_s
        self.acceleration = acceleration_m_per_s2
        self.stop_deceleration = stop_deceleration_m_per_s2
        self.max_travel_m = max_travel_m
        self.max_duration_s = max_duration_s
        self.approach_m = approach_m
        """The guarded approach: this much of the travel at ``approach_speed`` [m] (0: none)."""
        self.approach_speed = approach_speed
        self.approach_acceleration = approach_acceleration
        # Brake where the rest of the approach is just the way down from the speed reached to the contact
        # speed, as gently as the approach accelerated: the planned brake at the contact stop's 1.5 m/s^2
        # stepped the law's torque at joint 2 by 1.01 x Franka's rate limit in a tick.
        self._brake_rate = max(approach_acceleration, acceleration_m_per_s2)
        self._approaching = approach_m > 0.0 and approach_speed > speed_m_per_s
        self.adapt_stiffness = adapt_stiffness
        self.raise_threshold = raise_threshold
        if name is not None:
            self.name = name
        self.keep_line = False
        """Started again after a collision reflex, first go back onto the line the motion began on (a
        descent in free air onto a target below: a push must not make it miss)."""
        self.stiff_vertical = False
        """With ``adapt_stiffness``, the ellipsoid stays stiff along z (a slide on a layer above the floor:
        :attr:`cobot_fill.control.stiffness.StiffnessController.stiff_vertical`)."""
        self.keep_height = False
        """Started again after a collision reflex, first go back down to the height the motion began at (a
        slide of a held item on the box's floor: pushed up, it would slide on with the item's bottom over
        its neighbour's rim, tilting it)."""
        self.line_start: NDArray[np.float64] | None = None
        """Where the motion first started [m] (its line: through here along :attr:`direction`)."""
        d = self._direction_axes
        active = [i for i in range(3) if abs(d[i]) > 1e-3]
        if per_axis and len(active) > 1:
            self._axes = [_Axis(i, math.copysign(1.0, d[i]), threshold_n * abs(d[i])) for i in active]
        else:
            self._axes = []  # one test along u
        self._active_indices = active
        self._expected = (np.column_stack([axes[:, axis.index] * axis.sign for axis in self._axes]) if self._axes
                          else self.direction[:, None])
        self._moving_axes: tuple[int, ...] | None = None
        self._remaining: NDArray[np.float64] | None = self.direction
        self.contact_axes: list[str] = []
        self.bounded_axes: list[str] = []
        self.bias_n = np.zeros(3)
        self._velocity = [0.0, 0.0, 0.0]
        """The target's velocity in the axes frame (floats: cheaper than an array for the per-axis ramp)."""
        self._desired_key: object = False
        self._desired = [0.0, 0.0, 0.0]
        self._target_position = np.zeros(3)
        self._rotation = np.eye(3)
        self._travel = 0.0
        self._last_time = 0.0
        self._outcome: MotionOutcome | None = None
        self._reason = ""
        self.force_over_bias = np.zeros(3)
        self.contact_time_s: float | None = None
        """Sim time when the last axis met contact (before the target came to rest)."""

    def _brake_now(self, velocity: list[float]) -> bool:
        """Whether the rest of the approach is the way down from the present speed to the contact speed."""
        braking = max(sum(v * v for v in velocity) - self.speed * self.speed, 0.0) / (2.0 * self._brake_rate)
        return self.approach_m - self._travel <= braking + 1e-9

    @property
    def _stopped_along_u(self) -> bool:
        """With one test along u alone: whether it has stopped (on a contact or at the bound)."""
        return bool(self.contact_axes or self.bounded_axes)

    def _remaining_direction(self) -> NDArray[np.float64] | None:
        """The unit direction along the axes still moving (None once all met contact); the same object
        until an axis stops, so that callers can compare it by identity."""
        if not self._axes:
            return None if self._stopped_along_u else self.direction
        moving = tuple(axis.index for axis in self._axes if not axis.stopped)
        if moving != self._moving_axes:
            self._moving_axes = moving
            remaining = np.zeros(3)
            remaining[list(moving)] = self._direction_axes[list(moving)]
            norm = float(np.linalg.norm(remaining))
            self._remaining = self.axes @ (remaining / norm) if norm > 0 else None
        return self._remaining

    def _project_threshold(self) -> None:
        """The threshold projected on the direction of the axes still moving (iteration 6)."""
        moving = [axis for axis in self._axes if not axis.stopped]
        norm = math.sqrt(sum(self._direction_axes[axis.index] ** 2 for axis in moving))
        for axis in moving:
            axis.threshold_n = self.threshold_n * abs(float(self._direction_axes[axis.index])) / norm

    @property
    def axis_thresholds_n(self) -> dict[str, float]:
        """The threshold over the bias of each axis still tested now [N] (axis name -> threshold); the
        whole threshold along u under the name of every active axis when the test is along u alone."""
        if self._axes:
            return {AXIS_NAMES[axis.index]: axis.threshold_n for axis in self._axes if not axis.stopped}
        return {} if self._stopped_along_u else {AXIS_NAMES[i]: self.threshold_n for i in self._active_indices}

    def threshold_lines_in_robot(self) -> NDArray[np.float64]:
        """Where F_ext (Franka sign, in R) meets the contact test on each axis of R [N]: bias + sign x
        threshold on an axis of R that this motion tests (its axes frame aligned with R's within 1 deg),
        NaN on the others — for plots of F_ext with the thresholds drawn (the paper's Fig. 9)."""
        lines = np.full(3, np.nan)
        if self.event is not None:
            return lines
        if self._axes:
            tested = [(axis.index, axis.sign, axis.threshold_n) for axis in self._axes if not axis.stopped]
        elif not self._stopped_along_u and len(self._active_indices) == 1:
            index = self._active_indices[0]
            tested = [(index, math.copysign(1.0, self._direction_axes[index]), self.threshold_n)]
        else:
            tested = []
        for index, sign, threshold in tested:
            column = self.axes[:, index]
            along = int(np.argmax(np.abs(column)))
            if abs(column[along]) >= math.cos(math.radians(1.0)):
                lines[along] = self.bias_n[along] + math.copysign(1.0, column[along]) * sign * threshold
        return lines

    def expected_force_directions(self) -> NDArray[np.float64]:
        """The directions (3 x k, unit columns in R) this motion may push along: each active axis with its
        sign (those that met contact keep pressing), or u itself when the test is along u alone — the
        collision reflex expects a force there (``ControlLoop.reflex_level``); the same array every call."""
        return self._expected

    def start(self, feedback: MotionFeedback) -> None:
        """Start — or start again after a reflex — from rest at the held pose."""
        self._t0 = self._last_time = feedback.time_s
        self._velocity = [0.0, 0.0, 0.0]
        self.bias_n = feedback.external_wrench[:3].copy()
        self._target_position, self._rotation = feedback.start_pose()
        if self.line_start is None:
            self.line_start = self._target_position.copy()
        self.stiffness_direction = self._remaining_direction() if self.adapt_stiffness else None

    def back_on_line(self, position: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(the point of the motion's line nearest ``position``, the rotation it holds)."""
        start = self.line_start if self.line_start is not None else np.asarray(position, dtype=float)
        return start + float((position - start) @ self.direction) * self.direction, self._rotation

    def height_above_start(self, position: NDArray[np.float64]) -> float:
        """How far ``position`` stands above the height the motion began at [m]."""
        return 0.0 if self.line_start is None else float(position[2] - self.line_start[2])

    def _stop_where(self, vector: NDArray[np.float64], names: list[str], level: float | None = None) -> None:
        """Stop each moving axis along which ``vector`` (in R) reaches ``level`` (None: the axis's contact
        threshold; along u when the motion has no per-axis test), its name appended to ``names``."""
        if self._axes:
            along = self.axes.T @ vector
            stopped = False
            for axis in self._axes:
                if not axis.stopped and along[axis.index] * axis.sign >= (
                        axis.threshold_n if level is None else level):
                    axis.stopped = stopped = True
                    names.append(AXIS_NAMES[axis.index])
            if stopped and self.raise_threshold:
                self._project_threshold()
        elif not self._stopped_along_u and float(vector @ self.direction) >= (
                self.threshold_n if level is None else level):
            names.extend(AXIS_NAMES[i] for i in self._active_indices)

    def update(self, feedback: MotionFeedback) -> CartesianTarget:
        dt = feedback.time_s - self._last_time
        self._last_time = feedback.time_s
        if self.event is not None:
            return CartesianTarget(self._target_position.copy(), self._rotation)
        force = feedback.external_wrench[:3] - self.bias_n
        self.force_over_bias = force
        self._stop_where(force, self.contact_axes)  # contact: the force over the bias at the threshold
        if self.bound_point is not None and self._outcome is None:  # the travel bound
            self._stop_where(feedback.tcp_position - self.bound_point, self.bounded_axes, self.bound_overrun_m)
        if self._outcome is None and self._remaining_direction() is None:
            self._outcome = MotionOutcome.CONTACT if self.contact_axes else MotionOutcome.BOUNDED
            self.contact_time_s = feedback.time_s
        elapsed = feedback.time_s - self._t0
        if self._outcome is None and self._travel >= self.max_travel_m:
            self._outcome = MotionOutcome.FAILED
            self._reason = f"no contact within {self.max_travel_m:.3f} m of travel"
        elif self._outcome is None and elapsed >= self.max_duration_s:
            self._outcome = MotionOutcome.FAILED
            self._reason = f"no contact within {self.max_duration_s:.1f} s"
        remaining = None if self._outcome is not None else self._remaining_direction()
        if self.adapt_stiffness and remaining is not None:
            self.stiffness_direction = remaining
        velocity = self._velocity
        if self._approaching and (self.contact_axes or self._brake_now(velocity)):
            self._approaching = False
            self._desired_key = False  # the speed changed: new per-axis speeds
        if remaining is not self._desired_key:  # the remaining direction changed: new per-axis speeds
            self._desired_key = remaining
            speed = self.approach_speed if self._approaching else self.speed
            axes_speed = np.zeros(3) if remaining is None else speed * (self.axes.T @ remaining)
            self._desired = [float(v) if abs(v) > 1e-12 else 0.0 for v in axes_speed]
        if velocity != self._desired:
            # Per-axis rate limit: accelerate gently, stop quickly.
            acceleration = self.approach_acceleration if self._approaching else self.acceleration
            # Stopping on a contact (or a failure) is quick; the brake at the approach's end is planned.
            stop = self.stop_deceleration if self.contact_axes or self._outcome is not None else self._brake_rate
            for i, desired in enumerate(self._desired):
                current = velocity[i]
                rate = (stop if abs(desired) < abs(current) else acceleration) * dt
                velocity[i] = current + min(max(desired - current, -rate), rate)
        # The target's velocity in R and its step, in scalars (this runs every tick).
        (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = self._axes_rows
        v0, v1, v2 = velocity
        vx, vy, vz = a00 * v0 + a01 * v1 + a02 * v2, a10 * v0 + a11 * v1 + a12 * v2, a20 * v0 + a21 * v1 + a22 * v2
        dx, dy, dz = vx * dt, vy * dt, vz * dt
        x, y, z = self._target_position.tolist()
        self._target_position = np.array((x + dx, y + dy, z + dz))
        self._travel += math.sqrt(dx * dx + dy * dy + dz * dz)
        if self._outcome is not None and not any(velocity):
            self.event = MotionEvent(self.name, self._outcome, feedback.time_s, elapsed, self._travel,
                                     tuple(self.contact_axes), self._reason,
                                     tuple(float(v) for v in self.force_over_bias), tuple(self.bounded_axes))
        return CartesianTarget(self._target_position.copy(), self._rotation, np.array((vx, vy, vz, 0.0, 0.0, 0.0)))


def contact_motion_from_config(direction: NDArray[np.float64], config: PlanningConfig, *, threshold_n: float,
                               adapt_stiffness: bool = False, name: str | None = None,
                               max_travel_m: float | None = None,
                               axes: NDArray[np.float64] | None = None,
                               speed_m_per_s: float | None = None,
                               keep_line: bool = False, keep_height: bool = False,
                               stiff_vertical: bool = False, approach_m: float = 0.0,
                               approach_speed_m_per_s: float | None = None,
                               bound_point: NDArray[np.float64] | None = None,
                               bound_overrun_m: float = 0.0) -> ContactDetectionMotion:
    """A contact-detection motion with the configured speed (or ``speed_m_per_s``), bounds and per-axis
    behaviour (``keep_line``, ``keep_height``, ``stiff_vertical``: :attr:`ContactDetectionMotion.keep_line`,
    ``keep_height``, ``stiff_vertical``);
    ``approach_m`` > 0: a guarded approach over that much of the travel at ``approach_speed_m_per_s``
    (the configured one when None), accelerating at ``max_acceleration_m_per_s2``; ``bound_point``,
    ``bound_overrun_m``: the travel bound (:class:`ContactDetectionMotion`)."""
    approach_speed = config.approach_speed_m_per_s if approach_speed_m_per_s is None else approach_speed_m_per_s
    speed = config.contact_speed_m_per_s if speed_m_per_s is None else speed_m_per_s
    motion = ContactDetectionMotion(direction, threshold_n=threshold_n, speed_m_per_s=speed,
                                  acceleration_m_per_s2=config.contact_acceleration_m_per_s2,
                                  stop_deceleration_m_per_s2=config.contact_stop_deceleration_m_per_s2,
                                  max_travel_m=config.contact_max_travel_m if max_travel_m is None else max_travel_m,
                                  max_duration_s=config.contact_max_duration_s, per_axis=config.per_axis_stop,
                                  raise_threshold=config.raise_threshold_on_axis_stop,
                                  adapt_stiffness=adapt_stiffness, axes=axes, name=name,
                                  approach_m=approach_m,
                                  approach_speed_m_per_s=max(approach_speed, speed),
                                  approach_acceleration_m_per_s2=config.max_acceleration_m_per_s2,
                                  bound_point=bound_point, bound_overrun_m=bound_overrun_m)
    motion.keep_line, motion.keep_height, motion.stiff_vertical = keep_line, keep_height, stiff_vertical
    return motion


__all__ = [
    "ContactDetectionMotion",
    "Motion",
    "MotionEvent",
    "MotionFeedback",
    "MotionOutcome",
    "PointToPointMotion",
    "contact_motion_from_config",
    "AXIS_NAMES",
]

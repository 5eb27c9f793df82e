"""The contact-detection motion (paper 3.4; ``docs/motions.md``): move from the current pose along a unit
vector u until the force along the motion exceeds a threshold added to the bias sampled when the motion
starts.

With several axes (a diagonal slide), the threshold is projected on each axis (10 N -> about 7 N each)
and each axis stops on its own contact while the others go on, the stiffness adapting to the remaining
direction and the threshold projected on it again (the paper's iteration 6: once one axis is left, its
threshold rises to the full 10 N). The axes are R's by default; ``axes`` gives another frame (the box's,
so that each axis stops at its own wall in a box at any yaw). Travel and duration are bounded: no contact
within them is a failure. A guarded approach (:attr:`ContactSettings.approach_m`): the first part of the
travel at a higher speed, braking to the contact speed where it ends — a few cm above the surface
perception expects — the contact test on all the way. A travel bound (``bound_point``,
:attr:`ContactSettings.bound_overrun_m`): an axis also stops once the measured TCP has passed that point
by the overrun along it (the slide goes no further than where perception expects its contact: a
neighbour lighter than the threshold would be pushed along instead of stopping it).

:class:`ContactSettings` holds how the motion moves, tests and stops; the motion itself adds its
geometry (u, the axes frame, the travel bound's point) and its name. :func:`contact_motion_from_config`
makes one from the planning config.

Sign: the wrench is Franka's ``O_F_ext_hat_K``, the force the robot applies to the environment, so a
contact while moving along u reads (F - F_bias) . u > 0 (per axis: (F_i - F_bias,i) sign(u_i)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cobot_fill.config.models import PlanningConfig
from cobot_fill.control.impedance import CartesianTarget
from cobot_fill.planning.motions import AXIS_NAMES, Motion, MotionEvent, MotionFeedback, MotionOutcome


@dataclass(frozen=True)
class ContactSettings:
    """How a :class:`ContactDetectionMotion` moves, tests and stops (all but its geometry); checked when
    made (a ``ValueError`` names the first field out of range).

    The target accelerates to ``speed_m_per_s`` at ``acceleration_m_per_s2`` and, on an axis that met
    contact (or on every axis when the motion fails), decelerates to rest at ``stop_deceleration_m_per_s2``
    (``planning.contact_stop_deceleration_m_per_s2``: 0.03 m/s stops in 20 ms and 0.3 mm at 1.5 m/s^2),
    so the damping's feed-forward never jumps.
    """

    threshold_n: float
    """The contact threshold over the bias [N], along u (projected on the axes of a per-axis test)."""
    speed_m_per_s: float
    """The contact speed [m/s]."""
    max_travel_m: float
    """No contact within this travel of the target [m] is a failure."""
    max_duration_s: float
    """No contact within this time [s] is a failure."""
    acceleration_m_per_s2: float = 0.5
    """Per-axis rate at which the target's speed rises [m/s^2]."""
    stop_deceleration_m_per_s2: float = 1.5
    """Per-axis rate at which it falls to rest on a contact or a failure [m/s^2]."""
    per_axis: bool = True
    """With u along several axes, stop each axis on its own contact (False: one test along u)."""
    adapt_stiffness: bool = False
    """Ask for the stiffness ellipsoid along the (remaining) motion direction."""
    raise_threshold: bool = True
    """When an axis stops, project ``threshold_n`` on the remaining direction again (the paper's iteration
    6; False keeps each axis at its first projection, about 7 N on a diagonal)."""
    approach_m: float = 0.0
    """The guarded approach: this much of the travel at :attr:`approach_speed` [m] (0: none)."""
    approach_speed_m_per_s: float | None = None
    """The guarded approach's speed [m/s], at least ``speed_m_per_s`` (None: ``speed_m_per_s``)."""
    approach_acceleration_m_per_s2: float | None = None
    """The guarded approach's acceleration [m/s^2] (None: ``acceleration_m_per_s2``)."""
    bound_overrun_m: float = 0.0
    """How far past the motion's ``bound_point`` an axis stops [m]."""
    keep_line: bool = False
    """Started again after a collision reflex, first go back onto the line the motion began on (a descent
    in free air onto a target below: a push must not make it miss)."""
    keep_height: bool = False
    """Started again after a collision reflex, first go back down to the height the motion began at (a
    slide of a held item on the box's floor: pushed up, it would slide on with the item's bottom over its
    neighbour's rim, tilting it)."""
    stiff_vertical: bool = False
    """With ``adapt_stiffness``, the ellipsoid stays stiff along z (a slide on a layer above the floor:
    :attr:`cobot_fill.control.stiffness.StiffnessAdapter.stiff_vertical`)."""

    def __post_init__(self) -> None:
        for label in ("threshold_n", "speed_m_per_s", "max_travel_m", "max_duration_s", "acceleration_m_per_s2",
                      "stop_deceleration_m_per_s2"):
            value = getattr(self, label)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{label} must be > 0, got {value}")
        if not (math.isfinite(self.approach_m) and self.approach_m >= 0):
            raise ValueError(f"approach_m must be >= 0, got {self.approach_m}")
        if not (math.isfinite(self.approach_speed) and self.approach_speed >= self.speed_m_per_s):
            raise ValueError(f"approach_speed_m_per_s must be >= speed_m_per_s, got {self.approach_speed}")
        if not (math.isfinite(self.approach_acceleration) and self.approach_acceleration > 0):
            raise ValueError(f"approach_acceleration_m_per_s2 must be > 0, got {self.approach_acceleration}")
        if not (math.isfinite(self.bound_overrun_m) and self.bound_overrun_m >= 0):
            raise ValueError(f"bound_overrun_m must be >= 0, got {self.bound_overrun_m}")

    @property
    def approach_speed(self) -> float:
        """The guarded approach's speed [m/s] (``speed_m_per_s`` unless given)."""
        return self.speed_m_per_s if self.approach_speed_m_per_s is None else self.approach_speed_m_per_s

    @property
    def approach_acceleration(self) -> float:
        """The guarded approach's acceleration [m/s^2] (``acceleration_m_per_s2`` unless given)."""
        return (self.acceleration_m_per_s2 if self.approach_acceleration_m_per_s2 is None
                else self.approach_acceleration_m_per_s2)


def _unit_direction(direction: NDArray[np.float64]) -> NDArray[np.float64]:
    """u / |u| for a finite non-zero 3-vector u (in R)."""
    u = np.asarray(direction, dtype=float)
    norm = float(np.linalg.norm(u))
    if not math.isfinite(norm) or norm < 1e-9:
        raise ValueError(f"direction must be a finite non-zero vector, got {direction}")
    return u / norm


def _axes_frame(axes: NDArray[np.float64] | None) -> NDArray[np.float64]:
    """The per-axis test frame: a 3 x 3 rotation whose columns are the axes in R (None: R's own)."""
    axes = np.eye(3) if axes is None else np.asarray(axes, dtype=float)
    if axes.shape != (3, 3) or not np.all(np.isfinite(axes)) or not np.allclose(axes.T @ axes, np.eye(3),
                                                                                atol=1e-6):
        raise ValueError("axes must be a 3 x 3 rotation matrix (its columns the axes in R)")
    return axes


def _bound(bound_point: NDArray[np.float64] | None) -> NDArray[np.float64] | None:
    """The travel bound's point in R [m], checked finite (None: no bound)."""
    if bound_point is None:
        return None
    bound_point = np.asarray(bound_point, dtype=float)
    if bound_point.shape != (3,) or not np.all(np.isfinite(bound_point)):
        raise ValueError(f"bound_point must be a finite 3-vector, got {bound_point}")
    return bound_point


@dataclass
class _Axis:
    index: int
    sign: float
    threshold_n: float
    stopped: bool = False


class ContactDetectionMotion(Motion):
    """Move along ``direction`` (in R) until contact (paper 3.4), as ``settings`` say; see the module
    docstring. ``axes``: the per-axis test frame (a rotation, its columns in R; None: R's axes);
    ``bound_point``: the travel bound in R [m] (None: none); ``name``: the motion's name in its event.

    The event is emitted when the target is at rest.
    """

    name = "contact_detection"

    def __init__(self, direction: NDArray[np.float64], settings: ContactSettings, *,
                 axes: NDArray[np.float64] | None = None, bound_point: NDArray[np.float64] | None = None,
                 name: str | None = None) -> None:
        super().__init__()
        self.settings = settings
        self.direction = _unit_direction(direction)
        self.axes = _axes_frame(axes)
        """Columns: the per-axis test directions in R."""
        self.bound_point = _bound(bound_point)
        """The travel bound (in R): an axis stops once the TCP is ``bound_overrun_m`` past it (None: none)."""
        if name is not None:
            self.name = name
        self._axes_rows = tuple(tuple(row) for row in self.axes.tolist())
        self._direction_axes = self.axes.T @ self.direction
        # Brake where the rest of the approach is just the way down from the speed reached to the contact
        # speed, as gently as the approach accelerated: the planned brake at the contact stop's 1.5 m/s^2
        # stepped the law's torque at joint 2 by 1.01 x Franka's rate limit in a tick.
        self._brake_rate = max(settings.approach_acceleration, settings.acceleration_m_per_s2)
        self._approaching = settings.approach_m > 0.0 and settings.approach_speed > settings.speed_m_per_s
        self.line_start: NDArray[np.float64] | None = None
        """Where the motion first started [m] (its line: through here along :attr:`direction`)."""
        self._init_axes()
        self._init_progress()

    def _init_axes(self) -> None:
        """The per-axis tests (none: one test along u) and the directions the motion may push along."""
        d, axes, threshold_n = self._direction_axes, self.axes, self.settings.threshold_n
        active = [i for i in range(3) if abs(d[i]) > 1e-3]
        if self.settings.per_axis and len(active) > 1:
            self._axes = [_Axis(i, math.copysign(1.0, d[i]), threshold_n * abs(d[i])) for i in active]
        else:
            self._axes = []  # one test along u
        self._active_indices = active
        self._expected = (np.column_stack([axes[:, axis.index] * axis.sign for axis in self._axes]) if self._axes
                          else self.direction[:, None])
        self._moving_axes: tuple[int, ...] | None = None
        self._remaining: NDArray[np.float64] | None = self.direction

    def _init_progress(self) -> None:
        """What the motion has done so far: nothing yet."""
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

    @property
    def peak_speed_m_per_s(self) -> float:
        """The approach's speed, or the contact speed without one [m/s]."""
        return self.settings.approach_speed if self._approaching else self.settings.speed_m_per_s

    @property
    def threshold_n(self) -> float:
        """The contact threshold over the bias along u [N] (:attr:`ContactSettings.threshold_n`)."""
        return self.settings.threshold_n

    @property
    def keep_line(self) -> bool:
        """:attr:`ContactSettings.keep_line`."""
        return self.settings.keep_line

    @property
    def keep_height(self) -> bool:
        """:attr:`ContactSettings.keep_height`."""
        return self.settings.keep_height

    @property
    def stiff_vertical(self) -> bool:
        """:attr:`ContactSettings.stiff_vertical`."""
        return self.settings.stiff_vertical

    def _brake_now(self, velocity: list[float]) -> bool:
        """Whether the rest of the approach is the way down from the present speed to the contact speed."""
        s = self.settings
        braking = max(sum(v * v for v in velocity) - s.speed_m_per_s * s.speed_m_per_s, 0.0) / (2.0 * self._brake_rate)
        return s.approach_m - self._travel <= braking + 1e-9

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
            axis.threshold_n = self.settings.threshold_n * abs(float(self._direction_axes[axis.index])) / norm

    @property
    def axis_thresholds_n(self) -> dict[str, float]:
        """The threshold over the bias of each axis still tested now [N] (axis name -> threshold); the
        whole threshold along u under the name of every active axis when the test is along u alone."""
        if self._axes:
            return {AXIS_NAMES[axis.index]: axis.threshold_n for axis in self._axes if not axis.stopped}
        return {} if self._stopped_along_u else {AXIS_NAMES[i]: self.settings.threshold_n
                                                 for i in self._active_indices}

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
            tested = [(index, math.copysign(1.0, self._direction_axes[index]), self.settings.threshold_n)]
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

    def stop(self, reason: str) -> None:
        """End the motion as a failure for ``reason`` (the held item slipped): the target stops as on a contact."""
        if self._outcome is None:
            self._outcome, self._reason = MotionOutcome.FAILED, reason

    def start(self, feedback: MotionFeedback) -> None:
        """Start — or start again after a reflex — from rest at the held pose."""
        self._t0 = self._last_time = feedback.time_s
        self._velocity = [0.0, 0.0, 0.0]
        self.bias_n = feedback.external_wrench[:3].copy()
        self._target_position, self._rotation = feedback.start_pose()
        if self.line_start is None:
            self.line_start = self._target_position.copy()
        self.stiffness_direction = self._remaining_direction() if self.settings.adapt_stiffness else None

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
            if stopped and self.settings.raise_threshold:
                self._project_threshold()
        elif not self._stopped_along_u and float(vector @ self.direction) >= (
                self.settings.threshold_n if level is None else level):
            names.extend(AXIS_NAMES[i] for i in self._active_indices)

    def _test_stops(self, feedback: MotionFeedback, elapsed: float) -> NDArray[np.float64] | None:
        """This tick's contact test, travel bound and limits; the direction the target goes on along (None
        once the motion has its outcome)."""
        s = self.settings
        force = feedback.external_wrench[:3] - self.bias_n
        self.force_over_bias = force
        self._stop_where(force, self.contact_axes)  # contact: the force over the bias at the threshold
        if self.bound_point is not None and self._outcome is None:  # the travel bound
            self._stop_where(feedback.tcp_position - self.bound_point, self.bounded_axes, s.bound_overrun_m)
        if self._outcome is None and self._remaining_direction() is None:
            self._outcome = MotionOutcome.CONTACT if self.contact_axes else MotionOutcome.BOUNDED
            self.contact_time_s = feedback.time_s
        if self._outcome is None and self._travel >= s.max_travel_m:
            self._outcome = MotionOutcome.FAILED
            self._reason = f"no contact within {s.max_travel_m:.3f} m of travel"
        elif self._outcome is None and elapsed >= s.max_duration_s:
            self._outcome = MotionOutcome.FAILED
            self._reason = f"no contact within {s.max_duration_s:.1f} s"
        return None if self._outcome is not None else self._remaining_direction()

    def _ramp_velocity(self, remaining: NDArray[np.float64] | None, dt: float) -> list[float]:
        """The target's velocity in the axes frame after this tick's per-axis rate limit (in place)."""
        s = self.settings
        velocity = self._velocity
        if self._approaching and (self.contact_axes or self._brake_now(velocity)):
            self._approaching = False
            self._desired_key = False  # the speed changed: new per-axis speeds
        if remaining is not self._desired_key:  # the remaining direction changed: new per-axis speeds
            self._desired_key = remaining
            speed = s.approach_speed if self._approaching else s.speed_m_per_s
            axes_speed = np.zeros(3) if remaining is None else speed * (self.axes.T @ remaining)
            self._desired = [float(v) if abs(v) > 1e-12 else 0.0 for v in axes_speed]
        if velocity != self._desired:
            # Per-axis rate limit: accelerate gently, stop quickly.
            acceleration = s.approach_acceleration if self._approaching else s.acceleration_m_per_s2
            # Stopping on a contact (or a failure) is quick; the brake at the approach's end is planned.
            stop = (s.stop_deceleration_m_per_s2 if self.contact_axes or self._outcome is not None
                    else self._brake_rate)
            for i, desired in enumerate(self._desired):
                current = velocity[i]
                rate = (stop if abs(desired) < abs(current) else acceleration) * dt
                velocity[i] = current + min(max(desired - current, -rate), rate)
        return velocity

    def update(self, feedback: MotionFeedback) -> CartesianTarget:
        dt = feedback.time_s - self._last_time
        self._last_time = feedback.time_s
        if self.event is not None:
            return CartesianTarget(self._target_position.copy(), self._rotation)
        elapsed = feedback.time_s - self._t0
        remaining = self._test_stops(feedback, elapsed)
        if self.settings.adapt_stiffness and remaining is not None:
            self.stiffness_direction = remaining
        velocity = self._ramp_velocity(remaining, dt)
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
    """A contact-detection motion along ``direction`` (in R) with the configured speed (or
    ``speed_m_per_s`` [m/s]), bounds and per-axis behaviour (``keep_line``, ``keep_height``,
    ``stiff_vertical``: :class:`ContactSettings`); ``approach_m`` [m] > 0: a guarded approach over that
    much of the travel at ``approach_speed_m_per_s`` (the configured one when None), accelerating at
    ``approach_acceleration_m_per_s2``; ``bound_point`` (in R [m]), ``bound_overrun_m`` [m]: the travel bound
    (:class:`ContactDetectionMotion`)."""
    approach_speed = config.approach_speed_m_per_s if approach_speed_m_per_s is None else approach_speed_m_per_s
    speed = config.contact_speed_m_per_s if speed_m_per_s is None else speed_m_per_s
    settings = ContactSettings(
        threshold_n=threshold_n, speed_m_per_s=speed,
        max_travel_m=config.contact_max_travel_m if max_travel_m is None else max_travel_m,
        max_duration_s=config.contact_max_duration_s, acceleration_m_per_s2=config.contact_acceleration_m_per_s2,
        stop_deceleration_m_per_s2=config.contact_stop_deceleration_m_per_s2, per_axis=config.per_axis_stop,
        adapt_stiffness=adapt_stiffness, raise_threshold=config.raise_threshold_on_axis_stop,
        approach_m=approach_m, approach_speed_m_per_s=max(approach_speed, speed),
        approach_acceleration_m_per_s2=config.approach_acceleration_m_per_s2, bound_overrun_m=bound_overrun_m,
        keep_line=keep_line, keep_height=keep_height, stiff_vertical=stiff_vertical)
    return ContactDetectionMotion(direction, settings, axes=axes, bound_point=bound_point, name=name)


__all__ = ["ContactDetectionMotion", "ContactSettings", "contact_motion_from_config"]

"""Motions as the FSM sees them (paper 3.4; ``docs/motions.md``): each runs tick by tick on what the
controller knows (TCP pose from the measured joints, the observer's external wrench, sim time) and ends
with one :class:`MotionEvent`, the acknowledgement the FSM consumes.

- :class:`Motion`: what every motion is (:meth:`Motion.start` once, then :meth:`Motion.update` every tick
  on a :class:`MotionFeedback`, until its event is set).
- :class:`PointToPointMotion`: quintic (paper) or Ruckig time law between the current and a goal pose.
- :class:`cobot_fill.planning.contact_detection.ContactDetectionMotion`: move from the current pose along
  a unit vector u until contact (its own module).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from cobot_fill.config.models import PlanningConfig
from cobot_fill.control.impedance import CartesianTarget
from cobot_fill.planning.joint_path import ArmKinematics, JointLimits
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
    kinematics: ArmKinematics | None = None
    """The arm's kinematics at its measured joints (``kinematics.dynamics.arm_q``), for motions that time
    themselves by the joints' limits (None: not known)."""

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

    @property
    def peak_speed_m_per_s(self) -> float:
        """The TCP's peak speed the motion asks for at its own pace [m/s] (speed and separation monitoring
        scales its clock to keep under what the separation allows)."""
        return 0.0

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
        self.free = self.max_speed > config.box_approach_speed_m_per_s
        """Whether the motion moves in free space, its target's acceleration fed forward: one no faster than
        the guarded approach into the box starts or ends at a contact (the relax after a slide, the lift of
        the open pads, the way back after a reflex), where the arm cannot follow a feed-forward."""

    def start(self, feedback: MotionFeedback) -> None:
        c = self.config
        self._t0 = feedback.time_s
        p0, r0 = feedback.start_pose()
        if c.profile == "ruckig":
            limits = CartesianLimits(self.max_speed, c.max_acceleration_m_per_s2, c.max_jerk_m_per_s3,
                                     c.max_angular_speed_rad_per_s, c.max_acceleration_m_per_s2, c.max_jerk_m_per_s3)
            kinematics, joint_path = feedback.kinematics, None
            if kinematics is not None:
                joint_path = kinematics.joint_path(kinematics.dynamics.arm_q, p0, r0, self.goal_position,
                                                   self.goal_rotation)
            self.trajectory = RuckigPointToPoint(p0, r0, self.goal_position, self.goal_rotation, limits,
                                                 joint_path=joint_path,
                                                 joint_limits=JointLimits.franka(c.joint_limit_fraction))
        else:
            self.trajectory = PointToPoint.between(p0, r0, self.goal_position, self.goal_rotation,
                                                   max_speed_m_per_s=self.max_speed,
                                                   max_angular_speed_rad_per_s=c.max_angular_speed_rad_per_s)
        self._travel = float(np.linalg.norm(self.goal_position - p0))

    @property
    def peak_speed_m_per_s(self) -> float:
        """The TCP's peak linear speed along the motion's time law [m/s] (0 before it started)."""
        return 0.0 if self.trajectory is None else self.trajectory.peak_speed_m_per_s

    def update(self, feedback: MotionFeedback) -> CartesianTarget:
        assert self.trajectory is not None, "start() first"
        t = feedback.time_s - self._t0
        target = self.trajectory.sample(t)
        if not self.free:
            target.acceleration = None
        if self.event is None and t >= self.trajectory.duration_s + self.config.settle_s - 1e-9:
            self.event = MotionEvent(self.name, MotionOutcome.REACHED, feedback.time_s, t, self._travel)
        return target


__all__ = [
    "AXIS_NAMES",
    "Motion",
    "MotionEvent",
    "MotionFeedback",
    "MotionOutcome",
    "PointToPointMotion",
]

"""Jerk-limited point-to-point motion with Ruckig (a selectable alternative to the quintic).

The TCP moves on the straight line from p0 to p1 and turns along the slerp from R0 to R1, as the quintic
does, both with one progress s in [0, 1]: p = p0 + s (p1 - p0), R = exp(s log(R1 R0^T)) R0. Ruckig times s
rest to rest, time-optimally within the bounds of its rate, acceleration and jerk that the Cartesian
limits give (the path length's speed, acceleration, jerk; the turned angle's) and, given the joints along
the path (:mod:`cobot_fill.planning.joint_path`), the joints' velocity, acceleration and jerk limits. So
the TCP's Cartesian speed, acceleration and jerk are bounded by the limits themselves, and so is every
joint.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import ruckig
from numpy.typing import NDArray

from cobot_fill.control.impedance import CartesianTarget
from cobot_fill.planning.joint_path import JointLimits, progress_limits


@dataclass(frozen=True)
class CartesianLimits:
    """Limits of the TCP's linear [m/s, m/s^2, m/s^3] and angular [rad/s, rad/s^2, rad/s^3] motion."""

    speed: float
    acceleration: float
    jerk: float
    angular_speed: float
    angular_acceleration: float
    angular_jerk: float


def _bound(limit: float, extent: float) -> float:
    """The progress's bound from a limit on a coordinate that covers ``extent`` over the path (inf: none)."""
    return limit / extent if extent > 1e-12 else np.inf


class RuckigPointToPoint:
    """Rest-to-rest, jerk-limited motion between two poses; ``sample(t)`` like :class:`PointToPoint`.
    ``joint_path``: the joints (samples x 7) at equally spaced progress along the path, with
    ``joint_limits`` the joints' limits the timing keeps to (None: the Cartesian limits alone)."""

    def __init__(self, start_position: NDArray[np.float64], start_rotation: NDArray[np.float64],
                 goal_position: NDArray[np.float64], goal_rotation: NDArray[np.float64], limits: CartesianLimits, *,
                 joint_path: NDArray[np.float64] | None = None, joint_limits: JointLimits | None = None):
        self.start_position = np.array(start_position, dtype=float)
        self.start_rotation = np.array(start_rotation, dtype=float)
        self.goal_position = np.array(goal_position, dtype=float)
        self.goal_rotation = np.array(goal_rotation, dtype=float)
        self._delta_p = self.goal_position - self.start_position
        self._delta_r = pin.log3(self.goal_rotation @ self.start_rotation.T)
        self._length = float(np.linalg.norm(self._delta_p))
        self._angle = float(np.linalg.norm(self._delta_r))
        self._path = np.concatenate([self._delta_p, self._delta_r])  # d(pose)/ds: the twist per unit of ds/dt
        bounds = [min(_bound(limits.speed, self._length), _bound(limits.angular_speed, self._angle)),
                  min(_bound(limits.acceleration, self._length), _bound(limits.angular_acceleration, self._angle)),
                  min(_bound(limits.jerk, self._length), _bound(limits.angular_jerk, self._angle))]
        if joint_path is not None and joint_limits is not None:
            bounds = [min(b, j) for b, j in zip(bounds, progress_limits(joint_path, joint_limits), strict=True)]
        self.progress_bounds = tuple(float(b) for b in bounds)
        """(rate, acceleration, jerk) bounds of the progress s [1/s, 1/s^2, 1/s^3] the timing kept to."""
        self._trajectory = ruckig.Trajectory(1)
        self.duration_s = 0.0
        if np.isfinite(bounds[0]):  # else no motion at all: the goal is the start
            otg = ruckig.Ruckig(1)
            inp = ruckig.InputParameter(1)
            inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [0.0], [0.0]
            inp.target_position, inp.target_velocity, inp.target_acceleration = [1.0], [0.0], [0.0]
            inp.max_velocity, inp.max_acceleration, inp.max_jerk = [bounds[0]], [bounds[1]], [bounds[2]]
            result = otg.calculate(inp, self._trajectory)
            if result not in (ruckig.Result.Working, ruckig.Result.Finished):
                raise ValueError(f"Ruckig could not plan the motion: {result}")
            self.duration_s = float(self._trajectory.duration)
        rates = [self.progress(t)[1] for t in np.linspace(0.0, self.duration_s, 33)]
        self.peak_speed_m_per_s = float(max(rates)) * self._length
        """The TCP's peak linear speed along the motion [m/s]."""

    def progress(self, t_s: float) -> tuple[float, float, float]:
        """(s, ds/dt, d2s/dt2) at ``t_s`` since the start (s = 1 after the end)."""
        if self.duration_s == 0.0:
            return 1.0, 0.0, 0.0
        (s,), (ds,), (dds,) = self._trajectory.at_time(min(max(t_s, 0.0), self.duration_s))
        return s, ds, dds

    def sample(self, t_s: float) -> CartesianTarget:
        """Target pose, twist and acceleration at ``t_s`` since the start (held at the goal after the end)."""
        s, ds, dds = self.progress(t_s)
        position = self.start_position + s * self._delta_p
        rotation = pin.exp3(s * self._delta_r) @ self.start_rotation
        return CartesianTarget(position, rotation, self._path * ds, self._path * dds)

    def path_state(self, t_s: float) -> tuple[list[float], list[float], list[float]]:
        """(s, ds/dt, d2s/dt2) of the two path coordinates (length [m], angle [rad]) at ``t_s``."""
        s, ds, dds = self.progress(t_s)
        extents = (self._length, self._angle)
        return [s * e for e in extents], [ds * e for e in extents], [dds * e for e in extents]

"""Jerk-limited point-to-point motion with Ruckig (a selectable alternative to the quintic).

The TCP moves on the straight line from p0 to p1 and turns along the slerp from R0 to R1, as the
quintic does; Ruckig times the path length s_lin in [0, |p1 - p0|] and the turned angle s_ang in
[0, theta] as two degrees of freedom with time synchronization, within velocity, acceleration and
jerk limits. So the TCP's Cartesian speed, acceleration and jerk are bounded by the limits themselves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import ruckig
from numpy.typing import NDArray

from cobot_fill.control.impedance import CartesianTarget


@dataclass(frozen=True)
class CartesianLimits:
    """Limits of the TCP's linear [m/s, m/s^2, m/s^3] and angular [rad/s, rad/s^2, rad/s^3] motion."""

    speed: float
    acceleration: float
    jerk: float
    angular_speed: float
    angular_acceleration: float
    angular_jerk: float


class RuckigPointToPoint:
    """Rest-to-rest, jerk-limited motion between two poses; ``sample(t)`` like :class:`PointToPoint`."""

    def __init__(self, start_position: NDArray[np.float64], start_rotation: NDArray[np.float64],
                 goal_position: NDArray[np.float64], goal_rotation: NDArray[np.float64], limits: CartesianLimits):
        self.start_position = np.array(start_position, dtype=float)
        self.start_rotation = np.array(start_rotation, dtype=float)
        self.goal_position = np.array(goal_position, dtype=float)
        self.goal_rotation = np.array(goal_rotation, dtype=float)
        delta_p = self.goal_position - self.start_position
        delta_r = pin.log3(self.goal_rotation @ self.start_rotation.T)
        self._length = float(np.linalg.norm(delta_p))
        self._angle = float(np.linalg.norm(delta_r))
        self._unit_p = delta_p / self._length if self._length > 1e-12 else np.zeros(3)
        self._unit_r = delta_r / self._angle if self._angle > 1e-12 else np.zeros(3)
        otg = ruckig.Ruckig(2)
        inp = ruckig.InputParameter(2)
        inp.current_position = [0.0, 0.0]
        inp.current_velocity = [0.0, 0.0]
        inp.current_acceleration = [0.0, 0.0]
        inp.target_position = [self._length, self._angle]
        inp.target_velocity = [0.0, 0.0]
        inp.target_acceleration = [0.0, 0.0]
        inp.max_velocity = [limits.speed, limits.angular_speed]
        inp.max_acceleration = [limits.acceleration, limits.angular_acceleration]
        inp.max_jerk = [limits.jerk, limits.angular_jerk]
        inp.synchronization = ruckig.Synchronization.Time
        self._trajectory = ruckig.Trajectory(2)
        result = otg.calculate(inp, self._trajectory)
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            raise ValueError(f"Ruckig could not plan the motion: {result}")
        self.duration_s = float(self._trajectory.duration)

    def sample(self, t_s: float) -> CartesianTarget:
        """Target pose and twist at ``t_s`` since the start (held at the goal after the end)."""
        t = min(max(t_s, 0.0), self.duration_s)
        (s_lin, s_ang), (v_lin, v_ang), _ = self._trajectory.at_time(t)
        position = self.start_position + s_lin * self._unit_p
        rotation = pin.exp3(s_ang * self._unit_r) @ self.start_rotation
        twist = np.concatenate([v_lin * self._unit_p, v_ang * self._unit_r])
        return CartesianTarget(position, rotation, twist)

    def path_state(self, t_s: float) -> tuple[list[float], list[float], list[float]]:
        """(s, ds/dt, d2s/dt2) of the two path coordinates (length [m], angle [rad]) at ``t_s``."""
        return self._trajectory.at_time(min(max(t_s, 0.0), self.duration_s))

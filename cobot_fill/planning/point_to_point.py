"""Point-to-point motion: a fifth-order polynomial in time between two poses (paper 3.4).

Position: p(t) = p0 + s(t) (p1 - p0); orientation: R(t) = exp(s(t) log(R1 R0^T)) R0 (slerp); with the
quintic time scaling s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, tau = t / T, which starts and ends at rest
with zero acceleration (:mod:`cobot_fill.time_law`). The peak speed is 1.875 |p1 - p0| / T;
:meth:`PointToPoint.between` picks T from speed limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from cobot_fill.control.impedance import CartesianTarget
from cobot_fill.jit import njit
from cobot_fill.time_law import QUINTIC_PEAK_ACCELERATION, QUINTIC_PEAK_VELOCITY, quintic_time_scaling


@dataclass(frozen=True)
class PointToPoint:
    """A rest-to-rest motion of the TCP from (p0, R0) to (p1, R1) in ``duration_s`` seconds, in R."""

    start_position: NDArray[np.float64]
    start_rotation: NDArray[np.float64]
    goal_position: NDArray[np.float64]
    goal_rotation: NDArray[np.float64]
    duration_s: float

    def __post_init__(self) -> None:
        if not self.duration_s > 0.0:
            raise ValueError(f"duration_s must be > 0, got {self.duration_s}")
        object.__setattr__(self, "_delta_p", np.asarray(self.goal_position, float) - self.start_position)
        object.__setattr__(self, "_delta_r", pin.log3(self.goal_rotation @ self.start_rotation.T))

    @classmethod
    def between(cls, start_position: NDArray[np.float64], start_rotation: NDArray[np.float64],
                goal_position: NDArray[np.float64], goal_rotation: NDArray[np.float64], *,
                max_speed_m_per_s: float = 0.25, max_angular_speed_rad_per_s: float = 1.0,
                min_duration_s: float = 0.2) -> PointToPoint:
        """A motion whose peak linear and angular speeds stay within the given limits."""
        if max_speed_m_per_s <= 0 or max_angular_speed_rad_per_s <= 0:
            raise ValueError("speed limits must be > 0")
        distance = float(np.linalg.norm(np.asarray(goal_position) - start_position))
        angle = float(np.linalg.norm(pin.log3(goal_rotation @ start_rotation.T)))
        duration = max(min_duration_s, QUINTIC_PEAK_VELOCITY * distance / max_speed_m_per_s,
                       QUINTIC_PEAK_VELOCITY * angle / max_angular_speed_rad_per_s)
        return cls(np.array(start_position, float), np.array(start_rotation, float),
                   np.array(goal_position, float), np.array(goal_rotation, float), duration)

    @property
    def peak_speed_m_per_s(self) -> float:
        """The TCP's peak linear speed along the motion [m/s] (at its middle)."""
        return QUINTIC_PEAK_VELOCITY * float(np.linalg.norm(self._delta_p)) / self.duration_s

    def sample(self, t_s: float) -> CartesianTarget:
        """Target pose and twist at time ``t_s`` since the start (held at the goal after the end)."""
        position, rotation, twist = np.empty(3), np.empty((3, 3)), np.empty(6)
        _sample(t_s, self.duration_s, self.start_position, self.start_rotation, self._delta_p, self._delta_r,
                position, rotation, twist)
        return CartesianTarget(position, rotation, twist)


@njit
def _sample(t_s, duration_s, start_position, start_rotation, delta_p, delta_r, position, rotation, twist):
    """:meth:`PointToPoint.sample` compiled (it runs every tick of a motion): p0 + s dp, exp(s dr) R0 (the
    exponential by Rodrigues' formula, its series below 1e-4 rad) and the twist ds/dt (dp, dr)."""
    s, ds, _ = quintic_time_scaling(t_s / duration_s)
    rate = ds / duration_s if t_s < duration_s else 0.0
    for i in range(3):
        position[i] = start_position[i] + s * delta_p[i]
        twist[i] = rate * delta_p[i]
        twist[3 + i] = rate * delta_r[i]
    x, y, z = s * delta_r[0], s * delta_r[1], s * delta_r[2]
    theta2 = x * x + y * y + z * z
    if theta2 < 1e-8:
        a, b, c = 1.0 - theta2 / 6.0, 0.5 - theta2 / 24.0, 1.0 - theta2 / 2.0
    else:
        theta = math.sqrt(theta2)
        a, b, c = math.sin(theta) / theta, (1.0 - math.cos(theta)) / theta2, math.cos(theta)
    e = np.empty((3, 3))
    e[0, 0], e[0, 1], e[0, 2] = c + b * x * x, b * x * y - a * z, b * x * z + a * y
    e[1, 0], e[1, 1], e[1, 2] = b * x * y + a * z, c + b * y * y, b * y * z - a * x
    e[2, 0], e[2, 1], e[2, 2] = b * x * z - a * y, b * y * z + a * x, c + b * z * z
    for i in range(3):
        for j in range(3):
            rotation[i, j] = e[i, 0] * start_rotation[0, j] + e[i, 1] * start_rotation[1, j] \
                + e[i, 2] * start_rotation[2, j]


__all__ = ["QUINTIC_PEAK_ACCELERATION", "QUINTIC_PEAK_VELOCITY", "PointToPoint", "quintic_time_scaling"]

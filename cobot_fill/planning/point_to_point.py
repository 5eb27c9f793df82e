"""Point-to-point motion: a fifth-order polynomial in time between two poses (paper 3.4).

Position: p(t) = p0 + s(t) (p1 - p0); orientation: R(t) = exp(s(t) log(R1 R0^T)) R0 (slerp); with the
quintic time scaling s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, tau = t / T, which starts and ends at rest
with zero acceleration. The peak speed is 1.875 |p1 - p0| / T; :meth:`PointToPoint.between` picks T from
speed limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from cobot_fill.control.impedance import CartesianTarget

#: Peak of ds/dtau and of d2s/dtau2 for the quintic scaling.
QUINTIC_PEAK_VELOCITY = 1.875
QUINTIC_PEAK_ACCELERATION = 5.773502691896258  # 10 / sqrt(3)


def quintic_time_scaling(tau: float) -> tuple[float, float, float]:
    """(s, ds/dtau, d2s/dtau2) of the rest-to-rest quintic at normalized time tau (clamped to [0, 1])."""
    tau = min(max(tau, 0.0), 1.0)
    t2 = tau * tau
    t3 = t2 * tau
    s = t3 * (10.0 - 15.0 * tau + 6.0 * t2)
    ds = 30.0 * t2 * (1.0 - 2.0 * tau + t2)
    dds = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2)
    return s, ds, dds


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

    def sample(self, t_s: float) -> CartesianTarget:
        """Target pose and twist at time ``t_s`` since the start (held at the goal after the end)."""
        s, ds, _ = quintic_time_scaling(t_s / self.duration_s)
        rate = ds / self.duration_s if t_s < self.duration_s else 0.0
        position = self.start_position + s * self._delta_p
        rotation = pin.exp3(s * self._delta_r) @ self.start_rotation
        twist = np.empty(6)
        np.multiply(rate, self._delta_p, out=twist[:3])
        np.multiply(rate, self._delta_r, out=twist[3:])
        return CartesianTarget(position, rotation, twist)

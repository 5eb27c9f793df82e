"""ISO/TS 15066:2016 for this cell (``docs/human.md``, "Speed near the co-worker"): the body model's numbers,
the speed a transient contact allows (power and force limiting, Annex A) and the protective separation
distance of speed and separation monitoring (clause 5.5.4). Pure numbers, no MuJoCo: the task's monitor
and the simulated co-worker (``sim/human/body.py``) both take them from here.

Annex A models a body region struck by the robot as an effective mass m_H behind a spring k (Table A.3)
and limits the force it may feel (Table A.2; a transient contact, where the region can recoil, twice the
quasi-static value). The energy of a transient contact, E = F^2 / (2k) = mu v^2 / 2 with the reduced mass
mu = (1/m_H + 1/m_R)^-1, gives the highest relative speed whose contact stays within F_max (A.3.4)::

    v_max = F_max / sqrt(mu k)

with the robot's effective mass m_R = M/2 + m_L (A.3.2: M the mass of its moving parts, m_L the payload).

Speed and separation monitoring keeps the separation S between the robot and the person at least

    S_p = v_h (T_r + T_s) + v_r T_r + S_s + C + Z_d + Z_r                   (5.5.4)

v_h the person's speed (1.6 m/s, ISO 13855), T_r the time the robot takes to react (the sensor's period and
latency), T_s its stopping time (longer from a higher speed: the stop keeps within a deceleration), v_r its
speed, S_s its stopping distance (half the speed over a linear ramp, the whole of it over the arm's lag),
C the intrusion distance (how far a body part reaches in before it is detected), Z_d and Z_r the
uncertainties of the person's and the robot's positions. Solved for v_r, the speed a separation allows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: ISO/TS 15066, Annex A: a transient contact (the body region can recoil) may reach twice the
#: quasi-static limit of Table A.2 [-].
TRANSIENT_FACTOR = 2.0
#: The person's speed towards the robot SSM assumes [m/s] (ISO 13855's walking speed, ISO/TS 15066 5.5.4).
HUMAN_SPEED_M_PER_S = 1.6


@dataclass(frozen=True)
class Region:
    """A body region of Annex A: effective mass [kg] (Table A.3), spring constant [N/m] (Table A.3) and the
    quasi-static force limit [N] (Table A.2)."""

    name: str
    mass_kg: float
    spring_n_per_m: float
    quasi_static_limit_n: float

    @property
    def transient_limit_n(self) -> float:
        return TRANSIENT_FACTOR * self.quasi_static_limit_n


#: Hand and fingers (the palm's limit), and the lower arm and wrist.
HAND = Region("hand", 0.6, 75_000.0, 140.0)
LOWER_ARM = Region("forearm", 2.0, 40_000.0, 160.0)


def robot_effective_mass_kg(moving_mass_kg: float, payload_kg: float) -> float:
    """Annex A.3.2: m_R = M/2 + m_L [kg]."""
    return 0.5 * moving_mass_kg + payload_kg


def transient_speed_limit_m_per_s(region: Region, robot_mass_kg: float) -> float:
    """Annex A.3.4: the highest relative speed at which a transient contact with ``region`` stays within its
    transient force limit, for a robot of effective mass ``robot_mass_kg`` [m/s]."""
    reduced = 1.0 / (1.0 / region.mass_kg + 1.0 / robot_mass_kg)
    return region.transient_limit_n / math.sqrt(reduced * region.spring_n_per_m)


@dataclass(frozen=True)
class SeparationModel:
    """The terms of S_p: the reaction time T_r [s]; the stop, a ramp to rest over ``stop_ramp_s`` [s] or, from
    a speed v_r above ``stop_deceleration_m_per_s2`` times it, over v_r / that deceleration, and the arm's lag
    ``stop_lag_s`` [s] behind its target (T_s(v_r); its distance S_s = v_r (ramp / 2 + lag)); the intrusion
    distance C [m]; the position uncertainties Z_d + Z_r [m]; the person's speed v_h [m/s]."""

    reaction_s: float
    stop_ramp_s: float
    stop_deceleration_m_per_s2: float
    stop_lag_s: float
    intrusion_m: float
    uncertainty_m: float
    human_speed_m_per_s: float = HUMAN_SPEED_M_PER_S

    def _ramp_s(self, robot_speed_m_per_s: float) -> float:
        return max(self.stop_ramp_s, max(robot_speed_m_per_s, 0.0) / self.stop_deceleration_m_per_s2)

    def stopping_s(self, robot_speed_m_per_s: float) -> float:
        """T_s at the robot's speed: the ramp and the lag [s]."""
        return self._ramp_s(robot_speed_m_per_s) + self.stop_lag_s

    def stopping_distance_m(self, robot_speed_m_per_s: float) -> float:
        """S_s: half the speed over the ramp, the whole of it over the lag [m]."""
        v = max(robot_speed_m_per_s, 0.0)
        return v * (0.5 * self._ramp_s(v) + self.stop_lag_s)

    def protective_separation_m(self, robot_speed_m_per_s: float) -> float:
        """S_p at the robot's speed v_r [m]."""
        v = max(robot_speed_m_per_s, 0.0)
        return (self.human_speed_m_per_s * (self.reaction_s + self.stopping_s(v)) + v * self.reaction_s
                + self.stopping_distance_m(v) + self.intrusion_m + self.uncertainty_m)

    def allowed_speed_m_per_s(self, separation_m: float) -> float:
        """The highest v_r with S_p(v_r) <= ``separation_m`` [m/s] (0 when even a robot at rest is too near;
        inf when nobody is in view). S_p grows with v_r: bisection to 0.1 mm/s."""
        if math.isinf(separation_m):
            return math.inf
        if self.protective_separation_m(0.0) >= separation_m:
            return 0.0
        low, high = 0.0, 1.0
        while self.protective_separation_m(high) < separation_m:
            low, high = high, 2.0 * high
        while high - low > 1e-4:
            middle = 0.5 * (low + high)
            low, high = (middle, high) if self.protective_separation_m(middle) <= separation_m else (low, middle)
        return low


__all__ = ["HAND", "HUMAN_SPEED_M_PER_S", "LOWER_ARM", "TRANSIENT_FACTOR", "Region", "SeparationModel",
           "robot_effective_mass_kg", "transient_speed_limit_m_per_s"]

"""The quintic (minimum-jerk) time law of a rest-to-rest motion, on its own: s(tau) = 10 tau^3 - 15 tau^4
+ 6 tau^5 at normalized time tau = t / T, which starts and ends at rest with zero acceleration.

The robot's point-to-point motions (:mod:`cobot_fill.planning.point_to_point`) and the simulated human's
hand (``cobot_fill.sim.human``) both move along it. Pure: neither Pinocchio nor the controller, so the
simulator may use it without loading the controller.
"""

from __future__ import annotations

from cobot_fill.jit import njit

#: Peak of ds/dtau of the quintic scaling [-]: a motion over a distance d in T seconds peaks at
#: 1.875 d / T, so the shortest T for a peak speed v is 1.875 d / v.
QUINTIC_PEAK_VELOCITY = 1.875
#: Peak of d2s/dtau2 [-] (10 / sqrt(3)).
QUINTIC_PEAK_ACCELERATION = 5.773502691896258


@njit
def quintic_time_scaling(tau: float) -> tuple[float, float, float]:
    """(s, ds/dtau, d2s/dtau2) of the rest-to-rest quintic at normalized time tau (clamped to [0, 1])."""
    tau = min(max(tau, 0.0), 1.0)
    t2 = tau * tau
    t3 = t2 * tau
    s = t3 * (10.0 - 15.0 * tau + 6.0 * t2)
    ds = 30.0 * t2 * (1.0 - 2.0 * tau + t2)
    dds = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2)
    return s, ds, dds


__all__ = ["QUINTIC_PEAK_ACCELERATION", "QUINTIC_PEAK_VELOCITY", "quintic_time_scaling"]

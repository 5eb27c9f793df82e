"""What the impedance law asks for, before saturation, against Franka's limits.

The controller saturates its command like franka_ros (at most ``max_delta`` N m change per tick, then
within the torque limits), and the robot interface enforces the same again. Counting where the
*interface* clipped says nothing: the command it gets is already within both limits. What tells whether a
controller works within the robot's limits is the law's own torque tau_law, before any saturation:

- magnitude: |tau_law,i| / tau_max,i per joint (above 1: the law asked for more than the joint gives);
- rate: |tau_law,i - tau_cmd,i(previous tick)| / max_delta per joint (above 1: the law asked for a faster
  change than 1000 N m/s, so the rate limiter changed the command).

:class:`TorqueDemand` keeps the peaks of both ratios per joint and the ticks where either exceeded 1.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

#: Ratios within this of 1 count as at the limit, not over it (float round-off of the saturation).
_OVER = 1.0 + 1e-9


class TorqueDemand:
    """Peaks and exceedances of the law's torque against the magnitude and rate limits.

    ``tau_max`` [N m] (7,): the torque limits; ``max_delta`` [N m]: the largest change per tick (the rate
    limit times the control period).
    """

    def __init__(self, tau_max: NDArray[np.float64], max_delta: float) -> None:
        tau_max = np.asarray(tau_max, dtype=float)
        if tau_max.ndim != 1 or np.any(tau_max <= 0) or not max_delta > 0:
            raise ValueError("tau_max must be positive per joint and max_delta > 0")
        n = tau_max.size
        self.tau_max = tau_max
        self.max_delta = float(max_delta)
        # One buffer of 2n ratios (magnitude, then rate) keeps the per-tick cost to a few array operations.
        self._scale = np.concatenate([1.0 / tau_max, np.full(n, 1.0 / self.max_delta)])
        self._ratios = np.zeros(2 * n)
        self._peaks = np.zeros(2 * n)
        self._n = n
        self.peak_ratio = self._peaks[:n]
        """Largest |tau_law| / tau_max seen, per joint (a view, updated in place)."""
        self.peak_rate_ratio = self._peaks[n:]
        """Largest |tau_law - tau_cmd(previous)| / max_delta seen, per joint (a view, updated in place)."""
        self.ticks = 0
        self.ticks_over_limit = 0
        """Ticks where some joint's |tau_law| exceeded its limit."""
        self.ticks_over_rate_limit = 0
        """Ticks where some joint's change exceeded ``max_delta`` (the rate limiter acted)."""

    def observe(self, tau_law: NDArray[np.float64], tau_previous: NDArray[np.float64] | None) -> None:
        """Account one tick: the law's torque and the command of the previous tick (None: no rate test)."""
        self.ticks += 1
        ratios, n = self._ratios, self._n
        ratios[:n] = tau_law
        if tau_previous is None:
            ratios[n:] = 0.0
        else:
            np.subtract(tau_law, tau_previous, out=ratios[n:])
        np.abs(ratios, out=ratios)
        np.multiply(ratios, self._scale, out=ratios)
        np.maximum(self._peaks, ratios, out=self._peaks)
        if ratios.max() > _OVER:  # rare: find out which limit
            self.ticks_over_limit += int(ratios[:n].max() > _OVER)
            self.ticks_over_rate_limit += int(ratios[n:].max() > _OVER)

    @property
    def within_limits(self) -> bool:
        """The law never asked for more torque or a faster change than the limits allow."""
        return self.ticks_over_limit == 0 and self.ticks_over_rate_limit == 0

    def reset(self) -> None:
        self._peaks[:] = 0.0
        self.ticks = self.ticks_over_limit = self.ticks_over_rate_limit = 0


__all__ = ["TorqueDemand"]

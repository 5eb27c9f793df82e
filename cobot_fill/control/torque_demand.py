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

    With :meth:`defer`, the last ticks stay pending before they count, so that a collision reflex can take
    them (:meth:`hand_over`): the ticks of the impact itself, before the reflex trips, belong to the
    collision and not to the law's normal work. Reading the figures counts what is pending.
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
        self._pending = np.zeros((0, 2 * n))
        self._head = 0
        self._count = 0
        self._ticks = 0
        self._over = 0
        self._over_rate = 0

    def defer(self, ticks: int) -> None:
        """Keep the last ``ticks`` ticks pending (0: count every tick at once)."""
        self.flush()
        self._pending = np.zeros((max(int(ticks), 0), 2 * self._n))
        self._head = self._count = 0

    def observe(self, tau_law: NDArray[np.float64], tau_previous: NDArray[np.float64] | None) -> None:
        """Account one tick: the law's torque and the command of the previous tick (None: no rate test)."""
        pending = self._pending
        if len(pending):
            if self._count == len(pending):
                self._commit(pending[self._head])
            else:
                self._count += 1
            ratios = pending[self._head]
            self._head = (self._head + 1) % len(pending)
        else:
            ratios = self._ratios
        n = self._n
        ratios[:n] = tau_law
        if tau_previous is None:
            ratios[n:] = 0.0
        else:
            np.subtract(tau_law, tau_previous, out=ratios[n:])
        np.abs(ratios, out=ratios)
        np.multiply(ratios, self._scale, out=ratios)
        if not len(pending):
            self._commit(ratios)

    def _commit(self, ratios: NDArray[np.float64]) -> None:
        self._ticks += 1
        np.maximum(self._peaks, ratios, out=self._peaks)
        if ratios.max() > _OVER:  # rare: find out which limit
            n = self._n
            self._over += int(ratios[:n].max() > _OVER)
            self._over_rate += int(ratios[n:].max() > _OVER)

    def _take_pending(self):
        """The pending ticks, oldest first, and none left pending."""
        pending, count = self._pending, self._count
        rows = [pending[(self._head - count + k) % len(pending)] for k in range(count)] if count else []
        self._count = 0
        return rows

    def flush(self) -> None:
        """Count the pending ticks."""
        for row in self._take_pending():
            self._commit(row)

    def hand_over(self, other: TorqueDemand) -> None:
        """Give the pending ticks to ``other`` (the reflex's account: they were the collision's)."""
        for row in self._take_pending():
            other._commit(row)

    @property
    def peak_ratio(self) -> NDArray[np.float64]:
        """Largest |tau_law| / tau_max seen, per joint."""
        self.flush()
        return self._peaks[:self._n]

    @property
    def peak_rate_ratio(self) -> NDArray[np.float64]:
        """Largest |tau_law - tau_cmd(previous)| / max_delta seen, per joint."""
        self.flush()
        return self._peaks[self._n:]

    @property
    def ticks(self) -> int:
        self.flush()
        return self._ticks

    @property
    def ticks_over_limit(self) -> int:
        """Ticks where some joint's |tau_law| exceeded its limit."""
        self.flush()
        return self._over

    @property
    def ticks_over_rate_limit(self) -> int:
        """Ticks where some joint's change exceeded ``max_delta`` (the rate limiter acted)."""
        self.flush()
        return self._over_rate

    @property
    def within_limits(self) -> bool:
        """The law never asked for more torque or a faster change than the limits allow."""
        return self.ticks_over_limit == 0 and self.ticks_over_rate_limit == 0

    def reset(self) -> None:
        self._count = 0
        self._peaks[:] = 0.0
        self._ticks = self._over = self._over_rate = 0


__all__ = ["TorqueDemand"]

"""The collision reflex's release of the impedance, within Franka's torque-rate limit.

When the reflex trips, the arm must give way: the Cartesian spring lets go (no stiffness: the target
follows the measured pose) and the damping falls to a share ``r`` of its own (``safety.
reflex_damping_ratio``), gravity compensation kept. Letting go in one tick asks the joints for the whole
spring's torque at once, and a push that accelerates the arm makes the full damping torque D J dq rise
faster than 1 N m a tick (1000 N m/s, what Franka's interface accepts). :class:`ReflexRelease` releases
both together, each tick as far as the rate limit lets it, so the law never asks for a faster change
than the robot gives and the arm yields as soon as it can.

With the error at the trip e0 (position, then rotation vector, in R), the feed-forward twist dX_d,0 and
the release factor s (1 at the trip, falling to 0, never rising), the tick's target and damping are

    p_d = p_m + s e0[:3],   R_d = exp(s e0[3:]) R_m,   dX_d = s dX_d,0,   D = (r + (1 - r) s) D_c

so the law's torque is affine in the spring and the damping parts:

    tau(s) = tau_rest + s J^T K_c e0 + (r + (1 - r) s) J^T D_c (s dX_d,0 - J dq)

(tau_rest: the nullspace and the nonlinear terms, which s does not change). Each tick takes the smallest
s in [0, s_previous] whose tau(s) is within the rate limit of the last command (or, when none is, the
one closest to it): the release is as fast as the limit allows and no slower. Once the reflex has
cleared, the gains come back the same way (:meth:`ReflexRelease.regain`): the factor rises from where it
is to 1, the largest each tick that keeps the torque within the limit, on the motion's own targets (its
error and twist scaled by the factor), so the arm, still drifting from the push at the reflex's low
damping, is not caught by the full damping in one tick.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cobot_fill.control.impedance import CartesianImpedanceController, CartesianTarget
from cobot_fill.control.kernels import impedance_law
from cobot_fill.control.rotations import orientation_error, rotation_from_vector

#: The factors tried each tick, evenly spread over [0, s_previous].
CANDIDATES = 65
#: The share of the rate limit the release may use: the round-off of the next tick's state stays inside.
RATE_SHARE = 0.95


class ReflexRelease:
    """The targets and damping of one reflex, from the tick it trips (see the module docstring)."""

    def __init__(self, impedance: CartesianImpedanceController, target: CartesianTarget,
                 damping_ratio: float, *, factor: float = 1.0) -> None:
        """``target``: the one the last tick was asked to follow; ``factor``: where the gains were then (1:
        full; less while a previous reflex's gains were coming back)."""
        if not 0.0 <= damping_ratio <= 1.0:
            raise ValueError(f"damping_ratio must be in [0, 1], got {damping_ratio}")
        if not 0.0 <= factor <= 1.0:
            raise ValueError(f"factor must be in [0, 1], got {factor}")
        self.ratio = float(damping_ratio)
        # The law's last error was the factor's share of the target's.
        self.error = impedance.last_error / factor if factor > 0.0 else np.zeros(6)
        self.twist = np.array(target.twist, dtype=float)
        self.factor = float(factor)
        self.ticks = 0
        """Ticks taken so far."""
        self.released_ticks: int | None = None
        """The ticks the release took (None: not yet released)."""
        self.peak_torque_nm = float(np.max(np.abs(impedance.dynamics.tcp_jacobian.T @ impedance.last_wrench)))
        """max_i |J^T F_c|_i at the trip [N m]: what letting go of the spring and the damping in one tick asks."""
        self._grid = np.linspace(0.0, 1.0, CANDIDATES)
        self._rest = np.empty(7)
        self._wrench = np.empty(6)
        self._zero = np.zeros((6, 6))
        self._zero6 = np.zeros(6)
        self._regaining = False

    @property
    def released(self) -> bool:
        """The spring has let go and the damping is at its reflex share."""
        return self.released_ticks is not None

    @property
    def regaining(self) -> bool:
        """The reflex has cleared and the gains are coming back (:meth:`regain`)."""
        return self._regaining

    @property
    def regained(self) -> bool:
        """After :meth:`regain`: the full gains are back (the reflex is over)."""
        return self._regaining and self.factor >= 1.0

    def regain(self) -> None:
        """The reflex has cleared: from the next tick the spring and the damping come back, as fast as the
        rate limit allows, on the targets the motion gives (:meth:`shape`)."""
        self._regaining = True

    def shape(self, impedance: CartesianImpedanceController, q: NDArray[np.float64], dq: NDArray[np.float64],
              target: CartesianTarget) -> tuple[CartesianTarget, float]:
        """This tick's target and damping scale, for the state the dynamics were updated to (the gains of
        this tick in ``impedance``); ``target``: the one the runner asks for (followed once regaining)."""
        dyn = impedance.dynamics
        if self._regaining:
            error = np.concatenate([target.position - dyn.tcp_position,
                                    orientation_error(target.rotation, dyn.tcp_rotation)])
            twist = np.asarray(target.twist, dtype=float)
            grid = self.factor + (1.0 - self.factor) * self._grid[::-1]  # from 1 down: the largest first
        else:
            error, twist = self.error, self.twist
            grid = self._grid * self.factor  # from 0 up: the smallest first
        k, d = self._choose(impedance, q, dq, error, twist, grid)
        self.factor = float(grid[k])
        self.ticks += 1
        if self.factor <= 0.0 and self.released_ticks is None:
            self.released_ticks = self.ticks
        s = self.factor
        position, rotation = dyn.tcp_position, dyn.tcp_rotation
        return CartesianTarget(position + s * error[:3], rotation_from_vector(s * error[3:]) @ rotation,
                               s * twist), d

    def _choose(self, impedance: CartesianImpedanceController, q, dq, error, twist, grid) -> tuple[int, float]:
        """The first factor of ``grid`` whose torque is within the rate limit of the last command (else the
        closest to it) and its damping scale."""
        dyn = impedance.dynamics
        jt = dyn.tcp_jacobian.T
        damping = impedance.damping
        spring = jt @ (impedance.stiffness @ error)
        feed = jt @ (damping @ twist)
        drag = jt @ (damping @ (dyn.tcp_jacobian @ dq))
        impedance_law(dyn.tcp_jacobian, dq, q, self._zero6, self._zero6, self._zero, self._zero,
                      impedance.k_nullspace, impedance.d_nullspace, impedance.q_nullspace, impedance._lambda2,
                      impedance.bias_torque(q, dq), self._wrench, self._rest)
        d = self.ratio + (1.0 - self.ratio) * grid
        tau = self._rest + np.outer(grid, spring) + d[:, None] * (np.outer(grid, feed) - drag)
        previous = impedance.previous_command
        if previous is None:
            return 0, float(d[0])
        change = np.abs(tau - previous).max(axis=1)
        within = np.flatnonzero(change <= RATE_SHARE * impedance.max_torque_delta)
        k = int(within[0]) if within.size else int(np.argmin(change))
        return k, float(d[k])


__all__ = ["CANDIDATES", "RATE_SHARE", "ReflexRelease"]

"""External torque and wrench estimate: the generalized-momentum observer (De Luca et al.).

With p = M(q) dq, the arm's dynamics give dp/dt = tau + C^T(q, dq) dq - g(q) - D_j dq + tau_ext
(D_j: the joint damping of the model). The residual

    r(t) = K_o ( p(t) - p(0) - integral_0^t (tau + C^T dq - g - D_j dq + r) ds )

obeys dr/dt = K_o (tau_ext - r): a first-order filtered estimate of tau_ext, the torque the environment
exerts on the joints, with no acceleration measurement. The wrench at the TCP follows from
tau_ext = J^T F_env with a damped pseudo-inverse, F_env = (J J^T + lambda^2 I)^-1 J r.

Sign (Franka's ``O_F_ext_hat_K``, ``docs/control.md``): :meth:`MomentumObserver.external_wrench` returns the
wrench the robot applies to the environment, F_ext = -F_env, in R's axes at the TCP. Pressing down on
the bench gives F_ext[2] < 0.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cobot_fill.control.dynamics import PandaDynamics
from cobot_fill.control.exceptions import ControlError
from cobot_fill.control.kernels import damped_pinv_transpose_solve, observer_step, observer_terms


class MomentumObserver:
    """Generalized-momentum observer of tau_ext for the 7 arm joints.

    Precondition of :meth:`reset` and :meth:`update`: ``dynamics.update(q, dq, coriolis_matrix=True)`` was
    called for the current state.
    """

    def __init__(self, *, gain_per_s: float, dt_s: float, joint_damping: NDArray[np.float64],
                 pinv_damping: float = 0.05) -> None:
        if gain_per_s <= 0.0 or dt_s <= 0.0:
            raise ValueError("gain_per_s and dt_s must be > 0")
        self.gain = gain_per_s
        self.dt_s = dt_s
        self.joint_damping = np.asarray(joint_damping, dtype=float)
        self.lambda2 = pinv_damping**2
        """lambda^2 of the damped pseudo-inverse that turns the residual into F_ext."""
        self._p0 = np.zeros(7)
        self._integral = np.zeros(7)
        self.residual = np.zeros(7)
        """Estimate of tau_ext [N m]: the torque the environment applies to the joints."""

    def reset(self, dynamics: PandaDynamics, dq: NDArray[np.float64]) -> None:
        """Start the observer at the current state (estimate zero)."""
        self._p0 = dynamics.mass_matrix @ dq
        self._integral[:] = 0.0
        self.residual = np.zeros(7)

    def terms(self, dynamics: PandaDynamics,
              dq: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(p = M dq, beta = g - C^T dq + D_j dq) of this tick: the same for every observer of the arm."""
        momentum, beta = np.empty(7), np.empty(7)
        observer_terms(dynamics.mass_matrix, dynamics.coriolis_matrix, dynamics.gravity, self.joint_damping, dq,
                       momentum, beta)
        return momentum, beta

    def update(self, dynamics: PandaDynamics, dq: NDArray[np.float64], tau_measured: NDArray[np.float64], *,
               terms: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None) -> NDArray[np.float64]:
        """Advance one tick with the measured joint torque [N m]; returns the new residual (the array
        :attr:`residual`, updated in place). ``terms``: :meth:`terms` of this tick when already computed (a
        second observer shares them)."""
        momentum, beta = self.terms(dynamics, dq) if terms is None else terms
        observer_step(momentum, beta, tau_measured, self._p0, self._integral, self.residual, self.gain, self.dt_s)
        return self.residual

    def external_wrench(self, dynamics: PandaDynamics) -> NDArray[np.float64]:
        """F_ext [N, N m] the robot applies to the environment at the TCP, in R (Franka's convention)."""
        wrench = np.empty(6)
        if not damped_pinv_transpose_solve(dynamics.tcp_jacobian, self.lambda2, self.residual, wrench):
            raise ControlError("J J^T + lambda^2 I is not positive definite")
        return -wrench

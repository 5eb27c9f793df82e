"""Cartesian impedance controller (paper eqs. 4-7; the maths and signs in ``docs/control.md``).

    tau = J^T F_c + tau_null + C(q, dq) dq + g(q)
    F_c = K_c (X_d - X_m) + D_c (dX_d - dX_m)                               (eq. 7)
    tau_null = (I - J^T J^{+T}) (k_ns (q_i - q) - d_ns dq)                   (eq. 6, with damping)

J is the 6x7 TCP Jacobian in R's axes, J^+ = J^T (J J^T + lambda^2 I)^-1 the damped pseudo-inverse, so
J^T J^{+T} = J^T (J J^T + lambda^2 I)^-1 J. The orientation part of X_d - X_m is
:func:`cobot_fill.control.rotations.orientation_error`. The simulator adds no gravity compensation (a
real Panda does), so g(q) is added here. The commanded torque is then saturated like franka_ros: at most
1 N m change per 1 ms tick and within Franka's torque limits; :attr:`CartesianImpedanceController.demand`
keeps what the law asked for before that (:mod:`cobot_fill.control.torque_demand`). A non-finite result raises
:class:`ControlError` and leaves the previous command in place.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from cobot_fill import franka
from cobot_fill.config.models import ControllerConfig
from cobot_fill.control.dynamics import PandaDynamics
from cobot_fill.control.exceptions import ControlError, GainError
from cobot_fill.control.gains import cartesian_gains_from_config, check_spd
from cobot_fill.control.kernels import (
    damped_pinv_apply,
    feedforward_torque,
    impedance_law,
    joint_limit_torque,
    orientation_error,
    step_toward,
)
from cobot_fill.control.torque_demand import TorqueDemand


def _zero_twist() -> NDArray[np.float64]:
    return np.zeros(6)


@dataclass(slots=True)  # made every tick: not frozen (a frozen __init__ costs 4x); do not mutate
class CartesianTarget:
    """Desired TCP pose and twist, all in R.

    ``position`` [m] (3,), ``rotation`` (3x3) of the TCP frame, ``twist`` [m/s, rad/s] (6,): linear then
    angular velocity.
    """

    position: NDArray[np.float64]
    rotation: NDArray[np.float64]
    twist: NDArray[np.float64] = field(default_factory=_zero_twist)
    acceleration: NDArray[np.float64] | None = None
    """Desired TCP acceleration [m/s^2, rad/s^2] (6,), linear then angular, for the law's feed-forward
    (``controller.acceleration_feedforward``); None: none (at rest, a contact motion, the quintic)."""

    def time_scaled(self, scale: float) -> CartesianTarget:
        """This target of a motion on its own clock, run at ``scale`` of sim time: the twist scaled, the
        acceleration by scale^2. (Not the scale's own rate times the twist: a stop's linear ramp would step
        it, and the law's torque with it, by 15 N m in a tick; the law's spring brakes the arm instead.)"""
        acceleration = None if self.acceleration is None else self.acceleration * scale ** 2
        return CartesianTarget(self.position, self.rotation, self.twist * scale, acceleration)


class CartesianImpedanceController:
    """Torques that make the TCP behave like a spring-damper (K_c, D_c) around a target pose.

    Precondition of :meth:`compute`: ``dynamics.update(q, dq)`` was called for the same state this tick.
    """

    def __init__(self, dynamics: PandaDynamics, config: ControllerConfig, *, q_nullspace: NDArray[np.float64],
                 dt_s: float = 0.001) -> None:
        if dt_s <= 0.0:
            raise ValueError(f"dt_s must be > 0, got {dt_s}")
        self.dynamics = dynamics
        self.config = config
        self.dt_s = dt_s
        stiffness, damping = cartesian_gains_from_config(config)
        self._stiffness = stiffness
        self._damping = damping
        self.q_nullspace = np.array(q_nullspace, dtype=float)
        if self.q_nullspace.shape != (franka.N_JOINTS,):
            raise ValueError(f"q_nullspace must have shape (7,), got {self.q_nullspace.shape}")
        self.k_nullspace = config.nullspace_stiffness_nm_per_rad
        self.d_nullspace = config.nullspace_damping_nm_s_per_rad
        self._lambda2 = config.pinv_damping**2
        self._qd_desired = np.empty(7)
        self._limit_band = config.joint_limit_band_rad
        self._limit_stiffness = (config.joint_limit_torque_fraction * franka.TAU_MAX / self._limit_band
                                 if self._limit_band > 0.0 else np.zeros(7))
        self._limit_damping = 0.1 * self._limit_stiffness
        self._limit_torque = np.zeros(7)
        self.last_limit_torque = self._limit_torque
        """The joint-limit spring's torque of the last tick [N m] (zeros away from the limits)."""
        self.max_torque_delta = config.torque_rate_limit_nm_per_s * dt_s
        self._feedforward_on = config.acceleration_feedforward
        self._last_feedforward: NDArray[np.float64] | None = None
        self._tau_previous: NDArray[np.float64] | None = None
        self.last_error = np.zeros(6)
        """X_d - X_m of the last tick: position [m] then rotation vector [rad]."""
        self.last_wrench = np.zeros(6)
        """F_c of the last tick [N, N m]."""
        self.last_unsaturated_torque = np.zeros(7)
        """The impedance law's torque of the last tick before the rate and magnitude limits [N m]."""
        self.demand = TorqueDemand(franka.TAU_MAX, self.max_torque_delta)
        """The law's torque against the limits, before saturation, over every tick so far."""
        self.window_demand: TorqueDemand | None = None
        """A second account that also counts the ticks while it is set (the runner's: its reflexes)."""

    @property
    def stiffness(self) -> NDArray[np.float64]:
        """K_c (6x6) [N/m, N m/rad]."""
        return self._stiffness

    @property
    def damping(self) -> NDArray[np.float64]:
        """D_c (6x6) [N s/m, N m s/rad]."""
        return self._damping

    def set_impedance(self, stiffness: NDArray[np.float64], damping: NDArray[np.float64], *,
                      check: bool = True) -> None:
        """Set K_c and D_c (6x6 each). ``check`` verifies both are symmetric positive definite."""
        stiffness = np.asarray(stiffness, dtype=float)
        damping = np.asarray(damping, dtype=float)
        if stiffness.shape != (6, 6) or damping.shape != (6, 6):
            raise GainError("stiffness and damping must be 6x6")
        if check:
            check_spd(stiffness, "stiffness")
            check_spd(damping, "damping")
        self._stiffness = stiffness
        self._damping = damping

    def use_gains(self, stiffness: NDArray[np.float64], damping: NDArray[np.float64]) -> None:
        """Set K_c and D_c without checks, for the 1 kHz loop; the caller guarantees both are symmetric
        positive definite (the stiffness adapter does: its matrices are convex combinations of SPD ones)."""
        self._stiffness = stiffness
        self._damping = damping

    @property
    def previous_command(self) -> NDArray[np.float64] | None:
        """The command of the last tick, from which the rate limit counts [N m] (None before :meth:`reset`)."""
        return self._tau_previous

    def reset(self, tau_previous: NDArray[np.float64]) -> None:
        """Start from the torque currently applied (the rate limit counts from it)."""
        self._tau_previous = np.array(tau_previous, dtype=float)

    def _feed_forward_now(self, target: CartesianTarget) -> NDArray[np.float64]:
        """This tick's feed-forward torque: :meth:`_feedforward` while the target has an acceleration, none at
        rest on it or when it has none (a collision reflex's own target, a contact motion after a free one);
        from one tick to the next it changes by at most half the torque-rate limit, so that it fades in (a
        motion that goes on after a reflex, mid-way) and out instead of stepping."""
        desired = _NO_TORQUE
        if target.acceleration is not None and (target.acceleration.any() or target.twist.any()):
            desired = self._feedforward(target)
        last = self._last_feedforward
        if last is None:
            if desired is _NO_TORQUE:
                return _NO_TORQUE
            last = _NO_TORQUE
        feedforward = np.empty(7)
        moving = step_toward(last, desired, 0.5 * self.max_torque_delta, feedforward)
        self._last_feedforward = feedforward if moving else None
        return feedforward

    def _feedforward(self, target: CartesianTarget) -> NDArray[np.float64]:
        """M qdd_d, qdd_d = J^+ (a_d - dJ/dt qd_d) with qd_d = J^+ v_d: the joint torque that moves the arm
        along the target's acceleration a_d and twist v_d (the rest of the law holds it on them). The
        desired joint velocity, not the measured one: in a contact the measured one rings, and dJ/dt dq
        with it, which the torque-rate limit would have to clip."""
        dyn = self.dynamics
        jac = dyn.tcp_jacobian
        qd_desired, torque = self._qd_desired, np.empty(7)
        if not (damped_pinv_apply(jac, self._lambda2, target.twist, qd_desired)
                and feedforward_torque(jac, self._lambda2, dyn.mass_matrix, target.acceleration,
                                       dyn.jdot_dq(qd_desired), torque)):
            raise ControlError(f"non-finite feed-forward torque: {torque}")
        return torque

    def bias_torque(self, q: NDArray[np.float64], dq: NDArray[np.float64]) -> NDArray[np.float64]:
        """C(q, dq) dq + g(q), plus the joint-limit spring of the joints within ``joint_limit_band_rad`` of a
        limit (``docs/control.md``): the law's torque that no Cartesian gain scales."""
        nonlinear = self.dynamics.nonlinear_effects
        if self._limit_band <= 0.0 or not joint_limit_torque(q, dq, franka.Q_MIN, franka.Q_MAX, self._limit_band,
                                                             self._limit_stiffness, self._limit_damping,
                                                             self._limit_torque):
            self.last_limit_torque = _NO_TORQUE
            return nonlinear
        self.last_limit_torque = self._limit_torque.copy()
        return nonlinear + self._limit_torque

    def compute(self, q: NDArray[np.float64], dq: NDArray[np.float64], target: CartesianTarget) -> NDArray[np.float64]:
        """The saturated joint torque command [N m] for this tick."""
        dyn = self.dynamics
        error = self.last_error
        np.subtract(target.position, dyn.tcp_position, out=error[:3])
        orientation_error(target.rotation, dyn.tcp_rotation, error[3:])
        tau, wrench = np.empty(7), np.empty(6)
        # F_c = K e + D (dX_d - J dq); (I - J^T J^{+T}) tau0 = tau0 - J^T (J J^T + l^2 I)^-1 J tau0 (kernels)
        if not impedance_law(dyn.tcp_jacobian, dq, q, error, target.twist, self._stiffness, self._damping,
                             self.k_nullspace, self.d_nullspace, self.q_nullspace, self._lambda2,
                             self.bias_torque(q, dq), wrench, tau):
            raise ControlError(f"non-finite torque from the impedance law: {tau}")
        if self._feedforward_on and (target.acceleration is not None or self._last_feedforward is not None):
            # Without it the TCP lags its target by Lambda a_d / K (3 cm at 5 m/s^2 and 1400 N/m), and off its
            # line by the centripetal dJ/dt dq, and it arrives still moving.
            tau += self._feed_forward_now(target)  # finite: its kernel checks, and a fade only shrinks it
        self.last_unsaturated_torque = tau
        if self.window_demand is not None:
            self.window_demand.observe(tau, self._tau_previous)
        tau = self.demand.limit(tau, self._tau_previous)
        self._tau_previous = tau
        self.last_wrench = wrench
        return tau


#: The feed-forward at rest (read-only).
_NO_TORQUE = np.zeros(7)
_NO_TORQUE.flags.writeable = False

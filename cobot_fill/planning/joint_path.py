"""The joints along a Cartesian point-to-point, and the path speed they allow (``docs/motions.md``).

A point-to-point moves the TCP on the straight line from p0 to p1 while its rotation turns on the slerp
from R0 to R1, both with one progress s in [0, 1]. Along that path the joints follow q(s); with the
progress timed s(t),

    dq/dt     = q' ds/dt
    d2q/dt2   = q'' (ds/dt)^2 + q' d2s/dt2
    d3q/dt3   = q''' (ds/dt)^3 + 3 q'' ds/dt d2s/dt2 + q' d3s/dt3

(primes: derivatives along s). :func:`progress_limits` bounds |ds/dt| <= V, |d2s/dt2| <= A and |d3s/dt3| <= J
so that each line stays within the joint's limit: Franka's joint velocity, acceleration and jerk limits
hold along the whole path, not only the TCP's Cartesian ones (near the base's axis a TCP at 1.5 m/s would
turn joint 1 faster than its 2.175 rad/s). q(s) comes from :class:`ArmKinematics`: damped least-squares
steps from the measured joints, pose after pose along the path, as the impedance law's J^+ moves the arm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from cobot_fill import franka

#: Poses along a path at which the joints are solved (s = 0, 1/(n - 1), ..., 1).
PATH_SAMPLES = 41
#: Damped least-squares steps per pose, from the previous pose's joints.
IK_STEPS = 3
IK_DAMPING = 1e-3


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits of the arm's 7 joints: velocity [rad/s], acceleration [rad/s^2], jerk [rad/s^3]."""

    velocity: NDArray[np.float64]
    acceleration: NDArray[np.float64]
    jerk: NDArray[np.float64]

    @classmethod
    def franka(cls, fraction: float = 1.0) -> JointLimits:
        """Franka's own limits (:mod:`cobot_fill.franka`), times ``fraction`` (in (0, 1])."""
        if not 0.0 < fraction <= 1.0:
            raise ValueError(f"fraction must be in (0, 1], got {fraction}")
        return cls(franka.DQ_MAX * fraction, franka.DDQ_MAX * fraction, franka.DDDQ_MAX * fraction)


class ArmKinematics:
    """The arm's forward kinematics and Jacobian at the TCP on a Pinocchio model of its own data (the
    controller's tick state is not touched), the fingers locked where the model's configuration has them."""

    def __init__(self, model: pin.Model, tcp_frame_id: int, finger_q: NDArray[np.float64], dynamics=None) -> None:
        self.dynamics = dynamics
        """The controller's :class:`cobot_fill.control.dynamics.PandaDynamics` whose model this is, if any:
        its ``arm_q`` are the measured joints."""
        self.model = model
        self.data = model.createData()
        self.tcp_frame_id = tcp_frame_id
        self._q = np.zeros(model.nq)
        self._q[franka.N_JOINTS:] = finger_q

    @classmethod
    def of(cls, dynamics) -> ArmKinematics:
        """On the model of a :class:`cobot_fill.control.dynamics.PandaDynamics`."""
        return cls(dynamics.model, dynamics.tcp_frame_id, dynamics.finger_q, dynamics)

    def pose(self, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(TCP position, rotation, 6 x 7 Jacobian in R's axes) at the arm's joints ``q``."""
        self._q[:franka.N_JOINTS] = q
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, self._q)
        pin.updateFramePlacements(model, data)
        pose = data.oMf[self.tcp_frame_id]
        jacobian = pin.getFrameJacobian(model, data, self.tcp_frame_id, pin.LOCAL_WORLD_ALIGNED)[:, :franka.N_JOINTS]
        return pose.translation.copy(), pose.rotation.copy(), jacobian

    def joint_path(self, q0: NDArray[np.float64], p0: NDArray[np.float64], r0: NDArray[np.float64],
                   p1: NDArray[np.float64], r1: NDArray[np.float64],
                   samples: int = PATH_SAMPLES) -> NDArray[np.float64]:
        """The joints (samples x 7) at s = 0 .. 1 along the line p0 -> p1 and the slerp r0 -> r1, from ``q0``
        (the joints at the path's start)."""
        delta_p = np.asarray(p1, dtype=float) - p0
        delta_r = pin.log3(np.asarray(r1, dtype=float) @ np.asarray(r0, dtype=float).T)
        path = np.empty((samples, franka.N_JOINTS))
        q = np.array(q0, dtype=float)
        damping = IK_DAMPING ** 2 * np.eye(6)
        for k, s in enumerate(np.linspace(0.0, 1.0, samples)):
            position, rotation = p0 + s * delta_p, pin.exp3(s * delta_r) @ r0
            for _ in range(IK_STEPS if k else 2 * IK_STEPS):
                at, turned, jacobian = self.pose(q)
                error = np.concatenate([position - at, pin.log3(rotation @ turned.T)])
                q = q + jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + damping, error)
            path[k] = q
        return path


def _derivatives(path: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    """max over the path of |q'|, |q''|, |q'''| per joint (finite differences in s)."""
    step = 1.0 / (len(path) - 1)
    first = np.gradient(path, step, axis=0)
    second = np.gradient(first, step, axis=0)
    third = np.gradient(second, step, axis=0)
    return tuple(np.abs(d).max(axis=0) for d in (first, second, third))


def progress_limits(path: NDArray[np.float64], limits: JointLimits) -> tuple[float, float, float]:
    """(V, A, J): bounds of the progress's rate, acceleration and jerk [1/s, 1/s^2, 1/s^3] that keep every
    joint within ``limits`` along ``path`` (samples x 7 at equally spaced s). Half of each acceleration and
    jerk limit is left to the path's curvature terms (q'' V^2, q''' V^3, 3 q'' V A); V is lowered until
    they fit in it."""
    d1, d2, d3 = _derivatives(path)
    tiny = 1e-9
    speed = float(np.min(limits.velocity / np.maximum(d1, tiny)))
    speed = min(speed, float(np.min(np.sqrt(0.5 * limits.acceleration / np.maximum(d2, tiny)))))
    speed = min(speed, float(np.min(np.cbrt(0.25 * limits.jerk / np.maximum(d3, tiny)))))
    acceleration = float(np.min((limits.acceleration - d2 * speed ** 2) / np.maximum(d1, tiny)))
    acceleration = min(acceleration, float(np.min(0.25 * limits.jerk / np.maximum(3.0 * d2 * speed, tiny))))
    jerk = float(np.min((limits.jerk - d3 * speed ** 3 - 3.0 * d2 * speed * acceleration) / np.maximum(d1, tiny)))
    if not all(math.isfinite(v) and v > 0.0 for v in (speed, acceleration, jerk)):
        raise ValueError(f"no progress rate keeps the joints within their limits: {speed, acceleration, jerk}")
    return speed, acceleration, jerk


__all__ = ["ArmKinematics", "JointLimits", "progress_limits"]

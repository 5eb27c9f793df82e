"""Franka Emika Panda facts: limits, the published DH table, and the torque saturation of franka_ros.

Every number here is from Franka's documentation ("Robot and interface specifications", "Control
parameters documentation"); ``models/panda/panda.xml`` carries the same numbers and
``tests/test_kinematics.py`` checks the two against each other. This module is NumPy (and one compiled
kernel, :func:`limit_torque`) so that both the controller (:mod:`cobot_fill.control`) and the simulated
robot (:mod:`cobot_fill.sim`) can use it. The arrays are read-only: they are shared by every user, so
one that needs to change a copy makes it (``TAU_MAX * 0.9``, ``TAU_MAX.copy()``). The cell's own rules on
the hand (the widest item, how deep it grasps, what it must clear) are :mod:`cobot_fill.grasp`'s.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cobot_fill.jit import njit

N_JOINTS = 7


def _read_only(values) -> NDArray[np.float64]:
    """``values`` as a float array nobody can write into (a shared constant)."""
    array = np.array(values, dtype=float)
    array.setflags(write=False)
    return array


ARM_JOINT_NAMES = tuple(f"joint{i}" for i in range(1, N_JOINTS + 1))
FINGER_JOINT_NAMES = ("finger_joint1", "finger_joint2")

#: Joint torque limits [N m].
TAU_MAX = _read_only([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])
#: Limit of the rate of change of the commanded torque [N m / s] (franka_ros' kDeltaTauMax = 1 N m per
#: 1 ms tick).
TAU_RATE_MAX = 1000.0
#: Joint position limits [rad].
Q_MIN = _read_only([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
Q_MAX = _read_only([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
#: Joint velocity limits [rad / s].
DQ_MAX = _read_only([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61])
#: Joint acceleration limits [rad / s^2] (Franka's "Robot and interface specifications").
DDQ_MAX = _read_only([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])
#: Joint jerk limits [rad / s^3] (ibid.).
DDDQ_MAX = _read_only([7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0])
#: Cartesian translational velocity limit of the end effector [m / s].
CARTESIAN_SPEED_MAX = 1.7
#: ... its translational acceleration [m / s^2] and jerk [m / s^3] limits (ibid.).
CARTESIAN_ACCELERATION_MAX = 13.0
CARTESIAN_JERK_MAX = 6500.0
#: The end effector's rotational velocity [rad / s], acceleration [rad / s^2] and jerk [rad / s^3] limits.
ROTATION_SPEED_MAX = 2.5
ROTATION_ACCELERATION_MAX = 25.0
ROTATION_JERK_MAX = 12500.0

#: Franka's "ready" configuration [rad]: the arm above the bench, the hand pointing down.
Q_READY = _read_only([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])

#: Modified (Craig) Denavit-Hartenberg parameters (a [m], d [m], alpha [rad]) of joints 1-7.
DH_TABLE = (
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -np.pi / 2),
    (0.0, 0.316, np.pi / 2),
    (0.0825, 0.0, np.pi / 2),
    (-0.0825, 0.384, -np.pi / 2),
    (0.0, 0.0, np.pi / 2),
    (0.088, 0.0, np.pi / 2),
)
#: Distance from the frame of joint 7 to the flange along its z axis [m].
FLANGE_D = 0.107

#: Franka Hand: maximum opening [m] and continuous grasp force [N].
HAND_MAX_WIDTH = 0.08
HAND_MAX_FORCE = 70.0
#: TCP distance from the flange along z [m] (Franka Hand).
HAND_TCP_OFFSET = 0.1034
#: How far the hand's body stands above its fingertips [m]: the finger plates of models/panda/panda.xml
#: are 55 mm long below the hand's collision box, which is 0.18 m long along the finger axis.
HAND_OVER_FINGERTIPS_M = 0.055


def hand_bottom_over_item_bottom_m(item_height_m: float, grasp_depth_m: float) -> float:
    """How far the hand's body stands above the bottom of an item of ``item_height_m`` [m] held with the
    fingertips ``grasp_depth_m`` [m] below its top."""
    return item_height_m - grasp_depth_m + HAND_OVER_FINGERTIPS_M


def dh_transform(a: float, d: float, alpha: float, theta: float) -> NDArray[np.float64]:
    """The modified-DH link transform ``Rx(alpha) Tx(a) Rz(theta) Tz(d)`` as a 4x4 matrix."""
    ca, sa = np.cos(alpha), np.sin(alpha)
    ct, st = np.cos(theta), np.sin(theta)
    return np.array(
        [
            [ct, -st, 0.0, a],
            [st * ca, ct * ca, -sa, -d * sa],
            [st * sa, ct * sa, ca, d * ca],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def dh_flange_pose(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Pose of the flange in the robot base frame R from Franka's DH table, as a 4x4 matrix.

    ``q``: the 7 joint angles [rad]. This is the published kinematics, kept as the test oracle for the
    MJCF model.
    """
    q = np.asarray(q, dtype=float)
    if q.shape != (N_JOINTS,):
        raise ValueError(f"q must have shape (7,), got {q.shape}")
    pose = np.eye(4)
    for (a, d, alpha), theta in zip(DH_TABLE, q, strict=True):
        pose = pose @ dh_transform(a, d, alpha, theta)
    return pose @ dh_transform(0.0, FLANGE_D, 0.0, 0.0)


def saturate_torque_rate(
    tau: NDArray[np.float64], tau_previous: NDArray[np.float64], max_delta: float
) -> NDArray[np.float64]:
    """Limit the change of each commanded torque to ``max_delta`` [N m] per tick, as franka_ros'
    ``saturateTorqueRate`` does: ``tau_prev + clip(tau - tau_prev, -max_delta, max_delta)``."""
    return tau_previous + np.minimum(np.maximum(tau - tau_previous, -max_delta), max_delta)


def saturate_torque(
    tau: NDArray[np.float64], tau_previous: NDArray[np.float64], max_delta: float
) -> NDArray[np.float64]:
    """Rate limit, then clip to :data:`TAU_MAX`. If ``tau_previous`` is within the limits the result
    satisfies both limits. The NumPy statement of :func:`limit_torque` (its test oracle)."""
    return np.minimum(np.maximum(saturate_torque_rate(tau, tau_previous, max_delta), -TAU_MAX), TAU_MAX)


@njit
def limit_torque(tau_law, tau_previous, has_previous, max_delta, tau_max, ratios, command):
    """:func:`saturate_torque` compiled for the 1 kHz loop, with the ratios it takes: ``ratios`` (2n) gets
    |tau_law| / tau_max, then |tau_law - tau_previous| / max_delta (zeros when not ``has_previous``),
    ``command`` (n) the command — rate-limited, then clipped to +-tau_max; within both limits it is
    ``tau_law`` itself. Returns the largest ratio."""
    n = tau_law.shape[0]
    largest = 0.0
    for j in range(n):
        tau = tau_law[j]
        ratios[j] = abs(tau) / tau_max[j]
        if has_previous:
            delta = tau - tau_previous[j]
            ratios[n + j] = abs(delta) / max_delta
            if delta > max_delta or delta < -max_delta:
                tau = tau_previous[j] + min(max(delta, -max_delta), max_delta)
        else:
            ratios[n + j] = 0.0
        command[j] = min(max(tau, -tau_max[j]), tau_max[j])
        largest = max(largest, ratios[j], ratios[n + j])
    return largest

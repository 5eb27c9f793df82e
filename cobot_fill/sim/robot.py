"""The simulated Panda as Franka's FCI shows it: read the state, command joint torques.

:meth:`PandaInterface.command_torque` enforces what the real robot enforces: Franka's torque limits and
the 1000 N m/s torque-rate limit (saturated like franka_ros' ``saturateTorqueRate``: at most 1 N m
change per 1 ms tick). A command with NaN or inf is refused with :class:`NonFiniteTorqueError` and the
last safe command stays on the actuators; nothing non-finite ever reaches ``data.ctrl``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from cobot_fill import franka
from cobot_fill.sim.exceptions import NonFiniteTorqueError, SimError


@dataclass(slots=True)  # made every tick: not frozen (a frozen __init__ costs 4x); do not mutate
class RobotState:
    """One FCI-like reading: joint positions q [rad], velocities dq [rad/s], measured joint torques
    tau_J [N m] (the torques applied during the last tick) and the sim time [s]."""

    q: NDArray[np.float64]
    dq: NDArray[np.float64]
    tau_measured: NDArray[np.float64]
    time_s: float


class PandaInterface:
    """Torque interface to the 7 arm joints of the simulated Panda."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, *,
                 torque_rate_limit_nm_per_s: float = franka.TAU_RATE_MAX) -> None:
        self.model = model
        self.data = data
        joint_ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in franka.ARM_JOINT_NAMES]
        actuator_ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in franka.ARM_JOINT_NAMES]
        if min(joint_ids) < 0 or min(actuator_ids) < 0:
            raise SimError("model lacks the Panda's joint1..joint7 or their motors")
        self._qpos_idx = np.array([model.jnt_qposadr[j] for j in joint_ids])
        self._dof_idx = np.array([model.jnt_dofadr[j] for j in joint_ids])
        self._act_idx = np.array(actuator_ids)
        if not np.array_equal(self._act_idx, np.arange(self._act_idx[0], self._act_idx[0] + 7)):
            raise SimError("the arm motors must be consecutive actuators")
        self._act_slice = slice(int(self._act_idx[0]), int(self._act_idx[0]) + 7)
        for idx in (self._qpos_idx, self._dof_idx):
            if not np.array_equal(idx, np.arange(idx[0], idx[0] + 7)):
                raise SimError("the arm joints must be consecutive in qpos/qvel")
        self._qpos_slice = slice(int(self._qpos_idx[0]), int(self._qpos_idx[0]) + 7)
        self._dof_slice = slice(int(self._dof_idx[0]), int(self._dof_idx[0]) + 7)
        # Views made once (MjData's arrays keep their memory for the data's life): read and written every tick.
        self._q_view = data.qpos[self._qpos_slice]
        self._dq_view = data.qvel[self._dof_slice]
        self._tau_view = data.actuator_force[self._act_slice]
        self._ctrl_view = data.ctrl[self._act_slice]
        limits = model.actuator_ctrlrange[self._act_slice]
        if not np.allclose(limits[:, 1], franka.TAU_MAX) or not np.allclose(limits[:, 0], -franka.TAU_MAX):
            raise SimError(f"arm motor ctrlrange {limits.tolist()} differs from Franka's torque limits")
        if torque_rate_limit_nm_per_s > franka.TAU_RATE_MAX:
            raise ValueError("torque rate limit above Franka's 1000 N m/s")
        self.max_delta = torque_rate_limit_nm_per_s * model.opt.timestep
        self._last_command = np.zeros(7)
        self._ratios = np.zeros(14)
        self.saturated_ticks = 0
        """Ticks on which the rate or magnitude limit changed the command."""

    def reset(self, initial_torque: NDArray[np.float64]) -> None:
        """Put ``initial_torque`` [N m] on the actuators (e.g. gravity compensation at power-up)."""
        tau = np.asarray(initial_torque, dtype=float)
        if tau.shape != (7,) or not np.all(np.isfinite(tau)):
            raise NonFiniteTorqueError(f"initial torque must be 7 finite values, got {tau}")
        self._last_command = np.clip(tau, -franka.TAU_MAX, franka.TAU_MAX)
        self.data.ctrl[self._act_slice] = self._last_command
        self.saturated_ticks = 0

    def read_state(self) -> RobotState:
        """The current joint state; copies, so the caller may keep it."""
        return RobotState(self._q_view.copy(), self._dq_view.copy(), self._tau_view.copy(), float(self.data.time))

    @property
    def last_command(self) -> NDArray[np.float64]:
        """The torque on the actuators now [N m] (after saturation)."""
        return self._last_command.copy()

    def command_torque(self, tau: NDArray[np.float64]) -> NDArray[np.float64]:
        """Apply joint torques [N m] for the next tick; returns what was applied after saturation (a new
        array the caller may keep)."""
        if type(tau) is not np.ndarray or tau.dtype != np.float64:
            tau = np.asarray(tau, dtype=float)
        if tau.shape != (7,):
            raise ValueError(f"tau must have shape (7,), got {tau.shape}")
        if not math.isfinite(sum(tau.tolist())):  # NaN or inf anywhere makes the sum non-finite
            raise NonFiniteTorqueError(f"refused a non-finite torque command {tau}; holding the last safe one")
        applied = np.empty(7)
        if franka.limit_torque(tau, self._last_command, True, self.max_delta, franka.TAU_MAX, self._ratios,
                               applied) > 1.0 + 1e-9:  # not a round-off at the limit
            self.saturated_ticks += 1
        self._last_command = applied
        self._ctrl_view[:] = applied
        return applied

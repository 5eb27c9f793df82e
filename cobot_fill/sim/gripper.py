"""The Franka Hand, driven like franka_gripper: move to a width, grasp with a force, release.

The two finger motors of ``panda.xml`` take a force [N] each along the finger's opening axis; the
fingers are coupled by an equality constraint like the real hand's mechanism. This class runs the hand's
own low-level loop once per physics tick (:meth:`Gripper.apply`, called by the World): a position servo
with a force limit following a width reference that moves at the commanded speed. While grasping, the
reference closes past the object, so the servo saturates and each finger presses with exactly the
commanded force: a friction grasp, with no weld and no teleport.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import mujoco

from cobot_fill import franka
from cobot_fill.jit import njit
from cobot_fill.sim.exceptions import SimError


class GripperMode(Enum):
    MOVE = "move"
    GRASP = "grasp"


@dataclass(frozen=True, slots=True)
class GripperState:
    """Width between the fingers [m], its rate [m/s], the mode, and whether an object is held within the
    grasp tolerances (as franka_gripper's ``is_grasped``)."""

    width_m: float
    speed_m_per_s: float
    mode: GripperMode
    is_grasped: bool


class Gripper:
    """Finger control of the simulated Franka Hand."""

    SERVO_STIFFNESS_N_PER_M = 4000.0
    SERVO_DAMPING_N_S_PER_M = 14.0

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.model = model
        self.data = data
        ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in franka.FINGER_JOINT_NAMES]
        acts = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in ("finger1", "finger2")]
        if min(ids) < 0 or min(acts) < 0:
            raise SimError("model lacks finger_joint1/2 or the finger1/2 motors")
        self._finger_indices = [(int(model.jnt_qposadr[i]), int(model.jnt_dofadr[i]), int(a))
                                for i, a in zip(ids, acts, strict=True)]
        self._qpos = [q for q, _, _ in self._finger_indices]  # the World sets the fingers' width at reset
        (self._q0, self._v0, self._a0), (self._q1, self._v1, self._a1) = self._finger_indices
        # MjData's arrays keep their memory for the data's life: views made once serve every tick.
        self._data_qpos, self._data_qvel, self._data_ctrl = data.qpos, data.qvel, data.ctrl
        self._force_max = float(model.actuator_ctrlrange[acts[0], 1])
        self._dt = model.opt.timestep
        self.reset(franka.HAND_MAX_WIDTH)

    def reset(self, width_m: float) -> None:
        """Hold the fingers at ``width_m`` (the World sets the finger joints to match)."""
        self._mode = GripperMode.MOVE
        self._target = float(width_m)
        self._reference = float(width_m)
        self._speed = 0.1
        self._force = self._force_max
        self._grasp_width = 0.0
        self._eps_inner = self._eps_outer = 0.0
        self._give_way_ticks = 0
        self._force_before = self._force
        self.commands = 0
        """Commands given so far (a fault injector tells a new one by it)."""

    @property
    def width_m(self) -> float:
        qpos = self._data_qpos  # two scalar reads: a gather and a sum cost 2 us a tick
        return float(qpos[self._q0] + qpos[self._q1])

    @property
    def settled(self) -> bool:
        """The width reference has reached its target and the fingers have stopped (at the target, or
        blocked on the way)."""
        return abs(self._reference - self._target) < 1e-9 and abs(self._speed_m_per_s()) < 1e-3

    def _speed_m_per_s(self) -> float:
        qvel = self._data_qvel
        return float(qvel[self._v0] + qvel[self._v1])

    @property
    def grasped(self) -> bool:
        """``state().is_grasped``, without building the state (asked every tick by the task's hooks)."""
        return self._grasped(self.width_m)

    def _grasped(self, width: float) -> bool:
        return (self._mode is GripperMode.GRASP and self._reference <= 0.0
                and self._grasp_width - self._eps_inner <= width <= self._grasp_width + self._eps_outer)

    def state(self) -> GripperState:
        width = self.width_m
        speed = self._speed_m_per_s()
        return GripperState(width, speed, self._mode, self._grasped(width))

    def _command(self, mode: GripperMode, *, width_m: float, target_m: float, speed_m_per_s: float,
                 force_n: float) -> None:
        if not 0.0 <= width_m <= franka.HAND_MAX_WIDTH:
            raise ValueError(f"width {width_m} m is outside [0, {franka.HAND_MAX_WIDTH}]")
        if not 0.0 < speed_m_per_s <= 0.2:
            raise ValueError(f"speed {speed_m_per_s} m/s is outside (0, 0.2]")
        if not 0.0 < force_n <= self._force_max:
            raise ValueError(f"grasp force {force_n} N is outside (0, {self._force_max}]")
        self.commands += 1
        self._mode = mode
        self._reference = self.width_m
        self._target = target_m
        self._speed = speed_m_per_s
        self._force = force_n

    def move(self, width_m: float, speed_m_per_s: float = 0.1) -> None:
        """Open or close to ``width_m`` [m] at ``speed_m_per_s`` with the hand's full force available."""
        self._command(GripperMode.MOVE, width_m=width_m, target_m=width_m, speed_m_per_s=speed_m_per_s,
                      force_n=self._force_max)

    def open(self, speed_m_per_s: float = 0.1) -> None:
        """Open fully."""
        self.move(franka.HAND_MAX_WIDTH, speed_m_per_s)

    def release(self, speed_m_per_s: float = 0.1, opening_m: float = 0.02) -> None:
        """Let go: open to the present width plus ``opening_m`` (at most fully open)."""
        if not 0.0 < opening_m <= franka.HAND_MAX_WIDTH:
            raise ValueError(f"opening {opening_m} m is outside (0, {franka.HAND_MAX_WIDTH}]")
        self.move(min(franka.HAND_MAX_WIDTH, self.width_m + opening_m), speed_m_per_s)

    def grasp(self, width_m: float, force_n: float, *, speed_m_per_s: float = 0.1, epsilon_inner_m: float = 0.005,
              epsilon_outer_m: float = 0.005) -> None:
        """Close on an object expected ``width_m`` wide and squeeze it with ``force_n`` [N] per finger."""
        self._command(GripperMode.GRASP, width_m=width_m, target_m=0.0, speed_m_per_s=speed_m_per_s, force_n=force_n)
        self._grasp_width = width_m
        self._eps_inner, self._eps_outer = epsilon_inner_m, epsilon_outer_m

    def give_way(self, duration_s: float) -> None:
        """A fault (``sim/faults.py``): the fingers stop squeezing for ``duration_s`` (their force limit near 0),
        then squeeze again as commanded; a held item slides out under its weight meanwhile."""
        if self._give_way_ticks == 0:
            self._force_before = self._force
        self._force = 1e-3
        self._give_way_ticks = max(1, round(duration_s / self._dt))

    def stay(self) -> None:
        """A fault (``sim/faults.py``): the last command is lost; the fingers stay where they are."""
        self._target = self._reference = self.width_m

    def apply(self) -> None:
        """One tick of the hand's servo: write the finger forces into ``data.ctrl``."""
        if self._give_way_ticks:
            self._give_way_ticks -= 1
            if self._give_way_ticks == 0:
                self._force = self._force_before
        step = self._speed * self._dt
        self._reference += min(max(self._target - self._reference, -step), step)
        _finger_servo(self._data_qpos, self._data_qvel, self._data_ctrl, self._q0, self._v0, self._a0, self._q1,
                      self._v1, self._a1, 0.5 * self._reference, self._force, self.SERVO_STIFFNESS_N_PER_M,
                      self.SERVO_DAMPING_N_S_PER_M)


@njit
def _finger_servo(qpos, qvel, ctrl, q0, v0, a0, q1, v1, a1, half_reference, limit, stiffness, damping):
    """Each finger's servo force [N], stiffness (half the width reference - q) - damping dq, within the
    force limit, into ``ctrl`` (run every physics tick, so compiled: the Python loop cost 2-3 us)."""
    force = stiffness * (half_reference - qpos[q0]) - damping * qvel[v0]
    ctrl[a0] = min(max(force, -limit), limit)
    force = stiffness * (half_reference - qpos[q1]) - damping * qvel[v1]
    ctrl[a1] = min(max(force, -limit), limit)

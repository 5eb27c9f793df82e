"""The simulated work cell: the only package that touches MuJoCo's MjModel/MjData.

:class:`World` builds the cell from a :class:`~cobot_fill.config.SceneConfig` with ``mujoco.MjSpec``,
steps it at exactly 1 kHz and exposes the robot like Franka's FCI (:class:`PandaInterface`) and the
hand like franka_gripper (:class:`Gripper`).
"""

from cobot_fill.sim.exceptions import NonFiniteTorqueError, SimError
from cobot_fill.sim.gripper import Gripper, GripperState
from cobot_fill.sim.robot import PandaInterface, RobotState
from cobot_fill.sim.scene import build_scene_spec
from cobot_fill.sim.world import World

__all__ = [
    "Gripper",
    "GripperState",
    "NonFiniteTorqueError",
    "PandaInterface",
    "RobotState",
    "SimError",
    "World",
    "build_scene_spec",
]

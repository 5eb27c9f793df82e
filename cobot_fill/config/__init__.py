"""Configuration: pydantic models of the scenario TOML files, and their loader.

Every model forbids unknown keys and non-finite floats, so a bad value fails before a simulation starts
with a message that names the key (:class:`ConfigError`). One module per section of a scenario file:

- :mod:`~cobot_fill.config.base`: the strict base model and the float types (``Finite``, ``Positive`` ...);
- :mod:`~cobot_fill.config.robot`: ``[robot]`` (the Panda at reset) and ``[gripper]`` (the Franka Hand's use);
- :mod:`~cobot_fill.config.controller`: ``[controller]`` (impedance), ``[observer]``, ``[planning]`` (motions);
- :mod:`~cobot_fill.config.perception`: ``[perception]`` and its injected errors ``[perception.error]``;
- :mod:`~cobot_fill.config.task`: ``[task]`` (the FSM), ``[strategy]`` (Alg. 1, ``[strategy.support]``) and
  ``[additions]``;
- :mod:`~cobot_fill.config.safety`: ``[safety]`` (presence monitor, speed and separation, collision reflex);
- :mod:`~cobot_fill.config.human`: ``[human]`` and ``[[human.actions]]``;
  :mod:`~cobot_fill.config.human_timing`: ``[human.timing]``;
- :mod:`~cobot_fill.config.faults`: ``[faults]`` (faults injected on purpose: camera, gripper);
- :mod:`~cobot_fill.config.viz`: ``[viz]`` (the rerun recording);
- :mod:`~cobot_fill.config.scene`: ``[scene]`` (bench, box, conveyor, camera, items in the box at the start);
  :mod:`~cobot_fill.config.items`: ``[scene.items]`` (the kinds of items);
- :mod:`~cobot_fill.config.scenario`: the whole file (:class:`ScenarioConfig`) and the checks across sections;
- :mod:`~cobot_fill.config.item_stream`: the seeded stream of item kinds (not a schema);
- :mod:`~cobot_fill.config.loader`: TOML, ``include``, ``key=value`` overrides, :class:`ConfigError`.

The grasp rules the validators apply (the widest item, the grasp depth, the fingers' and the hand's
clearance over the walls) are :mod:`cobot_fill.grasp`'s, on the hand's numbers in :mod:`cobot_fill.franka`.
"""

from cobot_fill.config.base import Finite, NonNegative, Positive, StrictModel, Vec3Positive
from cobot_fill.config.controller import ControllerConfig, ObserverConfig, PlanningConfig
from cobot_fill.config.faults import CameraFaultsConfig, FaultsConfig, GripperFaultsConfig
from cobot_fill.config.human import HumanActionConfig, HumanActionKind, HumanConfig
from cobot_fill.config.human_timing import HumanTimingConfig
from cobot_fill.config.item_stream import kind_stream
from cobot_fill.config.items import ItemKind, ItemsConfig
from cobot_fill.config.loader import ConfigError, apply_overrides, load_scenario, parse_scenario
from cobot_fill.config.perception import PerceptionConfig, PerceptionErrorConfig
from cobot_fill.config.robot import GripperConfig, RobotConfig
from cobot_fill.config.safety import SafetyConfig
from cobot_fill.config.scenario import ScenarioConfig
from cobot_fill.config.scene import (
    BenchConfig,
    BoxConfig,
    CameraConfig,
    CameraNoiseConfig,
    ConveyorConfig,
    SafetyCameraConfig,
    SceneConfig,
)
from cobot_fill.config.task import AdditionsConfig, StrategyConfig, SupportConfig, TaskConfig
from cobot_fill.config.viz import VizConfig
from cobot_fill.grasp import (
    FINGERTIP_OVER_WALL_M,
    GRASP_MAX_WIDTH_M,
    HAND_OVER_WALL_M,
    MIN_GRASP_DEPTH_M,
    grasp_depth_m,
)

__all__ = [
    "FINGERTIP_OVER_WALL_M",
    "GRASP_MAX_WIDTH_M",
    "HAND_OVER_WALL_M",
    "MIN_GRASP_DEPTH_M",
    "AdditionsConfig",
    "CameraFaultsConfig",
    "FaultsConfig",
    "GripperFaultsConfig",
    "BenchConfig",
    "BoxConfig",
    "CameraConfig",
    "CameraNoiseConfig",
    "ConfigError",
    "ControllerConfig",
    "ConveyorConfig",
    "Finite",
    "GripperConfig",
    "HumanActionConfig",
    "HumanActionKind",
    "HumanConfig",
    "HumanTimingConfig",
    "ItemKind",
    "ItemsConfig",
    "NonNegative",
    "ObserverConfig",
    "PerceptionConfig",
    "PerceptionErrorConfig",
    "PlanningConfig",
    "Positive",
    "RobotConfig",
    "SafetyCameraConfig",
    "SafetyConfig",
    "ScenarioConfig",
    "SceneConfig",
    "StrategyConfig",
    "StrictModel",
    "SupportConfig",
    "TaskConfig",
    "Vec3Positive",
    "VizConfig",
    "apply_overrides",
    "grasp_depth_m",
    "kind_stream",
    "load_scenario",
    "parse_scenario",
]

"""The names this module held before the config was split into one module per section (issue 31), kept
so that ``from cobot_fill.config.models import ...`` keeps working until those imports name
:mod:`cobot_fill.config` (or a section's module) instead. Nothing is defined here: see
:mod:`cobot_fill.config` for where each section lives."""

from __future__ import annotations

from cobot_fill.config.base import Finite, NonNegative, Positive, StrictModel, Vec3Positive
from cobot_fill.config.controller import ControllerConfig, ObserverConfig, PlanningConfig
from cobot_fill.config.human import HumanActionConfig, HumanActionKind, HumanConfig
from cobot_fill.config.human_timing import HumanTimingConfig
from cobot_fill.config.items import ItemKind, ItemsConfig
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
    "BenchConfig",
    "BoxConfig",
    "CameraConfig",
    "CameraNoiseConfig",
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
    "grasp_depth_m",
]

"""Configuration: pydantic models of the scenario TOML files, and their loader.

Every model forbids unknown keys and non-finite floats, so a bad value fails before a simulation starts
with a message that names the key (:class:`ConfigError`).
"""

from cobot_fill.config.loader import ConfigError, apply_overrides, load_scenario, parse_scenario
from cobot_fill.config.models import (
    BenchConfig,
    BoxConfig,
    CameraConfig,
    ControllerConfig,
    ConveyorConfig,
    GripperConfig,
    HumanActionConfig,
    HumanConfig,
    ItemsConfig,
    ObserverConfig,
    PerceptionConfig,
    PerceptionErrorConfig,
    PlanningConfig,
    RobotConfig,
    SafetyConfig,
    ScenarioConfig,
    SceneConfig,
    VizConfig,
)

__all__ = [
    "BenchConfig",
    "BoxConfig",
    "CameraConfig",
    "ConfigError",
    "ControllerConfig",
    "ConveyorConfig",
    "GripperConfig",
    "HumanActionConfig",
    "HumanConfig",
    "ItemsConfig",
    "ObserverConfig",
    "PerceptionConfig",
    "PerceptionErrorConfig",
    "PlanningConfig",
    "RobotConfig",
    "SafetyConfig",
    "ScenarioConfig",
    "SceneConfig",
    "VizConfig",
    "apply_overrides",
    "load_scenario",
    "parse_scenario",
]

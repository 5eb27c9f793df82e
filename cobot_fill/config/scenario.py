"""A whole scenario file (:class:`ScenarioConfig`): its sections, and the validators that need more than
one of them — the layers that fit the box, the items the hand can hold over the walls
(:mod:`cobot_fill.grasp`), the human's items. Units are in the key names; all floats must be finite.

Our additions to the paper's method (``additions``) are on by default; ``scenes/paper.toml`` switches
every one off.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field, model_validator

from cobot_fill import franka, grasp
from cobot_fill.config.base import StrictModel
from cobot_fill.config.controller import ControllerConfig, ObserverConfig, PlanningConfig
from cobot_fill.config.faults import FaultsConfig
from cobot_fill.config.human import HumanConfig
from cobot_fill.config.perception import PerceptionConfig
from cobot_fill.config.robot import GripperConfig, RobotConfig
from cobot_fill.config.safety import SafetyConfig
from cobot_fill.config.scene import SceneConfig
from cobot_fill.config.task import AdditionsConfig, StrategyConfig, TaskConfig
from cobot_fill.config.viz import VizConfig


class ScenarioConfig(StrictModel):
    """A whole scenario file."""

    name: str = "default"
    seed: Annotated[int, Field(ge=0)] = 0
    robot: RobotConfig = RobotConfig()
    controller: ControllerConfig = ControllerConfig()
    observer: ObserverConfig = ObserverConfig()
    planning: PlanningConfig = PlanningConfig()
    gripper: GripperConfig = GripperConfig()
    perception: PerceptionConfig = PerceptionConfig()
    strategy: StrategyConfig = StrategyConfig()
    task: TaskConfig = TaskConfig()
    additions: AdditionsConfig = AdditionsConfig()
    safety: SafetyConfig = SafetyConfig()
    human: HumanConfig = HumanConfig()
    viz: VizConfig = VizConfig()
    scene: SceneConfig = SceneConfig()
    faults: FaultsConfig = FaultsConfig()

    @property
    def layered(self) -> bool:
        """Whether the box is filled in layers (``task.max_layers`` > 1)."""
        return self.task.max_layers > 1

    @property
    def fingertips_clear_m(self) -> float:
        """The height above the floor the fingertips of a held item stay over [m]: the wall tops on one
        layer; nothing (0) in a layered box, where the fingers go below the wall tops."""
        return 0.0 if self.layered else self.scene.box.wall_height_m

    @property
    def fill_height_m(self) -> float:
        """How high above the floor the items may stand [m] (``scene.box.fill_height_m``, else the walls')."""
        box = self.scene.box
        return box.wall_height_m if box.fill_height_m is None else box.fill_height_m

    @property
    def stack_height_m(self) -> float:
        """The highest the items in the box may reach above its floor [m]: the tallest item on one layer;
        with layers, ``max_layers`` of them, at most the fill height (plus the support tolerance)."""
        tallest = self.scene.items.max_height_m
        if not self.layered:
            return tallest
        return max(tallest, min(self.task.max_layers * tallest,
                                self.fill_height_m + self.strategy.support.tolerance_m))

    @model_validator(mode="after")
    def _layers_fit(self) -> ScenarioConfig:
        if not self.layered:
            return self
        low, box = self.scene.items.min_height_m, self.scene.box
        if 2 * low > self.fill_height_m + self.strategy.support.tolerance_m:
            raise ValueError(f"task.max_layers: {self.task.max_layers} layers, but two of the lowest items ({low} m) "
                             f"stand higher than the box is filled (scene.box.fill_height_m, else "
                             f"scene.box.wall_height_m: {self.fill_height_m} m): a second layer never fits")
        for k, kind in enumerate(self.scene.items.item_kinds):
            hand = grasp.hand_over_floor_m(kind.height, self.gripper.grasp_depth_m)
            if not grasp.hand_clears_walls(hand, box.wall_height_m):
                key = f"scene.items.kinds[{k}]" if self.scene.items.kinds else "scene.items"
                raise ValueError(
                    f"scene.box.wall_height_m: with the {kind.label} ({key}) on the floor, the hand's body "
                    f"({franka.HAND_OVER_FINGERTIPS_M * 1000:.0f} mm over the fingertips, 0.18 m long along the "
                    f"finger axis) would be {hand:.3f} m above the floor, below the wall tops at "
                    f"{box.wall_height_m} m (plus {grasp.HAND_OVER_WALL_M * 1000:.0f} mm): it would hit a wall "
                    f"whenever the item slides near one; lower the walls to {hand - grasp.HAND_OVER_WALL_M:.3f} m or "
                    "less (let scene.box.fill_height_m say how high the layers go)")
        if self.task.mode != "fill" or self.human.enabled:
            raise ValueError("task.max_layers > 1: layers are filled from the conveyor alone (task.mode = "
                             "'fill', human.enabled = false)")
        return self

    @model_validator(mode="after")
    def _items_can_be_held(self) -> ScenarioConfig:
        items, wall = self.scene.items, self.fingertips_clear_m
        for k, kind in enumerate(items.item_kinds):
            key = f"scene.items.kinds[{k}]" if items.kinds else "scene.items"
            depth = grasp.grasp_depth_m(kind.height, self.gripper.grasp_depth_m, wall)
            if not grasp.grasp_holds(depth):
                raise ValueError(
                    f"{key}: the {kind.label} is too low for walls of {wall} m: held with its fingertips "
                    f"{grasp.FINGERTIP_OVER_WALL_M * 1000:.0f} mm over the wall tops (so that they pass over the walls "
                    f"as it slides), the hand would hold it {max(depth, 0.0) * 1000:.1f} mm deep, less than the "
                    f"{grasp.MIN_GRASP_DEPTH_M * 1000:.0f} mm a grasp needs; lower scene.box.wall_height_m or take a "
                    "taller item")
        if self.human.enabled and self.human.supply_items and items.item_kinds[0].shape != "cylinder":
            raise ValueError("human.supply_items: the human's items are of the first kind of scene.items.kinds, "
                             "which must be a cylinder")
        return self

    @model_validator(mode="after")
    def _human_has_items(self) -> ScenarioConfig:
        adds = sum(a.action == "add_item" for a in self.human.actions)
        if self.human.enabled and adds > self.human.supply_items:
            raise ValueError(f"human: {adds} add_item actions but only supply_items = {self.human.supply_items}")
        return self


__all__ = ["ScenarioConfig"]

"""What :func:`~cobot_fill.task.place_plan.plan_place` needs of the scenario config, read once: the box,
the grid's cells, the placing rule and Alg. 1's options, the additions that shape the place, and how the
box is filled in layers. Pure: the config in, frozen values out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cobot_fill.config.models import ScenarioConfig, grasp_depth_m
from cobot_fill.strategy import BoxGeometry, Footprint, subgrid_shape
from cobot_fill.strategy.layers import Layering
from cobot_fill.strategy.rules import Scoring
from cobot_fill.strategy.support import SupportRule
from cobot_fill.task.held_item import HeldItem


@dataclass(frozen=True)
class PlaceContext:
    """What :func:`plan_place` needs of the scenario config, read once (:meth:`of`): the box, the grid's
    cells, Alg. 1's options and the additions that shape the place."""

    box: BoxGeometry
    resolution_m: float
    """The grid's cells [m] (``perception.grid_resolution_m``)."""
    peg_in_hole: bool
    """``strategy.method = "peg_in_hole"``: the item goes straight down at its goal (the baseline)."""
    close_gaps: bool
    """``additions.close_gaps``: one-cell gaps of the grid closed before Alg. 1."""
    goal_policy: str
    start_offset_m: float
    clear_sweep: bool
    push_back_cells: int
    """``strategy.push_back_cells`` with ``additions.push_back``, else 0."""
    near_start: bool
    start_clearance_m: float | None
    """``task.start_clearance_m`` [m] with ``additions.start_clearance``, else None."""
    seat: bool
    """``additions.seat``: the item is seated after its slide."""
    seat_max_travel_m: float
    """The seating move's own bound (``planning.seat_max_travel_m``) [m]."""
    support_tolerance_m: float
    """``strategy.support.tolerance_m`` [m]: on a layer, what stands higher than its surface by this."""
    layering: Layering | None
    """How the box is filled in layers (:func:`layering_of`); None on one layer."""
    gripper_grasp_depth_m: float
    """``gripper.grasp_depth_m`` [m]."""
    fingertips_clear_m: float
    """What the fingertips of a held item stay over [m] (``ScenarioConfig.fingertips_clear_m``)."""
    rule: str = "paper"
    """``strategy.rule``: the online placing rule (:mod:`cobot_fill.strategy.rules`)."""
    carton_margin_m: float | None = None
    """``strategy.carton_margin_m`` [m] (None: half a cell)."""
    retarget_goals: bool = False
    """``additions.retarget_goals`` (:func:`~cobot_fill.task.place_plan.plan_reachable_place`)."""
    min_gap_cells: int | None = None
    """The scored rule's narrowest useful gap: the smallest side, in cells, of the catalogue's footprints
    (a gap a smaller item of the stream may still take is not room lost)."""
    carton_plates: bool = True
    """Cartons planned with their finger plates (:func:`plans_with_plates`); without them, the plate's gap is
    closed after the release (:mod:`cobot_fill.task.finger_gap`)."""
    goal_reach_m: float = math.inf
    """How far past its goal subgrid's centre a slide may take the item [m]: half of
    ``task.placement_tolerance_m``, what the judge allows, with room for the slide's overrun."""
    goal_tolerance_m: float = math.inf
    """``task.placement_tolerance_m`` [m]: a plan whose item would end farther than this from its goal's
    centre is not taken while another goal is (:func:`plan_reachable_place`)."""

    @classmethod
    def of(cls, config: ScenarioConfig) -> PlaceContext:
        """The context of ``config`` (a scenario)."""
        strategy, additions = config.strategy, config.additions
        return cls(box=BoxGeometry.from_config(config.scene.box), resolution_m=config.perception.grid_resolution_m,
                   peg_in_hole=strategy.method == "peg_in_hole", close_gaps=additions.close_gaps,
                   goal_policy=strategy.goal_policy, rule=strategy.rule, start_offset_m=strategy.start_offset_m,
                   carton_margin_m=strategy.carton_margin_m, carton_plates=plans_with_plates(config),
                   min_gap_cells=min_gap_cells(config), retarget_goals=additions.retarget_goals,
                   clear_sweep=additions.clear_sweep,
                   push_back_cells=strategy.push_back_cells if additions.push_back else 0,
                   near_start=additions.near_start,
                   start_clearance_m=config.task.start_clearance_m if additions.start_clearance else None,
                   seat=additions.seat, seat_max_travel_m=config.planning.seat_max_travel_m,
                   support_tolerance_m=strategy.support.tolerance_m,
                   layering=layering_of(config) if config.layered else None,
                   gripper_grasp_depth_m=config.gripper.grasp_depth_m, fingertips_clear_m=config.fingertips_clear_m,
                   goal_reach_m=config.task.placement_tolerance_m / 2,
                   goal_tolerance_m=config.task.placement_tolerance_m)

    def alg1_options(self) -> dict[str, object]:
        """:func:`~cobot_fill.strategy.plan_item_placement`'s options."""
        return dict(rule=self.rule, goal_policy=self.goal_policy, start_offset_m=self.start_offset_m,
                    clear_sweep=self.clear_sweep, push_back_cells=self.push_back_cells, near_start=self.near_start,
                    scoring=Scoring(min_gap_cells=self.min_gap_cells))

    def footprint(self, held: HeldItem) -> Footprint:
        """The footprint Alg. 1 plans ``held`` with (:meth:`HeldItem.footprint`)."""
        return held.footprint(self.resolution_m, margin_m=self.carton_margin_m, plates=self.carton_plates)

    def grasp_depth_m(self, held: HeldItem) -> float:
        """How far below its top the fingertips hold ``held`` [m] (:meth:`HeldItem.grasp_depth_m`)."""
        if held.held_depth_m is not None:
            return held.held_depth_m
        return grasp_depth_m(held.height_m, self.gripper_grasp_depth_m, self.fingertips_clear_m)


def plans_with_plates(config: ScenarioConfig) -> bool:
    """Whether the planner plans cartons with their finger plates: unless ``additions.close_finger_gap``
    closes the gap, which it does on one layer only (in a box filled in layers the paddle, moved across to a
    carton's far side, brings the hand's body over a stack there that the place's own check does not cover:
    42 collision reflexes in a run of cartons in two layers)."""
    return not config.additions.close_finger_gap or config.layered


def kind_footprints(config: ScenarioConfig) -> list[Footprint]:
    """The footprint the planner plans each of the catalogue's kinds with (:meth:`HeldItem.footprint`, the
    scenario's carton margin and plates), in catalogue order."""
    res, margin = config.perception.grid_resolution_m, config.strategy.carton_margin_m
    return [HeldItem.of_kind(kind, k).footprint(res, margin_m=margin, plates=plans_with_plates(config))
            for k, kind in enumerate(config.scene.items.item_kinds)]


def min_gap_cells(config: ScenarioConfig) -> int:
    """The smallest side, in grid cells, of the footprints the planner plans the catalogue's kinds with."""
    res = config.perception.grid_resolution_m
    return min(min(subgrid_shape(f.item_size(), res)) for f in kind_footprints(config))


def layering_of(config: ScenarioConfig) -> Layering:
    """How the scenario's box is filled in layers (:class:`~cobot_fill.strategy.layers.Layering`)."""
    support = config.strategy.support
    return Layering(BoxGeometry.from_config(config.scene.box).fill_height_m, config.task.max_layers,
                    config.scene.items.min_height_m, SupportRule(support.min_share, support.tolerance_m,
                                                                 support.com_margin_m))


__all__ = ["PlaceContext", "kind_footprints", "layering_of", "min_gap_cells", "plans_with_plates"]

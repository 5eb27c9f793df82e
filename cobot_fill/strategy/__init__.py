"""Items placing and reorganizing strategies (paper Alg. 1 and 2, made exact in ``docs/strategy.md``).

Pure functions on occupancy grids: ``probabilities[r, c]`` is the occupancy probability of the cell in
row r (along the box's y) and column c (along its x), cell (0, 0) at B's origin corner. No simulator,
no perception here.
"""

from cobot_fill.strategy.box import BoxGeometry
from cobot_fill.strategy.footprint import Footprint, footprint_cells, item_cells, subgrid_shape, subgrid_size
from cobot_fill.strategy.placement import (
    BORDER_ORDER,
    GoalPolicy,
    Placement,
    border_candidates,
    plan_item_placement,
    plan_placement,
    plan_placement_reference,
)
from cobot_fill.strategy.reorganize import ReorganizationStep, plan_reorganization, reorganization_grid
from cobot_fill.strategy.transforms import PlacementTargets, placement_in_robot_frame

__all__ = [
    "BORDER_ORDER",
    "BoxGeometry",
    "Footprint",
    "GoalPolicy",
    "Placement",
    "border_candidates",
    "PlacementTargets",
    "ReorganizationStep",
    "footprint_cells",
    "item_cells",
    "placement_in_robot_frame",
    "plan_item_placement",
    "plan_placement",
    "plan_placement_reference",
    "plan_reorganization",
    "reorganization_grid",
    "subgrid_shape",
    "subgrid_size",
]

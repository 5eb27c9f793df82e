"""One placement planned from the fused occupancy grid (paper 3.2-3.3): Alg. 1 on the grid (goals given
up count as occupied; ``strategy.method = "peg_in_hole"`` keeps its goal and puts the start there), eq. 10
into R, and what shapes the motions there — the start clearance
(``additions.start_clearance``), the seat direction (``additions.seat``) and the hand's finger axis.
Pure: grids, poses and the config in, a :class:`PlacePlan` out.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from cobot_fill.config.models import ScenarioConfig
from cobot_fill.strategy import Placement, PlacementTargets, placement_in_robot_frame, plan_placement, subgrid_size
from cobot_fill.strategy.grid_geometry import (
    finger_axis_in_box,
    pick_finger_axis,
    seat_direction_in_box,
    start_clearance_shift,
)
from cobot_fill.task.poses import hand_rotation


@dataclass(frozen=True)
class PlacePlan:
    """A placement and how to carry it out: the targets in R (the start shifted by the clearance), the
    hand's rotation over the start, where to seat the item after the slide (unit 2-vector in B, or None)
    and the grid it was planned on."""

    placement: Placement
    targets: PlacementTargets
    rotation: NDArray[np.float64]
    seat_b: NDArray[np.float64] | None
    grid: NDArray[np.float64]


def grid_without_goals(grid: NDArray[np.float64], goals: Sequence[tuple[int, int]], size: int) -> NDArray[np.float64]:
    """``grid`` with the D x D subgrids at ``goals`` (top-left cells) marked occupied (a copy if any)."""
    if not goals:
        return grid
    grid = grid.copy()
    for r, c in goals:
        grid[r:r + size, c:c + size] = 1.0
    return grid


def plan_place(grid: NDArray[np.float64], config: ScenarioConfig, *, box_in_robot: NDArray[np.float64],
               camera_in_robot: NDArray[np.float64], excluded_goals: Sequence[tuple[int, int]] = ()
               ) -> tuple[NDArray[np.float64], PlacePlan | None]:
    """(the grid planned on, the plan) for the next item; the plan is None when no subgrid is free."""
    res = config.perception.grid_resolution_m
    items, additions = config.scene.items, config.additions
    grid = grid_without_goals(grid, excluded_goals, subgrid_size(items.diameter_m, res))
    placement = plan_placement(grid, res, items.diameter_m, goal_policy=config.strategy.goal_policy,
                               start_offset_m=config.strategy.start_offset_m, clear_sweep=additions.clear_sweep,
                               push_back_cells=config.strategy.push_back_cells if additions.push_back else 0)
    if placement is None:
        return grid, None
    peg = config.strategy.method == "peg_in_hole"
    if peg:  # the baseline: straight down at the goal
        placement = replace(placement, start_cell=placement.goal_cell, start_xy=placement.goal_xy, direction=None)
    box_in_camera = np.linalg.inv(camera_in_robot) @ box_in_robot
    targets = placement_in_robot_frame(placement, box_in_camera=box_in_camera, camera_in_robot=camera_in_robot)
    if additions.start_clearance:  # peg-in-hole too: its put-down point keeps the same margin
        box = config.scene.box
        shift_b = start_clearance_shift(grid, placement, res, config.task.start_clearance_m,
                                        (box.inner_length_m, box.inner_width_m))
        targets = replace(targets, start_position=targets.start_position + box_in_robot[:3, :3] @ shift_b)
    rotation = hand_rotation(box_in_robot[:2, :2] @ finger_axis_in_box(grid, res, placement))
    seat = seat_direction_in_box(grid, placement) if additions.seat and not peg else None
    return grid, PlacePlan(placement, targets, rotation, seat, grid)


def pick_in_box(item_xy: tuple[float, float], others_xy: Sequence[tuple[float, float]], *,
                box_in_robot: NDArray[np.float64], config: ScenarioConfig
                ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(item centre in R [m], hand rotation) to pick the item at ``item_xy`` in B out of the box, the
    fingers turned where they keep farthest from the other items (``others_xy``) and the walls."""
    items, box = config.scene.items, config.scene.box
    axis_b = pick_finger_axis(item_xy, others_xy, items.diameter_m / 2, (box.inner_length_m, box.inner_width_m))
    rotation_b = box_in_robot[:3, :3]
    position = rotation_b @ np.array([*item_xy, items.height_m / 2]) + box_in_robot[:3, 3]
    return position, hand_rotation(rotation_b[:2, :2] @ axis_b)


__all__ = ["PlacePlan", "grid_without_goals", "pick_in_box", "plan_place"]

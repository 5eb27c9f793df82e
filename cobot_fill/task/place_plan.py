"""One placement planned from the fused occupancy grid (paper 3.2-3.3): Alg. 1 on the grid for the held
item's footprint and orientations (goals given up count as occupied, one-cell gaps closed with
``additions.close_gaps``; ``strategy.method = "peg_in_hole"``
keeps its goal and puts the start there), eq. 10 into R, and what shapes the motions there — the start
clearance (``additions.start_clearance``), the seat direction (``additions.seat``), the hand's finger
axis (a cylinder's along a box diagonal, a carton's across its width at the orientation chosen) and
where the slide should leave the item (:func:`~cobot_fill.strategy.grid_geometry.expected_center_in_box`).
Pure: grids, poses and the config in, a :class:`PlacePlan` out.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from cobot_fill import franka
from cobot_fill.config.models import ScenarioConfig
from cobot_fill.strategy import Placement, PlacementTargets, placement_in_robot_frame, plan_item_placement
from cobot_fill.strategy.grid_geometry import (
    STANDS_ABOVE_M,
    close_single_cell_gaps,
    expected_center_in_box,
    expected_center_on_heights,
    finger_axis_in_box,
    pick_finger_axis,
    plate_points,
    plate_reach_m,
    plates_inside_walls,
    seat_direction_in_box,
    start_clearance_shift,
    surface_under,
    surface_under_plates,
)
from cobot_fill.strategy.hand import HandOutline
from cobot_fill.strategy.layers import Layering, SupportedSlide, plan_on_layers
from cobot_fill.strategy.support import SupportRule
from cobot_fill.task.held_item import FINGER_HALF_WIDTH_M, FINGER_PLATE_M, HeldItem
from cobot_fill.task.poses import hand_rotation

#: Below the wall tops, the finger plates are put down at least this far inside the walls [m].
PLATES_OFF_WALLS_M = 0.002
#: In a layered box, a cylinder's put-down point may move this far across u [m] ...
ACROSS_OFFSETS_M = (0.002, -0.002, 0.004, -0.004)
#: ... when its slide then ends at least this much nearer its goal subgrid's centre [m].
ACROSS_GAIN_M = 0.002


@dataclass(frozen=True)
class PlacePlan:
    """A placement and how to carry it out: the targets in R (the start shifted by the clearance), the
    hand's rotation over the start, where to seat the item after the slide (unit 2-vector in B, or None),
    the grid it was planned on, where the slide should leave the item's centre (in B [m]), the highest
    surface under the item where it is put down, above the floor [m] (0 without a height map), and where
    the TCP is when the item's centre is there (in R [m]: the start target moved by as much)."""

    placement: Placement
    targets: PlacementTargets
    rotation: NDArray[np.float64]
    seat_b: NDArray[np.float64] | None
    grid: NDArray[np.float64]
    expected_xy_b: tuple[float, float]
    start_surface_m: float = 0.0
    expected_tcp: NDArray[np.float64] | None = None
    layer: int = 0
    """The layer the item goes on (0: the floor; ``task.max_layers``)."""
    layer_surface_m: float = 0.0
    """The height of that layer's surface above the floor [m], as the height map shows it."""
    bounded_at_edge: bool = False
    """In a box filled in layers: the slide is stopped at ``expected_tcp``, where the item would leave the
    positions it may stand at (a layer's support, the hand's body clear of the stacks;
    :class:`~cobot_fill.strategy.layers.SupportedSlide`), whether or not ``additions.slide_bound`` is on."""


def grid_without_goals(grid: NDArray[np.float64], goals: Sequence[tuple[tuple[int, int], tuple[int, int]]]
                       ) -> NDArray[np.float64]:
    """``grid`` with the subgrids ``goals`` ((top-left cell, (rows, cols)) each) marked occupied (a copy
    if any)."""
    if not goals:
        return grid
    grid = grid.copy()
    for (r, c), (rows, cols) in goals:
        grid[r:r + rows, c:c + cols] = 1.0
    return grid


def plan_place(grid: NDArray[np.float64], config: ScenarioConfig, held: HeldItem, *,
               box_in_robot: NDArray[np.float64], camera_in_robot: NDArray[np.float64],
               excluded_goals: Sequence[tuple[tuple[int, int], tuple[int, int]]] = (),
               contact_map: tuple[NDArray[np.float64], float] | None = None,
               heights: NDArray[np.float64] | None = None) -> tuple[NDArray[np.float64], PlacePlan | None]:
    """(the grid planned on, the plan) for the ``held`` item; the plan is None when no subgrid is free
    for it in any orientation. ``contact_map``: (heights [m], their cells' size [m]) over the inner floor,
    finer than the grid (the box's height map, :func:`cobot_fill.perception.heightmap.contact_heights`):
    where the slide should leave the item is found on it (the grid's cells place a neighbour's side only
    to half a cell, and know nothing of its height, which says whether the finger plates meet it), else
    on the grid. ``heights``: the box's fused height map on the grid's cells [m] (a box filled in layers,
    ``task.max_layers`` > 1): the item goes on the lowest layer with a supported goal
    (:func:`~cobot_fill.strategy.layers.plan_on_layers`), planned on that layer's grid."""
    res = config.perception.grid_resolution_m
    additions = config.additions
    grid, placement, layer, layer_m, slide = _alg1(grid, config, held, excluded_goals, heights)
    if placement is None:
        return grid, None
    peg = config.strategy.method == "peg_in_hole"
    if peg:  # the baseline: straight down at the goal (where the item may stand: no slide to check)
        placement, slide = placement.dropped_at_goal(), None
    box_in_camera = np.linalg.inv(camera_in_robot) @ box_in_robot
    targets = placement_in_robot_frame(placement, box_in_camera=box_in_camera, camera_in_robot=camera_in_robot)
    box = config.scene.box
    shift_b = np.zeros(3)
    if additions.start_clearance:  # peg-in-hole too: its put-down point keeps the same margin
        shift_b = start_clearance_shift(grid, _swept(placement) if held.is_carton else placement, res,
                                        config.task.start_clearance_m, (box.inner_length_m, box.inner_width_m))
        if held.is_carton and placement.direction is not None:  # only across u: the slide goes along it
            u = np.array([*placement.direction, 0.0])
            shift_b = shift_b - float(shift_b @ u) * u
        if slide is not None and not _stands_shifted(slide, placement, shift_b):
            shift_b = np.zeros(3)  # it would take the item off where it may stand (a layer's gap, a stack's side)
    axis_b = held.finger_axis(placement.yaw_rad) if held.is_carton else finger_axis_in_box(grid, res, placement)
    extent = (held.length_m, held.length_m)
    if held.is_carton:
        extent = (held.length_m, held.width_m) if placement.yaw_rad == 0.0 else (held.width_m, held.length_m)
    fingertips_up = held.height_m - held.grasp_depth_m(config)  # the plates' bottom edge over the item's
    plates_clear_walls = layer_m + fingertips_up > box.wall_height_m
    if not plates_clear_walls:
        # Below the wall tops the finger plates must be put down inside the box, not on a wall's top.
        inside = plates_inside_walls(np.array([placement.start_xy[0] + shift_b[0], placement.start_xy[1] + shift_b[1]]),
                                     axis_b, plate_reach_m(axis_b, extent, circle=not held.is_carton),
                                     FINGER_PLATE_M, FINGER_HALF_WIDTH_M, (box.inner_length_m, box.inner_width_m),
                                     PLATES_OFF_WALLS_M)
        if inside is not None:
            shift_b = shift_b + [*inside, 0.0]
    seat = seat_direction_in_box(grid, placement) if additions.seat and not peg else None
    # The place is where the item's sides meet what it is slid against, not its subgrid's centre (in a
    # mixed box a goal subgrid is seldom blocked on the sides u points to).
    put_down = replace(placement, start_xy=(placement.start_xy[0] + float(shift_b[0]),
                                            placement.start_xy[1] + float(shift_b[1])))
    box_size = (box.inner_length_m, box.inner_width_m)
    rotation = hand_rotation(box_in_robot[:2, :2] @ axis_b)
    seat_travel = config.planning.seat_max_travel_m  # the seating move's own bound
    surface = 0.0
    if contact_map is not None:
        contact, cell = contact_map
        # A carton with its plates, against what stands unshrunk (flat sides meet square); a cylinder alone
        # (its plates stand into the gaps along a diagonal), brushing past a corner it overlaps by a cell.
        shape = (dict(finger_axis=axis_b, plate_m=FINGER_PLATE_M, plate_half_width_m=FINGER_HALF_WIDTH_M,
                      plate_bottom_m=layer_m + fingertips_up, graze_cells=0, plates_clear_walls=plates_clear_walls)
                 if held.is_carton else dict(circle=True, graze_cells=1))
        # On a layer the item meets what stands above the layer's surface.
        floor_above = layer_m + (config.strategy.support.tolerance_m if layer else STANDS_ABOVE_M)
        def expected_from(start: Placement) -> tuple[float, float]:
            return expected_center_on_heights(contact, cell, start, extent, seat_b=seat, box_size_m=box_size,
                                              step_m=cell / 2, seat_max_travel_m=seat_travel,
                                              floor_above_m=floor_above, **shape)

        expected = expected_from(put_down)
        if config.layered and not held.is_carton and put_down.direction is not None:
            # Below the wall tops a cylinder's diagonal plates keep it 2 mm off a wall, and the next one slid
            # past it along its row's 6-cell pitch rides up its side. Put it down a little to either side
            # across u where that brings it nearer its goal subgrid's centre.
            across = np.array([-put_down.direction[1], put_down.direction[0]])
            best = (math.dist(expected, placement.goal_xy), 0.0)
            for offset in ACROSS_OFFSETS_M:
                xy = np.asarray(put_down.start_xy) + offset * across
                if surface_under(contact, cell, tuple(xy), extent, circle=True) > floor_above:
                    continue  # it would land on something there
                if slide is not None and not _stands_shifted(slide, placement, shift_b + [*(offset * across), 0.0]):
                    continue  # or off where it may stand
                moved = expected_from(replace(put_down, start_xy=(float(xy[0]), float(xy[1]))))
                if math.dist(moved, placement.goal_xy) < best[0] - ACROSS_GAIN_M:
                    best, expected = (math.dist(moved, placement.goal_xy), offset), moved
            if best[1]:
                shift_b = shift_b + best[1] * np.array([*across, 0.0])
                put_down = replace(placement, start_xy=(placement.start_xy[0] + float(shift_b[0]),
                                                        placement.start_xy[1] + float(shift_b[1])))
        # What the item, or a finger plate, would land on: a plate's bottom edge meets a neighbour's top
        # when the item is that much lower. The plates are taken a map cell larger all round: a
        # neighbour's edge cells hold its side's points, lower than its top.
        plates = plate_points(axis_b, plate_reach_m(axis_b, extent, circle=not held.is_carton), FINGER_PLATE_M + cell,
                              FINGER_HALF_WIDTH_M + cell, cell / 2)
        surface = max(surface_under(contact, cell, put_down.start_xy, extent, circle=not held.is_carton),
                      surface_under_plates(contact, cell, put_down.start_xy, plates) - fingertips_up)
    else:
        plates = dict(plate_axis=1 if placement.yaw_rad == 0.0 else 0, plate_m=FINGER_PLATE_M) if held.is_carton else {}
        expected = expected_center_in_box(grid, put_down, res, extent, seat_b=seat, box_size_m=box_size,
                                          circle=not held.is_carton, seat_max_travel_m=seat_travel, **plates)
    expected, bounded = _within_standing(expected, put_down.direction, slide)
    # The start target moved as the put-down point was: the clearance, the plates inside the walls, across u.
    targets = replace(targets, start_position=targets.start_position + box_in_robot[:3, :3] @ shift_b)
    to_expected = np.array([expected[0] - put_down.start_xy[0], expected[1] - put_down.start_xy[1], 0.0])
    expected_tcp = targets.start_position + box_in_robot[:3, :3] @ to_expected
    return grid, PlacePlan(placement, targets, rotation, seat, grid, expected, surface, expected_tcp, layer, layer_m,
                           bounded)


def _stands_shifted(slide: SupportedSlide, placement: Placement, shift_b: NDArray[np.float64]) -> bool:
    """Whether the put-down point and the slide's end, both moved by ``shift_b`` (in B [m]: the start
    clearance, a cylinder's offset across u), are still where the item may stand, at the grid's own
    precision (the subgrid position nearest to each: a shift under half a cell keeps the subgrid planned,
    and a carton's subgrid is half a cell larger than the carton all round)."""
    dx, dy = float(shift_b[0]), float(shift_b[1])
    return all(slide.stands_at((x + dx, y + dy), nearest=True) for x, y in (placement.start_xy, slide.end_xy))


def _alg1(grid: NDArray[np.float64], config: ScenarioConfig, held: HeldItem,
          excluded_goals: Sequence[tuple[tuple[int, int], tuple[int, int]]], heights: NDArray[np.float64] | None
          ) -> tuple[NDArray[np.float64], Placement | None, int, float, SupportedSlide | None]:
    """Alg. 1 for :func:`plan_place`: (the grid planned on, the placement or None, its layer, the layer's
    surface [m], its checked slide or None), on the occupancy grid (goals given up occupied, one-cell gaps
    closed) or, in a box filled in layers, on the lowest surface with an admissible goal, the hand's body
    clear of the stacks (:func:`~cobot_fill.strategy.layers.plan_on_layers`)."""
    res, additions = config.perception.grid_resolution_m, config.additions
    grid = grid_without_goals(grid, excluded_goals)
    if additions.close_gaps:
        grid = close_single_cell_gaps(grid)
    options = dict(goal_policy=config.strategy.goal_policy, start_offset_m=config.strategy.start_offset_m,
                   clear_sweep=additions.clear_sweep,
                   push_back_cells=config.strategy.push_back_cells if additions.push_back else 0,
                   near_start=additions.near_start)
    if heights is None or not config.layered:
        return grid, plan_item_placement(grid, res, held.footprint(res), **options), 0, 0.0, None
    hand = HandOutline(franka.hand_bottom_over_item_bottom_m(held.height_m, held.grasp_depth_m(config)))
    on_layer = plan_on_layers(grid, heights, res, held.footprint(res), held.height_m, layering_of(config),
                              hand=hand, **options)
    if on_layer is None:
        return grid, None, 0, 0.0, None
    return on_layer.grid, on_layer.placement, on_layer.layer, on_layer.surface_m, on_layer.slide


def _within_standing(expected: tuple[float, float], direction: tuple[float, float] | None,
                     slide: SupportedSlide | None) -> tuple[tuple[float, float], bool]:
    """(``expected``, whether the task must bound the slide there): where the slide leaves the item's centre
    (in B [m], found on the finer height map), not past the slide's end on each axis where the slide is
    bounded at the edge of the positions the item may stand at (a layer's support, the hand's body clear:
    :attr:`~cobot_fill.strategy.layers.SupportedSlide.bounded_axes`), however far the contact lies. On the
    other axes the slide ends on what stands, and the finer map places that contact within a cell of the
    grid's: it is kept. No slide, or none checked: unchanged, not bounded."""
    if slide is None or direction is None:
        return expected, False
    result = list(expected)
    for axis in slide.bounded_axes:
        if abs(direction[axis]) > 1e-9 and (result[axis] - slide.end_xy[axis]) * direction[axis] > 0.0:
            result[axis] = slide.end_xy[axis]
    kept = (float(result[0]), float(result[1]))
    return kept, slide.bounded or kept != expected


def layering_of(config: ScenarioConfig) -> Layering:
    """How the scenario's box is filled in layers (:class:`~cobot_fill.strategy.layers.Layering`)."""
    support = config.strategy.support
    return Layering(config.fill_height_m, config.task.max_layers, config.scene.items.min_height_m,
                    SupportRule(support.min_share, support.tolerance_m, support.com_margin_m))


def _swept(placement: Placement) -> Placement:
    """The placement with its start subgrid grown to the rectangle the item sweeps from start to goal: a
    carton slid past a neighbour's corner must clear it all the way, not only where it is put down (the
    seat brings it back against the neighbour after the slide)."""
    (rg, cg), (rs, cs), (rows, cols) = placement.goal_cell, placement.start_cell, placement.size_rc
    corner = (min(rg, rs), min(cg, cs))
    size = (abs(rg - rs) + rows, abs(cg - cs) + cols)
    return replace(placement, start_cell=corner, size_rc=size)


def pick_in_box(item_xy: tuple[float, float], others_xy: Sequence[tuple[float, float]], *,
                box_in_robot: NDArray[np.float64], config: ScenarioConfig
                ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(item centre in R [m], hand rotation) to pick the item at ``item_xy`` in B out of the box, the
    fingers turned where they keep farthest from the other items (``others_xy``) and the walls."""
    kind, box = config.scene.items.item_kinds[0], config.scene.box  # the box's items are of the first kind
    axis_b = pick_finger_axis(item_xy, others_xy, kind.width_m / 2, (box.inner_length_m, box.inner_width_m))
    rotation_b = box_in_robot[:3, :3]
    position = rotation_b @ np.array([*item_xy, kind.height / 2]) + box_in_robot[:3, 3]
    return position, hand_rotation(rotation_b[:2, :2] @ axis_b)


__all__ = ["PlacePlan", "grid_without_goals", "layering_of", "pick_in_box", "plan_place"]

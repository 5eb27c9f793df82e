"""Closing the finger plate's gap (task/finger_gap.py): where the plan pushes, and where it cannot; the
footprints the planner then plans cartons with (task/place_context.py)."""

from __future__ import annotations

import numpy as np
import pytest

from cobot_fill.config import parse_scenario
from cobot_fill.task.finger_gap import gap_push_in_box
from cobot_fill.task.held_item import HeldItem
from cobot_fill.task.place_context import PlaceContext, min_gap_cells, plans_with_plates

RES = 0.01
BOX = (0.305, 0.245)
CARTON = (0.100, 0.055)  # yaw 0: its length along x, the fingers along y


def _grid() -> np.ndarray:
    grid = np.zeros((24, 30))
    grid[0:6, 0:10] = 1.0  # a carton against the -y wall, y in [0, 0.055] (its last row half covered)
    return grid


def test_a_carton_let_go_a_plate_off_its_neighbour_is_pushed_towards_it():
    """Let go 5 mm off the carton at y = 0.055 (its centre at 0.0875): pushed -y; the same carton 3 cm
    further off has no gap to close."""
    push = gap_push_in_box(_grid(), RES, BOX, (0.05, 0.06 + 0.0275), CARTON, np.array([0.0, 1.0]))
    assert push == pytest.approx([0.0, -1.0])
    assert gap_push_in_box(_grid(), RES, BOX, (0.05, 0.09 + 0.0275), CARTON, np.array([0.0, 1.0])) is None


def test_a_wall_is_a_neighbour_and_no_room_for_the_paddle_is_no_push():
    """Against the +y wall (5 mm off it): pushed +y. With a neighbour 5 mm off either side the paddle has no
    room on the far side: no push. Across the fingers (along x) nothing is pushed however near it stands."""
    grid = np.zeros((24, 30))
    assert gap_push_in_box(grid, RES, BOX, (0.15, 0.245 - 0.005 - 0.0275), CARTON, np.array([0.0, 1.0])) == (
        pytest.approx([0.0, 1.0]))
    sandwich = np.zeros((24, 30))
    sandwich[0:6, 0:30] = 1.0
    sandwich[13:24, 0:30] = 1.0  # free rows 6..12: y in [0.06, 0.13), the carton at [0.065, 0.12]
    assert gap_push_in_box(sandwich, RES, BOX, (0.15, 0.0925), CARTON, np.array([0.0, 1.0])) is None
    beside = np.zeros((24, 30))
    beside[:, 0:10] = 1.0  # a neighbour at x < 0.10, the carton 5 mm off it along x
    assert gap_push_in_box(beside, RES, BOX, (0.155, 0.15), CARTON, np.array([0.0, 1.0])) is None


def test_the_gap_is_closed_on_one_layer_only_and_plans_follow():
    """With the gap closed the planner plans a 55 mm carton 1 mm larger all round (57 mm: 6 cells), not
    with its plates (a plate's 5 mm each side: 65 mm, 7 cells); in a box filled in layers, and with the
    addition off, with its plates."""
    one = parse_scenario({})
    layered = parse_scenario({"task": {"max_layers": 2}, "scene": {"box": {"wall_height_m": 0.08,
                                                                             "fill_height_m": 0.13}}})
    off = parse_scenario({"additions": {"close_finger_gap": False}})
    assert plans_with_plates(one) is False and plans_with_plates(layered) and plans_with_plates(off)
    carton = HeldItem("carton", 0.100, 0.055, 0.055)
    assert PlaceContext.of(one).footprint(carton).width_m == pytest.approx(0.057)
    assert PlaceContext.of(off).footprint(carton).width_m == pytest.approx(0.065)
    assert PlaceContext.of(layered).footprint(carton).width_m == pytest.approx(0.065)
    assert PlaceContext.of(parse_scenario({"strategy": {"carton_margin_m": None}})).footprint(carton).width_m == (
        pytest.approx(0.065))  # half a cell all round, and the gap closed
    assert min_gap_cells(one) == 6  # the default catalogue: 6 cm cylinders


def test_a_carton_planned_without_its_plates_still_needs_their_room_between_two_neighbours():
    """A lane 7 cells wide between two neighbours along the finger axis holds a 65 mm carton planned
    without its plates (67 mm: 7 cells), not the carton and its plates (75 mm: 8 cells): not admissible;
    8 cells are (at both positions the plated window covers). Along the carton's length no plates stand."""
    from cobot_fill.task.finger_gap import plate_room

    grid = np.zeros((24, 30))
    grid[0:12, 0:10] = 1.0
    grid[19:24, 0:10] = 1.0  # free rows 12..18 at x < 0.10
    yaw0 = (0.122, 0.067)  # a 120 x 65 mm carton, 1 mm all round: 13 columns x 7 rows, fingers along y
    assert not plate_room(grid, RES, 0.065, 0.001)(yaw0)[12, 0]
    assert plate_room(grid, RES, 0.065, 0.001)(yaw0)[12, 10]  # beyond the neighbours the lane is open
    grid[19, 0:10] = 0.0  # 8 free rows: the plated window at rows 12..19 covers the subgrid at 12 and at 13
    room = plate_room(grid, RES, 0.065, 0.001)(yaw0)
    assert room[12, 0] and room[13, 0] and not room[11, 0]
    turned = (0.067, 0.122)  # yaw pi/2: 7 columns x 13 rows, fingers along x
    lane = np.zeros((24, 30))
    lane[:, 0:5] = 1.0
    lane[:, 12:30] = 1.0  # free columns 5..11: 7
    assert not plate_room(lane, RES, 0.065, 0.001)(turned)[0, 5]
    lane[:, 12] = 0.0
    assert plate_room(lane, RES, 0.065, 0.001)(turned)[0, 5]


def test_a_plan_that_ends_in_a_free_subgrid_takes_it_as_its_goal():
    """The plan of a carton whose slide is expected to end away from its goal: with the subgrid at the
    expected end free, that subgrid becomes the goal (the expected end at its centre); with it occupied, or
    on a layered box, the plan is left as it is (the check of the rule)."""
    from dataclasses import replace

    from cobot_fill.task.place_plan import _goal_reached, plan_place

    config = parse_scenario({"scene": {"box": {"inner_length_m": 0.305, "inner_width_m": 0.245}}})
    context = PlaceContext.of(config)
    grid = np.zeros((24, 30))
    camera = np.eye(4)
    camera[:3, 3] = [0.45, -0.1, 1.1]
    _, plan = plan_place(grid, context, HeldItem("carton", 0.10, 0.055, 0.055, 0), box_in_robot=np.eye(4),
                         camera_in_robot=camera)
    rows, cols = plan.placement.size_rc
    away = replace(plan, expected_xy_b=((10 + cols / 2) * RES + 0.003, (8 + rows / 2) * RES))
    reached = _goal_reached(grid, context, away)
    assert reached.placement.goal_cell == (8, 10) and reached.placement.start_cell == plan.placement.start_cell
    assert reached.placement.goal_xy == pytest.approx(((10 + cols / 2) * RES, (8 + rows / 2) * RES))
    grid[9, 12] = 0.9  # something in that subgrid
    assert _goal_reached(grid, context, away) is None
    layered = PlaceContext.of(parse_scenario({"task": {"max_layers": 2}, "scene": {"box": {
        "wall_height_m": 0.08, "fill_height_m": 0.13}}}))
    assert _goal_reached(np.zeros((24, 30)), layered, away) is None


def test_a_cylinder_on_its_side_is_planned_with_its_plates_and_never_pushed_after_its_release():
    """A cylinder picked up again lying (``HeldItem.rolls``): the carton of its outline, 6 cm by its 6 cm length,
    held by its flat ends; planned with the plates across its length (6 x 7 cells, no margin: its long sides
    are round) and no push after the release, which would roll it. The check of the check: the same outline
    as a plain carton gets the margin, is planned without its plates, and is pushed to close their gap."""
    from dataclasses import replace

    from cobot_fill.perception.belt_item import BeltItem
    from cobot_fill.task.place_plan import plan_place

    config = parse_scenario({})
    assert not plans_with_plates(config)  # the default: the paddle closes a carton's gap after its release
    kind = config.scene.items.item_kinds[0]
    found = BeltItem("rectangle", 0.058, 0.063, 0.059, np.array([0.3, 0.1, 0.059]), 0.2, 300, lying=True)
    lying = HeldItem.lying_cylinder(kind, found)
    assert lying.rolls and lying.is_carton and lying.kind is None
    assert (lying.length_m, lying.width_m, lying.height_m) == (kind.diameter_m, kind.height, kind.diameter_m)
    assert lying.center_in_robot[2] == pytest.approx(0.059 - kind.diameter_m / 2) and lying.yaw_rad == 0.2
    across = HeldItem.lying_cylinder(kind, found, 0.035)  # held across its round side, 35 mm below its top
    assert (across.length_m, across.width_m) == (kind.height, kind.diameter_m) and across.rolls
    assert across.grasp_depth_m(config) == 0.035 == PlaceContext.of(config).grasp_depth_m(across)
    assert lying.grasp_depth_m(config) == PlaceContext.of(config).grasp_depth_m(lying) < 0.03  # its kind's
    footprint = lying.footprint(RES, plates=False)
    assert (footprint.length_m, footprint.width_m) == pytest.approx((0.06, 0.07))
    camera = np.eye(4)
    camera[:3, 3] = [0.45, -0.1, 1.1]
    context = PlaceContext.of(config)
    _, plan = plan_place(np.zeros((24, 30)), context, lying, box_in_robot=np.eye(4), camera_in_robot=camera)
    assert plan is not None and plan.gap_push_b is None
    plain = replace(lying, rolls=False)
    assert plain.footprint(RES, plates=False).width_m == pytest.approx(0.07)  # margin, and no plates
    assert plain.footprint(RES, plates=False).length_m == pytest.approx(0.07)
    _, pushed = plan_place(np.zeros((24, 30)), context, plain, box_in_robot=np.eye(4), camera_in_robot=camera)
    assert pushed is not None and pushed.gap_push_b is not None

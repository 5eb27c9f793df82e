"""Alg. 2 (items reorganizing), the footprint of items, the idealized slide, and eq. 10."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cobot_fill.strategy import footprint_cells, placement_in_robot_frame, plan_placement, plan_reorganization
from cobot_fill.strategy.ideal import footprint_is_free, slide_until_contact
from cobot_fill.strategy.reorganize import match_reorganized

RES = 0.01
ITEM = 0.06
SHAPE = (24, 30)  # a 0.30 x 0.24 m box floor


def grid_of(items, shape=SHAPE):
    grid = np.zeros(shape)
    for xy in items:
        grid[footprint_cells(shape, RES, xy, ITEM)] = 1.0
    return grid


def bounding_area(items):
    xs = [x for x, _ in items]
    ys = [y for _, y in items]
    return (max(xs) - min(xs) + ITEM) * (max(ys) - min(ys) + ITEM)


def test_footprint_of_a_disc_covers_its_area():
    mask = footprint_cells(SHAPE, RES, (0.10, 0.10), ITEM)
    assert mask.sum() * RES**2 >= math.pi * 0.03**2
    assert mask.sum() <= 6 * 6 + 4 * 6  # at most a 8 x 8 square less its corners: it is a disc
    square = footprint_cells(SHAPE, RES, (0.10, 0.10), ITEM, shape="square")
    assert square.sum() == 36
    with pytest.raises(ValueError, match="shape"):
        footprint_cells(SHAPE, RES, (0.1, 0.1), ITEM, shape="hexagon")


def reorganize_ideally(items, **kwargs):
    """Run Alg. 2 to the end, executing each move ideally (lift, put down at the start, slide until
    contact on the other items). Returns the final items, the number of moves and whether every start
    was physically free of the other items."""
    items = list(items)
    reorganized: list[tuple[float, float]] = []
    moves = 0
    starts_free = True
    while (step := plan_reorganization(grid_of(items), RES, ITEM, items, reorganized, match_tolerance=0.01,
                                       **kwargs)) is not None:
        moves += 1
        assert moves <= len(items), "every item is reorganized once"
        others = grid_of([xy for k, xy in enumerate(items) if k != step.item_index])
        starts_free &= footprint_is_free(others, RES, step.placement.start_xy, ITEM)
        final = slide_until_contact(others, RES, step.placement.start_xy, step.placement.direction, ITEM)
        items[step.item_index] = final
        reorganized.append(final)
    return items, moves, starts_free


def test_scattered_items_are_compacted_into_the_corner_in_three_moves():
    """The paper's Fig. 11: three items lie scattered; each reorganizing move slides one into the packed
    corner; after three moves all three are reorganized and the occupied rectangle shrank."""
    scattered = [(0.24, 0.18), (0.20, 0.10), (0.25, 0.04)]
    items, moves, starts_free = reorganize_ideally(scattered)
    assert moves == 3
    assert starts_free
    assert bounding_area(items) <= 0.7 * bounding_area(scattered)
    # Packed against the origin corner, along the y = 0 wall.
    assert min(x for x, _ in items) == pytest.approx(0.03, abs=0.002)
    assert max(y for _, y in items) == pytest.approx(0.03, abs=0.002)
    for a in range(3):
        for b in range(a + 1, 3):
            assert math.dist(items[a], items[b]) >= ITEM - 0.002  # no overlap


def test_paper_og_star_can_plan_onto_an_item_not_yet_moved_and_the_option_prevents_it():
    """OG* removes every detected item (paper), so a start may lie on an item that is still there;
    ``others_as_obstacles`` keeps those items in OG* and every start is free."""
    scattered = [(0.21, 0.17), (0.12, 0.09), (0.25, 0.05)]
    _, _, paper_starts_free = reorganize_ideally(scattered)
    items, moves, starts_free = reorganize_ideally(scattered, others_as_obstacles=True)
    assert not paper_starts_free
    assert starts_free and moves == 3
    assert bounding_area(items) <= 0.5 * bounding_area(scattered)


def test_an_item_moved_by_a_human_is_not_reorganized_any_more():
    reorganized = [(0.03, 0.03), (0.09, 0.03)]
    moved = [(0.03, 0.03), (0.20, 0.15)]  # the human took the second one elsewhere
    assert match_reorganized(moved, reorganized, 0.01) == [True, False]
    step = plan_reorganization(grid_of(moved), RES, ITEM, moved, reorganized, match_tolerance=0.01)
    assert step is not None and step.item_index == 1
    # OG* holds the reorganized item, not the one to move: the goal is next to the first item.
    assert step.placement.goal_cell == (0, 6)
    assert step.grid[footprint_cells(SHAPE, RES, moved[1], ITEM)].max() == 0.0


def test_everything_reorganized_gives_none_and_bad_inputs_raise():
    items = [(0.03, 0.03), (0.09, 0.03)]
    assert plan_reorganization(grid_of(items), RES, ITEM, items, items, match_tolerance=0.005) is None
    with pytest.raises(ValueError, match="match_tolerance"):
        plan_reorganization(grid_of(items), RES, ITEM, items, [], match_tolerance=0.0)
    with pytest.raises(ValueError, match="detected_items"):
        plan_reorganization(grid_of(items), RES, ITEM, [(0.1, float("nan"))], [], match_tolerance=0.01)


def test_slide_stops_per_axis_like_iteration_6():
    """A diagonal slide towards a corner whose x path is blocked by an item stops x at the item and keeps
    going along y to the wall."""
    grid = grid_of([(0.03, 0.10)])  # an item against the x = 0 wall, above the corner slot
    final = slide_until_contact(grid, RES, (0.15, 0.15), (-math.sqrt(0.5), -math.sqrt(0.5)), ITEM)
    assert final[1] == pytest.approx(0.03, abs=0.002)  # reached the y = 0 wall
    assert final[0] >= 0.03  # x stopped when it touched the item or the corner


def rot_z(yaw):
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def test_equation_10_chains_camera_box_and_item_frames():
    placement = plan_placement(np.zeros(SHAPE), RES, ITEM)
    camera_in_robot = np.eye(4)
    camera_in_robot[:3, :3] = np.diag([1.0, -1.0, -1.0])  # looking down
    camera_in_robot[:3, 3] = [0.45, -0.1, 1.1]
    box_in_robot = np.eye(4)
    box_in_robot[:3, :3] = rot_z(0.6)
    box_in_robot[:3, 3] = [0.35, -0.02, 0.01]
    box_in_camera = np.linalg.inv(camera_in_robot) @ box_in_robot
    targets = placement_in_robot_frame(placement, box_in_camera=box_in_camera, camera_in_robot=camera_in_robot,
                                       height_m=0.03)
    expected_goal = box_in_robot[:3, :3] @ [0.03, 0.03, 0.03] + box_in_robot[:3, 3]
    np.testing.assert_allclose(targets.goal_position, expected_goal, atol=1e-12)
    expected_start = box_in_robot[:3, :3] @ [0.09, 0.09, 0.03] + box_in_robot[:3, 3]
    np.testing.assert_allclose(targets.start_position, expected_start, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(targets.direction), 1.0)
    np.testing.assert_allclose(targets.direction, (targets.goal_position - targets.start_position)
                               / np.linalg.norm(targets.goal_position - targets.start_position), atol=1e-12)
    with pytest.raises(ValueError, match="camera_in_robot"):
        placement_in_robot_frame(placement, box_in_camera=box_in_camera, camera_in_robot=np.ones((4, 4)))

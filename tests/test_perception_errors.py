"""Injected perception errors (``perception.error``) and the peg-in-hole baseline's plan: pure, no simulator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cobot_fill.config import ConfigError, parse_scenario
from cobot_fill.perception import Perception
from cobot_fill.perception.aruco import MarkerDetection
from cobot_fill.perception.box_detection import BoxDetection
from cobot_fill.perception.error_injection import PerceptionErrors
from cobot_fill.task.held_item import HeldItem
from cobot_fill.task.place_plan import plan_place

CYLINDER = HeldItem("cylinder", 0.06, 0.06, 0.06, 0)


def _box(yaw: float = 0.3, center=(0.5, 0.1)) -> BoxDetection:
    c, s = math.cos(yaw), math.sin(yaw)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    half = np.array([0.1625, 0.1325, 0.0])
    pose = np.eye(4)
    pose[:3, :3] = rotation
    pose[:3, 3] = np.array([*center, 0.01]) - rotation @ half  # B at the inner corner
    signs = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]])
    corners = np.array([[*center]] * 4) + (signs * half[:2]) @ rotation[:2, :2].T
    return BoxDetection(pose, tuple(center), yaw, corners, 100, 0.001)


def _marker() -> MarkerDetection:
    pick = np.eye(4)
    pick[:3, 3] = [0.35, -0.4, 0.05]
    return MarkerDetection(7, np.zeros((4, 2)), np.eye(4), pick.copy(), pick.copy(), 0.1)


def _errors(**values) -> PerceptionErrors:
    return PerceptionErrors(parse_scenario({"perception": {"error": values}}).perception.error, 3, (24, 30))


def test_the_box_offset_moves_the_pose_rigidly_about_its_centre():
    errors = _errors(box_xy_std_m=0.01, box_yaw_std_rad=0.05)
    drawn = errors.begin_iteration()
    box = _box()
    moved = errors.box(box)
    assert drawn.box_dxy_m != (0.0, 0.0) and drawn.box_dyaw_rad != 0.0
    np.testing.assert_allclose(np.array(moved.center_xy) - box.center_xy, drawn.box_dxy_m, atol=1e-12)
    assert moved.yaw_rad == pytest.approx(box.yaw_rad + drawn.box_dyaw_rad)
    # The box's centre, seen from B, stays where it was: a rigid motion of the whole box.
    half = np.array([0.1625, 0.1325, 0.01])
    np.testing.assert_allclose(moved.box_in_robot[:3, :3] @ (half - [0, 0, 0.01]) + moved.box_in_robot[:3, 3],
                               [*moved.center_xy, 0.01], atol=1e-12)
    np.testing.assert_allclose(moved.corners_xy.mean(axis=0), moved.center_xy, atol=1e-12)
    assert np.allclose(moved.box_in_robot[:3, :3].T @ moved.box_in_robot[:3, :3], np.eye(3))
    assert errors.box(box) is not box  # the same offset all iteration long
    np.testing.assert_allclose(errors.box(box).box_in_robot, moved.box_in_robot)


def test_errors_are_seeded_per_iteration_and_off_by_default():
    a, b = _errors(box_xy_std_m=0.004), _errors(box_xy_std_m=0.004)
    draws_a = [a.begin_iteration().box_dxy_m for _ in range(5)]
    assert draws_a == [b.begin_iteration().box_dxy_m for _ in range(5)]
    assert len(set(draws_a)) == 5
    spread = np.std([a.begin_iteration().box_dxy_m for _ in range(4000)])
    assert spread == pytest.approx(0.004, rel=0.05)
    config = parse_scenario({})
    assert not config.perception.error.enabled
    perception = Perception(config)
    assert perception.errors is None and perception.begin_iteration() is None


def test_marker_offset_moves_the_pick_pose_only_in_xy():
    errors = _errors(marker_xy_std_m=0.003)
    drawn = errors.begin_iteration()
    marker = _marker()
    moved = errors.marker(marker)
    np.testing.assert_allclose(moved.pick_in_robot[:3, 3] - marker.pick_in_robot[:3, 3], [*drawn.marker_dxy_m, 0.0])
    np.testing.assert_allclose(moved.pick_in_robot[:3, :3], marker.pick_in_robot[:3, :3])


def test_grid_flips_the_drawn_share_of_cells():
    errors = _errors(grid_flip_fraction=0.1)
    drawn = errors.begin_iteration()
    grid = np.full((24, 30), 0.2)
    seen = errors.grid(grid)
    flipped = np.isclose(seen, 0.8)
    assert flipped.sum() == drawn.flipped_cells
    assert 0.05 < drawn.flipped_cells / grid.size < 0.15
    assert np.all(np.isclose(seen[~flipped], 0.2))


def test_the_grid_is_fused_in_the_box_as_measured_and_the_robot_acts_on_the_offset_one(monkeypatch):
    config = parse_scenario({"perception": {"error": {"box_xy_std_m": 0.01}}})
    perception = Perception(config, seed=1)
    measured = _box()
    monkeypatch.setattr(perception.box_detector, "detect", lambda frame, previous=None: measured)
    seen: list[np.ndarray] = []
    monkeypatch.setattr(perception.grid, "update", lambda frames, pose: seen.append(pose) or "update")
    perception.begin_iteration()
    acting = perception.detect_box(None)
    assert acting is not measured and perception.last_box is measured
    assert not np.allclose(acting.box_in_robot, measured.box_in_robot)
    perception.update_grid([None], acting)
    np.testing.assert_array_equal(seen[-1], measured.box_in_robot)
    # A check of the check: without the pairing the grid would have been fused in the offset frame.
    perception.begin_iteration()
    perception.update_grid([None], acting)
    np.testing.assert_array_equal(seen[-1], acting.box_in_robot)


@pytest.mark.parametrize("key, value, reason", [
    ("box_xy_std_m", -0.001, "greater than or equal to 0"),
    ("grid_flip_fraction", 1.5, "less than or equal to 1"),
    ("box_yaw_std_rad", float("nan"), "finite"),
    ("marker_std_m", 0.001, "unknown key"),
])
def test_bad_error_values_name_the_key(key, value, reason):
    with pytest.raises(ConfigError) as error:
        parse_scenario({"perception": {"error": {key: value}}})
    assert f"perception.error.{key}" in str(error.value) and reason in str(error.value)


def test_peg_in_hole_plans_straight_down_at_the_goal(config):
    grid = np.zeros((24, 30))
    box = np.eye(4)
    camera = np.eye(4)
    camera[:3, 3] = [0.45, -0.1, 1.1]
    _, slide = plan_place(grid, config, CYLINDER, box_in_robot=box, camera_in_robot=camera)
    peg_config = parse_scenario({"strategy": {"method": "peg_in_hole"}})
    _, peg = plan_place(grid, peg_config, CYLINDER, box_in_robot=box, camera_in_robot=camera)
    assert slide.placement.direction is not None
    assert peg.placement.goal_cell == slide.placement.goal_cell
    assert peg.placement.start_cell == peg.placement.goal_cell and peg.placement.direction is None
    assert peg.targets.direction is None and peg.seat_b is None
    np.testing.assert_allclose(peg.targets.goal_position, slide.targets.goal_position)
    # The put-down point is the goal, kept the start clearance (4 mm) off the corner walls, diagonally.
    shift = peg.targets.start_position - peg.targets.goal_position
    np.testing.assert_allclose(shift, [0.004 / np.sqrt(2), 0.004 / np.sqrt(2), 0.0], atol=1e-9)
    bare = parse_scenario({"strategy": {"method": "peg_in_hole"}, "additions": {"start_clearance": False}})
    _, bare_peg = plan_place(grid, bare, CYLINDER, box_in_robot=box, camera_in_robot=camera)
    np.testing.assert_allclose(bare_peg.targets.start_position, bare_peg.targets.goal_position)

"""The box's geometry in one place (``cobot_fill/strategy/box.py``): which points lie over the floor at
which margin and edges, the two grid shapes on and just off a multiple of the resolution, the transforms
between R and B (round trips, and the same bits as the hand-written forms they replaced), and the
constructor from a config's box section."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from cobot_fill.config import load_scenario, parse_scenario
from cobot_fill.strategy.box import BoxGeometry, as_box, pose_matrix

ROOT = Path(__file__).resolve().parents[1]
BOX = BoxGeometry(0.305, 0.245, wall_height_m=0.04, wall_thickness_m=0.01, floor_thickness_m=0.01,
                  fill_height_m=0.04)


def random_pose(rng: np.random.Generator, *, upright: bool = False) -> np.ndarray:
    """A T_B^R: a yaw about R's z, tilted a little unless ``upright``, anywhere within a metre."""
    yaw = rng.uniform(-math.pi, math.pi)
    c, s = math.cos(yaw), math.sin(yaw)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    if not upright:
        axis = rng.normal(size=3)
        angle = rng.uniform(0.0, 0.2)
        k = axis / np.linalg.norm(axis)
        cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
        rotation = rotation @ (np.eye(3) + math.sin(angle) * cross + (1 - math.cos(angle)) * cross @ cross)
    return pose_matrix(rotation, rng.uniform(-1.0, 1.0, 3))


# ----- the inner floor -----

@pytest.mark.parametrize(("edges", "on_low", "on_high"), [("closed", True, True), ("open", False, False),
                                                          ("half_open", True, False)])
def test_a_point_on_an_edge_is_in_as_the_edges_say(edges, on_low, on_high):
    assert BOX.contains((0.0, 0.1), edges=edges) is on_low
    assert BOX.contains((0.1, 0.0), edges=edges) is on_low
    assert BOX.contains((0.305, 0.1), edges=edges) is on_high
    assert BOX.contains((0.1, 0.245), edges=edges) is on_high
    assert BOX.contains((0.1, 0.1), edges=edges) is True


def test_a_margin_grows_the_floor_and_a_negative_one_insets_it():
    assert not BOX.contains((-0.004, 0.1)) and BOX.contains((-0.004, 0.1), 0.005)
    assert BOX.contains((0.305 + 0.005, 0.245 + 0.005), 0.005) and not BOX.contains((0.3101, 0.1), 0.005)
    assert BOX.contains((0.002, 0.1)) and not BOX.contains((0.002, 0.1), -0.003)
    assert BOX.contains((0.003, 0.1), -0.003) and not BOX.contains((0.003, 0.1), -0.003, edges="open")
    # The inset edges are exactly the hand-written ones: x >= m and x < L - m.
    m = 0.003
    assert BOX.contains((0.305 - m - 1e-12, 0.1), -m, edges="half_open")
    assert not BOX.contains((0.305 - m, 0.1), -m, edges="half_open")


def test_many_points_give_an_array_and_a_margin_per_point_is_taken():
    points = np.array([[0.1, 0.1, 0.0], [-0.02, 0.1, 0.5], [0.4, 0.1, 0.0]])
    np.testing.assert_array_equal(BOX.contains(points), [True, False, False])
    np.testing.assert_array_equal(BOX.contains(points, np.array([0.0, 0.03, 0.03])), [True, True, False])
    assert BOX.contains(np.zeros((0, 3))).shape == (0,)
    with pytest.raises(ValueError, match="edges"):
        BOX.contains((0.1, 0.1), edges="shut")


def test_the_corners_go_round_from_the_origin_and_follow_the_margin():
    np.testing.assert_array_equal(BOX.corners_xy(), [[0.0, 0.0], [0.305, 0.0], [0.305, 0.245], [0.0, 0.245]])
    np.testing.assert_array_equal(BOX.corners_xy(-0.03), [[0.03, 0.03], [0.305 - 0.03, 0.03],
                                                          [0.305 - 0.03, 0.245 - 0.03], [0.03, 0.245 - 0.03]])
    assert BOX.contains(BOX.corners_xy(0.01), 0.01).all() and not BOX.contains(BOX.corners_xy(0.01)).any()
    assert BOX.size_xy == (0.305, 0.245) and BOX.center_xy == (0.1525, 0.1225)
    assert BOX.area_m2 == 0.305 * 0.245 and not BOX.is_square and BoxGeometry(0.24, 0.24).is_square


# ----- the grid over it -----

@pytest.mark.parametrize(("length", "width", "resolution", "whole", "cover"), [
    (0.30, 0.24, 0.01, (24, 30), (24, 30)),        # on a multiple: both the same
    (0.31, 0.25, 0.01, (25, 31), (25, 31)),        # 0.31 / 0.01 = 31.000000000000004
    (0.29, 0.07, 0.01, (7, 29), (7, 29)),          # 0.29 / 0.01 = 28.999999999999996: still 29
    (0.30 + 1e-12, 0.24 - 1e-12, 0.01, (24, 30), (24, 30)),  # within the tolerance: on the multiple
    (0.305, 0.245, 0.01, (24, 30), (25, 31)),      # half a cell over: 30 whole cells, 31 cover
    (0.3001, 0.2401, 0.01, (24, 30), (25, 31)),    # just off a multiple: the partial cell covers
    (0.305, 0.245, 0.002, (122, 152), (123, 153)),  # the default box's 2 mm height map
])
def test_the_whole_cells_and_the_covering_cells(length, width, resolution, whole, cover):
    box = BoxGeometry(length, width)
    assert box.grid_shape(resolution) == whole
    assert box.cover_shape(resolution) == cover


def test_the_whole_cell_check_fails_on_a_rule_without_the_tolerance():
    """The check of the check: the plain floor (no tolerance) loses a cell of a 0.29 m side at 1 cm
    (0.29 / 0.01 = 28.999999999999996), and the shape test above would catch it."""
    def naive(length: float, width: float, resolution: float) -> tuple[int, int]:
        return (math.floor(width / resolution), math.floor(length / resolution))

    assert naive(0.29, 0.07, 0.01) != (7, 29)
    assert BoxGeometry(0.29, 0.07).grid_shape(0.01) == (7, 29)


def test_every_scene_keeps_its_grid_shapes():
    """The rules each site used before: the grid floor(side / res + 1e-9), the 2 mm height map
    ceil(side / res - 1e-9); they differ (a different quantity, the module docstring) where a side is
    not a whole number of cells, e.g. the default box."""
    differ = set()
    for path in sorted((ROOT / "scenes").glob("*.toml")):
        config = load_scenario(path)
        box, res = BoxGeometry.from_config(config.scene.box), config.perception.grid_resolution_m
        length, width = box.size_xy
        assert box.grid_shape(res) == (int(math.floor(width / res + 1e-9)), int(math.floor(length / res + 1e-9)))
        assert box.cover_shape(0.002) == (int(math.ceil(width / 0.002 - 1e-9)), int(math.ceil(length / 0.002 - 1e-9)))
        if box.grid_shape(0.002) != box.cover_shape(0.002):
            differ.add(path.stem)
    assert "default" in differ and "collaborative" not in differ  # 0.305 x 0.245 against 0.31 x 0.25


def test_bad_sizes_and_resolutions_are_refused_by_name():
    with pytest.raises(ValueError, match="inner_width_m"):
        BoxGeometry(0.3, 0.0)
    with pytest.raises(ValueError, match="wall_height_m"):
        BoxGeometry(0.3, 0.2, wall_height_m=-0.01)
    with pytest.raises(ValueError, match="resolution_m"):
        BOX.grid_shape(math.nan)
    with pytest.raises(ValueError, match="resolution_m"):
        BOX.cover_shape(0.0)


# ----- between R and B -----

def test_the_transforms_go_there_and_back():
    rng = np.random.default_rng(0)
    for _ in range(50):
        box_in_robot = random_pose(rng)
        points = rng.uniform(-0.5, 0.5, (20, 3))
        np.testing.assert_allclose(BoxGeometry.to_robot(BoxGeometry.to_box(points, box_in_robot), box_in_robot),
                                   points, atol=1e-12)
        np.testing.assert_allclose(BoxGeometry.to_box(BoxGeometry.to_robot(points[0], box_in_robot), box_in_robot),
                                   points[0], atol=1e-12)
        vectors = rng.normal(size=(5, 3))
        np.testing.assert_allclose(BoxGeometry.rotate_to_box(BoxGeometry.rotate_to_robot(vectors, box_in_robot),
                                                             box_in_robot), vectors, atol=1e-12)
        # Directions keep their length; a point moves by the pose's translation, a direction does not.
        np.testing.assert_allclose(np.linalg.norm(BoxGeometry.rotate_to_robot(vectors, box_in_robot), axis=1),
                                   np.linalg.norm(vectors, axis=1))
        np.testing.assert_allclose(BoxGeometry.to_robot(np.zeros(3), box_in_robot), box_in_robot[:3, 3])


def test_a_camera_sees_the_box_through_the_same_transforms():
    rng = np.random.default_rng(1)
    box_in_robot, camera_in_robot = random_pose(rng), random_pose(rng)
    points_c = rng.uniform(-0.3, 0.3, (4, 6, 3))  # an image's worth of deprojected pixels, (H, W, 3)
    in_box = BoxGeometry.from_frame(points_c, camera_in_robot, box_in_robot)
    via_robot = BoxGeometry.to_box(BoxGeometry.to_robot(points_c.reshape(-1, 3), camera_in_robot), box_in_robot)
    np.testing.assert_allclose(in_box.reshape(-1, 3), via_robot, atol=1e-12)
    box_in_camera = BoxGeometry.box_in_frame(camera_in_robot, box_in_robot)
    np.testing.assert_allclose(box_in_camera @ BoxGeometry.frame_in_box(camera_in_robot, box_in_robot), np.eye(4),
                               atol=1e-12)


def test_in_the_floor_plane_an_upright_box_needs_only_x_and_y():
    rng = np.random.default_rng(2)
    box_in_robot = random_pose(rng, upright=True)
    points = np.column_stack([rng.uniform(0.0, 0.3, 10), rng.uniform(0.0, 0.2, 10), np.zeros(10)])
    np.testing.assert_array_equal(BoxGeometry.to_robot(points[:, :2], box_in_robot),
                                  (points[:, :2] @ box_in_robot[:2, :2].T + box_in_robot[:2, 3]))
    np.testing.assert_allclose(BoxGeometry.to_robot(points[:, :2], box_in_robot),
                               BoxGeometry.to_robot(points, box_in_robot)[:, :2], atol=1e-15)


def round_trip_error(box_in_robot: np.ndarray, points: np.ndarray) -> float:
    """How far points taken into B and back land from where they were [m]."""
    back = BoxGeometry.to_robot(BoxGeometry.to_box(points, box_in_robot), box_in_robot)
    return float(np.max(np.linalg.norm(back - points, axis=1)))


def test_the_round_trip_check_fails_on_a_transform_that_is_no_pose():
    """The check of the check: a 4x4 whose rotation part is scaled (not a rotation) does not come back."""
    rng = np.random.default_rng(3)
    pose = random_pose(rng)
    points = rng.uniform(-0.5, 0.5, (10, 3))
    assert round_trip_error(pose, points) < 1e-12
    broken = pose.copy()
    broken[:3, :3] *= 1.01
    assert round_trip_error(broken, points) > 1e-3


def test_the_transforms_give_the_bits_of_the_forms_they_replaced():
    """Every site's arithmetic kept: one point (R @ p + t, R.T @ (p - t), R @ v, R[:2, :2] @ v), many
    points (points @ R.T + t, the 4x4 product with the points made homogeneous, (p - t) @ R) and the planar
    form of the arm's check (R2 @ [u; v] + t2)."""
    rng = np.random.default_rng(4)
    for _ in range(200):
        box_in_robot = random_pose(rng)
        rotation, origin = box_in_robot[:3, :3].copy(), box_in_robot[:3, 3].copy()
        p, v = rng.uniform(-1, 1, 3), rng.normal(size=3)
        many = rng.uniform(-1, 1, (8, 3))
        assert np.array_equal(BoxGeometry.to_robot(p, box_in_robot), rotation @ p + origin)
        assert np.array_equal(BoxGeometry.to_box(p, box_in_robot), rotation.T @ (p - origin))
        assert np.array_equal(BoxGeometry.rotate_to_robot(v, box_in_robot), rotation @ v)
        assert np.array_equal(BoxGeometry.rotate_to_box(v, box_in_robot), rotation.T @ v)
        assert np.array_equal(BoxGeometry.rotate_to_robot(v[:2], box_in_robot), box_in_robot[:2, :2] @ v[:2])
        assert np.array_equal(BoxGeometry.to_robot(many, box_in_robot), many @ rotation.T + origin)
        homogeneous = np.column_stack([many, np.ones(len(many))]).T
        assert np.array_equal(BoxGeometry.to_robot(many, box_in_robot), (box_in_robot @ homogeneous)[:3].T)
        assert np.array_equal(BoxGeometry.to_box(many, box_in_robot), (many - origin) @ rotation)
        uv = rng.uniform(0, 0.3, (2, 12))
        assert np.array_equal(BoxGeometry.to_robot(uv.T, box_in_robot),
                              (box_in_robot[:2, :2] @ uv + box_in_robot[:2, 3:4]).T)


def test_a_pose_from_the_centre_and_yaw_puts_b_at_the_inner_corner():
    pose = BOX.pose_in_robot((0.5, 0.1), 0.3, 0.01)
    np.testing.assert_allclose(BoxGeometry.to_robot([*BOX.center_xy, 0.0], pose), [0.5, 0.1, 0.01], atol=1e-15)
    np.testing.assert_allclose(pose[:3, 0], [math.cos(0.3), math.sin(0.3), 0.0])
    np.testing.assert_array_equal(pose[:3, 2], [0.0, 0.0, 1.0])
    # The bits of the two hand-written forms it replaced (the box detector's and the feasibility check's).
    rotation = np.array([[math.cos(0.3), -math.sin(0.3)], [math.sin(0.3), math.cos(0.3)]])
    assert np.array_equal(pose[:2, 3], np.array([0.5, 0.1]) - rotation @ (0.5 * np.array(BOX.size_xy)))


# ----- from the config -----

def test_the_config_section_gives_the_geometry_by_attributes_alone():
    config = parse_scenario({"scene": {"box": {"inner_length_m": 0.31, "inner_width_m": 0.25}}})
    box = BoxGeometry.from_config(config.scene.box)
    assert box.size_xy == (0.31, 0.25) and box.wall_height_m == config.scene.box.wall_height_m
    assert box.fill_height_m == config.fill_height_m == box.wall_height_m  # none given: the wall tops
    layered = parse_scenario({"task": {"max_layers": 2}, "scene": {"box": {"wall_height_m": 0.09,
                                                                           "fill_height_m": 0.12}}})
    assert BoxGeometry.from_config(layered.scene.box).fill_height_m == layered.fill_height_m == 0.12
    section = SimpleNamespace(inner_length_m=0.2, inner_width_m=0.1, wall_height_m=0.03, wall_thickness_m=0.005,
                              floor_thickness_m=0.004)
    assert BoxGeometry.from_config(section) == BoxGeometry(0.2, 0.1, 0.03, 0.005, 0.004, 0.03)
    assert as_box((0.2, 0.1)) == BoxGeometry(0.2, 0.1) and as_box(BOX) is BOX


def test_the_open_hands_clearance_in_the_box_sees_neighbours_and_walls():
    """``pick_clearance_m``, the room the open hand's finger pads keep (the in-box pick's "no room" verdict,
    ``docs/faults.md``), and ``pick_finger_axis``, the axis that keeps the most of it."""
    from cobot_fill.strategy.grid_geometry import PAD_HALF_WIDTH_M, PAD_OUTER_M, pick_clearance_m, pick_finger_axis

    size, radius = (0.305, 0.245), 0.03
    center = (0.15, 0.12)
    x, y = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    alone = pick_clearance_m(center, x, [], radius, size)
    assert alone == pytest.approx(min(center[0] - PAD_OUTER_M, center[1] - PAD_HALF_WIDTH_M))  # the walls
    # Neighbours 7 cm away along x: the pads along x land on them; turned along y they keep clear.
    others = [(center[0] - 0.07, center[1]), (center[0] + 0.07, center[1])]
    assert pick_clearance_m(center, x, others, radius, size) == pytest.approx(0.07 - PAD_OUTER_M - radius)
    assert pick_clearance_m(center, x, others, radius, size) < 0.0 < pick_clearance_m(center, y, others, radius,
                                                                                       size)
    assert abs(float(pick_finger_axis(center, others, radius, size) @ y)) > 0.99
    # Against a wall, the axis across it keeps nothing: negative.
    assert pick_clearance_m((0.03, 0.12), x, [], radius, size) < 0.0

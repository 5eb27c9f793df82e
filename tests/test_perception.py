"""Perception from the simulated camera, scored against simulator ground truth (tests may read it)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cobot_fill.experiments import perception_eval as ev
from cobot_fill.perception import CameraModel
from cobot_fill.perception.heightmap import FusedHeightmap
from cobot_fill.perception.occupancy import belief
from cobot_fill.sim import World
from cobot_fill.sim.exceptions import SimError

# ----- camera -----

def test_deprojected_bench_is_flat_and_projection_inverts_it():
    world = World(ev.perception_config(noise=False))
    frame = ev.fresh_frame(world)
    heights = frame.camera.height_image(frame.depth)
    # The bench fills most of the view; its points deproject to z = 0 within a millimetre.
    assert (np.abs(heights) < 1e-3).mean() > 0.5
    assert np.abs(np.median(heights)) < 1e-4
    rng = np.random.default_rng(0)
    points = rng.uniform([0.1, -0.3, 0.0], [0.8, 0.3, 0.2], size=(50, 3))
    pixels = frame.camera.project(points)
    depth = (points - frame.camera.camera_in_robot[:3, 3]) @ frame.camera.camera_in_robot[:3, :3][:, 2]
    rays = np.column_stack([(pixels - frame.camera.intrinsics[:2, 2]) / frame.camera.intrinsics[0, 0],
                            np.ones(len(points))])
    back = (rays * depth[:, None]) @ frame.camera.camera_in_robot[:3, :3].T + frame.camera.camera_in_robot[:3, 3]
    np.testing.assert_allclose(back, points, atol=1e-9)


def test_intrinsics_from_fovy():
    camera = CameraModel.from_fovy(55.0, 640, 480, np.eye(4))
    assert camera.intrinsics[1, 1] == pytest.approx(240 / math.tan(math.radians(27.5)))
    assert tuple(camera.intrinsics[:2, 2]) == (319.5, 239.5)


def two_worlds_with_an_item(config, ticks: int) -> tuple[World, World]:
    """Two worlds of ``config`` alike: an item on the bench under the camera, ``ticks`` stepped."""
    worlds = World(config), World(config)
    for world in worlds:
        world.set_free_body_pose("item_0", [0.45, -0.18, 0.03])
        world.step(ticks)
    return worlds


def test_a_depth_only_frame_is_the_full_frames_depth_without_its_rgb():
    """``capture(rgb=False)``: the same depth (same scene, same noise draws) with a black RGB; within one
    frame period a full frame serves a depth request, and a request for RGB after a depth frame adds the
    RGB to the same depth; the RGB's noise takes no draw from the depth's."""
    config = ev.perception_config(items=1)
    worlds = two_worlds_with_an_item(config, 200)
    depth_only, full = worlds[0].camera.capture(rgb=False), worlds[1].camera.capture()
    np.testing.assert_array_equal(depth_only.depth, full.depth)
    assert not depth_only.rgb.any() and full.rgb.shape == depth_only.rgb.shape and full.rgb.any()
    assert worlds[1].camera.capture(rgb=False) is full and worlds[1].camera.renders == 1
    again = worlds[0].camera.capture()
    assert again is not depth_only and again.rgb.any() and worlds[0].camera.renders == 2
    np.testing.assert_array_equal(again.depth, depth_only.depth)  # the slot's depth is noised once
    # Each frame's noise is its own: one world renders RGB the other does not, one world skips frames the
    # other takes, and the frame both take later is noised alike; two frames of the still scene are not.
    worlds = World(config), World(config)
    worlds[0].camera.capture(), worlds[1].camera.capture(rgb=False)
    for world in worlds:
        world.step(100)
    skipped = worlds[1].camera.capture(rgb=False)
    worlds[1].camera.capture(), worlds[1].camera.capture_depth(160, 120)
    for world in worlds:
        world.step(100)
    later = [world.camera.capture(rgb=False).depth for world in worlds]
    np.testing.assert_array_equal(later[0], later[1])
    assert np.mean(skipped.depth != later[0]) > 0.5


def test_a_frames_rgb_rendered_later_is_the_rgb_rendered_with_it():
    """``rgb_for``: a depth-only frame's RGB, rendered afterwards on the render thread (a recording's), is
    the RGB the frame would have had, noise included; a frame with its RGB gives its own; a frame whose
    scene is no longer stored is an error, not another scene."""
    config = ev.perception_config(items=1)
    worlds = two_worlds_with_an_item(config, 100)
    depth_only, full = worlds[0].camera.capture(rgb=False), worlds[1].camera.capture()
    later = worlds[0].camera.rgb_for(depth_only)
    worlds[0].step(30)  # the run goes on meanwhile
    np.testing.assert_array_equal(later.result(), full.rgb)
    assert worlds[1].camera.rgb_for(full).result() is full.rgb
    worlds[0].step(200)
    with pytest.raises(SimError, match="no longer stored"):
        worlds[0].camera.rgb_for(depth_only)


def test_depth_rendered_with_one_sample_a_pixel_is_the_multisampled_depth():
    """Depth frames come from a renderer with one sample a pixel, at half the cost of the multisampled one
    the RGB needs (its anti-aliased edges): the depth is the same, at every edge of the items and the box,
    at the full and at the presence monitor's resolution."""
    config = ev.perception_config(items=3, noise=False)
    world = World(config)
    for k, xy in enumerate([(0.45, -0.18), (0.52, -0.12), (0.40, -0.05)]):
        world.set_free_body_pose(f"item_{k}", [*xy, 0.03])
    world.step(50)
    camera = world.camera

    def both(width, height):  # on the render thread, where the camera's GL contexts live
        multisampled = camera._new_renderer(height, width)
        multisampled.enable_depth_rendering()
        multisampled.update_scene(world.data, camera.camera_id)
        single = camera._depth_renderer(width, height)
        single.update_scene(world.data, camera.camera_id)
        depth, reference = single.render(), multisampled.render()
        multisampled.close()
        return depth, reference

    for width, height in ((config.scene.camera.width_px, config.scene.camera.height_px), (160, 120)):
        depth, reference = camera.in_render_thread(both, width, height)
        assert np.ptp(reference) > 0.1  # the bench, the box and the items at their depths
        np.testing.assert_array_equal(depth, reference)


def test_a_depth_frame_rendered_ahead_is_the_frame_rendered_in_line():
    """The presence monitor has its next frame rendered ahead on the render thread
    (``prefetch_depth``): delivered, it is the frame rendered when asked (same scene, same noise draws),
    and a guess that does not come true (asked earlier, or later) changes no frame either."""
    config = ev.perception_config(items=1)
    worlds = two_worlds_with_an_item(config, 100)
    ahead, in_line = worlds[0].camera, worlds[1].camera
    frames = []
    for at_s, ask_s in ((0.3, 0.3), (0.5, 0.5), (0.7, 0.6), (0.8, 0.9)):  # the last two guesses miss
        ahead.prefetch_depth(160, 120, at_s)
        for world in worlds:
            world.step(int(round((ask_s - world.time_s) / world.timestep_s)))
        frames.append((ahead._ahead.copy(), ahead.capture_depth(160, 120), in_line.capture_depth(160, 120)))
    for k, (pending, frame, reference) in enumerate(frames):
        assert frame.time_s == reference.time_s
        np.testing.assert_array_equal(frame.depth, reference.depth)
        slot = round(frame.time_s / ahead.period_s)
        assert ((slot, 160, 120) in pending) == (k < 2)  # the first two were rendered ahead, the others not
    assert not ahead._ahead  # what was rendered ahead for the misses is dropped once its slot is past
    # A look's frames (capture) at the camera's own resolution, ahead while the robot holds.
    size = (config.scene.camera.width_px, config.scene.camera.height_px)
    ahead.prefetch_depth(*size, 1.0)
    for world in worlds:
        world.step(int(round((1.0 - world.time_s) / world.timestep_s)))
    pending = ahead._ahead.copy()
    frame, reference = ahead.capture(rgb=False), in_line.capture(rgb=False)
    assert (round(frame.time_s / ahead.period_s), *size) in pending and not ahead._ahead
    np.testing.assert_array_equal(frame.depth, reference.depth)
    for world in worlds:
        world.close()
    assert ahead.capture_depth(160, 120).depth.shape == (120, 160)  # closed, it renders anew


def test_frames_render_on_request_at_the_frame_rate_with_latency():
    config = ev.perception_config(items=1)
    world = World(config)
    camera = world.camera
    assert camera.renders == 0  # nothing rendered until asked
    world.set_free_body_pose("item_0", [0.45, -0.18, 0.03])
    world.step(200)
    first = camera.capture()
    again = camera.capture()
    world.step(10)  # same 33 ms frame period
    assert camera.capture() is first is again and camera.renders == 1
    period = camera.period_s
    latency = config.scene.camera.noise.latency_frames
    assert first.time_s == pytest.approx((math.floor(world.time_s / period) - latency) * period, abs=1e-9)
    # Latency: an item that moves now is seen moved only `latency` frames later.
    world.set_free_body_pose("item_0", [0.45, -0.05, 0.03])
    world.step(int(round(period / world.timestep_s)))
    stale = camera.capture()
    world.step(int(round(period / world.timestep_s)) * latency)
    fresh = camera.capture()

    def item_visible_at(frame, xy):
        u, v = frame.camera.project(np.array([[*xy, 0.06]]))[0]
        return frame.camera.height_image(frame.depth)[int(v), int(u)] > 0.04

    assert item_visible_at(stale, (0.45, -0.18)) and not item_visible_at(stale, (0.45, -0.05))
    assert item_visible_at(fresh, (0.45, -0.05))


def test_noise_model_statistics():
    """Against a noise-free render of the same scene: missing pixels at the configured rate, depth error
    with standard deviation k z^2, RGB error with the configured standard deviation."""
    config = ev.perception_config(noise=True)
    noisy = ev.fresh_frame(World(config))
    clean = ev.fresh_frame(World(ev.perception_config(noise=False)))
    noise = config.scene.camera.noise
    missing = noisy.depth == 0
    assert missing.mean() == pytest.approx(noise.missing_fraction, abs=0.003)
    valid = ~missing & (clean.depth > 0)
    normalized = (noisy.depth[valid] - clean.depth[valid]) / clean.depth[valid] ** 2
    assert np.std(normalized) == pytest.approx(noise.depth_std_at_1m_m, rel=0.05)
    assert abs(np.mean(normalized)) < 0.05 * noise.depth_std_at_1m_m
    rgb_error = noisy.rgb.astype(float) - clean.rgb.astype(float)
    assert np.std(rgb_error) == pytest.approx(noise.rgb_std, rel=0.15)


# ----- conveyor, box -----

@pytest.mark.parametrize("noise", [False, True])
def test_aruco_pick_pose_within_3_mm_and_2_degrees(noise):
    errors = ev.eval_aruco(20, seed=10 + noise, noise=noise)
    assert errors.missed == 0
    assert errors.max_position_m <= 0.003
    assert errors.max_angle_deg <= 2.0


def test_aruco_not_found_is_a_result():
    cases = ev.aruco_not_found_cases()
    assert cases == {"covered_found": False, "out_of_view_found": False}


@pytest.mark.parametrize("noise", [False, True])
def test_box_pose_within_5_mm_and_1_degree(noise):
    errors = ev.eval_box(20, seed=20 + noise, noise=noise)
    assert errors.missed == 0
    assert errors.max_position_m <= 0.005
    assert errors.max_angle_deg <= 1.0


def test_box_half_out_of_view_is_no_detection():
    assert not ev.box_half_out_of_view_found()


def test_the_box_is_found_with_cartons_standing_above_its_rim():
    """A run's box in two layers (second-layer cartons 3-4 cm above the rim along three sides, their edges
    in the rim's height band): found within 5 mm and 1 degree. Gated on its PCA axes, the rim's cluster,
    with those edges inside it, looked 0.39 x 0.41 m against the box's 0.325 x 0.265, and the run gave up."""
    config, world, perception = ev.two_layer_run_world()
    detection = perception.detect_box(ev.fresh_frame(world))
    assert detection is not None
    truth = ev.canonical_box(world, config, detection.yaw_rad)
    assert np.linalg.norm(detection.box_in_robot[:2, 3] - truth[:2, 3]) <= 0.005
    assert ev.rotation_angle_deg(detection.box_in_robot[:3, :3], truth[:3, :3]) <= 1.0


def test_box_corner_stays_put_across_frames_near_the_symmetry():
    """With the box's long side near the y axis (yaw ~ 90 deg, where yaw and yaw - 180 deg are equally
    canonical), the previous detection keeps the choice of corner from frame to frame."""
    config = ev.perception_config()
    world = World(config)
    perception = ev.Perception(config)
    yaws = []
    for yaw in np.radians([88.0, 90.5, 91.5, 89.5, 92.0]):
        world.set_free_body_pose("box", [0.5, 0.05, 0.0], ev.yaw_quat(float(yaw)))
        detection = perception.detect_box(ev.fresh_frame(world))
        assert detection is not None
        yaws.append(detection.yaw_rad)
    assert np.ptp(np.unwrap(yaws)) < np.radians(6)
    assert -math.pi / 2 < yaws[0] <= math.pi / 2


# ----- occupancy grid -----

def test_belief_is_the_corrected_equation_3():
    assert belief(np.array([0.0]))[0] == 0.5
    assert belief(np.array([3.0]))[0] == pytest.approx(1 / (1 + math.exp(-3.0)))
    assert belief(np.array([-3.0]))[0] == pytest.approx(1 - 1 / (1 + math.exp(-3.0)))


def test_grid_matches_the_items_footprint():
    scores = ev.eval_grid(range(12))  # 40 scenes in tools/eval_perception.py
    assert min(s.correct_fraction for s in scores) >= 0.95
    assert all(s.static for s in scores)


def test_a_removed_item_reads_free_within_one_request():
    result = ev.grid_after_removal(seed=3)
    assert result["cells"] > 8  # the cells well inside its outline
    assert result["min_before"] > 0.8
    assert result["max_after"] < 0.2


def test_an_arm_above_the_box_is_transient_and_not_occupied():
    result = ev.grid_with_arm(seed=4, hold_s=4.0)  # held still longer than an item must stand to be one
    assert not result["static"]
    assert result["transient_cells"] > 50
    assert result["max_p_free_cells_under_arm"] <= 0.5


@pytest.mark.parametrize("seed", [0, 1])
def test_an_item_lying_on_others_above_the_rim_is_occupied_once_it_has_stood_still(seed):
    # An item that slipped from the hand onto two others stands above the transient height: an arm, were it
    # not still. Once still (3 s), the scene is static and its cells are occupied; never static before.
    result = ev.grid_with_an_item_on_others(seed, hold_s=4.0)
    assert result["top_m"] > 0.1  # above the transient height (the items' 6 cm and 3 cm)
    assert result["static_at_s"] and min(result["static_at_s"]) >= 3.0
    assert result["still_cells"] >= result["cells"] > 10
    assert result["min_p_under_item"] > 0.9
    if seed == 0:  # the check of the check: told nothing high is ever still, the scene never becomes static
        assert not ev.grid_with_an_item_on_others(seed, still=False, hold_s=4.0)["static_at_s"]


# ----- items -----

def test_every_item_found_within_5_mm_and_no_false_positives():
    scores = ev.eval_items(range(12))  # 40 scenes in tools/eval_perception.py
    assert all(s.found == s.expected for s in scores)
    assert sum(s.false_positives for s in scores) == 0
    assert max(s.max_error_m for s in scores) <= 0.005
    assert sum(s.expected for s in scores) > 60


def test_the_fused_height_map_is_within_5_mm_on_95_percent_of_cells(monkeypatch):
    scores = ev.eval_heightmap(range(2))
    assert all(s.static for s in scores)
    assert min(s.within_5mm for s in scores) >= 0.95
    # The check of the check: a map that reads every surface 6 mm high fails it.
    update = FusedHeightmap.update

    def high(self, *args, **kwargs):
        result = update(self, *args, **kwargs)
        self.heights += 0.006
        return result

    monkeypatch.setattr(FusedHeightmap, "update", high)
    assert max(s.within_5mm for s in ev.eval_heightmap(range(1))) < 0.95

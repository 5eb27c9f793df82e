"""The work cell built from config: box, conveyor marker, items, camera; determinism of a reset."""

from __future__ import annotations

import cv2
import mujoco
import numpy as np
import pytest

from cobot_fill.cell import new_runner
from cobot_fill.config import parse_scenario
from cobot_fill.planning import PointToPoint
from cobot_fill.sim import World
from cobot_fill.sim.items import ITEM_SIDES
from cobot_fill.sim.scene import CAMERA_NAME, MARKER_GEOM


def rz(yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@pytest.mark.parametrize(("x", "y", "yaw", "length", "width"),
                         [(0.5, 0.1, 0.0, 0.30, 0.24), (0.55, 0.2, 0.7, 0.36, 0.2), (0.4, -0.05, -2.5, 0.24, 0.24)])
def test_box_follows_the_config_and_rests_on_the_bench(x, y, yaw, length, width):
    config = parse_scenario({"scene": {"items": {"count": 0}, "box": {
        "center_x_m": x, "center_y_m": y, "yaw_rad": yaw, "inner_length_m": length, "inner_width_m": width}}})
    world = World(config)
    box = config.scene.box
    expected = np.array([x, y, 0.0]) + rz(yaw) @ [-length / 2, -width / 2, 0.0] + [0, 0, box.floor_thickness_m]
    position, rotation = world.site_pose("box_frame")
    np.testing.assert_allclose(position, expected, atol=1e-9)
    np.testing.assert_allclose(rotation, rz(yaw), atol=1e-9)
    inner = world.model.geom("box_wall_xp").pos[0] - world.model.geom("box_wall_xn").pos[0] - box.wall_thickness_m
    assert inner == pytest.approx(length)
    world.step(1000)
    settled, _ = world.site_pose("box_frame")
    assert np.linalg.norm(settled - expected) < 1e-3


def test_items_are_the_configured_cylinders_and_one_waits_at_the_pick_station(config):
    world = World(config)
    items = config.scene.items
    assert len(world.item_names()) == items.count == 12
    for name in world.item_names():
        geom = world.model.geom(f"{name}_geom")
        assert geom.type == mujoco.mjtGeom.mjGEOM_MESH  # a 48-sided prism: see scene.py
        mesh = world.model.mesh(geom.dataid[0])
        vertices = world.model.mesh_vert[mesh.vertadr[0]:mesh.vertadr[0] + mesh.vertnum[0]]
        assert len(vertices) == 2 * ITEM_SIDES
        np.testing.assert_allclose(np.hypot(vertices[:, 0], vertices[:, 1]), items.diameter_m / 2, atol=1e-9)
        np.testing.assert_allclose(np.abs(vertices[:, 2]), items.height_m / 2, atol=1e-9)
        assert world.model.body(name).mass == pytest.approx(items.mass_kg)
    world.step(500)
    pick, _ = world.site_pose("pick_station")
    first, _ = world.body_pose("item_0")
    np.testing.assert_allclose(first[:2], pick[:2], atol=2e-3)
    assert first[2] == pytest.approx(pick[2] + items.height_m / 2, abs=2e-3)


def test_top_camera_sees_the_marker_where_the_pinhole_model_puts_it(config):
    world = World(config)
    cam = config.scene.camera
    renderer = mujoco.Renderer(world.model, cam.height_px, cam.width_px)
    try:
        renderer.update_scene(world.data, CAMERA_NAME)
        rgb = renderer.render()
        renderer.enable_depth_rendering()
        renderer.update_scene(world.data, CAMERA_NAME)
        depth = renderer.render()
    finally:
        renderer.close()
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, config.scene.conveyor.marker_dictionary))
    corners, ids, _ = cv2.aruco.ArucoDetector(dictionary).detectMarkers(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY))
    assert ids is not None and ids.ravel().tolist() == [config.scene.conveyor.marker_id]
    # Project the marker centre with the intrinsics from fovy and the camera's pose (OpenCV frame).
    k = world.camera.camera_model.intrinsics  # from fovy and the resolution
    cam_id = world.model.camera(CAMERA_NAME).id
    cam_pos = world.data.cam_xpos[cam_id]
    r_cv = world.data.cam_xmat[cam_id].reshape(3, 3) @ np.diag([1.0, -1.0, -1.0])
    marker = world.data.geom_xpos[world.model.geom(MARKER_GEOM).id]
    p_c = r_cv.T @ (marker - cam_pos)
    u, v, _ = k @ (p_c / p_c[2])
    detected = corners[0][0].mean(axis=0)
    assert np.hypot(detected[0] - u, detected[1] - v) < 2.0
    # Depth is metric distance along the optical axis: the bench at about the camera height.
    bench_depth = np.median(depth[depth > cam.height_m - 0.01])
    assert bench_depth == pytest.approx(cam.height_m, abs=0.01)


def test_same_seed_same_trajectory(config):
    def run(seed):
        runner = new_runner(config, seed=seed)
        start = runner.target
        move = PointToPoint.between(start.position, start.rotation, start.position + [0.1, -0.1, -0.2], start.rotation)
        runner.run(move.sample, 0.6)
        return runner.world.data.qpos.copy(), runner.world.rng.random()

    (qpos_a, draw_a), (qpos_b, draw_b) = run(3), run(3)
    np.testing.assert_array_equal(qpos_a, qpos_b)
    assert draw_a == draw_b
    assert run(4)[1] != draw_a


def test_a_camera_the_collector_finds_unclosed_takes_no_lock_and_is_closed_at_the_next_frame():
    """The collector may finalize a World nobody closed anywhere an allocation happens: once it did so inside
    another camera's ``ThreadPoolExecutor.submit``, which holds the executors' global lock while it starts its
    thread, and a submit from ``__del__`` then waited on that lock for ever. ``__del__`` now only queues the
    camera; the next frame any camera takes frees its renderers on its render thread. The check of the check:
    closing from ``__del__`` as before blocks while that lock is held."""
    import concurrent.futures.thread as executors
    import threading

    from cobot_fill.sim import camera as sim_camera

    config = parse_scenario({})
    dropped = World(config)
    dropped.camera.capture()  # its render thread started
    camera = dropped.camera

    def finalized_while_locked(finalize) -> bool:
        done = threading.Event()
        with executors._global_shutdown_lock:  # held, as inside another pool's submit (CPython's own lock)
            threading.Thread(target=lambda: (finalize(), done.set()), daemon=True).start()
            return done.wait(2.0)

    assert finalized_while_locked(camera.__del__)
    assert camera._pool is not None  # queued, not closed yet
    fresh = World(config)
    fresh.camera.capture()
    assert camera._pool is None and sim_camera._COLLECTED.empty()
    again = World(config)
    again.camera.capture()
    assert not finalized_while_locked(lambda: again.camera.close(wait=False))  # the old __del__'s call

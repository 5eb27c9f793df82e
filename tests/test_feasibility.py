"""What a valid file asks that cannot work is refused before simulating — and what can work is not: the
shipped scenarios and the benchmarks' random box poses pass, and the checks' camera is the simulator's."""

from __future__ import annotations

import numpy as np
import pytest

from cobot_fill.config import ConfigError, load_scenario, parse_scenario
from cobot_fill.experiments.scenario_runs import with_random_box_pose
from cobot_fill.paths import scenes_dir
from cobot_fill.sim import World
from cobot_fill.task.feasibility import PANDA_REACH_M, check_scenario, robot_body_names, scenario_problems, top_camera


@pytest.mark.parametrize("path", sorted(scenes_dir().glob("*.toml")), ids=lambda p: p.name)
def test_every_shipped_scenario_can_work(path):
    assert scenario_problems(load_scenario(path)) == []


def test_the_benchmarks_random_box_poses_can_work():
    config = load_scenario(scenes_dir() / "autonomous.toml")
    for seed in range(20):
        assert scenario_problems(with_random_box_pose(config, seed)) == [], seed


def test_the_checks_see_through_the_simulators_camera():
    config = parse_scenario({"scene": {"items": {"count": 0}, "camera": {"x_m": 0.4, "y_m": -0.05}}})
    world = World(config)
    sim = world.camera.camera_model
    ours = top_camera(config)
    np.testing.assert_allclose(ours.camera_in_robot, sim.camera_in_robot, atol=1e-9)
    np.testing.assert_allclose(ours.intrinsics, sim.intrinsics, atol=1e-9)


def test_reach_is_measured_from_joint_2_with_the_hand_down():
    """Moving the box away along x: refused exactly when its far corner's flange (the hand pointing down
    at the grasp height, 0.1034 m below the flange) passes 0.855 m from joint 2 (0.333 m above the base)."""
    box = parse_scenario({}).scene.box
    refused_at = None
    for x in np.arange(0.50, 0.80, 0.005):
        problems = scenario_problems(parse_scenario({"scene": {"box": {"center_x_m": float(x)}}}))
        if any("reach" in p for p in problems):
            refused_at = float(x)
            break
    assert refused_at is not None

    def far_flange(x):  # the far corner where an item centre can be, at the grasp height
        corner = np.array([x + box.inner_length_m / 2 - 0.03, box.center_y_m + box.inner_width_m / 2 - 0.03])
        z = box.floor_thickness_m + 0.06 - 0.018 + 0.01 + 0.1034
        return float(np.hypot(np.linalg.norm(corner), z - 0.333))

    assert far_flange(refused_at) > PANDA_REACH_M >= far_flange(refused_at - 0.005)
    assert f"{PANDA_REACH_M} m" in problems[0]
    with pytest.raises(ConfigError, match="scene.box"):
        check_scenario(parse_scenario({"scene": {"box": {"center_x_m": refused_at}}}))


def test_the_robot_bodies_are_the_models():
    assert {"link1", "link4", "link7", "hand", "left_finger", "right_finger"} <= robot_body_names()
    assert "link9" not in robot_body_names()

"""The Franka Hand: move, a friction grasp with the set force, release."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from cobot_fill.cell import new_runner
from cobot_fill.config import parse_scenario
from cobot_fill.planning import PointToPoint

ITEM_XY = np.array([0.45, -0.18])


def finger_normal_forces(world, item_geom: str) -> list[float]:
    model, data = world.model, world.data
    item = model.geom(item_geom).id
    fingers = {model.geom("left_finger_col").id, model.geom("right_finger_col").id}
    forces = []
    for i in range(data.ncon):
        contact = data.contact[i]
        if {contact.geom1, contact.geom2} & fingers and item in (contact.geom1, contact.geom2):
            f = np.zeros(6)
            mujoco.mj_contactForce(model, data, i, f)
            forces.append(f[0])
    return forces


@pytest.fixture
def runner_at_item():
    config = parse_scenario({"scene": {"items": {"count": 1}}})
    runner = new_runner(config)
    world = runner.world
    height = config.scene.items.height_m
    # Stand the item on the bench in front of the robot.
    world.set_free_body_pose("item_0", [*ITEM_XY, height / 2])
    start = runner.target
    above = np.array([*ITEM_XY, height + 0.12])
    grasp_at = np.array([*ITEM_XY, height / 2 + 0.01])
    move = PointToPoint.between(start.position, start.rotation, above, start.rotation)
    runner.run(move.sample, move.duration_s + 0.2)
    down = PointToPoint.between(above, start.rotation, grasp_at, start.rotation, max_speed_m_per_s=0.1)
    runner.run(down.sample, down.duration_s + 0.3)
    return runner


def test_grasp_squeezes_with_the_set_force_and_lifts_the_item(runner_at_item):
    runner = runner_at_item
    world = runner.world
    world.gripper.grasp(0.06, 30.0, speed_m_per_s=0.1)
    runner.hold(0.8)
    state = world.gripper.state()
    assert state.is_grasped
    assert state.width_m == pytest.approx(0.06, abs=2e-3)
    forces = finger_normal_forces(world, "item_0_geom")
    assert forces, "the fingers should touch the item"
    # Each finger presses with 30 N; contacts of one finger share its force.
    assert sum(forces) == pytest.approx(2 * 30.0, rel=0.1)
    tcp_p, tcp_r = world.tcp_pose()
    item_p, _ = world.body_pose("item_0")
    offset = tcp_r.T @ (item_p - tcp_p)
    lift_from = runner.target
    lift = PointToPoint.between(lift_from.position, lift_from.rotation, lift_from.position + [0, 0, 0.15],
                                lift_from.rotation, max_speed_m_per_s=0.2)
    runner.run(lift.sample, lift.duration_s + 0.3)
    tcp_p, tcp_r = world.tcp_pose()
    item_p, _ = world.body_pose("item_0")
    assert item_p[2] > 0.12, "the item should have been lifted with the hand"
    assert np.linalg.norm(tcp_r.T @ (item_p - tcp_p) - offset) < 2e-3
    world.gripper.release()
    runner.hold(0.5)
    assert not world.gripper.state().is_grasped
    assert world.gripper.width_m > 0.075


def test_grasping_nothing_is_not_a_grasp(empty_cell_config):
    runner = new_runner(empty_cell_config)
    runner.world.gripper.grasp(0.06, 20.0)
    runner.hold(1.0)
    state = runner.world.gripper.state()
    assert not state.is_grasped
    assert state.width_m < 0.01


def test_move_reaches_the_width_and_rejects_bad_arguments(empty_cell_config):
    runner = new_runner(empty_cell_config)
    gripper = runner.world.gripper
    gripper.move(0.04, 0.1)
    runner.hold(0.6)
    assert gripper.width_m == pytest.approx(0.04, abs=1e-3)
    with pytest.raises(ValueError, match="width"):
        gripper.move(0.1)
    with pytest.raises(ValueError, match="force"):
        gripper.grasp(0.05, 500.0)
    with pytest.raises(ValueError, match="speed"):
        gripper.move(0.05, 0.0)


def test_release_opens_by_the_set_amount_and_settles(empty_cell_config):
    runner = new_runner(empty_cell_config)
    gripper = runner.world.gripper
    gripper.move(0.05, 0.1)
    runner.hold(0.5)
    assert gripper.settled
    gripper.release(0.1, 0.01)
    assert not gripper.settled  # the reference has 1 cm to go
    assert runner.wait_until(lambda: gripper.settled, 1.0)
    assert gripper.width_m == pytest.approx(0.06, abs=1e-3)
    with pytest.raises(ValueError, match="opening"):
        gripper.release(0.1, 0.0)

"""The momentum observer's F_ext against MuJoCo's constraint forces, and its sign (Franka convention)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from cobot_fill.cell import new_runner
from cobot_fill.planning import PointToPoint

PRESS_XY = np.array([0.45, -0.18])
FINGERTIP_BELOW_TCP_M = 0.01  # the finger boxes end 1 cm below the TCP
DEPTH_M = 0.02  # target this far below the bench surface


def oracle_wrench(world) -> np.ndarray:
    """Wrench the robot applies to the environment at the TCP, from MuJoCo's qfrc_constraint."""
    model, data = world.model, world.data
    jac_p = np.zeros((3, model.nv))
    jac_r = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jac_p, jac_r, model.site("tcp").id)
    jac = np.vstack([jac_p, jac_r])[:, :7]
    wrench_on_robot = np.linalg.lstsq(jac.T, world.arm_constraint_torque(), rcond=None)[0]
    return -wrench_on_robot


def contact_force_on_robot(world) -> np.ndarray:
    """Sum of the contact forces the world applies to robot geoms, in R [N]."""
    model, data = world.model, world.data
    robot_bodies = {model.body(n).id for n in ("left_finger", "right_finger", "hand", "link7")}
    total = np.zeros(3)
    for i in range(data.ncon):
        contact = data.contact[i]
        force = np.zeros(6)
        mujoco.mj_contactForce(model, data, i, force)
        world_force = contact.frame.reshape(3, 3).T @ force[:3]  # force on geom2 from geom1
        if model.geom_bodyid[contact.geom2] in robot_bodies:
            total += world_force
        elif model.geom_bodyid[contact.geom1] in robot_bodies:
            total -= world_force
    return total


@pytest.fixture(scope="module")
def pressing_runner():
    from cobot_fill.config import parse_scenario

    runner = new_runner(parse_scenario({"scene": {"items": {"count": 0}}}))
    start = runner.target
    above = np.array([*PRESS_XY, 0.1])
    goal = np.array([*PRESS_XY, FINGERTIP_BELOW_TCP_M - DEPTH_M])
    move = PointToPoint.between(start.position, start.rotation, above, start.rotation)
    runner.run(move.sample, move.duration_s + 0.3)
    down = PointToPoint.between(above, start.rotation, goal, start.rotation, max_speed_m_per_s=0.05)
    runner.run(down.sample, down.duration_s + 2.0)
    return runner


def test_observer_matches_the_constraint_forces_at_steady_state(pressing_runner):
    world = pressing_runner.world
    estimate = pressing_runner.controller.external_wrench()
    oracle = oracle_wrench(world)
    assert np.abs(estimate[:3] - oracle[:3]).max() < 1.0
    # The contact forces on the fingers, summed, tell the same story.
    np.testing.assert_allclose(estimate[:3], -contact_force_on_robot(world), atol=1.0)


def test_pressing_down_reads_negative_z_of_the_expected_size(pressing_runner):
    """Franka's sign: the force the robot applies to the bench points down, F_z < 0, and its size is the
    spring force of the z stiffness over the penetration of the target (1400 N/m x 2 cm = 28 N)."""
    estimate = pressing_runner.controller.external_wrench()
    assert estimate[2] < 0.0
    tcp_z = pressing_runner.world.tcp_pose()[0][2]
    k_z = pressing_runner.config.controller.base_translational_stiffness[2]
    expected = k_z * (tcp_z - pressing_runner.target.position[2])
    assert estimate[2] == pytest.approx(-expected, abs=1.0)
    assert 20.0 < -estimate[2] < 35.0


def test_free_space_estimate_is_near_zero(empty_cell_config):
    runner = new_runner(empty_cell_config)
    start = runner.target
    move = PointToPoint.between(start.position, start.rotation, start.position + [0.1, 0.1, -0.1], start.rotation,
                                max_speed_m_per_s=0.2)
    worst = 0.0
    for k in range(int(move.duration_s * 1000)):
        runner.tick(move.sample(k * 1e-3))
        worst = max(worst, float(np.linalg.norm(runner.controller.external_wrench()[:3])))
    assert worst < 1.0

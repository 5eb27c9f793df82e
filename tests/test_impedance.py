"""Impedance behaviour at the default gains, in sim time, against simulator ground truth."""

from __future__ import annotations

import numpy as np
import pytest

from cobot_fill import franka
from cobot_fill.cell import new_runner
from cobot_fill.config import parse_scenario
from cobot_fill.control import CartesianTarget, GainError, damping_from_stiffness


def test_holds_a_pose_under_gravity_for_ten_seconds(empty_cell_config):
    runner = new_runner(empty_cell_config)
    start, _ = runner.world.tcp_pose()
    drift = 0.0
    for _ in range(10_000):
        runner.tick()
        drift = max(drift, float(np.linalg.norm(runner.world.tcp_pose()[0] - start)))
    assert runner.world.time_s == pytest.approx(10.0)
    assert drift < 1e-3


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_five_centimetre_step_settles_fast_without_overshoot(empty_cell_config, axis, sign):
    runner = new_runner(empty_cell_config)
    start = runner.target.position.copy()
    step = np.zeros(3)
    step[axis] = 0.05 * sign
    goal = CartesianTarget(start + step, runner.target.rotation.copy())
    along, errors, margins = [], [], []
    for _ in range(2000):
        runner.tick(goal)
        position = runner.world.tcp_pose()[0]
        along.append(float((position - start) @ step / 0.05))
        errors.append(float(np.linalg.norm(position - goal.position)))
        margins.append(runner.world.joint_limit_margin())
    errors_arr = np.array(errors)
    outside = np.flatnonzero(errors_arr > 0.002)
    settle_time_s = (outside[-1] + 1) * 1e-3 if outside.size else 0.0
    overshoot = (max(along) - 0.05) / 0.05
    assert settle_time_s < 1.5
    assert overshoot < 0.05
    assert min(margins) > 0.05, "a joint came within 0.05 rad of its limit"


def test_nullspace_spring_brings_the_elbow_back(empty_cell_config):
    """A push on the elbow moves the arm in the null space; the null-space spring (k_ns = 10 N m/rad)
    brings it back while the TCP barely moves."""
    runner = new_runner(empty_cell_config)
    world = runner.world
    q0 = world.robot.read_state().q
    tcp0 = world.tcp_pose()[0]
    elbow = world.model.body("link4").id
    # 20 N sideways on the elbow for 0.5 s.
    for _ in range(500):
        world.data.xfrc_applied[elbow, :3] = [0.0, 20.0, 0.0]
        runner.tick()
    pushed = np.abs(world.robot.read_state().q - q0).max()
    world.data.xfrc_applied[elbow, :] = 0.0
    tcp_motion = 0.0
    for _ in range(4000):
        runner.tick()
        tcp_motion = max(tcp_motion, float(np.linalg.norm(world.tcp_pose()[0] - tcp0)))
    back = np.abs(world.robot.read_state().q - q0).max()
    assert pushed > 0.05, "the push should move the elbow"
    assert back < 0.2 * pushed
    assert tcp_motion < 0.01


def test_damping_from_ratio_and_gain_checks():
    rng = np.random.default_rng(10)
    basis, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    stiffness = basis @ np.diag([1400.0, 200.0, 200.0]) @ basis.T
    damping = damping_from_stiffness(stiffness, 1.0, 8.0)
    for k, v in zip([1400.0, 200.0, 200.0], basis.T, strict=True):
        np.testing.assert_allclose(damping @ v, 2.0 * np.sqrt(k * 8.0) * v, atol=1e-9)
    with pytest.raises(GainError):
        damping_from_stiffness(-stiffness, 1.0, 8.0)
    config = parse_scenario({})
    runner = new_runner(parse_scenario({"scene": {"items": {"count": 0}}}))
    impedance = runner.controller.impedance
    with pytest.raises(GainError):
        impedance.set_impedance(np.diag([1.0, 1, 1, 1, 1, -1]), np.eye(6))
    with pytest.raises(GainError):
        impedance.set_impedance(np.full((6, 6), np.nan), np.eye(6))
    assert config.controller.k_high_n_per_m == 1400.0 and config.controller.k_low_n_per_m == 200.0
    np.testing.assert_allclose(np.diag(impedance.stiffness)[:3], [1400.0] * 3)
    assert franka.TAU_RATE_MAX * 1e-3 == pytest.approx(impedance.max_torque_delta)

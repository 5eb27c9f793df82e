"""Torque and torque-rate limits hold for every tick; non-finite torques never reach the actuators."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from conftest import random_arm_configurations

from cobot_fill import franka
from cobot_fill.control import CartesianTarget, ControlError, ControlLoop
from cobot_fill.control.rotations import rotation_from_vector
from cobot_fill.sim import NonFiniteTorqueError, World

TICKS = 10_000


def test_randomized_states_and_target_jumps_respect_franka_limits(empty_cell_config):
    """10^4 ticks, each at a random state (q in range, |dq| up to the limit) with a random far target:
    the commanded torques stay within the limits and change by at most 1 N m per tick."""
    world = World(empty_cell_config)
    loop = ControlLoop(empty_cell_config)
    rng = np.random.default_rng(11)
    state = world.robot.read_state()
    loop.reset(state.q, state.dq, state.tau_measured)
    previous = world.robot.last_command
    qs = random_arm_configurations(rng, TICKS)
    worst_delta = worst_ratio = 0.0
    for k in range(TICKS):
        world.data.qpos[:7] = qs[k]
        world.data.qvel[:7] = rng.uniform(-franka.DQ_MAX, franka.DQ_MAX)
        mujoco.mj_forward(world.model, world.data)
        state = world.robot.read_state()
        if k % 50 == 0:  # jump the target every 50 ticks
            target = CartesianTarget(rng.uniform([-0.8, -0.8, -0.2], [0.8, 0.8, 1.2]),
                                     rotation_from_vector(rng.normal(size=3)), rng.normal(size=6))
        tau = loop.tick(state.q, state.dq, state.tau_measured, target)
        world.robot.command_torque(tau)
        ctrl = world.data.ctrl[:7].copy()
        assert np.all(np.isfinite(ctrl))
        worst_ratio = max(worst_ratio, float(np.max(np.abs(ctrl) / franka.TAU_MAX)))
        worst_delta = max(worst_delta, float(np.max(np.abs(ctrl - previous))))
        previous = ctrl
    assert worst_ratio <= 1.0 + 1e-12
    assert worst_delta <= 1.0 + 1e-9
    assert worst_ratio > 0.9, "the random targets should have pushed some joint to its torque limit"


def test_the_robot_interface_saturates_any_command(empty_cell_config):
    """The FCI-like interface enforces the limits by itself, whatever the caller sends."""
    world = World(empty_cell_config)
    rng = np.random.default_rng(12)
    previous = world.robot.last_command
    for _ in range(2000):
        applied = world.robot.command_torque(rng.uniform(-500, 500, 7))
        assert np.all(np.abs(applied) <= franka.TAU_MAX)
        assert np.all(np.abs(applied - previous) <= 1.0 + 1e-12)
        np.testing.assert_array_equal(world.data.ctrl[:7], applied)
        previous = applied
    assert world.robot.saturated_ticks == 2000


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_torque_raises_and_holds_the_last_safe_command(empty_cell_config, bad):
    world = World(empty_cell_config)
    world.robot.command_torque(world.robot.last_command + 0.5)
    safe = world.data.ctrl.copy()
    tau = world.robot.last_command
    tau[3] = bad
    with pytest.raises(NonFiniteTorqueError, match="non-finite"):
        world.robot.command_torque(tau)
    np.testing.assert_array_equal(world.data.ctrl, safe)
    world.step(10)
    assert np.all(np.isfinite(world.data.ctrl)) and np.all(np.isfinite(world.data.qpos))


def test_controller_refuses_a_non_finite_state(empty_cell_config):
    world = World(empty_cell_config)
    loop = ControlLoop(empty_cell_config)
    state = world.robot.read_state()
    loop.reset(state.q, state.dq, state.tau_measured)
    q = state.q.copy()
    q[2] = np.nan
    with pytest.raises(ControlError):
        loop.tick(q, state.dq, state.tau_measured, loop.hold_target())

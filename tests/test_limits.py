"""Torque and torque-rate limits hold for every tick; non-finite torques never reach the actuators."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from conftest import random_arm_configurations

from cobot_fill import franka
from cobot_fill.control import CartesianTarget, ControlError, ControlLoop
from cobot_fill.control.rotations import rotation_from_vector
from cobot_fill.control.torque_demand import TorqueDemand
from cobot_fill.sim import NonFiniteTorqueError, World

TICKS = 10_000


def test_randomized_states_and_target_jumps_respect_franka_limits(empty_cell_config):
    """10^4 ticks, each at a random state (q in range, |dq| up to the limit) with a random far target.
    The impedance law asks for far more than the Panda gives, and the torque demand counts exactly the
    ticks it did (computed here from the law's own output); the controller's command — what it hands the
    robot, before the robot interface's own clamp — stays within the torque limits and changes by at most
    1 N m per tick, so the interface never has to change it."""
    world = World(empty_cell_config)
    loop = ControlLoop(empty_cell_config)
    rng = np.random.default_rng(11)
    state = world.robot.read_state()
    loop.reset(state.q, state.dq, state.tau_measured)
    previous = world.robot.last_command
    qs = random_arm_configurations(rng, TICKS)
    worst_delta = worst_ratio = 0.0
    law_over = law_rate_over = 0
    law_peak = np.zeros(7)
    for k in range(TICKS):
        world.data.qpos[:7] = qs[k]
        world.data.qvel[:7] = rng.uniform(-franka.DQ_MAX, franka.DQ_MAX)
        mujoco.mj_forward(world.model, world.data)
        state = world.robot.read_state()
        if k % 50 == 0:  # jump the target every 50 ticks
            target = CartesianTarget(rng.uniform([-0.8, -0.8, -0.2], [0.8, 0.8, 1.2]),
                                     rotation_from_vector(rng.normal(size=3)), rng.normal(size=6))
        tau = loop.tick(state.q, state.dq, state.tau_measured, target)
        law = loop.impedance.last_unsaturated_torque
        law_over += int(np.any(np.abs(law) > franka.TAU_MAX * (1 + 1e-9)))
        law_rate_over += int(np.any(np.abs(law - previous) > 1.0 + 1e-9))
        law_peak = np.maximum(law_peak, np.abs(law) / franka.TAU_MAX)
        assert np.all(np.isfinite(tau))
        worst_ratio = max(worst_ratio, float(np.max(np.abs(tau) / franka.TAU_MAX)))
        worst_delta = max(worst_delta, float(np.max(np.abs(tau - previous))))
        previous = tau.copy()
        applied = world.robot.command_torque(tau)
        np.testing.assert_array_equal(applied, tau)
    assert worst_ratio <= 1.0 + 1e-12
    assert worst_delta <= 1.0 + 1e-9
    assert worst_ratio > 0.9, "the random targets should have pushed some joint to its torque limit"
    assert world.robot.saturated_ticks == 0  # the interface never changed what the controller sent
    demand = loop.impedance.demand
    assert demand.ticks == TICKS
    assert demand.ticks_over_limit == law_over > 1000  # the law asked for more torque than the joints give
    assert demand.ticks_over_rate_limit == law_rate_over > 1000
    np.testing.assert_allclose(demand.peak_ratio, law_peak)
    assert demand.peak_ratio.max() > 2.0 and not demand.within_limits


def test_torque_demand_counts_only_what_exceeds():
    """The check itself: within the limits nothing is counted; a joint 1 % over is, at its ratio."""
    demand = TorqueDemand(franka.TAU_MAX, 1.0)
    demand.observe(franka.TAU_MAX * 0.99, franka.TAU_MAX * 0.99 - 0.5)
    assert demand.within_limits and demand.ticks_over_limit == demand.ticks_over_rate_limit == 0
    over = franka.TAU_MAX * 0.99
    over[4] = franka.TAU_MAX[4] * 1.01
    demand.observe(over, franka.TAU_MAX * 0.99)
    assert demand.ticks_over_limit == 1 and demand.ticks_over_rate_limit == 0
    assert demand.peak_ratio[4] == pytest.approx(1.01) and not demand.within_limits
    demand.observe(np.zeros(7), np.full(7, 1.5))
    assert demand.ticks_over_rate_limit == 1 and demand.peak_rate_ratio.max() == pytest.approx(1.5)


def test_deferred_ticks_go_to_the_reflex_or_count_as_the_laws():
    """The last ticks before a reflex trips are the collision's: handed over, they leave the law's account;
    not handed over, they count once they are old enough, or when read."""
    law, reflex = TorqueDemand(franka.TAU_MAX, 1.0), TorqueDemand(franka.TAU_MAX, 1.0)
    law.defer(3)
    calm = np.zeros(7)
    for _ in range(5):
        law.observe(calm, calm)
    law.observe(calm, np.full(7, 2.0))  # an impact: the damping torque jumps
    law.hand_over(reflex)
    assert law.within_limits and law.ticks == 3 and law.peak_rate_ratio.max() == 0.0
    assert reflex.ticks_over_rate_limit == 1 and reflex.ticks == 3
    law.observe(calm, np.full(7, 2.0))  # not handed over: the law's, when read
    law.observe(calm, calm)
    assert law.ticks_over_rate_limit == 1 and law.ticks == 5 and law.peak_rate_ratio.max() == pytest.approx(2.0)


def test_absurd_gains_make_the_torque_demand_exceed_the_limits(tmp_path):
    """The acceptance's 'within the limits' can fail: 200 000 N/m of stiffness asks the joints for torque
    changes far faster than 1000 N m/s (the command stays saturated, the report says so)."""
    import json

    from cobot_fill.cli import main
    from cobot_fill.paths import scenes_dir

    out = tmp_path / "r.json"
    assert main(["run", str(scenes_dir() / "autonomous.toml"), "--set", "controller.k_high_n_per_m=200000",
                 "--max-sim-s", "20", "--quiet", "--report", str(out)]) == 0
    demand = json.loads(out.read_text())["torque_demand"]
    assert not demand["within_limits"]
    assert demand["ticks_over_rate_limit"] > 10 and max(demand["peak_rate_ratio"]) > 5.0
    default = tmp_path / "default.json"
    assert main(["run", str(scenes_dir() / "autonomous.toml"), "--max-sim-s", "20", "--quiet",
                 "--report", str(default)]) == 0
    assert json.loads(default.read_text())["torque_demand"]["within_limits"]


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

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


def _pushed_arm(config, *, shaped: bool, push_n: float = 60.0, ticks: int = 900, reflex_at: int = 300):
    """A held arm leaned on at its hand by a force along -x that builds up over 0.3 s (the spring deflects
    until it carries the push), then a collision reflex at ``reflex_at``, the push going on for 0.2 s and
    the reflex ending 0.1 s after it: ``shaped``, the release and the regain of control/release.py; else the
    target jumps to the measured pose at once (the reflex before it was shaped). Returns the law's torque
    demand over the push and the release (None unshaped)."""
    world = World(config)
    loop = ControlLoop(config)
    state = world.robot.read_state()
    loop.reset(state.q, state.dq, state.tau_measured)
    target = loop.hold_target()
    demand = loop.impedance.demand
    demand.reset()
    hand = world.model.body("hand").id
    release = None
    for k in range(ticks):
        if k == reflex_at and shaped:
            release = loop.yield_to_contact(target)
        if k == reflex_at + 300 and shaped:
            loop.stop_yielding()
            target = loop.hold_target()  # the motion starts again from where the arm is
        if reflex_at <= k < reflex_at + 300 and not shaped:
            target = loop.hold_target()
        pushing = k < reflex_at + 200
        world.data.xfrc_applied[hand, :3] = [-push_n * min(1.0, (k + 1) / 300) * pushing, 0.0, 0.0]
        state = world.robot.read_state()
        world.robot.command_torque(loop.tick(state.q, state.dq, state.tau_measured, target))
        world.step()
    return demand, release


def test_a_reflex_releases_within_the_rate_limit_where_letting_go_at_once_does_not(empty_cell_config):
    """The collision reflex lets go of a spring carrying a 60 N lean on the hand, and of most of its damping
    as the push then accelerates the arm: released in a few tens of ticks, and the law never asks for more than
    1 N m a tick. The check can fail: the same arm whose target jumps to the measured pose in one tick (what
    the reflex did before it was shaped) asks for several times the limit."""
    demand, release = _pushed_arm(empty_cell_config, shaped=True)
    assert release.released and release.released_ticks <= 80
    assert release.regained  # the gains came back after the reflex
    assert release.peak_torque_nm > 5.0  # letting go at once would ask this much of a joint in one tick
    assert demand.within_limits, max(demand.peak_rate_ratio)
    unshaped, _ = _pushed_arm(empty_cell_config, shaped=False)
    assert not unshaped.within_limits and max(unshaped.peak_rate_ratio) > 5.0


def test_a_reflex_release_refuses_a_damping_ratio_outside_0_1(empty_cell_config):
    from cobot_fill.control.release import ReflexRelease

    world, loop = World(empty_cell_config), ControlLoop(empty_cell_config)
    state = world.robot.read_state()
    loop.reset(state.q, state.dq, state.tau_measured)

    with pytest.raises(ValueError, match="damping_ratio"):
        ReflexRelease(loop.impedance, loop.hold_target(), 1.5)


def test_absurd_gains_make_the_torque_demand_exceed_the_limits(tmp_path):
    """The acceptance's 'within the limits' can fail: 200 000 N/m of stiffness asks the joints for torque
    changes far faster than 1000 N m/s (the command stays saturated, the report says so)."""
    import json

    from cobot_fill.cli import main
    from cobot_fill.paths import scenes_dir

    out = tmp_path / "r.json"
    assert main(["run", str(scenes_dir() / "autonomous.toml"), "--set", "controller.k_high_n_per_m=200000",
                 "--max-sim-s", "15", "--quiet", "--report", str(out)]) == 0
    demand = json.loads(out.read_text())["torque_demand"]
    assert not demand["within_limits"]
    assert demand["ticks_over_rate_limit"] > 10 and max(demand["peak_rate_ratio"]) > 5.0
    default = tmp_path / "default.json"
    assert main(["run", str(scenes_dir() / "autonomous.toml"), "--max-sim-s", "15", "--quiet",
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

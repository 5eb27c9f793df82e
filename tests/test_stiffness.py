"""Self-tuning stiffness (paper eqs. 8-9): the ellipsoid, its smoothing, and smooth torques in closed loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cobot_fill.cell import new_runner
from cobot_fill.config import parse_scenario
from cobot_fill.control.gains import (
    cartesian_gains_from_config,
    damping_from_stiffness,
    from_principal,
    principal_damping,
)
from cobot_fill.control.stiffness import (
    StiffnessAdapter,
    filter_coefficient,
    motion_basis,
    stiffness_ellipsoid,
)
from cobot_fill.planning import PointToPointMotion

K_HIGH, K_LOW = 1400.0, 200.0


def random_directions(rng, n):
    dirs = [np.array([0, 0, 1.0]), np.array([0, 0, -1.0]), np.array([1e-12, 0, 1.0]), np.array([1.0, 0, 0])]
    dirs += list(rng.normal(size=(n, 3)))
    return dirs


def test_ellipsoid_is_stiff_along_u_and_soft_across():
    rng = np.random.default_rng(20)
    config = parse_scenario({}).controller
    adapter = StiffnessAdapter(config, dt_s=0.001)
    for u in random_directions(rng, 200):
        u = u / np.linalg.norm(u)
        basis = motion_basis(u)
        np.testing.assert_allclose(basis.T @ basis, np.eye(3), atol=1e-12)
        assert np.linalg.det(basis) == pytest.approx(1.0)
        np.testing.assert_allclose(basis[:, 0], u, atol=1e-12)
        stiffness = stiffness_ellipsoid(u, K_HIGH, K_LOW)
        np.testing.assert_allclose(stiffness @ u, K_HIGH * u, atol=1e-9)
        for v in basis[:, 1:].T:
            np.testing.assert_allclose(stiffness @ v, K_LOW * v, atol=1e-9)
        np.testing.assert_allclose(stiffness, stiffness.T, atol=1e-12)
        assert np.linalg.eigvalsh(stiffness).min() > 0
        adapter.set_motion_direction(u)
        damping = adapter.desired_damping
        d_high = 2 * config.damping_ratio * math.sqrt(K_HIGH * config.apparent_mass_kg)
        d_low = 2 * config.damping_ratio * math.sqrt(K_LOW * config.apparent_mass_kg)
        np.testing.assert_allclose(damping @ u, d_high * u, atol=1e-9)
        np.testing.assert_allclose(damping @ basis[:, 1], d_low * basis[:, 1], atol=1e-9)
        np.testing.assert_allclose(damping, damping.T, atol=1e-12)
    with pytest.raises(ValueError, match="direction"):
        motion_basis(np.zeros(3))


def test_the_adapter_builds_its_gains_with_the_gains_module():
    """The base gains are the configured ones (:func:`cartesian_gains_from_config`, as the impedance
    controller's), and the ellipsoid's K and D are :func:`from_principal` and :func:`principal_damping` of
    its principal stiffnesses — the same numbers to the bit, and D the damping of K by the ratio."""
    config = parse_scenario({"controller": {"translational_stiffness_n_per_m": [1000.0, 1200.0, 900.0]}}).controller
    adapter = StiffnessAdapter(config, dt_s=0.001)
    base_k, base_d = cartesian_gains_from_config(config)
    np.testing.assert_array_equal(adapter.desired_stiffness, base_k[:3, :3])
    np.testing.assert_array_equal(adapter.desired_damping, base_d[:3, :3])
    np.testing.assert_array_equal(adapter.update()[0], base_k)
    u = np.array([0.3, -0.5, 0.2])
    adapter.set_motion_direction(u)
    basis, values = motion_basis(u), np.array([K_HIGH, K_LOW, K_LOW])
    np.testing.assert_array_equal(adapter.desired_stiffness, from_principal(values, basis))
    np.testing.assert_array_equal(adapter.desired_stiffness, stiffness_ellipsoid(u, K_HIGH, K_LOW))
    np.testing.assert_array_equal(adapter.desired_damping,
                                  principal_damping(values, basis, config.damping_ratio, config.apparent_mass_kg))
    np.testing.assert_allclose(adapter.desired_damping, damping_from_stiffness(
        adapter.desired_stiffness, config.damping_ratio, config.apparent_mass_kg), atol=1e-9)


@pytest.mark.parametrize(("mode", "along", "across"), [("adaptive", K_HIGH, K_LOW), ("stiff", K_HIGH, K_HIGH),
                                                       ("compliant", K_LOW, K_LOW)])
def test_modes(mode, along, across):
    config = parse_scenario({"controller": {"stiffness_mode": mode}}).controller
    adapter = StiffnessAdapter(config, dt_s=0.001, mode=config.stiffness_mode)
    u = np.array([0.6, -0.8, 0.0])
    adapter.set_motion_direction(u)
    np.testing.assert_allclose(adapter.desired_stiffness @ u, along * u, atol=1e-9)
    np.testing.assert_allclose(adapter.desired_stiffness @ [0, 0, 1.0], [0, 0, across], atol=1e-9)
    adapter.set_motion_direction(None)
    np.testing.assert_allclose(adapter.desired_stiffness, np.diag(config.base_translational_stiffness))


def rise_time_95(dt_s: float) -> float:
    config = parse_scenario({}).controller
    adapter = StiffnessAdapter(config, dt_s=dt_s)
    start = adapter.stiffness[2, 2]
    adapter.set_motion_direction(np.array([1.0, 0.0, 0.0]))  # z goes from 1400 to 200
    goal = adapter.desired_stiffness[2, 2]
    t = 0.0
    while (adapter.stiffness[2, 2] - start) / (goal - start) < 0.95:
        adapter.update()
        t += dt_s
    return t


def test_smoothing_is_rate_independent():
    """Eq. 9 with tau = 0.2 s: f = 0.005 at 1 kHz, and 95 % of a step after 3 tau = 0.6 s at 1 kHz and at
    500 Hz alike."""
    assert filter_coefficient(0.001, 0.2) == pytest.approx(0.005, rel=0.01)
    t_1khz = rise_time_95(0.001)
    t_500hz = rise_time_95(0.002)
    assert t_1khz == pytest.approx(0.6, abs=0.005)
    assert t_500hz == pytest.approx(0.6, abs=0.005)
    assert abs(t_1khz - t_500hz) <= 0.0025


def test_switching_stiffness_never_jumps_the_torque():
    """Pressing the fingertips 2 cm "into" the bench (28 N at 1400 N/m), the stiffness switches to the
    ellipsoid of a slide along x (z drops to k_low: the force to 4 N) and back. The impedance law's own
    torque (before the rate limiter) changes by < 1 N m per tick, so the limiter never has to act; an
    unfiltered switch would jump it by ~10 N m. (The press is a point-to-point motion into the bench on
    purpose: the collision reflex is off.)"""
    config = parse_scenario({"scene": {"items": {"count": 0}}, "safety": {"reflex": False}})
    runner = new_runner(config)
    start = runner.target
    above = np.array([0.45, -0.18, 0.1])
    runner.execute(PointToPointMotion(above, start.rotation, config.planning))
    runner.execute(PointToPointMotion(above - [0, 0, 0.11], start.rotation, config.planning, max_speed_m_per_s=0.05))
    runner.hold(0.5)
    demand = runner.controller.impedance.demand
    over_before = demand.ticks_over_rate_limit
    force_before = runner.controller.external_wrench()[2]
    previous = runner.controller.impedance.last_unsaturated_torque.copy()
    worst = 0.0
    stiffness = runner.controller.stiffness
    for direction, ticks in ((np.array([1.0, 0.0, 0.0]), 1500), (None, 1500)):
        stiffness.set_motion_direction(direction)
        for _ in range(ticks):
            runner.tick()
            torque = runner.controller.impedance.last_unsaturated_torque
            worst = max(worst, float(np.abs(torque - previous).max()))
            previous = torque.copy()
        if direction is not None:
            force_soft = runner.controller.external_wrench()[2]
    assert force_before < -20.0 and force_soft > -8.0  # the switch really changed the contact force
    assert worst < 1.0
    assert demand.ticks_over_rate_limit == over_before  # the law never asked the rate limiter to act

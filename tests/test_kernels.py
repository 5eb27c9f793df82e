"""The compiled kernels of the 1 kHz loop (``cobot_fill/control/kernels.py``, ``franka.limit_torque``)
against the NumPy formulas they replace, on random states, and on broken inputs."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from cobot_fill import franka
from cobot_fill.control import kernels

RNG = np.random.default_rng(7)


def _state():
    jacobian = RNG.normal(size=(6, 7))
    a = RNG.normal(size=(6, 6))
    stiffness, damping = a @ a.T + 6 * np.eye(6), np.diag(RNG.uniform(5, 50, 6))
    return dict(jacobian=jacobian, dq=RNG.normal(size=7), q=RNG.normal(size=7), error=RNG.normal(size=6) * 0.01,
                twist=RNG.normal(size=6) * 0.1, stiffness=stiffness, damping=damping, k_nullspace=10.0,
                d_nullspace=2.0, q_nullspace=RNG.normal(size=7), lambda2=0.05**2, nonlinear=RNG.normal(size=7))


def _numpy_law(s):
    j = s["jacobian"]
    wrench = s["stiffness"] @ s["error"] + s["damping"] @ (s["twist"] - j @ s["dq"])
    tau0 = s["k_nullspace"] * (s["q_nullspace"] - s["q"]) - s["d_nullspace"] * s["dq"]
    z = np.linalg.solve(j @ j.T + s["lambda2"] * np.eye(6), j @ tau0)
    return j.T @ (wrench - z) + tau0 + s["nonlinear"], wrench


@pytest.mark.parametrize("trial", range(5))
def test_the_impedance_law_is_the_numpy_formula(trial):
    s = _state()
    tau, wrench = np.empty(7), np.empty(6)
    assert kernels.impedance_law(*s.values(), wrench, tau)
    expected_tau, expected_wrench = _numpy_law(s)
    np.testing.assert_allclose(wrench, expected_wrench, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(tau, expected_tau, rtol=1e-10, atol=1e-10)
    s["stiffness"] = s["stiffness"] * 1.01  # the comparison sees a 1 % change of K
    assert not np.allclose(_numpy_law(s)[0], tau, rtol=1e-6, atol=1e-8)


def test_the_impedance_law_reports_a_non_finite_torque():
    s = _state()
    s["q"][3] = np.nan
    assert not kernels.impedance_law(*s.values(), np.empty(6), np.empty(7))
    s = _state()
    s["jacobian"][2, 2] = np.inf
    assert not kernels.impedance_law(*s.values(), np.empty(6), np.empty(7))


@pytest.mark.parametrize("trial", range(3))
def test_the_feedforward_is_m_jplus_of_the_acceleration_less_jdot_qd(trial):
    j, twist, acceleration, jdot = RNG.normal(size=(6, 7)), RNG.normal(size=6), RNG.normal(size=6), RNG.normal(size=6)
    a = RNG.normal(size=(7, 7))
    mass = a @ a.T + np.eye(7)
    pinv = j.T @ np.linalg.inv(j @ j.T + 0.01 * np.eye(6))
    qd, torque = np.empty(7), np.empty(7)
    assert kernels.damped_pinv_apply(j, 0.01, twist, qd)
    np.testing.assert_allclose(qd, pinv @ twist, rtol=1e-10, atol=1e-12)
    assert kernels.feedforward_torque(j, 0.01, mass, acceleration, jdot, torque)
    np.testing.assert_allclose(torque, mass @ pinv @ (acceleration - jdot), rtol=1e-10, atol=1e-12)
    assert not np.allclose(torque, mass @ pinv @ (acceleration + jdot), rtol=1e-6)  # the sign of dJ/dt qd counts
    mass[1, 1] = np.inf
    assert not kernels.feedforward_torque(j, 0.01, mass, acceleration, jdot, torque)
    j[0, 0] = np.nan
    assert not kernels.damped_pinv_apply(j, 0.01, twist, qd)


def test_the_damped_solve_is_a_linear_solve():
    j, v, out = RNG.normal(size=(6, 7)), RNG.normal(size=7), np.empty(6)
    assert kernels.damped_pinv_transpose_solve(j, 0.01, v, out)
    np.testing.assert_allclose(out, np.linalg.solve(j @ j.T + 0.01 * np.eye(6), j @ v), rtol=1e-10, atol=1e-12)
    j[0, 0] = np.nan
    assert not kernels.damped_pinv_transpose_solve(j, 0.01, v, out)


@pytest.mark.parametrize("scale", [0.5, 1.5])
def test_limit_torque_is_frankas_saturation_and_its_ratios(scale):
    previous = franka.TAU_MAX * RNG.uniform(-0.9, 0.9, 7)
    law = previous + RNG.uniform(-1.0, 1.0, 7) * scale * 1.0  # max_delta 1 N m: some over at scale 1.5
    law[0] = franka.TAU_MAX[0] * 1.2 * scale
    ratios, command = np.empty(14), np.empty(7)
    largest = franka.limit_torque(law, previous, True, 1.0, franka.TAU_MAX, ratios, command)
    np.testing.assert_allclose(command, franka.saturate_torque(law, previous, 1.0), rtol=0, atol=1e-12)
    expected = np.concatenate([np.abs(law) / franka.TAU_MAX, np.abs(law - previous) / 1.0])
    np.testing.assert_allclose(ratios, expected, rtol=1e-12)
    assert largest == pytest.approx(expected.max())
    # Without a previous command: clipped to the limits only, no rate ratios.
    franka.limit_torque(law, law, False, 1.0, franka.TAU_MAX, ratios, command)
    np.testing.assert_allclose(command, np.clip(law, -franka.TAU_MAX, franka.TAU_MAX))
    assert not ratios[7:].any()


def test_the_observer_kernels_are_the_momentum_observers_formula():
    a = RNG.normal(size=(7, 7))
    mass, coriolis, gravity = a @ a.T + np.eye(7), RNG.normal(size=(7, 7)), RNG.normal(size=7)
    damping, dq, tau = RNG.uniform(0, 1, 7), RNG.normal(size=7), RNG.normal(size=7)
    momentum, beta = np.empty(7), np.empty(7)
    kernels.observer_terms(mass, coriolis, gravity, damping, dq, momentum, beta)
    np.testing.assert_allclose(momentum, mass @ dq, rtol=1e-12)
    np.testing.assert_allclose(beta, gravity - coriolis.T @ dq + damping * dq, rtol=1e-12)
    assert not np.allclose(beta, gravity - coriolis @ dq + damping * dq)  # C^T, not C: the test can tell
    p0, integral, residual = RNG.normal(size=7), RNG.normal(size=7), RNG.normal(size=7)
    expected_integral = integral + (tau - beta + residual) * 0.001
    expected_residual = 25.0 * (momentum - p0 - expected_integral)
    kernels.observer_step(momentum, beta, tau, p0, integral, residual, 25.0, 0.001)
    np.testing.assert_allclose(integral, expected_integral, rtol=1e-12)
    np.testing.assert_allclose(residual, expected_residual, rtol=1e-12)


def _random_rotation():
    return pin.exp3(RNG.normal(size=3))


@pytest.mark.parametrize("angle", [0.0, 1e-7, 1e-3, 0.5, 2.0, np.pi - 1e-3, np.pi - 1e-7, np.pi])
def test_the_orientation_error_is_pinocchios_log3(angle):
    out = np.empty(3)
    for _ in range(20):
        measured = _random_rotation()
        axis = RNG.normal(size=3)
        axis /= np.linalg.norm(axis)
        desired = pin.exp3(angle * axis) @ measured
        kernels.orientation_error(desired, measured, out)
        np.testing.assert_allclose(pin.exp3(out) @ measured, desired, atol=1e-9)  # it turns R_m into R_d
        assert np.linalg.norm(out) == pytest.approx(angle, abs=1e-7)
        if angle < np.pi - 1e-6:  # off pi the vector is unique: Pinocchio's
            np.testing.assert_allclose(out, pin.log3(desired @ measured.T), atol=1e-9)
    kernels.orientation_error(measured, desired, out)  # the other way round: the error changes sign
    if 1e-3 <= angle < np.pi - 1e-6:
        assert not np.allclose(out, pin.log3(desired @ measured.T), atol=1e-6)


def test_filter_toward_is_eq_9s_step():
    current, desired, block = RNG.normal(size=(3, 3)), RNG.normal(size=(3, 3)), np.eye(6)
    expected = current + 0.01 * (desired - current)
    kernels.filter_toward(current, desired, 0.01, block)
    np.testing.assert_allclose(current, expected, rtol=1e-12)
    np.testing.assert_allclose(block[:3, :3], expected, rtol=1e-12)
    assert block[4, 4] == 1.0 and block[0, 4] == 0.0  # the rest of the 6x6 untouched


def _numpy_reflex_level(jacobian, lambda2, residual, inverse_torque, inverse_force, directions, bound):
    force = -np.linalg.solve(jacobian @ jacobian.T + lambda2 * np.eye(6), jacobian @ residual)[:3]
    along_level = 0.0
    if directions.shape[1]:
        along = directions.T @ force
        along_level = float(along.max()) / bound
        expected = directions @ np.clip(along, 0.0, bound)
        force = force - expected
        residual = residual + jacobian[:3].T @ expected
    torque = float(np.abs(residual * inverse_torque).max())
    return max(torque, float(np.linalg.norm(force)) * inverse_force, along_level)


@pytest.mark.parametrize("k", [0, 1, 2])
def test_the_reflex_level_is_the_numpy_formula(k):
    for _ in range(10):
        jacobian, residual = RNG.normal(size=(6, 7)), RNG.normal(size=7) * 5.0
        directions = np.linalg.qr(RNG.normal(size=(3, 3)))[0][:, :k]
        inverse_torque = 1.0 / RNG.uniform(5.0, 20.0, 7)
        args = (jacobian, 0.05**2, residual, inverse_torque, 1.0 / 20.0, directions, 40.0)
        assert kernels.reflex_level(*args) == pytest.approx(_numpy_reflex_level(*args), rel=1e-10)
    assert kernels.reflex_level(jacobian, 0.05**2, residual * 2.0, *args[3:]) != pytest.approx(
        _numpy_reflex_level(*args), rel=1e-6)  # the comparison sees a doubled residual


def test_the_joint_limit_spring_pushes_off_the_limits_and_starts_at_nothing():
    lower, upper = np.asarray(franka.Q_MIN), np.asarray(franka.Q_MAX)
    stiffness, damping, out = np.full(7, 30.0), np.full(7, 3.0), np.empty(7)
    middle = 0.5 * (lower + upper)
    assert not kernels.joint_limit_torque(middle, np.ones(7), lower, upper, 0.1, stiffness, damping, out)
    assert not out.any()
    q = middle.copy()
    q[5] = upper[5] - 0.04  # 6 cm into joint 6's band of 0.1 rad, at rest
    q[0] = lower[0] + 0.1 - 1e-12  # where joint 1's band starts: next to nothing
    assert kernels.joint_limit_torque(q, np.zeros(7), lower, upper, 0.1, stiffness, damping, out)
    assert out[5] == pytest.approx(-30.0 * 0.06) and out[0] == pytest.approx(0.0, abs=1e-9)
    assert not np.delete(out, [0, 5]).any()
    toward, away = np.zeros(7), np.zeros(7)
    toward[5], away[5] = 1.0, -1.0
    kernels.joint_limit_torque(q, toward, lower, upper, 0.1, stiffness, damping, out)
    assert out[5] == pytest.approx(-30.0 * 0.06 - 3.0 * 0.6 * 1.0)  # braked towards the limit, by the depth's share
    kernels.joint_limit_torque(q, away, lower, upper, 0.1, stiffness, damping, out)
    assert out[5] == pytest.approx(-30.0 * 0.06)  # not held back on its way out


def test_the_law_adds_the_joint_limit_spring_near_a_limit_only():
    from cobot_fill.config import parse_scenario
    from cobot_fill.control.dynamics import PandaDynamics
    from cobot_fill.control.impedance import CartesianImpedanceController, CartesianTarget

    def law(band, q):
        config = parse_scenario({"controller": {"joint_limit_band_rad": band}}).controller
        dynamics = PandaDynamics()
        dynamics.update(q, np.zeros(7))
        controller = CartesianImpedanceController(dynamics, config, q_nullspace=np.asarray(franka.Q_READY))
        controller.reset(np.zeros(7))
        target = CartesianTarget(dynamics.tcp_position + 0.001, dynamics.tcp_rotation)
        controller.compute(q, np.zeros(7), target)
        return controller.last_unsaturated_torque, controller.last_limit_torque

    ready = np.asarray(franka.Q_READY, dtype=float)
    assert np.array_equal(law(0.1, ready)[0], law(0.0, ready)[0])  # far from the limits: the paper's law
    near = ready.copy()
    near[5] = franka.Q_MAX[5] - 0.02
    with_spring, spring = law(0.1, near)
    k = 0.5 * franka.TAU_MAX[5] / 0.1
    assert spring[5] == pytest.approx(-k * 0.08) and not np.delete(spring, 5).any()
    np.testing.assert_allclose(with_spring - law(0.0, near)[0], spring, atol=1e-9)


def test_the_feedforward_fades_in_and_out_at_half_the_rate_limit():
    """A motion that goes on mid-way (after a reflex) starts the feed-forward at its full value: it rises
    from none by at most half the torque-rate limit a tick, and falls the same way when it stops."""
    from cobot_fill.config import parse_scenario
    from cobot_fill.control.dynamics import PandaDynamics
    from cobot_fill.control.impedance import CartesianImpedanceController, CartesianTarget

    config = parse_scenario({}).controller
    dynamics = PandaDynamics()
    q = np.asarray(franka.Q_READY, dtype=float)
    dynamics.update(q, np.zeros(7))
    controller = CartesianImpedanceController(dynamics, config, q_nullspace=q)
    step = 0.5 * controller.max_torque_delta
    moving = CartesianTarget(dynamics.tcp_position, dynamics.tcp_rotation, np.full(6, 0.2), np.full(6, 4.0))
    full = controller._feedforward(moving)
    assert np.abs(full).max() > 5 * step
    seen = [np.zeros(7)]
    for _ in range(200):
        seen.append(controller._feed_forward_now(moving).copy())
    assert np.abs(np.diff(seen, axis=0)).max() <= step + 1e-12 and np.array_equal(seen[-1], full)
    still = CartesianTarget(dynamics.tcp_position, dynamics.tcp_rotation)  # a reflex's own target: none
    for _ in range(200):
        seen.append(controller._feed_forward_now(still).copy())
    assert np.abs(np.diff(seen, axis=0)).max() <= step + 1e-12 and not seen[-1].any()

"""Finite-difference checks of every Jacobian and rotation quantity the controller computes."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from conftest import random_arm_configurations

from cobot_fill.control import PandaDynamics, orientation_error
from cobot_fill.control.rotations import quaternion_error_vector, rotation_from_vector
from cobot_fill.planning import quintic_time_scaling


def random_rotation(rng):
    axis = rng.normal(size=3)
    return rotation_from_vector(axis / np.linalg.norm(axis) * rng.uniform(0, np.pi))


def test_tcp_jacobian_matches_finite_differences_of_the_pose():
    dynamics = PandaDynamics()
    rng = np.random.default_rng(6)
    h = 1e-6
    for q in random_arm_configurations(rng, 30, margin=1e-3):
        dynamics.update(q, np.zeros(7))
        jac = dynamics.tcp_jacobian.copy()
        for i in range(7):
            step = np.zeros(7)
            step[i] = h
            p_plus, r_plus = dynamics.tcp_pose_at(q + step)
            p_minus, r_minus = dynamics.tcp_pose_at(q - step)
            linear = (p_plus - p_minus) / (2 * h)
            angular = pin.log3(r_plus @ r_minus.T) / (2 * h)  # world-frame angular velocity
            np.testing.assert_allclose(jac[:3, i], linear, atol=1e-7)
            np.testing.assert_allclose(jac[3:, i], angular, atol=1e-7)


def test_orientation_error_is_the_rotation_from_measured_to_desired():
    rng = np.random.default_rng(7)
    for _ in range(200):
        measured = random_rotation(rng)
        axis = rng.normal(size=3)
        w = axis / np.linalg.norm(axis) * rng.uniform(0.0, 0.999 * np.pi)
        desired = rotation_from_vector(w) @ measured
        np.testing.assert_allclose(orientation_error(desired, measured), w, atol=1e-9)


def test_orientation_error_derivative_is_minus_the_angular_velocity():
    """d/dt e(R_d, R(t)) at R = R_d equals -omega for R(t) = exp(omega t) R_d (finite difference)."""
    rng = np.random.default_rng(8)
    h = 1e-6
    for _ in range(50):
        desired = random_rotation(rng)
        omega = rng.normal(size=3)
        plus = orientation_error(desired, rotation_from_vector(h * omega) @ desired)
        minus = orientation_error(desired, rotation_from_vector(-h * omega) @ desired)
        np.testing.assert_allclose((plus - minus) / (2 * h), -omega, atol=1e-6)


def test_orientation_error_takes_the_short_way_like_the_quaternion_sign_flip():
    """A 270 degree turn about z is a -90 degree error; franka_ros' quaternion error agrees (x2) for small
    errors and flips sign with the same rule."""
    measured = np.eye(3)
    desired = rotation_from_vector([0, 0, 1.5 * np.pi])
    np.testing.assert_allclose(orientation_error(desired, measured), [0, 0, -0.5 * np.pi], atol=1e-9)
    np.testing.assert_allclose(quaternion_error_vector(desired, measured),
                               [0, 0, -np.sin(np.pi / 4)], atol=1e-9)
    rng = np.random.default_rng(9)
    for _ in range(100):
        measured = random_rotation(rng)
        w = rng.normal(size=3) * 1e-3
        desired = rotation_from_vector(w) @ measured
        np.testing.assert_allclose(2 * quaternion_error_vector(desired, measured), orientation_error(desired, measured),
                                   atol=1e-8)


def test_quintic_scaling_derivatives_match_finite_differences():
    h = 1e-6
    for tau in np.linspace(0.01, 0.99, 25):
        s_plus, ds_plus, _ = quintic_time_scaling(tau + h)
        s_minus, ds_minus, _ = quintic_time_scaling(tau - h)
        _, ds, dds = quintic_time_scaling(tau)
        assert abs((s_plus - s_minus) / (2 * h) - ds) < 1e-6
        assert abs((ds_plus - ds_minus) / (2 * h) - dds) < 1e-5
    assert quintic_time_scaling(0.0) == (0.0, 0.0, 0.0)
    assert quintic_time_scaling(1.0) == (1.0, 0.0, 0.0)

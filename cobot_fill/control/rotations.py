"""Orientation error for the impedance law (paper eq. 7) and small rotation helpers.

The orientation part of X_d - X_m is the rotation vector of R_d R_m^T, expressed in R:

    e_rot = log(R_d R_m^T)   (|e_rot| = the angle from R_m to R_d, in [0, pi])

This equals franka_ros' quaternion error with the sign flip (take the error quaternion q_d q_m^-1 with a
non-negative scalar part, so the shortest rotation is used), except that franka_ros feeds the vector
part sin(theta/2) n, i.e. half the angle for small errors; we use the full angle theta n so a rotational
stiffness is in N m/rad. For small errors both agree up to that factor of 2 (tests check it).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray


def orientation_error(rotation_desired: NDArray[np.float64], rotation_measured: NDArray[np.float64]) -> NDArray[
    np.float64
]:
    """Rotation vector [rad] that turns ``rotation_measured`` into ``rotation_desired``, in the base frame.

    Both arguments are 3x3 rotation matrices of the same frame expressed in R.
    """
    return pin.log3(rotation_desired @ rotation_measured.T)


def rotation_from_vector(rotation_vector: NDArray[np.float64]) -> NDArray[np.float64]:
    """exp map: the rotation matrix of a rotation vector [rad]."""
    return pin.exp3(np.asarray(rotation_vector, dtype=float))


def quaternion_error_vector(rotation_desired: NDArray[np.float64], rotation_measured: NDArray[np.float64]) -> NDArray[
    np.float64
]:
    """franka_ros' orientation error: the vector part of the error quaternion with the sign flip, in R.

    Kept for comparison (``2 *`` this equals :func:`orientation_error` to second order).
    """
    q_d = pin.Quaternion(rotation_desired)
    q_m = pin.Quaternion(rotation_measured)
    if q_d.coeffs().dot(q_m.coeffs()) < 0.0:
        q_m = pin.Quaternion(-q_m.coeffs())
    error = q_m.inverse() * q_d  # rotation from measured to desired, in the measured frame
    return rotation_measured @ np.array([error.x, error.y, error.z])

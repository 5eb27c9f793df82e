"""The 1 kHz loop's arithmetic, compiled (numba): the impedance law, the momentum observer's step and the
damped pseudo-inverse solve (the torque limits: :func:`cobot_fill.franka.limit_torque`).

Each kernel is the maths of its module written as loops over 6- and 7-vectors (``docs/control.md``);
with NumPy the same maths costs ten times more, nearly all of it the overhead of thirty small array
operations (``docs/performance.md``). The kernels write into arrays the caller owns and allocate nothing
but a few 6x6 scratch arrays. ``tests/test_kernels.py`` checks each against the NumPy formula it replaces.

Compiled on first use (:func:`cobot_fill.jit.njit`) and cached next to this file, the cache keyed by the
contents of all the package's files with kernels: the first run after an install, or after an edit of any
of those files, spends about 2.5 s compiling the controller's kernels (``docs/performance.md``).
"""

from __future__ import annotations

import math

import numpy as np

from cobot_fill.jit import njit


@njit
def _cholesky_solve_jjt(jacobian, lambda2, rhs, out):
    """out = (J J^T + lambda2 I)^-1 rhs for the 6x7 ``jacobian`` (Cholesky; lambda2 > 0 keeps it SPD)."""
    lower = np.zeros((6, 6))
    for i in range(6):
        for j in range(i + 1):
            s = lambda2 if i == j else 0.0
            for k in range(7):
                s += jacobian[i, k] * jacobian[j, k]
            for k in range(j):
                s -= lower[i, k] * lower[j, k]
            if i == j:
                if not s > 0.0:
                    return False
                lower[i, i] = math.sqrt(s)
            else:
                lower[i, j] = s / lower[j, j]
    y = np.empty(6)
    for i in range(6):
        s = rhs[i]
        for k in range(i):
            s -= lower[i, k] * y[k]
        y[i] = s / lower[i, i]
    for i in range(5, -1, -1):
        s = y[i]
        for k in range(i + 1, 6):
            s -= lower[k, i] * out[k]
        out[i] = s / lower[i, i]
    return True


@njit
def damped_pinv_transpose_solve(jacobian, lambda2, vector, out):
    """out = (J J^T + lambda2 I)^-1 J v (6), for the 6x7 J and a joint vector v (7); False if not SPD."""
    rhs = np.empty(6)
    for i in range(6):
        s = 0.0
        for k in range(7):
            s += jacobian[i, k] * vector[k]
        rhs[i] = s
    return _cholesky_solve_jjt(jacobian, lambda2, rhs, out)


@njit
def damped_pinv_apply(jacobian, lambda2, vector, out):
    """out = J^+ v = J^T (J J^T + lambda2 I)^-1 v (7), for the 6x7 J and a twist-like v (6); False if not
    SPD."""
    z = np.empty(6)
    if not _cholesky_solve_jjt(jacobian, lambda2, vector, z):
        return False
    for j in range(7):
        s = 0.0
        for i in range(6):
            s += jacobian[i, j] * z[i]
        out[j] = s
    return True


@njit
def feedforward_torque(jacobian, lambda2, mass_matrix, acceleration, jdot_dq, out):
    """out = M J^+ (a_d - dJ/dt qd_d) (7): the law's feed-forward (``docs/control.md``) for the desired TCP
    acceleration ``acceleration`` (6) and the classical ``jdot_dq`` (6) at the desired joint velocity;
    False if J J^T + lambda2 I is not SPD or a torque is not finite."""
    rhs = np.empty(6)
    for i in range(6):
        rhs[i] = acceleration[i] - jdot_dq[i]
    qdd = np.empty(7)
    if not damped_pinv_apply(jacobian, lambda2, rhs, qdd):
        return False
    finite = True
    for i in range(7):
        s = 0.0
        for j in range(7):
            s += mass_matrix[i, j] * qdd[j]
        out[i] = s
        finite = finite and math.isfinite(s)
    return finite


@njit
def step_toward(last, desired, step, out):
    """out = desired (7) where it is within ``step`` of ``last``, else last moved ``step`` towards it (exactly
    ``desired`` when within: no round-off of last + (desired - last)); True when some of out is not 0."""
    nonzero = False
    for i in range(7):
        change = desired[i] - last[i]
        if change > step:
            out[i] = last[i] + step
        elif change < -step:
            out[i] = last[i] - step
        else:
            out[i] = desired[i]
        nonzero = nonzero or out[i] != 0.0
    return nonzero


@njit
def joint_limit_torque(q, dq, lower, upper, band, stiffness, damping, out):
    """The joint-limit spring into ``out`` (7): within ``band`` [rad] of a joint's limit, stiffness_i times the
    depth into the band pushes it back, and damping_i, scaled by the depth's share of the band (0 where the
    band starts: no step), brakes its velocity towards the limit (``docs/control.md``). True when some joint
    is within its band."""
    inside = False
    for i in range(7):
        torque = 0.0
        depth = band - (q[i] - lower[i])
        if depth > 0.0:
            torque += stiffness[i] * depth - damping[i] * min(depth / band, 1.0) * min(dq[i], 0.0)
            inside = True
        depth = band - (upper[i] - q[i])
        if depth > 0.0:
            torque -= stiffness[i] * depth + damping[i] * min(depth / band, 1.0) * max(dq[i], 0.0)
            inside = True
        out[i] = torque
    return inside


@njit
def impedance_law(jacobian, dq, q, error, twist, stiffness, damping, k_nullspace, d_nullspace, q_nullspace,
                  lambda2, nonlinear, wrench, tau):
    """The impedance law's torque (paper eqs. 4-7) into ``tau`` (7) and F_c into ``wrench`` (6):

    F_c = K e + D (twist - J dq); tau0 = k_ns (q_ns - q) - d_ns dq;
    tau = J^T (F_c - (J J^T + lambda2 I)^-1 J tau0) + tau0 + C dq + g.

    True when every torque is finite."""
    velocity_error = np.empty(6)
    for i in range(6):
        s = twist[i]
        for j in range(7):
            s -= jacobian[i, j] * dq[j]
        velocity_error[i] = s
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += stiffness[i, j] * error[j] + damping[i, j] * velocity_error[j]
        wrench[i] = s
    tau0 = np.empty(7)
    for j in range(7):
        tau0[j] = k_nullspace * (q_nullspace[j] - q[j]) - d_nullspace * dq[j]
    z = np.empty(6)
    if not damped_pinv_transpose_solve(jacobian, lambda2, tau0, z):
        return False
    finite = True
    for j in range(7):
        s = tau0[j] + nonlinear[j]
        for i in range(6):
            s += jacobian[i, j] * (wrench[i] - z[i])
        tau[j] = s
        finite = finite and math.isfinite(s)
    return finite


@njit
def orientation_error(rotation_desired, rotation_measured, out):
    """out = log(R_d R_m^T) (3), the rotation vector from R_m to R_d in R, |out| in [0, pi]
    (:func:`cobot_fill.control.rotations.orientation_error`, Pinocchio's log3)."""
    r = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            s = 0.0
            for k in range(3):
                s += rotation_desired[i, k] * rotation_measured[j, k]
            r[i, j] = s
    cos_angle = min(max(0.5 * (r[0, 0] + r[1, 1] + r[2, 2] - 1.0), -1.0), 1.0)
    wx, wy, wz = r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]  # 2 sin(theta) n
    sin_angle = 0.5 * math.sqrt(wx * wx + wy * wy + wz * wz)
    angle = math.atan2(sin_angle, cos_angle)  # not acos: exact near 0 and pi too
    if sin_angle > 1e-6 or cos_angle > 0.0:
        # theta / (2 sin theta) (R - R^T)^v, its series near 0
        scale = 0.5 * angle / sin_angle if angle > 1e-4 else 0.5 + angle * angle / 12.0
        out[0], out[1], out[2] = scale * wx, scale * wy, scale * wz
        return
    # theta near pi: the axis from the symmetric part, (R + R^T) / 2 = cos(theta) I + (1 - cos(theta)) n n^T
    k = 0
    if r[1, 1] > r[k, k]:
        k = 1
    if r[2, 2] > r[k, k]:
        k = 2
    versine = 1.0 - cos_angle
    n = np.empty(3)
    n[k] = math.sqrt(max((r[k, k] - cos_angle) / versine, 0.0))
    for i in range(3):
        if i != k:
            n[i] = 0.5 * (r[i, k] + r[k, i]) / (versine * n[k])
    # the sign that agrees with the (tiny) skew part, 2 sin(theta) n
    sign = -1.0 if n[0] * wx + n[1] * wy + n[2] * wz < 0.0 else 1.0
    norm = math.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
    for i in range(3):
        out[i] = sign * angle * n[i] / norm


@njit
def filter_toward(current, desired, factor, block_of):
    """current += factor (desired - current) (3x3, in place; eq. 9's step), and the result into the top-left
    3x3 block of ``block_of`` (6x6)."""
    for i in range(3):
        for j in range(3):
            value = current[i, j] + factor * (desired[i, j] - current[i, j])
            current[i, j] = value
            block_of[i, j] = value


@njit
def reflex_level(jacobian, lambda2, residual, inverse_torque, inverse_force, directions, bound):
    """:meth:`cobot_fill.control.loop.ControlLoop.reflex_level` for the observer's ``residual`` (7): the
    largest of |tau_i| / threshold_i (``inverse_torque``: 1 / thresholds) and |f| / threshold
    (``inverse_force``), with F_ext = -(J J^T + lambda2 I)^-1 J r; the part of f along ``directions``
    (3 x k unit columns; k = 0: none) up to ``bound`` taken out of f and, as -J_v^T f, out of the
    residual, and the largest force along them over ``bound`` a level too."""
    wrench = np.empty(6)
    if not damped_pinv_transpose_solve(jacobian, lambda2, residual, wrench):
        return math.inf
    f0, f1, f2 = -wrench[0], -wrench[1], -wrench[2]
    k = directions.shape[1]
    level = -math.inf if k else 0.0
    e0 = e1 = e2 = 0.0
    for j in range(k):
        along = directions[0, j] * f0 + directions[1, j] * f1 + directions[2, j] * f2
        level = max(level, along / bound)
        kept = min(max(along, 0.0), bound)
        e0 += directions[0, j] * kept
        e1 += directions[1, j] * kept
        e2 += directions[2, j] * kept
    f0, f1, f2 = f0 - e0, f1 - e1, f2 - e2
    torque = 0.0
    for i in range(7):
        tau = residual[i] + jacobian[0, i] * e0 + jacobian[1, i] * e1 + jacobian[2, i] * e2
        torque = max(torque, abs(tau) * inverse_torque[i])
    return max(max(torque, math.sqrt(f0 * f0 + f1 * f1 + f2 * f2) * inverse_force), level)


@njit
def observer_terms(mass_matrix, coriolis, gravity, joint_damping, dq, momentum, beta):
    """The momentum observer's terms of a tick: p = M dq into ``momentum``, g - C^T dq + D_j dq into
    ``beta`` (7 each)."""
    for i in range(7):
        p = 0.0
        c = 0.0
        for j in range(7):
            p += mass_matrix[i, j] * dq[j]
            c += coriolis[j, i] * dq[j]
        momentum[i] = p
        beta[i] = gravity[i] - c + joint_damping[i] * dq[i]


@njit
def observer_step(momentum, beta, tau_measured, p0, integral, residual, gain, dt):
    """One step of r = K_o (p - p0 - integral(tau - beta + r)), in place on ``integral`` and
    ``residual``."""
    for i in range(7):
        integral[i] += (tau_measured[i] - beta[i] + residual[i]) * dt
    for i in range(7):
        residual[i] = gain * (momentum[i] - p0[i] - integral[i])


__all__ = ["damped_pinv_apply", "damped_pinv_transpose_solve", "feedforward_torque", "filter_toward", "impedance_law",
           "joint_limit_torque", "observer_step", "observer_terms", "orientation_error", "reflex_level", "step_toward"]

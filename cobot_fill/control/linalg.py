"""Small dense linear algebra for the 1 kHz loop (LAPACK called directly: NumPy's wrappers cost more
than the arithmetic for 6x6 systems)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import lapack

from cobot_fill.control.exceptions import ControlError


def solve_spd(matrix: NDArray[np.float64], rhs: NDArray[np.float64]) -> NDArray[np.float64]:
    """x with ``matrix @ x = rhs`` for a symmetric positive definite ``matrix`` (Cholesky, LAPACK dposv)."""
    _, solution, info = lapack.dposv(matrix, rhs)
    if info != 0:
        raise ControlError(f"matrix is not positive definite (LAPACK dposv info = {info})")
    return solution


def damped_pinv_transpose_solve(jacobian: NDArray[np.float64], lambda2_eye: NDArray[np.float64],
                                vector: NDArray[np.float64]) -> NDArray[np.float64]:
    """(J J^T + lambda^2 I)^-1 J v: applying pinv_damped(J^T) to a joint vector v (6x7 J, v of 7)."""
    return solve_spd(jacobian @ jacobian.T + lambda2_eye, jacobian @ vector)

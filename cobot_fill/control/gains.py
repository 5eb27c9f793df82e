"""Cartesian stiffness and damping matrices (6x6, translation first, in R's axes).

Damping from a damping ratio: for a stiffness K (3x3, symmetric positive definite) and an apparent mass
m, D = 2 zeta sqrt(m) K^(1/2), i.e. along each principal direction of K, d_i = 2 zeta sqrt(k_i m). With
the paper's ellipsoid K = U diag(k_high, k_low, k_low) U^T this is D = U diag(d_high, d_low, d_low) U^T
(paper eq. 8).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cobot_fill.config.models import ControllerConfig
from cobot_fill.control.exceptions import GainError


def check_spd(matrix: NDArray[np.float64], name: str) -> None:
    """Raise :class:`GainError` unless ``matrix`` is finite, symmetric and positive definite."""
    if not np.all(np.isfinite(matrix)):
        raise GainError(f"{name} is not finite")
    if not np.allclose(matrix, matrix.T, rtol=1e-9, atol=1e-9):
        raise GainError(f"{name} is not symmetric")
    if np.linalg.eigvalsh(0.5 * (matrix + matrix.T)).min() <= 0.0:
        raise GainError(f"{name} is not positive definite")


def from_principal(values: NDArray[np.float64], basis: NDArray[np.float64]) -> NDArray[np.float64]:
    """U diag(values) U^T: the symmetric matrix whose principal directions are the columns of the
    orthonormal ``basis`` U (n x n, in R's axes) and whose principal values are ``values`` (n,)."""
    return (basis * values) @ basis.T


def principal_damping(values: NDArray[np.float64], basis: NDArray[np.float64], damping_ratio: float,
                      mass: float) -> NDArray[np.float64]:
    """D = U diag(2 zeta sqrt(k_i m)) U^T for K = U diag(k_i) U^T (``values`` k_i [N/m or N m/rad], U the
    orthonormal ``basis``, ``mass`` m [kg or kg m^2]): the damping of ratio ``damping_ratio`` along each
    principal direction of K."""
    return from_principal(2.0 * damping_ratio * np.sqrt(values * mass), basis)


def damping_from_stiffness(stiffness: NDArray[np.float64], damping_ratio: float, mass: float) -> NDArray[np.float64]:
    """D = 2 zeta sqrt(mass) K^(1/2) for a symmetric positive definite 3x3 (or n x n) K."""
    check_spd(stiffness, "stiffness")
    values, vectors = np.linalg.eigh(stiffness)
    return principal_damping(values, vectors, damping_ratio, mass)


def cartesian_gains_from_config(
    config: ControllerConfig, translational_stiffness: NDArray[np.float64] | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(K, D) 6x6 from the config; ``translational_stiffness`` (3x3) replaces the configured diagonal."""
    if translational_stiffness is None:
        k_t = np.diag(config.base_translational_stiffness)
    else:
        k_t = np.asarray(translational_stiffness, dtype=float)
    k_r = np.diag(config.rotational_stiffness_nm_per_rad)
    if config.translational_damping_n_s_per_m is not None and translational_stiffness is None:
        d_t = np.diag(config.translational_damping_n_s_per_m)
    else:
        d_t = damping_from_stiffness(k_t, config.damping_ratio, config.apparent_mass_kg)
    if config.rotational_damping_nm_s_per_rad is not None:
        d_r = np.diag(config.rotational_damping_nm_s_per_rad)
    else:
        d_r = damping_from_stiffness(k_r, config.damping_ratio, config.apparent_inertia_kg_m2)
    stiffness = np.zeros((6, 6))
    damping = np.zeros((6, 6))
    stiffness[:3, :3], stiffness[3:, 3:] = k_t, k_r
    damping[:3, :3], damping[3:, 3:] = d_t, d_r
    return stiffness, damping

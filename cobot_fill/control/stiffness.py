"""Self-tuning stiffness (paper eqs. 8-9; ``docs/motions.md``): the ellipsoid along the motion direction and
its rate-independent smoothing.

Eq. 8: K_des = U Sigma_k U^T, D_des = U Sigma_d U^T with Sigma_k = diag(k_high, k_low, k_low) and
U = [u, v, w] an orthonormal basis whose first column is the motion direction u. Damping follows from
the damping ratio (d = 2 zeta sqrt(k m), :mod:`cobot_fill.control.gains`) unless given explicitly.

Eq. 9: K <- f K_des + (1 - f) K every tick, with f = 0.005 at 1 kHz. Written rate-independently as a
first-order filter with time constant tau: f = 1 - exp(-dt / tau); tau = 0.2 s gives f = 0.00499 at
1 kHz (the paper's 0.005) and the same 95 % rise time (3 tau = 0.6 s) at any control rate.

The rotational stiffness stays constant. Modes (config ``stiffness_mode``) let the paper's comparison be
rerun: ``adaptive`` (the ellipsoid during motions that adapt), ``stiff`` (isotropic k_high) and
``compliant`` (isotropic k_low).
"""

from __future__ import annotations

import math
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from cobot_fill.config.models import ControllerConfig
from cobot_fill.control.gains import cartesian_gains_from_config, from_principal, principal_damping
from cobot_fill.control.kernels import filter_toward


class StiffnessMode(StrEnum):
    ADAPTIVE = "adaptive"
    STIFF = "stiff"
    COMPLIANT = "compliant"


def motion_basis(direction: NDArray[np.float64]) -> NDArray[np.float64]:
    """U (3x3, orthonormal, right-handed) with U[:, 0] = direction / |direction|.

    The second column is built from the cross product with the world axis least aligned with u (so
    u parallel to z is handled), the third completes the basis.
    """
    u = np.asarray(direction, dtype=float)
    norm = math.sqrt(float(u @ u))
    if not math.isfinite(norm) or norm < 1e-9:
        raise ValueError(f"motion direction must be a finite non-zero vector, got {direction}")
    ux, uy, uz = (float(c) / norm for c in u)
    # v = u x e_k with e_k the world axis least aligned with u; w = u x v.
    k = min(range(3), key=lambda i: abs((ux, uy, uz)[i]))
    if k == 0:
        vx, vy, vz = 0.0, uz, -uy
    elif k == 1:
        vx, vy, vz = -uz, 0.0, ux
    else:
        vx, vy, vz = uy, -ux, 0.0
    vn = math.sqrt(vx * vx + vy * vy + vz * vz)
    vx, vy, vz = vx / vn, vy / vn, vz / vn
    wx, wy, wz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    return np.array([[ux, vx, wx], [uy, vy, wy], [uz, vz, wz]])


def stiffness_ellipsoid(direction: NDArray[np.float64], k_high: float, k_low: float) -> NDArray[np.float64]:
    """K_des = U diag(k_high, k_low, k_low) U^T [N/m] (eq. 8)."""
    return from_principal(np.array([k_high, k_low, k_low]), motion_basis(direction))


def filter_coefficient(dt_s: float, time_constant_s: float) -> float:
    """f of eq. 9 for a control period ``dt_s`` and a time constant: 1 - exp(-dt / tau)."""
    if dt_s <= 0 or time_constant_s <= 0:
        raise ValueError("dt_s and time_constant_s must be > 0")
    return 1.0 - math.exp(-dt_s / time_constant_s)


class StiffnessAdapter:
    """Desired and smoothed translational stiffness and damping (3x3 each, in R).

    :meth:`set_motion_direction` (u, or None for the base stiffness) chooses the target per the mode;
    :meth:`update` advances the eq. 9 filter by one control period and returns the 6x6 (K, D) to use.
    """

    def __init__(self, config: ControllerConfig, *, dt_s: float, mode: StiffnessMode | str = StiffnessMode.ADAPTIVE,
                 ) -> None:
        self.config = config
        self.mode = StiffnessMode(mode)
        self.dt_s = dt_s
        self.f = filter_coefficient(dt_s, config.stiffness_filter_time_constant_s)
        base_k, base_d = cartesian_gains_from_config(config)
        self._base_k = base_k[:3, :3].copy()
        self._base_d = base_d[:3, :3].copy()
        self._stiffness6 = base_k
        self._damping6 = base_d
        self.direction: NDArray[np.float64] | None = None
        self.stiff_vertical = False
        """Keep k_high along z in the ellipsoid of a horizontal motion (a held item slid on the items of a
        lower layer: soft along z, it sags into the gaps between them and catches on their rims)."""
        self.desired_stiffness = self._base_k.copy()
        self.desired_damping = self._base_d.copy()
        self.stiffness = self._base_k.copy()
        self.damping = self._base_d.copy()
        # After 25 time constants the remaining gap is e^-25 ~ 1e-11 of the step: snap and stop filtering.
        self._ticks_to_converge = 0
        self._converge_ticks = max(1, math.ceil(25.0 * config.stiffness_filter_time_constant_s / dt_s))

    def set_motion_direction(self, direction: NDArray[np.float64] | None) -> None:
        """Adapt to motion along ``direction`` (a 3-vector in R), or go back to the base stiffness (None).

        ``adaptive``: the eq. 8 ellipsoid (k_high along u, k_low across); ``stiff``: k_high everywhere;
        ``compliant``: k_low everywhere. With None every mode uses the configured base stiffness. With
        :attr:`stiff_vertical` set and u horizontal, ``adaptive`` keeps k_high along z too.
        """
        c = self.config
        self._ticks_to_converge = self._converge_ticks
        if direction is None:
            self.direction = None
            self.desired_stiffness = self._base_k.copy()
            self.desired_damping = self._base_d.copy()
            return
        basis = motion_basis(direction)
        self.direction = basis[:, 0]
        if self.mode is StiffnessMode.ADAPTIVE:
            values = np.array([c.k_high_n_per_m, c.k_low_n_per_m, c.k_low_n_per_m])
            if self.stiff_vertical and abs(float(basis[2, 2])) > 0.99:  # w is vertical when u is horizontal
                values[2] = c.k_high_n_per_m
        elif self.mode is StiffnessMode.STIFF:
            values = np.full(3, c.k_high_n_per_m)
        else:
            values = np.full(3, c.k_low_n_per_m)
        self.desired_stiffness = from_principal(values, basis)  # eq. 8: U Sigma_k U^T
        self.desired_damping = principal_damping(values, basis, c.damping_ratio, c.apparent_mass_kg)  # U Sigma_d U^T

    def snap(self) -> None:
        """Jump to the desired stiffness without smoothing (e.g. at reset)."""
        self.stiffness = self.desired_stiffness.copy()
        self.damping = self.desired_damping.copy()
        self._stiffness6[:3, :3] = self.stiffness
        self._damping6[:3, :3] = self.damping
        self._ticks_to_converge = 0

    @property
    def converged(self) -> bool:
        """Whether K and D have reached the desired values (to 1e-11 of the last step)."""
        return self._ticks_to_converge == 0

    def update(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """One eq. 9 step; returns the 6x6 (K, D) with the constant rotational part."""
        if self._ticks_to_converge == 0:
            return self._stiffness6, self._damping6
        self._ticks_to_converge -= 1
        if self._ticks_to_converge == 0:
            self.snap()
            return self._stiffness6, self._damping6
        filter_toward(self.stiffness, self.desired_stiffness, self.f, self._stiffness6)
        filter_toward(self.damping, self.desired_damping, self.f, self._damping6)
        return self._stiffness6, self._damping6

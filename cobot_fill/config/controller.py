"""The control sections: the Cartesian impedance controller (``[controller]``, paper eqs. 5-9), the
momentum observer of the external torques (``[observer]``) and the motions (``[planning]``, paper 3.4).

The defaults are the paper's numbers where it gives them (k_high = 1400 N/m, k_low = 200 N/m, f = 0.005
at 1 kHz, i.e. a 0.2 s time constant, 3 N and 10 N contact thresholds) and Franka's limits; the rest are
documented choices.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from cobot_fill import franka
from cobot_fill.config.base import NonNegative, Positive, StrictModel, Vec3Positive


class ControllerConfig(StrictModel):
    """Cartesian impedance controller gains (paper eqs. 5-9) and limits."""

    translational_stiffness_n_per_m: Vec3Positive | None = None
    """Stiffness along the x, y, z axes of R used outside adaptive phases [N/m] (None: ``k_high_n_per_m``
    along every axis, the paper's robot, stiff wherever it does not slide)."""
    rotational_stiffness_nm_per_rad: Vec3Positive = (60.0, 60.0, 60.0)
    """Rotational stiffness about x, y, z of R [N m/rad]; constant (the paper adapts only translation)."""
    damping_ratio: Positive = 1.0
    """Damping ratio zeta used when no explicit damping is given."""
    translational_damping_n_s_per_m: Vec3Positive | None = None
    """Explicit translational damping [N s/m]; overrides ``damping_ratio`` for translation."""
    rotational_damping_nm_s_per_rad: Vec3Positive | None = None
    """Explicit rotational damping [N m s/rad]; overrides ``damping_ratio`` for rotation."""
    apparent_mass_kg: Positive = 8.0
    """Apparent translational mass of the TCP used to turn a damping ratio into damping,
    d = 2 zeta sqrt(k m) [kg]. With the orientation held, the Cartesian inertia (J M^-1 J^T)^-1 of the
    Panda near the ready pose is 5-12 kg along x, y, z (armature included); 8 kg keeps a 5 cm step
    under 5 % overshoot on every axis."""
    apparent_inertia_kg_m2: Positive = 0.2
    """Apparent rotational inertia of the TCP for the same purpose [kg m^2]."""
    acceleration_feedforward: bool = True
    """Add M J^+ (a_d - dJ/dt qd_d) to the law, a_d the target's acceleration (Ruckig's point-to-point
    motions) and qd_d = J^+ v_d its twist in joints: the TCP keeps to its target through fast motions instead
    of lagging it by Lambda a_d / K (the paper's law has no such term; its motions are slow)."""
    joint_limit_band_rad: Annotated[float, Field(ge=0.0, le=0.5, allow_inf_nan=False)] = 0.1
    """Within this of a joint's position limit a joint spring pushes it back, in the law's full joint space
    (not the null space: the limit wins over the Cartesian target) [rad]; 0: none (the paper's law has
    none). Without it a push can drive a joint onto its stop, whose torque the observers read as a
    contact."""
    joint_limit_torque_fraction: Annotated[float, Field(gt=0.0, le=1.0, allow_inf_nan=False)] = 0.5
    """The joint-limit spring's torque at the limit, as a share of the joint's torque limit [-] (its
    stiffness that over the band; its damping there 0.1 s times the stiffness)."""
    k_high_n_per_m: Positive = 1400.0
    """Stiffness along the motion direction in adaptive mode (paper eq. 8) [N/m]."""
    k_low_n_per_m: Positive = 200.0
    """Stiffness across the motion direction in adaptive mode (paper eq. 8) [N/m]."""
    stiffness_mode: Literal["adaptive", "stiff", "compliant"] = "adaptive"
    """During motions that adapt (the slide): ``adaptive`` is the paper's ellipsoid (k_high along the
    motion, k_low across), ``stiff`` isotropic k_high, ``compliant`` isotropic k_low."""
    stiffness_filter_time_constant_s: Positive = 0.2
    """Time constant of the stiffness smoothing (paper eq. 9: f = 0.005 at 1 kHz) [s]."""
    nullspace_stiffness_nm_per_rad: NonNegative = 10.0
    """Joint spring towards the initial configuration in the null space (paper eq. 6) [N m/rad]."""
    nullspace_damping_nm_s_per_rad: NonNegative = 2.0
    """Joint damping in the null space [N m s/rad]."""
    pinv_damping: Positive = 0.01
    """Damping lambda of the damped pseudo-inverses J^T (J J^T + lambda^2 I)^-1 [-]."""
    torque_rate_limit_nm_per_s: Annotated[float, Field(gt=0, le=franka.TAU_RATE_MAX, allow_inf_nan=False)] = (
        franka.TAU_RATE_MAX
    )
    """Limit of the change of commanded torque [N m/s]; at most Franka's 1000 N m/s."""
    damping_velocity_filter_s: Annotated[float, Field(ge=0.0, le=0.02, allow_inf_nan=False)] = 0.002
    """Time constant of the first-order low-pass on the joint velocities the law's damping acts on
    (Cartesian and nullspace; docs/control.md) [s]; 0: the measured velocities. An impact changes the
    arm's velocity within a tick, and the full damping would change its torque faster than the rate limit."""

    @property
    def base_translational_stiffness(self) -> tuple[float, float, float]:
        """The stiffness outside adaptive phases, x, y, z of R [N/m]."""
        if self.translational_stiffness_n_per_m is None:
            return (self.k_high_n_per_m,) * 3
        return self.translational_stiffness_n_per_m


class ObserverConfig(StrictModel):
    """Generalized-momentum observer of the external joint torques."""

    gain_per_s: Positive = 60.0
    """Observer gain K_o [1/s]: the residual follows tau_ext with a first-order lag of 1/K_o."""


class PlanningConfig(StrictModel):
    """Motions (paper 3.4)."""

    profile: Literal["quintic", "ruckig"] = "ruckig"
    """Point-to-point time law: fifth-order polynomial (the paper) or jerk-limited Ruckig (time-optimal within
    the Cartesian limits below and the joints' limits along the path, ``docs/motions.md``)."""
    max_speed_m_per_s: Annotated[float, Field(gt=0, le=franka.CARTESIAN_SPEED_MAX, allow_inf_nan=False)] = 1.5
    """Peak TCP speed of point-to-point motions [m/s] (at most Franka's 1.7 m/s; the paper's cell: 0.25)."""
    max_angular_speed_rad_per_s: Annotated[float, Field(gt=0, le=franka.ROTATION_SPEED_MAX, allow_inf_nan=False)] = 2.0
    """Peak rotational speed of the TCP in point-to-point motions [rad/s] (at most Franka's 2.5 rad/s; the
    paper's cell: 1.0)."""
    max_acceleration_m_per_s2: Annotated[float, Field(gt=0, le=franka.CARTESIAN_ACCELERATION_MAX,
                                                       allow_inf_nan=False)] = 5.0
    """Ruckig only: TCP acceleration limit [m/s^2] (angular: the same number in rad/s^2)."""
    max_jerk_m_per_s3: Annotated[float, Field(gt=0, le=franka.CARTESIAN_JERK_MAX, allow_inf_nan=False)] = 50.0
    """Ruckig only: TCP jerk limit [m/s^3] (angular: the same number in rad/s^3)."""
    joint_limit_fraction: Annotated[float, Field(gt=0, le=1.0, allow_inf_nan=False)] = 0.9
    """Ruckig only: the share of Franka's joint velocity, acceleration and jerk limits the motion keeps to
    along its whole path (``docs/motions.md``) [-]."""
    settle_s: NonNegative = 0.1
    """Hold at the goal after a point-to-point motion before it reports 'reached' [s]."""
    settle_before_contact_s: NonNegative = 0.1
    """Hold before a contact-detection motion (the pick's descent, the put-down, the slide, the seat), so
    that the force bias is sampled at rest [s] (the paper's cell: 0.25 s)."""
    rise_speed_m_per_s: Annotated[float, Field(gt=0, le=franka.CARTESIAN_SPEED_MAX, allow_inf_nan=False)] = 0.25
    """Peak speed of the pick's rise from the surface it touched to the grasp height (the open fingers
    beside the item, touching nothing) [m/s]."""
    clear_pads_speed_m_per_s: Annotated[float, Field(gt=0, le=0.1, allow_inf_nan=False)] = 0.03
    """Peak speed of the retreat's first 2 cm after a release, the open pads in the gaps beside the
    neighbours [m/s] (at full speed they stuck and slipped on them, and the law's torque stepped over
    Franka's rate limit; the paper's cell: the contact speed)."""
    contact_speed_m_per_s: Positive = 0.03
    """Speed of contact-detection motions [m/s]."""
    contact_acceleration_m_per_s2: Positive = 0.5
    approach_speed_m_per_s: Annotated[float, Field(gt=0, le=franka.CARTESIAN_SPEED_MAX, allow_inf_nan=False)] = 0.25
    """The guarded approach's speed (``additions.guarded_approach``) [m/s]: a contact-detection motion
    towards a surface perception expects goes this fast until ``approach_guard_m`` above it."""
    box_approach_speed_m_per_s: Annotated[float, Field(gt=0, le=franka.CARTESIAN_SPEED_MAX,
                                                       allow_inf_nan=False)] = 0.1
    """The guarded approach's speed into the box [m/s] (the put-down, a pick from the box): beside the
    neighbours, where a few millimetres of error land the held item on a rim; met at 0.25 m/s, a rim
    tripped the collision reflex (at 0.1 m/s it does not)."""
    approach_acceleration_m_per_s2: Positive = 1.0
    """The guarded approach's and the guarded slide's acceleration, and their braking to the contact speed
    [m/s^2] (braking at 1.5 m/s^2 stepped the law's torque at joint 2 by 1.01 x Franka's rate limit)."""
    slide_approach_speed_m_per_s: Annotated[float, Field(gt=0, le=0.25, allow_inf_nan=False)] = 0.1
    """The guarded slide's speed (``additions.guarded_slide``) [m/s], until ``approach_guard_m`` short of the
    item's expected contact."""
    approach_guard_m: Positive = 0.01
    """Where the guarded approach has slowed to the contact speed: this far above the expected surface [m]
    (the perceived belt or box floor; the error it must cover is a few millimetres)."""
    slide_guard_m: Positive = 0.02
    """Where the guarded slide has slowed to the contact speed: this far short of the item's expected
    contact on each axis [m] (from the box's height map on a 1 cm grid: half a cell and the items' error)."""
    contact_stop_deceleration_m_per_s2: Positive = 1.5
    """How fast a contact-detection motion's target comes to rest on an axis that met contact [m/s^2]:
    0.03 m/s stops in 20 ms and 0.3 mm. The damping's feed-forward ramps down with it (D dv per tick,
    about 0.3 N at k_high); faster, that ramp and the velocity step of the impact itself may together
    ask for more than the 1 N m per tick the torque-rate limit allows."""
    down_threshold_n: Positive = 3.0
    """Contact threshold of downward contact-detection motions (conveyor, box floor) [N], over the bias."""
    slide_threshold_n: Positive = 10.0
    """Contact threshold of the slide along u [N], projected on the axes (about 7 N each on a diagonal)."""
    seat_threshold_n: Positive = 5.0
    """Contact threshold of the seating move after the slide [N] (``task.seat``)."""
    seat_speed_m_per_s: Annotated[float, Field(gt=0, le=0.1, allow_inf_nan=False)] = 0.02
    """Speed of the seating move [m/s]: slower than the slide's, as a carton's plate drags along the row it
    was slid against while its side meets the next neighbour (at 3 cm/s that impact stepped the law's
    torque at joint 4 by 1.04 x Franka's rate limit in one tick)."""
    seat_max_travel_m: Positive = 0.015
    """The seating move ends after this much travel without contact [m] (not a failure: nothing was
    there to seat against)."""
    slide_overrun_m: NonNegative = 0.002
    """``additions.slide_bound``: an axis of the slide stops once the item is this far past where the
    box's height map expects it to meet its neighbour or wall [m] (where it stops on a contact, an item
    ends within about 2 mm of that; at 3 mm a bounded carton ended up to 5.3 mm off its plan)."""
    contact_max_travel_m: Positive = 0.25
    """A contact-detection motion that travels this far without contact ends as a failure [m]."""
    contact_max_duration_s: Positive = 12.0
    """... or that lasts this long [s]."""
    per_axis_stop: bool = True
    """Stop each axis of a diagonal slide on its own contact and continue along the other (paper iter. 6)."""
    raise_threshold_on_axis_stop: bool = True
    """When an axis of a diagonal slide stops, project the threshold on the remaining direction again: the
    axis left goes on with the full ``slide_threshold_n`` (paper iter. 6: "F_ext,th(x) raises"). ``false``
    keeps the first projection (about 7 N each on a diagonal)."""


__all__ = ["ControllerConfig", "ObserverConfig", "PlanningConfig"]

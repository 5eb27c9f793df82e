"""The safety section (``[safety]``): the presence monitor that pauses the robot, speed and separation
monitoring, and the collision reflex, with the human-contact limit the report checks."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from cobot_fill.config.base import NonNegative, Positive, StrictModel


class SafetyConfig(StrictModel):
    """Working beside a human: the presence monitor that pauses the robot, and the collision reflex."""

    monitor: bool = True
    """Watch the box area with the camera while the robot moves; pause while something that is not the
    robot rises above the items there (a hand, an arm), resume by itself once it is gone."""
    monitor_rate_hz: Positive = 10.0
    """Depth frames per second of sim time the monitor looks at while the robot moves [Hz]."""
    monitor_resolution_px: tuple[Annotated[int, Field(ge=16, le=4096)], Annotated[int, Field(ge=16, le=4096)]] = (
        160, 120)
    """(width, height) of the monitor's depth frames: the camera's stream, downscaled [px]."""
    monitor_margin_m: NonNegative = 0.30
    """The watched zone: the box's inner floor grown by this on every side [m]."""
    monitor_min_pixels: Annotated[int, Field(ge=1)] = 6
    """Pixels above the items in the zone, off the robot, that count as a person [-]."""
    monitor_clear_s: Positive = 1.0
    """Resume after the zone has been seen clear for this long [s]."""
    monitor_blind_stop_s: Positive = 0.3
    """A monitor whose frames are unfit (stale, frozen, holed: ``perception/frame_check.py``) for longer than
    this stops the arm [s]; until then each blind look lets it run only as fast as the last fresh look's
    separation, less what the person and the arm may have closed since, allows."""
    pause_ramp_s: Positive = 0.1
    """A paused motion slows to rest (and later back to speed) over this time [s], or longer: ..."""
    stop_deceleration_m_per_s2: Positive = 2.0
    """... a motion whose peak speed is higher than this times ``pause_ramp_s`` slows at this deceleration
    (its peak speed / this) [m/s^2]: from 0.68 m/s in 0.1 s the law's damping and spring stepped its torque
    by 1.35 N m a tick, over Franka's rate limit."""
    ssm: bool = True
    """Speed and separation monitoring (ISO/TS 15066 5.5.4), with the presence monitor: in the monitor's depth
    frames, over the whole view, the separation S from the arm's surface to the person; the motion runs no
    faster than the speed whose protective separation distance S_p is at most S (``cobot_fill/iso_ts_15066.py``;
    ``docs/human.md``), and stops where even a robot at rest is too near."""
    ssm_stop_lag_s: NonNegative = 0.05
    """The stopping time T_s of S_p is the stop's ramp (``pause_ramp_s`` or the peak speed over
    ``stop_deceleration_m_per_s2``) and this: the arm's lag behind its target (``tests/test_safety.py``
    measures the stop) [s]."""
    ssm_intrusion_m: NonNegative = 0.09
    """The intrusion distance C of S_p [m]: ISO 13855's C = 8 (d - 14 mm) for the monitor's detection
    capability d, ``monitor_min_pixels`` pixels of about 1 cm at 160 x 120 over the cell (d about 25 mm)."""
    ssm_uncertainty_m: NonNegative = 0.02
    """Z_d + Z_r of S_p [m]: the monitor's error in S (the ``monitor_min_pixels``-th nearest point lies a
    pixel or two inside his edge: about 1 cm a pixel in the top camera's frames, 1.6 cm in the safety
    camera's, where 0.04 covers it; the depth noise) and the arm's tracking error."""
    pfl: bool = True
    """Power and force limiting caps the speed near the person (while SSM slows the motion) at the transient
    contact speed of ISO/TS 15066 Annex A for the hand and the lower arm, with the Panda's effective mass."""
    ssm_robot_radius_m: NonNegative = 0.07
    """The separation is measured from the arm's surface: the distance to its skeleton (segments through
    the joints, from the controller's model) less this radius [m]."""
    pause_timeout_s: Positive = 120.0
    """A motion paused this long without a break fails (the FSM's retries take over) [s]."""
    reflex: bool = True
    """Collision reflex outside contact-detection motions (like Franka's): an unexpected external force
    stops the motion compliantly; it resumes once the contact is gone."""
    reflex_force_n: Positive = 20.0
    """Reflex threshold on |F_ext| at the TCP [N] (franka_ros' default lower force threshold, 20 N)."""
    reflex_torque_nm: tuple[Positive, Positive, Positive, Positive, Positive, Positive, Positive] = (
        20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0)
    """Reflex thresholds on the external joint torques [N m] (franka_ros' default lower torque
    thresholds), for contacts on the arm away from the TCP."""
    reflex_observer_gain_per_s: Positive = 400.0
    """Gain of the reflex's own momentum observer [1/s]: 2.5 ms of lag, fast enough to stop within
    10 ms (the contact-detection motions keep the smoother ``observer.gain_per_s``)."""
    reflex_contact_margin_n: Positive = 30.0
    """During a contact-detection motion the force along its direction is expected up to its threshold
    plus this [N]; more, a force across it above ``reflex_force_n``, or a joint torque the TCP force does
    not explain (a contact on another link) trips the reflex."""
    reflex_damping_ratio: Annotated[float, Field(ge=0.0, le=1.0, allow_inf_nan=False)] = 0.1
    """In a reflex the Cartesian damping falls to this share of its own (the spring to none), both released
    as fast as the torque-rate limit allows (docs/control.md): the arm gives way to the push [-]."""
    reflex_clear_s: Positive = 0.5
    """After a reflex, resume once the external force has stayed below half the thresholds this long [s]."""
    reflex_timeout_s: Positive = 30.0
    """... or give the motion up after this long [s]."""
    reflex_max_per_motion: Annotated[int, Field(ge=1, le=100)] = 3
    """A motion that trips the reflex this many times fails (it keeps running into something) [-]."""
    human_contact_limit_n: Positive = 140.0
    """Limit of the robot-human contact force the report checks [N] (ISO/TS 15066, quasi-static, hand)."""


__all__ = ["SafetyConfig"]

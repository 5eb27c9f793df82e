"""Pydantic models of a scenario file (TOML). Units are in the key names; all floats must be finite.

The defaults are the paper's numbers where it gives them (k_high = 1400 N/m, k_low = 200 N/m, f = 0.005
at 1 kHz, i.e. a 0.2 s time constant, 3 N and 10 N contact thresholds) and Franka's limits; the rest are
documented choices. Our additions to the paper's method (``additions``) are on by default;
``scenes/paper.toml`` switches every one off.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from cobot_fill import franka

Finite = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Vec3Positive = tuple[Positive, Positive, Positive]


class StrictModel(BaseModel):
    """Base of every config model: unknown keys, non-finite floats and wrong types are errors."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True, strict=False)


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

    profile: Literal["quintic", "ruckig"] = "quintic"
    """Point-to-point time law: fifth-order polynomial (the paper) or jerk-limited Ruckig."""
    max_speed_m_per_s: Annotated[float, Field(gt=0, le=franka.CARTESIAN_SPEED_MAX, allow_inf_nan=False)] = 0.25
    """Peak TCP speed of point-to-point motions [m/s] (at most Franka's 1.7 m/s)."""
    max_angular_speed_rad_per_s: Positive = 1.0
    max_acceleration_m_per_s2: Positive = 1.0
    """Ruckig: TCP acceleration limit [m/s^2] (angular: the same number in rad/s^2); and the guarded
    approach's (``additions.guarded_approach``)."""
    max_jerk_m_per_s3: Positive = 10.0
    """Ruckig only: TCP jerk limit [m/s^3] (angular: the same number in rad/s^3)."""
    settle_s: NonNegative = 0.1
    """Hold at the goal after a point-to-point motion before it reports 'reached' [s]."""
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
    approach_guard_m: Positive = 0.02
    """Where the guarded approach has slowed to the contact speed: this far above the expected surface [m]
    (the perceived belt or box floor; the error it must cover is a few millimetres)."""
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


class PerceptionErrorConfig(StrictModel):
    """Errors injected into what perception reports, to measure how the method copes with it (default:
    none; ``docs/perception.md``). Each is drawn once per iteration (a pick-and-place cycle) from a
    generator seeded by the scenario's seed, apart from the camera's noise, and holds for the whole
    iteration, as a wrong estimate would."""

    box_xy_std_m: NonNegative = 0.0
    """Standard deviation of the detected box pose's offset along each of R's x and y [m]."""
    box_yaw_std_rad: NonNegative = 0.0
    """Standard deviation of the detected box yaw's offset, about the box's centre [rad]."""
    grid_flip_fraction: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)] = 0.0
    """Share of the occupancy grid's cells whose belief the strategy sees flipped (p -> 1 - p)."""
    marker_xy_std_m: NonNegative = 0.0
    """Standard deviation of the pick pose's offset from the marker along each of R's x and y [m]."""

    @property
    def enabled(self) -> bool:
        return any(v > 0 for v in (self.box_xy_std_m, self.box_yaw_std_rad, self.grid_flip_fraction,
                                   self.marker_xy_std_m))


class PerceptionConfig(StrictModel):
    """Perception from the top-down camera (paper 3.1)."""

    grid_resolution_m: Positive = 0.01
    """Occupancy grid cell size [m] (the paper: 1 cm)."""
    grid_frames: Annotated[int, Field(ge=1, le=60)] = 5
    """Depth frames fused per grid request."""
    p_hit: Annotated[float, Field(gt=0.5, lt=1, allow_inf_nan=False)] = 0.75
    """Inverse sensor model: occupancy probability after one 'occupied' observation."""
    p_miss: Annotated[float, Field(gt=0, lt=0.5, allow_inf_nan=False)] = 0.25
    """... after one 'free' observation."""
    log_odds_max: Positive = 3.0
    """Clamp of the log-odds (|l| <= 3: p within [0.047, 0.953]), so a removed item reads free within
    4 frames."""
    marker_refine_with_depth: bool = True
    """Refine the ArUco pose with the depth over the marker (distance and normal)."""
    error: PerceptionErrorConfig = PerceptionErrorConfig()
    """Injected errors (default none): :class:`PerceptionErrorConfig`."""


class GripperConfig(StrictModel):
    """Franka Hand use."""

    grasp_force_n: Annotated[float, Field(gt=0, le=franka.HAND_MAX_FORCE, allow_inf_nan=False)] = 30.0
    """Squeeze force per finger [N]."""
    speed_m_per_s: Annotated[float, Field(gt=0, le=0.2, allow_inf_nan=False)] = 0.1
    epsilon_m: Annotated[float, Field(gt=0, le=0.04, allow_inf_nan=False)] = 0.008
    """Grasp tolerance on the width, both ways [m]."""
    timeout_s: Positive = 2.0
    grasp_depth_m: Positive = 0.018
    """The fingertips close this far below the top of an item [m]: items are held by their top, so the
    fingers stay above the box walls and clear of neighbouring items (the hand's finger axis runs along
    the box diagonal) while the item slides."""
    release_opening_m: Annotated[float, Field(gt=0, le=0.04, allow_inf_nan=False)] = 0.01
    """Open this much wider than the item to let go of it [m]: half of it per finger. The pads stand in
    the gaps between the neighbours; opening further pushes them."""


class SupportConfig(StrictModel):
    """The support rule of a layered box (``docs/strategy.md``, "Layers"): a goal or a start on a layer
    above the floor is admissible when at least ``min_share`` of the footprint stands on surfaces within
    ``tolerance_m`` of the layer's height and its centre lies ``com_margin_m`` inside the support polygon."""

    min_share: Annotated[float, Field(gt=0, le=1, allow_inf_nan=False)] = 0.75
    tolerance_m: Annotated[float, Field(gt=0, le=0.02, allow_inf_nan=False)] = 0.008
    """Also: a cell higher than the layer by more than this stands above it (occupied there) [m]."""
    com_margin_m: Annotated[float, Field(ge=0, le=0.05, allow_inf_nan=False)] = 0.0


class StrategyConfig(StrictModel):
    """Items placing strategy (paper Alg. 1) as the task uses it."""

    goal_policy: Literal["scan", "contact"] = "scan"
    """``scan``: the paper's first empty subgrid; ``contact``: the most enclosed empty subgrid."""
    start_offset_m: Positive | None = None
    """Start further than one subgrid from the goal, up to this distance, when space allows [m]."""
    push_back_cells: Annotated[int, Field(ge=1, le=3)] = 2
    """With ``additions.push_back``: how far a displaced neighbour may overlap a goal [cells]."""
    support: SupportConfig = SupportConfig()
    """Where an item may stand on the items below it (``task.max_layers`` > 1)."""
    method: Literal["place_and_slide", "peg_in_hole"] = "place_and_slide"
    """``place_and_slide``: the paper's method, put down at a free start and slide along u to the goal;
    ``peg_in_hole``: the baseline it argues against, lowered straight down at the goal (start = goal,
    kept ``task.start_clearance_m`` off the occupied sides when ``additions.start_clearance`` is on) with
    the same contact detection and released where it stopped, a jam (contact above the floor) included."""


class SafetyConfig(StrictModel):
    """Working beside a human: the presence monitor that pauses the robot, and the collision reflex."""

    monitor: bool = True
    """Watch the box area with the camera while the robot moves; pause while something that is not the
    robot rises above the items there (a hand, an arm), resume by itself once it is gone."""
    monitor_rate_hz: Positive = 5.0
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
    pause_ramp_s: Positive = 0.1
    """A paused motion slows to rest (and later back to speed) over this time [s]."""
    ssm: bool = True
    """Speed and separation monitoring (ISO 10218-2), with the presence monitor: the motion's speed scales
    with the human's distance to the arm, measured in the monitor's depth frames over the whole view —
    full speed above ``ssm_full_speed_m``, stopped below ``ssm_stop_m``, linear between."""
    ssm_full_speed_m: Positive = 0.5
    ssm_stop_m: Positive = 0.2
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
    reflex_clear_s: Positive = 0.5
    """After a reflex, resume once the external force has stayed below half the thresholds this long [s]."""
    reflex_timeout_s: Positive = 30.0
    """... or give the motion up after this long [s]."""
    reflex_max_per_motion: Annotated[int, Field(ge=1, le=100)] = 3
    """A motion that trips the reflex this many times fails (it keeps running into something) [-]."""
    human_contact_limit_n: Positive = 140.0
    """Limit of the robot-human contact force the report checks [N] (ISO/TS 15066, quasi-static, hand)."""

    @model_validator(mode="after")
    def _ssm_band(self) -> SafetyConfig:
        if self.ssm_stop_m >= self.ssm_full_speed_m:
            raise ValueError(f"ssm_stop_m ({self.ssm_stop_m}) must be below ssm_full_speed_m "
                             f"({self.ssm_full_speed_m})")
        return self


HumanActionKind = Literal["add_item", "remove_item", "move_item", "move_box", "reach_into_box", "reach_to_robot"]


class HumanActionConfig(StrictModel):
    """One action of the scripted human (``[[human.actions]]``), done in the order of the file.

    An action starts once the robot has placed ``after_robot_placed`` items and the sim time is at least
    ``at_s``, then ``delay_s`` later (and after the previous action ended).
    """

    action: HumanActionKind
    after_robot_placed: Annotated[int, Field(ge=0)] = 0
    at_s: NonNegative = 0.0
    delay_s: NonNegative = 0.0
    cell: tuple[Annotated[int, Field(ge=0)], Annotated[int, Field(ge=0)]] | None = None
    """(row, col) of an item-sized cell of the box (row along B's y): where to add an item, which to remove,
    or where to reach. None: the human chooses (add: a free spot from the far corner, clear of the robot;
    remove: the item nearest the far corner)."""
    from_xy_m: tuple[Finite, Finite] | None = None
    """``move_item``: take the item nearest this point of B [m]."""
    to_xy_m: tuple[Finite, Finite] | None = None
    """``move_item``: put it here, in B [m]; ``move_box``: the box's new centre in R [m]."""
    to_yaw_rad: Finite | None = None
    """``move_box``: the box's new yaw in R [rad] (None: keep it)."""
    stay_s: NonNegative = 2.0
    """``reach_into_box``: how long the hand stays in the box [s]."""
    robot_body: str = "link4"
    """``reach_to_robot``: the body of the arm the hand pushes."""
    push_m: NonNegative = 0.05
    """``reach_to_robot``: how far past first touch the hand pushes on [m]."""
    speed_m_per_s: Annotated[float, Field(gt=0, le=1.6, allow_inf_nan=False)] | None = None
    """Peak hand speed of this action [m/s] (None: ``human.speed_m_per_s``); ``reach_to_robot``: of the
    push (None: 0.25 m/s)."""
    wait_for_robot: bool = True
    """Wait (at most ``human.wait_for_robot_s``) for the robot's hand to move off where he reaches; False:
    reach in at once, whatever the robot does (the robot then pauses for him)."""
    near_robot: bool = False
    """``remove_item``: take the item nearest the robot's hand (the one it may be sliding towards)."""
    during: Literal["any", "free_motion", "contact", "slide", "paused", "hold"] = "any"
    """Start only while the robot does this (after the other triggers): a point-to-point motion, a
    contact-detection motion down, a slide (or its seat), a motion stopped by the monitor, holding between
    motions — a scripted trouble's timing. The human learns it as he would by looking."""
    during_timeout_s: Positive = 120.0
    """... waiting for that at most this long, then starting anyway (noted in his events) [s]."""

    @model_validator(mode="after")
    def _needs(self) -> HumanActionConfig:
        if self.action == "move_item" and (self.from_xy_m is None or self.to_xy_m is None):
            raise ValueError("move_item needs from_xy_m and to_xy_m")
        if self.action == "move_box" and self.to_xy_m is None:
            raise ValueError("move_box needs to_xy_m (the box's new centre in R)")
        return self


class HumanConfig(StrictModel):
    """The scripted human co-worker: a hand and forearm (capsules the camera sees and the robot can touch)
    moved along smooth paths, who works through ``actions``."""

    enabled: bool = False
    supply_items: Annotated[int, Field(ge=0, le=60)] = 0
    """Items the human adds from: they stand on the bench at the human's side, out of the camera's view."""
    supply_xy_m: tuple[Finite, Finite] = (0.30, 0.62)
    """Where the human's supply begins on the bench, in R [m] (a row along +x)."""
    shoulder_xyz_m: tuple[Finite, Finite, Finite] = (0.55, 1.00, 0.45)
    """The human's shoulder, in R [m]: the forearm points from the hand towards it."""
    rest_xyz_m: tuple[Finite, Finite, Finite] = (0.55, 0.78, 0.30)
    """Where the hand waits between actions, out of the camera's view, in R [m]."""
    speed_m_per_s: Annotated[float, Field(gt=0, le=1.6, allow_inf_nan=False)] = 1.0
    """Peak hand speed of a reach [m/s] (at most 1.6 m/s: human speed, ISO/TS 15066)."""
    carry_box_speed_m_per_s: Annotated[float, Field(gt=0, le=1.6, allow_inf_nan=False)] = 0.2
    """Peak speed of the box while the human moves it [m/s] (the items in it ride along)."""
    placement_noise_m: NonNegative = 0.0005
    """Standard deviation of where the human puts an item down, per axis [m]."""
    push_force_n: Annotated[float, Field(gt=0, le=250, allow_inf_nan=False)] = 50.0
    """The most the human pulls his hand or forearm towards where he means it to be [N] (the weight of
    what he carries comes on top): a person pushes with tens of newtons; he does not impose a
    displacement."""
    withdraw_after_s: Positive = 3.0
    """Blocked by the robot for this long, the human withdraws his hand and tries again [s]."""
    max_withdrawals: Annotated[int, Field(ge=0, le=10)] = 2
    """... and after this many withdrawals in one action he gives the action up [-]."""
    wait_for_robot_s: Positive = 20.0
    """The longest the human waits for the robot's hand to move off where he is going, before he goes
    there anyway (the robot then pauses for him) [s]."""
    actions: tuple[HumanActionConfig, ...] = ()


class VizConfig(StrictModel):
    """The rerun recording (``cobot-fill run --rrd`` / ``--spawn``)."""

    decimation_ticks: Annotated[int, Field(ge=1, le=10000)] = 20
    """Log the time series every this many 1 ms ticks (20: 50 Hz)."""
    images: bool = True
    """Log the camera's RGB and depth at each perception request."""
    scene_3d_period_s: Positive = 0.2
    """Log the robot's and the items' 3D poses this often [s of sim time]."""


class TaskConfig(StrictModel):
    """The box-filling task (the FSM of ``docs/fsm.md``)."""

    max_retries: Annotated[int, Field(ge=0, le=20)] = 3
    """Retries of a failed step (marker not found, box not found, grasp failed, contact never found)
    before the FSM gives up on it."""
    retry_wait_s: Positive = 0.5
    """Hold between retries [s]."""
    item_wait_s: Positive = 20.0
    """How long to wait for the conveyor to bring an item before the run ends [s]."""
    static_wait_s: Positive = 0.5
    """Hold before perceiving again when the scene was not static [s]."""
    static_timeout_s: Positive = 60.0
    """Give up waiting for a static scene after this long [s]."""
    box_full_wait_s: Positive = 2.0
    """Hold before looking again while the box is full [s]."""
    box_full_timeout_s: NonNegative = 0.0
    """Keep waiting for space this long before the run ends [s] (0: a full box ends the run)."""
    clearance_m: Positive = 0.03
    """Height of a held item's bottom above the other items' tops on the way to the start [m]."""
    start_clearance_m: NonNegative = 0.004
    """``additions.start_clearance``: put an item down this far off the occupied cells around the start
    subgrid [m]."""
    start_search_step_m: NonNegative = 0.0015
    """``additions.feel_for_floor``: when the item put down at the start stops on something (a
    neighbour's rim in a narrow lane or pocket), lift it a little and feel for the floor again this far
    off in 8 directions (along B's y and x first), then twice as far — at most ``start_search_tries``
    times — before giving the start up [m]."""
    start_search_tries: Annotated[int, Field(ge=0, le=16)] = 16
    placement_tolerance_m: Positive = 0.015
    """A placement succeeds when the item's settled centre (ground truth, once the arm has left) is
    within this of the goal subgrid's centre [m], the item upright and the slide ended in contact. One
    grid cell plus 5 mm: the goal is the first free subgrid of a perceived 1 cm grid, so a half-covered
    cell beside a wall or a neighbour moves it a cell away from where the slide (and the seat) then
    correctly bring the item into contact; 5 mm is the box's slack and the perception error."""
    placement_max_tilt_deg: Annotated[float, Field(gt=0, le=45, allow_inf_nan=False)] = 5.0
    """... and tilted by less than this from the box's vertical [deg] (``items_upright`` too)."""
    placement_max_yaw_deg: Annotated[float, Field(gt=0, le=45, allow_inf_nan=False)] = 3.0
    """... and a carton turned by at most this from its planned yaw in the box [deg]."""
    max_items: Annotated[int, Field(ge=0)] | None = None
    """Stop after placing this many items (None: until the box is full or no item comes)."""
    mode: Literal["fill", "reorganize"] = "fill"
    """``fill``: pick from the conveyor and fill the box (paper 3.5); ``reorganize``: pick the items lying
    in the box and compact them with Alg. 2 (paper Fig. 11)."""
    reorganize_match_m: Positive = 0.02
    """Alg. 2: a detected item within this of a reorganized pose is that item [m]."""
    max_layers: Annotated[int, Field(ge=1, le=4)] = 1
    """Fill the box in up to this many layers (``docs/strategy.md``, "Layers"); 1: the floor only, the
    paper's single layer."""


class AdditionsConfig(StrictModel):
    """Our additions to the paper's method, one switch each (``docs/additions.md`` says what each fixes
    and ``tools/exp_ablation.py`` measures what it buys). All ``false`` is the paper's pipeline
    (``scenes/paper.toml``)."""

    clear_sweep: bool = True
    """Alg. 1: prefer starts whose slide to the goal crosses no occupied cell (the paper's ring weights can
    choose a diagonal start past a neighbour, which the slide then shoves)."""
    push_back: bool = True
    """Alg. 1 (scan order): a goal that a displaced neighbour overlaps by at most
    ``strategy.push_back_cells`` on its -y or -x side counts as free when there is room behind the
    neighbour; the straight slide from the opposite side pushes it back (a box moved with the robot's item
    in it shoves the item's neighbour 2 cm off its wall, and the slot beside it was lost)."""
    near_start: bool = True
    """Alg. 1: with no border grid free to start from, a start nearer than one subgrid, overlapping the
    goal, as far from it as the free cells allow, instead of a drop at the goal (in the last lane of a box
    a carton has centimetres, not a subgrid, of room beside its goal)."""
    close_gaps: bool = True
    """Alg. 1 plans on the grid with its one-cell gaps closed: a free cell between two occupied ones along
    a row or a column reads occupied (a cell half covered by an item's edge reads occupied and free by
    turns along it, and a goal is taken beside a row that seems blocked but is not; no footprint of two
    cells or more loses a place by it)."""
    start_clearance: bool = True
    """Put the item down ``task.start_clearance_m`` off the occupied cells and walls around the start (the
    start subgrid touches its neighbours exactly; millimetres of error land the item on a rim)."""
    feel_for_floor: bool = True
    """A start where the item stops above the floor is felt around (``task.start_search_*``) before it is
    given up (in a lane barely wider than the item, the item rests on a neighbour's rim)."""
    give_up_blocked_goals: bool = True
    """A goal whose start stays blocked after ``task.max_retries`` looks counts as occupied from then on,
    and the next goal is tried; the paper's FSM has no such branch (the run ends there)."""
    slide_axes_in_box_frame: bool = True
    """The slide's axes stop one by one in the box's frame, not in R's (in a box at any yaw, R's axes do
    not meet the walls square: an axis stops on the wrong wall)."""
    second_slide_pass: bool = True
    """After a diagonal slide, a second pass along u from rest (an axis stops for good on its first
    contact, even a neighbour's side it was passing; the second pass lets it reach its real contact)."""
    slide_bound: bool = True
    """The slide goes no further than ``planning.slide_overrun_m`` past where the box's height map expects
    the item's contact, axis by axis (a 0.25 kg item needs about 1 N to push, a tenth of the slide's
    threshold: a neighbour met at a slant or a round one is pushed on, not felt, and both items end
    centimetres off)."""
    seat: bool = True
    """After the slide, a short contact move across u towards the goal's blocked side (the start clearance
    and the grasp offset would otherwise stay in the box; a row drifts out of its subgrids)."""
    guarded_approach: bool = True
    """Contact-detection towards a surface perception expects (the conveyor's belt for the pick, the box's
    floor for the put-down) goes at ``planning.approach_speed_m_per_s`` until ``planning.approach_guard_m``
    above it, and only then at the contact speed (the paper's 3 cm/s all the way costs 5 s a pick), the
    contact test on all the way."""
    plan_during_pick: bool = True
    """Look at the box while the gripper closes on the conveyor's item (the arm is out of the camera's view
    of the box there) and plan the place then; carry the item straight to its start, and go from the place
    straight to the next pick, not by home (the paper's cycle returns home twice an iteration). It looks
    from the observe position as before when the arm at the pick would hide the box, or when the monitor
    stopped the arm or the human acted since the look."""
    reorganize_others_as_obstacles: bool = True
    """Alg. 2: keep the items not yet reorganized in OG* (the paper removes every detected item, so a goal
    or start can lie on an item that is still there)."""

    def names(self) -> tuple[str, ...]:
        """The additions' names, in the order of the file."""
        return tuple(type(self).model_fields)


class RobotConfig(StrictModel):
    """The simulated Panda."""

    initial_q_rad: tuple[Finite, Finite, Finite, Finite, Finite, Finite, Finite] = tuple(
        float(v) for v in franka.Q_READY
    )  # type: ignore[assignment]
    """Joint configuration at reset [rad]; also the null-space target."""
    initial_finger_width_m: Annotated[float, Field(ge=0, le=franka.HAND_MAX_WIDTH, allow_inf_nan=False)] = 0.08

    @model_validator(mode="after")
    def _within_joint_limits(self) -> RobotConfig:
        for i, (q, lo, hi) in enumerate(zip(self.initial_q_rad, franka.Q_MIN, franka.Q_MAX, strict=True)):
            if not lo <= q <= hi:
                raise ValueError(f"initial_q_rad[{i}] = {q} is outside the joint range [{lo}, {hi}]")
        return self


class BenchConfig(StrictModel):
    """The workbench; its top surface is the plane z = 0 of R (the robot stands on it)."""

    size_x_m: Positive = 1.8
    size_y_m: Positive = 1.6
    center_x_m: Finite = 0.2
    center_y_m: Finite = 0.0
    thickness_m: Positive = 0.05
    height_m: Positive = 0.75
    """Height of the bench top above the floor [m]."""

    def holds_box(self, box: BoxConfig, center_xy: tuple[float, float]) -> bool:
        """Whether ``box`` centred at ``center_xy`` (in R [m]) stands on the bench at any yaw."""
        half_diag = 0.5 * math.hypot(box.inner_length_m, box.inner_width_m) + box.wall_thickness_m
        return (abs(center_xy[0] - self.center_x_m) + half_diag <= self.size_x_m / 2
                and abs(center_xy[1] - self.center_y_m) + half_diag <= self.size_y_m / 2)


class BoxConfig(StrictModel):
    """The open box to fill; B is at its inner floor corner, x along the long inner side."""

    inner_length_m: Positive = 0.305
    inner_width_m: Positive = 0.245
    wall_height_m: Annotated[float, Field(gt=0, le=0.2, allow_inf_nan=False)] = 0.04
    """Height of the walls above the inner floor [m]. On one layer lower than the items, so that the
    fingers, which hold an item by its top, pass over the walls when the item slides against them. In a
    box filled in layers (``task.max_layers`` > 1) the fingers may go below the wall tops (their plates
    meet the walls), but the hand's body, 0.18 m long along the finger axis, must pass over them with
    the lowest item on the floor: walls up to that item's height less its grasp depth plus 5.0 cm."""
    fill_height_m: Annotated[float, Field(gt=0, le=0.4, allow_inf_nan=False)] | None = None
    """How high above the inner floor the items may stand [m] (None: the wall tops). A box filled in layers
    may be filled above its walls: a layer is not begun when its items would pass this."""
    wall_thickness_m: Positive = 0.01
    floor_thickness_m: Positive = 0.01
    mass_kg: Positive = 4.0
    """Mass of the empty box [kg]: with the bench's friction (0.6) it takes about 24 N to push it, more
    than the 10 N slide threshold."""
    center_x_m: Finite = 0.50
    """Centre of the box on the bench, x in R [m]."""
    center_y_m: Finite = 0.10
    yaw_rad: Finite = 0.0
    """Rotation of the box about z of R [rad]."""
    friction: Positive = 0.5

    @model_validator(mode="after")
    def _long_side_is_x(self) -> BoxConfig:
        if self.inner_width_m > self.inner_length_m:
            raise ValueError("inner_width_m must not exceed inner_length_m (x runs along the long side)")
        return self


#: The widest item the Franka Hand grasps across: its 80 mm stroke less 2.5 mm of opening either side [m].
GRASP_MAX_WIDTH_M = franka.HAND_MAX_WIDTH - 0.005
#: The fingertips stay this far above the box's wall tops while an item slides against a wall [m].
FINGERTIP_OVER_WALL_M = 0.002
#: In a layered box, the hand's body stays this far above the wall tops with an item on the floor [m].
HAND_OVER_WALL_M = 0.005
#: The shallowest grasp (fingertips below an item's top) that still holds an item [m].
MIN_GRASP_DEPTH_M = 0.006


def grasp_depth_m(item_height_m: float, gripper_depth_m: float, wall_height_m: float) -> float:
    """How far below an item's top the fingertips close [m]: ``gripper.grasp_depth_m``, or less for an item
    so low that the fingertips would not clear the walls (:data:`FINGERTIP_OVER_WALL_M` above their top)
    while it slides against one."""
    return min(gripper_depth_m, item_height_m - wall_height_m - FINGERTIP_OVER_WALL_M)


class ItemKind(StrictModel):
    """One kind of item the conveyor brings: a cylinder standing on its end (``diameter_m``, ``height_m``)
    or a carton lying on a face (``size_m`` = length, width, height, the length along the carton's x).
    The hand grasps a cylinder across its diameter and a carton across its width."""

    shape: Literal["cylinder", "carton"] = "cylinder"
    diameter_m: Positive | None = None
    height_m: Positive | None = None
    size_m: Vec3Positive | None = None
    mass_kg: Positive = 0.25
    friction: Positive = 0.4
    """Sliding friction (MuJoCo takes the larger of two geoms')."""
    weight: Positive = 1.0
    """Relative share of the stream (``order = "random"``)."""

    @model_validator(mode="after")
    def _sizes_match_the_shape(self) -> ItemKind:
        if self.shape == "cylinder":
            if self.diameter_m is None or self.height_m is None or self.size_m is not None:
                raise ValueError("a cylinder gives diameter_m and height_m (not size_m)")
        else:
            if self.size_m is None or self.diameter_m is not None or self.height_m is not None:
                raise ValueError("a carton gives size_m = [length, width, height] (not diameter_m or height_m)")
            if self.size_m[1] > self.size_m[0]:
                raise ValueError(f"size_m: the width {self.size_m[1]} exceeds the length {self.size_m[0]} "
                                 "(give [length, width, height])")
        if self.grasp_width_m > GRASP_MAX_WIDTH_M + 1e-12:
            across = "diameter" if self.shape == "cylinder" else "width"
            raise ValueError(f"the {across} {self.grasp_width_m} m is wider than the Franka Hand grasps "
                             f"({GRASP_MAX_WIDTH_M} m across the grasp)")
        return self

    @property
    def length_m(self) -> float:
        """Extent along the item's x [m] (a cylinder's diameter)."""
        return self.diameter_m if self.size_m is None else self.size_m[0]

    @property
    def width_m(self) -> float:
        """Extent along the item's y [m], the width the hand grasps across."""
        return self.diameter_m if self.size_m is None else self.size_m[1]

    @property
    def height(self) -> float:
        """Height of the item as it stands [m]."""
        return self.height_m if self.size_m is None else self.size_m[2]

    @property
    def grasp_width_m(self) -> float:
        return self.width_m

    @property
    def area_m2(self) -> float:
        """Area of the floor the item covers [m^2]."""
        return math.pi * self.diameter_m ** 2 / 4 if self.shape == "cylinder" else self.length_m * self.width_m

    @property
    def label(self) -> str:
        if self.shape == "cylinder":
            return f"cylinder {self.diameter_m * 1000:.0f} x {self.height_m * 1000:.0f} mm"
        return "carton " + " x ".join(f"{v * 1000:.0f}" for v in self.size_m) + " mm"


class ItemsConfig(StrictModel):
    """The items the conveyor brings: ``count`` of them, of one kind (the single-kind keys below: a
    cylinder, "motor shells") or of several (``kinds``), in a seeded random or a cyclic ``order``."""

    count: Annotated[int, Field(ge=0, le=200)] = 12
    order: Literal["random", "cycle"] = "random"
    """``random``: each item's kind drawn with the kinds' ``weight`` from the scenario's seed; ``cycle``:
    the kinds in turn."""
    diameter_m: Annotated[float, Field(gt=0, lt=franka.HAND_MAX_WIDTH, allow_inf_nan=False)] = 0.06
    height_m: Positive = 0.06
    mass_kg: Positive = 0.25
    friction: Positive = 0.4
    """Sliding friction of the items (against each other; MuJoCo takes the larger of two geoms'):
    machined, slightly oily steel shells. With 0.6 a row of items buckles under the 10 N slide of the
    next one and the default box filled 17 of 20 instead of 19."""
    kinds: tuple[ItemKind, ...] = ()
    """The kinds of a mixed stream; empty: one cylinder of the single-kind keys above. Items standing in
    the box at the start and the human's supply are of the first kind."""

    @model_validator(mode="after")
    def _one_way_to_give_the_kinds(self) -> ItemsConfig:
        single = {"diameter_m", "height_m", "mass_kg", "friction"} & self.model_fields_set
        if self.kinds and single:
            raise ValueError(f"{', '.join(sorted(single))}: with kinds, each kind gives its own size, mass and "
                             "friction")
        return self

    @property
    def item_kinds(self) -> tuple[ItemKind, ...]:
        """The kinds of the stream (one cylinder of the single-kind keys when ``kinds`` is empty)."""
        if self.kinds:
            return self.kinds
        return (ItemKind(shape="cylinder", diameter_m=self.diameter_m, height_m=self.height_m,
                         mass_kg=self.mass_kg, friction=self.friction),)

    def stream(self, seed: int) -> tuple[int, ...]:
        """The kind (an index into :attr:`item_kinds`) of each of the ``count`` items, in the order the
        conveyor brings them; ``random`` draws from ``SeedSequence(seed, spawn_key=(4,))``."""
        kinds = self.item_kinds
        if len(kinds) == 1:
            return (0,) * self.count
        if self.order == "cycle":
            return tuple(k % len(kinds) for k in range(self.count))
        weights = np.array([kind.weight for kind in kinds])
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(4,)))
        return tuple(int(k) for k in rng.choice(len(kinds), size=self.count, p=weights / weights.sum()))

    @property
    def max_height_m(self) -> float:
        return max(kind.height for kind in self.item_kinds)

    @property
    def min_height_m(self) -> float:
        return min(kind.height for kind in self.item_kinds)


class ConveyorConfig(StrictModel):
    """The conveyor, with the ArUco marker at its pick station."""

    pick_x_m: Finite = 0.35
    """Pick station (where items stop), x in R [m]."""
    pick_y_m: Finite = -0.40
    yaw_rad: Finite = 0.0
    """Direction of travel of the belt, about z of R [rad]."""
    length_m: Positive = 0.9
    width_m: Positive = 0.12
    height_m: Positive = 0.05
    """Height of the belt surface above the bench [m]."""
    marker_dictionary: str = "DICT_4X4_50"
    marker_id: Annotated[int, Field(ge=0)] = 7
    marker_size_m: Positive = 0.08
    """Side of the black marker square [m]."""
    marker_offset_m: Finite = 0.12
    """Marker centre ahead of the pick station along the belt's travel direction [m]."""
    speed_m_per_s: Positive = 0.15
    """Belt speed carrying an item from the belt's upstream end to the pick station [m/s]."""
    lateral_jitter_m: Annotated[float, Field(ge=0, le=0.02, allow_inf_nan=False)] = 0.0
    """Items come to rest up to this far across the belt from the pick station, uniformly at random
    (seeded per item) [m]; 0: exactly at the station."""
    yaw_jitter_deg: Annotated[float, Field(ge=0, le=45, allow_inf_nan=False)] = 0.0
    """Items lie up to this far turned from the belt's travel direction, uniformly at random (seeded per
    item) [deg]; a carton's length runs along the belt."""

    @model_validator(mode="after")
    def _known_dictionary(self) -> ConveyorConfig:
        import cv2  # imported here: only this check needs OpenCV

        if not hasattr(cv2.aruco, self.marker_dictionary):
            raise ValueError(f"marker_dictionary {self.marker_dictionary!r} is not an OpenCV ArUco dictionary")
        return self


class CameraNoiseConfig(StrictModel):
    """Noise of the simulated RGB-D camera (structured-light sensors like the paper's ASUS Xtion)."""

    enabled: bool = True
    depth_std_at_1m_m: NonNegative = 0.0015
    """Standard deviation of the depth noise at 1 m [m]; it grows with z^2."""
    missing_fraction: Annotated[float, Field(ge=0, lt=1, allow_inf_nan=False)] = 0.01
    """Fraction of depth pixels reported missing (0), at random."""
    rgb_std: NonNegative = 2.0
    """Standard deviation of the RGB noise [0-255 levels]."""
    latency_frames: Annotated[int, Field(ge=0, le=10)] = 1
    """A frame shows the scene this many frame periods before it is delivered."""


class CameraConfig(StrictModel):
    """The top-down RGB-D camera (OpenCV frame: x right, y down, z forward)."""

    x_m: Finite = 0.45
    y_m: Finite = -0.10
    height_m: Positive = 1.10
    """Height above the bench [m]."""
    fovy_deg: Annotated[float, Field(gt=1, lt=179, allow_inf_nan=False)] = 55.0
    width_px: Annotated[int, Field(ge=16, le=4096)] = 640
    height_px: Annotated[int, Field(ge=16, le=4096)] = 480
    rate_hz: Positive = 30.0
    """Frame rate in sim time [Hz]."""
    noise: CameraNoiseConfig = CameraNoiseConfig()


class SceneConfig(StrictModel):
    """The work cell."""

    bench: BenchConfig = BenchConfig()
    box: BoxConfig = BoxConfig()
    items: ItemsConfig = ItemsConfig()
    """The items the conveyor brings (``count``) and the size of every item."""
    conveyor: ConveyorConfig = ConveyorConfig()
    camera: CameraConfig = CameraConfig()
    box_items_xy_m: tuple[tuple[Finite, Finite], ...] = ()
    """Items standing in the box at the start: their centres in B [m] (the reorganize scenario)."""

    @model_validator(mode="after")
    def _box_items_fit(self) -> SceneConfig:
        first = self.items.item_kinds[0]
        if self.box_items_xy_m and first.shape != "cylinder":
            raise ValueError("box_items_xy_m: the items standing in the box are of the first kind of "
                             "items.kinds, which must be a cylinder")
        r = first.length_m / 2
        box = self.box
        for k, (x, y) in enumerate(self.box_items_xy_m):
            if not (r <= x <= box.inner_length_m - r and r <= y <= box.inner_width_m - r):
                raise ValueError(f"box_items_xy_m[{k}] = ({x}, {y}) is not inside the box's inner floor")
            for j in range(k):
                if math.dist((x, y), self.box_items_xy_m[j]) < 2 * r:
                    raise ValueError(f"box_items_xy_m[{k}] overlaps box_items_xy_m[{j}]")
        return self

    @model_validator(mode="after")
    def _items_fit_the_box(self) -> SceneConfig:
        box = self.box
        for k, kind in enumerate(self.items.item_kinds):
            key = f"items.kinds[{k}]" if self.items.kinds else "items"
            if kind.length_m > box.inner_length_m or kind.width_m > box.inner_width_m:
                raise ValueError(f"{key}: the {kind.label} does not fit the box's inner floor "
                                 f"({box.inner_length_m} x {box.inner_width_m} m)")
        return self

    @model_validator(mode="after")
    def _box_on_bench(self) -> SceneConfig:
        if not self.bench.holds_box(self.box, (self.box.center_x_m, self.box.center_y_m)):
            raise ValueError("box: the box does not fit on the bench at this pose")
        return self


class ScenarioConfig(StrictModel):
    """A whole scenario file."""

    name: str = "default"
    seed: Annotated[int, Field(ge=0)] = 0
    robot: RobotConfig = RobotConfig()
    controller: ControllerConfig = ControllerConfig()
    observer: ObserverConfig = ObserverConfig()
    planning: PlanningConfig = PlanningConfig()
    gripper: GripperConfig = GripperConfig()
    perception: PerceptionConfig = PerceptionConfig()
    strategy: StrategyConfig = StrategyConfig()
    task: TaskConfig = TaskConfig()
    additions: AdditionsConfig = AdditionsConfig()
    safety: SafetyConfig = SafetyConfig()
    human: HumanConfig = HumanConfig()
    viz: VizConfig = VizConfig()
    scene: SceneConfig = SceneConfig()

    @property
    def layered(self) -> bool:
        """Whether the box is filled in layers (``task.max_layers`` > 1)."""
        return self.task.max_layers > 1

    @property
    def fingertips_clear_m(self) -> float:
        """The height above the floor the fingertips of a held item stay over [m]: the wall tops on one
        layer; nothing (0) in a layered box, where the fingers go below the wall tops."""
        return 0.0 if self.layered else self.scene.box.wall_height_m

    @property
    def fill_height_m(self) -> float:
        """How high above the floor the items may stand [m] (``scene.box.fill_height_m``, else the walls')."""
        box = self.scene.box
        return box.wall_height_m if box.fill_height_m is None else box.fill_height_m

    @property
    def stack_height_m(self) -> float:
        """The highest the items in the box may reach above its floor [m]: the tallest item on one layer;
        with layers, ``max_layers`` of them, at most the fill height (plus the support tolerance)."""
        tallest = self.scene.items.max_height_m
        if not self.layered:
            return tallest
        return max(tallest, min(self.task.max_layers * tallest,
                                self.fill_height_m + self.strategy.support.tolerance_m))

    @model_validator(mode="after")
    def _layers_fit(self) -> ScenarioConfig:
        if not self.layered:
            return self
        low, box = self.scene.items.min_height_m, self.scene.box
        if 2 * low > self.fill_height_m + self.strategy.support.tolerance_m:
            raise ValueError(f"task.max_layers: {self.task.max_layers} layers, but two of the lowest items ({low} m) "
                             f"stand higher than the box is filled (scene.box.fill_height_m, else "
                             f"scene.box.wall_height_m: {self.fill_height_m} m): a second layer never fits")
        for k, kind in enumerate(self.scene.items.item_kinds):
            hand = franka.hand_bottom_over_item_bottom_m(kind.height,
                                                          grasp_depth_m(kind.height, self.gripper.grasp_depth_m, 0.0))
            if hand < box.wall_height_m + HAND_OVER_WALL_M - 1e-12:
                key = f"scene.items.kinds[{k}]" if self.scene.items.kinds else "scene.items"
                raise ValueError(
                    f"scene.box.wall_height_m: with the {kind.label} ({key}) on the floor, the hand's body "
                    f"({franka.HAND_OVER_FINGERTIPS_M * 1000:.0f} mm over the fingertips, 0.18 m long along the "
                    f"finger axis) would be {hand:.3f} m above the floor, below the wall tops at "
                    f"{box.wall_height_m} m (plus {HAND_OVER_WALL_M * 1000:.0f} mm): it would hit a wall whenever the "
                    f"item slides near one; lower the walls to {hand - HAND_OVER_WALL_M:.3f} m or less (let "
                    "scene.box.fill_height_m say how high the layers go)")
        if self.task.mode != "fill" or self.human.enabled:
            raise ValueError("task.max_layers > 1: layers are filled from the conveyor alone (task.mode = "
                             "'fill', human.enabled = false)")
        return self

    @model_validator(mode="after")
    def _items_can_be_held(self) -> ScenarioConfig:
        items, wall = self.scene.items, self.fingertips_clear_m
        for k, kind in enumerate(items.item_kinds):
            key = f"scene.items.kinds[{k}]" if items.kinds else "scene.items"
            depth = grasp_depth_m(kind.height, self.gripper.grasp_depth_m, wall)
            if depth < MIN_GRASP_DEPTH_M - 1e-12:
                raise ValueError(
                    f"{key}: the {kind.label} is too low for walls of {wall} m: held with its fingertips "
                    f"{FINGERTIP_OVER_WALL_M * 1000:.0f} mm over the wall tops (so that they pass over the walls "
                    f"as it slides), the hand would hold it {max(depth, 0.0) * 1000:.1f} mm deep, less than the "
                    f"{MIN_GRASP_DEPTH_M * 1000:.0f} mm a grasp needs; lower scene.box.wall_height_m or take a "
                    "taller item")
        if self.human.enabled and self.human.supply_items and items.item_kinds[0].shape != "cylinder":
            raise ValueError("human.supply_items: the human's items are of the first kind of scene.items.kinds, "
                             "which must be a cylinder")
        return self

    @model_validator(mode="after")
    def _human_has_items(self) -> ScenarioConfig:
        adds = sum(a.action == "add_item" for a in self.human.actions)
        if self.human.enabled and adds > self.human.supply_items:
            raise ValueError(f"human: {adds} add_item actions but only supply_items = {self.human.supply_items}")
        return self

"""Manipulation primitives built from motions and the gripper (paper 3.5): pick, lower to a surface,
slide and release. Each runs to its end in sim time and returns a :class:`PrimitiveResult` with the
motion events it consumed and, on failure, the cause.

- :func:`pick`: open, point-to-point above the item, contact-detection down (3 N) until the fingertips
  touch the surface the item stands on (which measures that surface's height), rise to the grasp
  height (``grasp_depth_m`` below the item's top), grasp with the set force, lift; a grasp that does not
  close on the item, or an item lost during the lift, is a failure.
- :func:`lower_to_surface`: contact-detection down (3 N) until the held item touches the surface.
- :func:`feel_for_floor`: a held item stopped above the floor is lifted, shifted a little and lowered
  again around where it stopped (``additions.feel_for_floor``).
- :func:`slide_and_release`: contact-detection along u (10 N, projected on the axes), with the
  stiffness ellipsoid along the remaining direction of motion, then release and retreat upwards.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from cobot_fill import franka
from cobot_fill.planning import (
    ContactDetectionMotion,
    MotionEvent,
    MotionOutcome,
    PointToPointMotion,
    contact_motion_from_config,
)
from cobot_fill.task.causes import Cause
from cobot_fill.task.runner import CellRunner

#: Fingertips below the TCP along the hand's z [m] (the finger pads end 1 cm past the Franka Hand's TCP).
FINGERTIP_BELOW_TCP_M = 0.01


def tcp_height_above_item_bottom(item_height_m: float, grasp_depth_m: float) -> float:
    """Height of the TCP above the bottom of an item held ``grasp_depth_m`` below its top [m]."""
    return item_height_m - grasp_depth_m + FINGERTIP_BELOW_TCP_M


@dataclass
class PrimitiveResult:
    """How a primitive ended: ``ok``, the events of its motions, and the failure cause if any."""

    name: str
    ok: bool = True
    events: list[MotionEvent] = field(default_factory=list)
    cause: str = ""
    notes: list[tuple[float, str]] = field(default_factory=list)
    """What it tried along the way: (sim time [s], words), for the FSM's transition log."""
    slip_m: float = 0.0
    """:func:`put_down`: how far the held item had slid down in the hand [m] (0: as grasped)."""
    let_go: bool = False
    """:func:`pick`: the item was let go where it stood, as ``while_grasping`` asked (not a failure)."""

    def fail(self, cause: str) -> PrimitiveResult:
        self.ok = False
        self.cause = cause
        return self


def _down() -> NDArray[np.float64]:
    return np.array([0.0, 0.0, -1.0])


def move_to(runner: CellRunner, position: NDArray[np.float64], rotation: NDArray[np.float64] | None = None, *,
            max_speed_m_per_s: float | None = None) -> MotionEvent:
    """Point-to-point to a TCP pose (orientation kept when ``rotation`` is None)."""
    rotation = runner.tcp_rotation.copy() if rotation is None else rotation
    return runner.execute(PointToPointMotion(position, rotation, runner.config.planning,
                                             max_speed_m_per_s=max_speed_m_per_s))


def _approach_m(height_above_surface_m: float, guard_m: float | None) -> float:
    """How much of a descent to the surface a guarded approach covers fast (0 without one)."""
    return 0.0 if guard_m is None else max(0.0, height_above_surface_m - guard_m)


def pick(runner: CellRunner, item_position: NDArray[np.float64], rotation: NDArray[np.float64], *,
         item_width_m: float, item_height_m: float, grasp_depth_m: float | None = None,
         approach_height_m: float = 0.10, lift_height_m: float = 0.15, guard_m: float | None = None,
         in_box: bool = False, while_grasping: Callable[[], bool | None] | None = None) -> PrimitiveResult:
    """Pick the item standing at ``item_position`` (its centre in R: x, y of its axis, z half its height
    above the surface it stands on) with the hand at ``rotation`` (pointing down). ``guard_m``: the
    descent is a guarded approach to that far above the surface (at the box's approach speed when
    ``in_box``: the fingers pass between neighbours). ``while_grasping``: called once the
    gripper has been told to close, while it closes (the arm held still); when it returns True the item is
    let go where it stands (the gripper opens, the hand rises to where it came down from; ``let_go``).
    ``grasp_depth_m``: how far below the item's top the fingertips close (default: ``gripper.grasp_depth_m``)."""
    result = PrimitiveResult("pick")
    gripper = runner.world.gripper
    cfg = runner.config
    if not 0.0 < item_width_m <= franka.HAND_MAX_WIDTH:  # measured so (something lies on or beside it)
        return result.fail(Cause.ITEM_TOO_WIDE.detail(f"measured {item_width_m * 1000:.0f} mm wide"))
    gripper.open(cfg.gripper.speed_m_per_s)
    above = np.asarray(item_position, dtype=float) + [0.0, 0.0, item_height_m / 2 + approach_height_m]
    result.events.append(move_to(runner, above, rotation))
    # Open 1 cm wider than the item, or as wide as the hand opens (a 7 cm item: 5 mm either side).
    opened = min(item_width_m + 0.01, franka.HAND_MAX_WIDTH - 0.001)
    if not runner.wait_until(lambda: gripper.width_m > opened, cfg.gripper.timeout_s):
        return result.fail(Cause.GRIPPER_DID_NOT_OPEN)
    runner.hold(SETTLE_BEFORE_CONTACT_S)
    surface_z = float(item_position[2]) - item_height_m / 2
    fingertips_above = float(runner.tcp_position[2]) - FINGERTIP_BELOW_TCP_M - surface_z
    down = contact_motion_from_config(_down(), cfg.planning, threshold_n=cfg.planning.down_threshold_n,
                                      name="pick_down", max_travel_m=approach_height_m + item_height_m + 0.08,
                                      keep_line=True, approach_m=_approach_m(fingertips_above, guard_m),
                                      approach_speed_m_per_s=cfg.planning.box_approach_speed_m_per_s if in_box
                                      else None)
    event = runner.execute(down)
    result.events.append(event)
    if event.outcome is not MotionOutcome.CONTACT:
        return result.fail(Cause.CONTACT_NEVER_FOUND.detail(event.reason))
    # The fingertips touch the surface: rise until they are grasp_depth below the item's top.
    rise = item_height_m - (cfg.gripper.grasp_depth_m if grasp_depth_m is None else grasp_depth_m)
    if rise < 0:
        return result.fail(Cause.GRASP_DEEPER_THAN_ITEM)
    result.events.append(move_to(runner, runner.tcp_position + [0.0, 0.0, rise],
                                 max_speed_m_per_s=RISE_SPEED_M_PER_S))
    gripper.grasp(item_width_m, cfg.gripper.grasp_force_n, speed_m_per_s=cfg.gripper.speed_m_per_s,
                  epsilon_inner_m=cfg.gripper.epsilon_m, epsilon_outer_m=cfg.gripper.epsilon_m)
    if while_grasping is not None and while_grasping():
        gripper.open(cfg.gripper.speed_m_per_s)
        if not runner.wait_until(lambda: gripper.width_m > opened, cfg.gripper.timeout_s):
            return result.fail(Cause.GRIPPER_DID_NOT_OPEN)
        result.events.append(move_to(runner, above, max_speed_m_per_s=RISE_SPEED_M_PER_S))
        result.let_go = True
        return result
    if not runner.wait_until(lambda: (state := gripper.state()).is_grasped and abs(state.speed_m_per_s) < 1e-3,
                             cfg.gripper.timeout_s):
        gripper.open(cfg.gripper.speed_m_per_s)
        return result.fail(Cause.GRASP_FAILED)
    lift = runner.tcp_position + [0.0, 0.0, lift_height_m]
    result.events.append(move_to(runner, lift))
    if not gripper.state().is_grasped:
        return result.fail(Cause.ITEM_LOST)
    return result


#: Peak speed of the pick's rise from the surface to the grasp height [m/s] (the open fingers beside the
#: item, touching nothing).
RISE_SPEED_M_PER_S = 0.1

#: Speed at which the target is brought back to the measured pose after pressing on a contact [m/s]: the
#: force of the pressing spring fades out over a tenth of a second instead of vanishing in one tick.
RELAX_SPEED_M_PER_S = 0.1
#: How far the hand lifts slowly after letting go, for its pads to leave the neighbours' sides [m].
CLEAR_PADS_M = 0.02

#: How far the opening fingers may push the hand along their axis before one counts as blocked [m].
FINGER_PUSHED_HAND_M = 0.001

#: How far a disturbed place backs the held item off its contacts (against u) before it lifts it [m].
BACK_OFF_M = 0.003

#: Hold this long before a contact-detection motion, so the force bias is sampled at rest [s].
SETTLE_BEFORE_CONTACT_S = 0.25


def relax(runner: CellRunner) -> MotionEvent:
    """Bring the target back to the measured TCP position, smoothly (the orientation target kept): after a
    contact motion the target stands past the contact, pressing with the threshold force; the next motion
    should start from rest, and the hand must not lunge when it lets go."""
    return move_to(runner, runner.tcp_position.copy(), runner.target.rotation,
                   max_speed_m_per_s=RELAX_SPEED_M_PER_S)


def lower_to_surface(runner: CellRunner, *, max_travel_m: float | None = None,
                     speed_m_per_s: float | None = None, approach_m: float = 0.0) -> PrimitiveResult:
    """Contact-detection down until what the hand holds (or the fingertips) touches a surface (at the
    contact speed, or ``speed_m_per_s``; the first ``approach_m`` of it a guarded approach at the box's
    approach speed)."""
    result = PrimitiveResult("lower_to_surface")
    cfg = runner.config.planning
    runner.hold(SETTLE_BEFORE_CONTACT_S)
    event = runner.execute(contact_motion_from_config(_down(), cfg, threshold_n=cfg.down_threshold_n,
                                                      name="lower", max_travel_m=max_travel_m,
                                                      speed_m_per_s=speed_m_per_s, keep_line=True,
                                                      approach_m=approach_m,
                                                      approach_speed_m_per_s=cfg.box_approach_speed_m_per_s))
    result.events.append(event)
    if event.outcome is not MotionOutcome.CONTACT:
        return result.fail(Cause.CONTACT_NEVER_FOUND.detail(event.reason))
    return result


def feel_for_floor(runner: CellRunner, *, box_rotation: NDArray[np.float64], floor_tcp_z: float, step_m: float,
                   tries: int, holding: Callable[[], bool], tolerance_m: float = 0.012
                   ) -> list[tuple[float, float, float | None]]:
    """The held item stopped above the floor — on a neighbour's rim, in a lane barely wider than the
    item: lift it a few millimetres, shift it by ``step_m`` to one side and lower again, trying y then x of
    the box (``box_rotation``: B in R), both ways, then the diagonals, then twice as far (at most
    ``tries``), until the TCP is within ``tolerance_m`` of ``floor_tcp_z`` (the item on the floor) or
    ``holding()`` says the item is gone. Returns each offset tried (in B [m]) with how far above
    ``floor_tcp_z`` the TCP stopped there [m] (None: no contact), the last one the one that found the
    floor if any."""
    origin = runner.tcp_position.copy()
    # Rings of 8 directions at one and two steps: the lane's or pocket's free band is a millimetre or two.
    offsets = [(ring * step_m * math.cos(k * math.pi / 4), ring * step_m * math.sin(k * math.pi / 4))
               for ring in (1, 2) for k in (2, 6, 0, 4, 1, 5, 3, 7)][:tries]
    tried = []
    for dx, dy in offsets:
        if not holding():
            break
        target = origin + box_rotation @ np.array([dx, dy, 0.0]) + [0.0, 0.0, 0.008]
        move_to(runner, target, max_speed_m_per_s=0.05)
        # At half the contact speed: the item comes down 8 mm onto a neighbour's rim, item on item, the
        # stiffest impact of the cell (at full speed the damping torque's jump passes the rate limit).
        lowered = lower_to_surface(runner, max_travel_m=0.03,
                                   speed_m_per_s=0.5 * runner.config.planning.contact_speed_m_per_s)
        tried.append((dx, dy, float(runner.tcp_position[2] - floor_tcp_z) if lowered.ok else None))
        if lowered.ok and runner.tcp_position[2] <= floor_tcp_z + tolerance_m:
            break
    return tried


#: The item has slid in the hand (not landed on something) when it stops at heights this close together
#: everywhere feel_for_floor tried [m]: a rim or an item under the start gives way to a few millimetres'
#: shift, or stands at an item's height.
SLIP_SPREAD_M = 0.003


def slid_in_hand(heights_m: Sequence[float | None], *, tolerance_m: float, max_slip_m: float,
                 min_tries: int = 8) -> float | None:
    """How far the held item has slid down in the hand [m], or None: every lowering (at least
    ``min_tries`` + 1) stopped above the floor's tolerance, at most ``max_slip_m`` above it, all within
    :data:`SLIP_SPREAD_M` — the same "floor" wherever it was tried, so the floor it is, with the item lower
    in the fingers than grasped."""
    if len(heights_m) < min_tries + 1 or any(h is None for h in heights_m):
        return None
    low, high = min(heights_m), max(heights_m)
    if low <= tolerance_m or high > max_slip_m or high - low > SLIP_SPREAD_M:
        return None
    return float(np.median(heights_m))


def put_down(runner: CellRunner, above: NDArray[np.float64], rotation: NDArray[np.float64], *, floor_tcp_z: float,
             max_travel_m: float, holding: Callable[[], bool], box_rotation: NDArray[np.float64] | None = None,
             step_m: float = 0.0, tries: int = 0, tolerance_m: float = 0.012,
             guard_m: float | None = None, max_slip_m: float | None = None,
             surface_m: float = 0.0) -> PrimitiveResult:
    """Carry the held item to ``above`` (TCP position, hand at ``rotation``), then lower it until it touches
    a surface (``guard_m``: a guarded approach to that far above the floor, or above ``surface_m`` over it
    when perception saw something stand there under the item: it slows down before it meets it). It must
    stand on the floor (the TCP within ``tolerance_m`` of ``floor_tcp_z``); if it stopped higher and ``tries`` > 0,
    :func:`feel_for_floor` around there (``box_rotation``: B in R, ``step_m``). ``max_slip_m``: when the
    floor was not found but every try stopped at the same height, at most this far up
    (:func:`slid_in_hand`), the item has slid in the fingers (a push while it was held turned it there) and
    stands on the floor: the put-down succeeds and ``slip_m`` says by how much.
    Failures: ``item lost``, ``contact never found``, ``start pose blocked`` (the note says how high)."""
    result = PrimitiveResult("put_down")
    result.events.append(move_to(runner, above, rotation))
    if not holding():
        return result.fail(Cause.ITEM_LOST)
    height = float(runner.tcp_position[2]) - floor_tcp_z - max(surface_m, 0.0)
    lowered = lower_to_surface(runner, max_travel_m=max_travel_m, approach_m=_approach_m(height, guard_m))
    result.events += lowered.events
    if not lowered.ok:
        return result.fail(Cause.CONTACT_NEVER_FOUND)
    above_floor = float(runner.tcp_position[2] - floor_tcp_z)
    if above_floor > tolerance_m and tries > 0:
        result.notes.append((runner.world.time_s, f"the item stopped {above_floor * 1000:.0f} mm above the floor: "
                                                  "feeling for it around there"))
        first = above_floor
        tried = feel_for_floor(runner, box_rotation=box_rotation, floor_tcp_z=floor_tcp_z, step_m=step_m,
                               tries=tries, holding=holding, tolerance_m=tolerance_m)
        above_floor = float(runner.tcp_position[2] - floor_tcp_z)
        found = above_floor <= tolerance_m
        where = f"found it {tried[-1][0] * 1e3:+.1f}, {tried[-1][1] * 1e3:+.1f} mm off (in B)" if found else "not found"
        result.notes.append((runner.world.time_s, f"felt for the floor at {len(tried)} offsets: {where}"))
        slip = None if found or max_slip_m is None else slid_in_hand(
            [first, *(h for _, _, h in tried)], tolerance_m=tolerance_m, max_slip_m=max_slip_m)
        if slip is not None and holding():
            result.slip_m = slip
            result.notes.append((runner.world.time_s, f"it stopped {slip * 1000:.0f} mm up at every offset: the item "
                                                      "has slid in the hand and stands on the floor"))
            return result
    if above_floor > tolerance_m:
        result.notes.append((runner.world.time_s, f"the item stopped {above_floor * 1000:.0f} mm above the floor"))
        return result.fail(Cause.START_POSE_BLOCKED)
    return result


def slide_and_release(runner: CellRunner, direction: NDArray[np.float64] | None, *, retreat_height_m: float = 0.10,
                      max_travel_m: float | None = None, axes: NDArray[np.float64] | None = None,
                      seat: NDArray[np.float64] | None = None, second_pass: bool = True,
                      bound: NDArray[np.float64] | None = None,
                      disturbed: Callable[[], bool] | None = None,
                      clear_pads_m: float = CLEAR_PADS_M, stiff_vertical: bool = False,
                      hover_m: float = 0.0,
                      after_release: Callable[[PrimitiveResult], None] | None = None) -> PrimitiveResult:
    """Slide along ``direction`` (a unit vector in R's xy-plane; None: just release) until contact,
    stiff along the motion and soft across it, then release and retreat (after a collision reflex each
    contact motion here first goes back down to its height: ``keep_height``). ``axes``: the frame whose axes
    stop one by one (the box's; R's when None). ``second_pass`` (``additions.second_slide_pass``): after
    a slide that stopped on more than one axis, slide along u once more from rest. ``seat``
    (``additions.seat``): after the slide, a short contact-detection move along this unit vector
    (``planning.seat_threshold_n``, ``planning.seat_speed_m_per_s``, at most ``planning.seat_max_travel_m``;
    no contact there is not a failure), stiff every way (soft across it, the slide's contact drifted off).
    ``bound`` (``additions.slide_bound``): where the TCP is when the item stands where its contact is
    expected (in R); no axis of the slide, nor the seat, goes on more than ``planning.slide_overrun_m``
    past it (an axis stopped there is not a failure). ``disturbed``: asked before the release; True keeps
    the item, backs it :data:`BACK_OFF_M` off its contacts, lifts it ``retreat_height_m`` and fails with
    the cause ``disturbed`` (the caller re-plans). ``clear_pads_m``: how far the open hand rises slowly
    before the rest of the retreat (the pads off the neighbours, or, below the wall tops, off the walls).
    ``stiff_vertical``: the slides' ellipsoid stays stiff along z (on a layer above the floor). ``hover_m``:
    lift the item this far off the surface it stands on before the slide, and let it down there (on the
    items of a lower layer, whose rims across the gaps between them catch an item's edge slid on them).
    ``after_release``: what the open hand does before the retreat (closing a finger plate's gap)."""
    result = PrimitiveResult("slide_and_release")
    if direction is not None:
        slide = _SlideWay(np.asarray(direction, dtype=float), max_travel_m, axes, bound, stiff_vertical)
        _slide(runner, slide, result, second_pass=second_pass, hover_m=hover_m)
    if seat is not None and result.ok:
        _seat(runner, np.asarray(seat, dtype=float), result, axes=axes, bound=bound)
    # Release where the hand is: the slide's target ends past the contact (pressing with the threshold
    # force), and with the item let go the TCP would lunge there and shove the item and its neighbours
    # with the pads.
    relax(runner)
    if disturbed is not None and disturbed():
        return _keep_and_lift(runner, direction, result, retreat_height_m=retreat_height_m)
    _release(runner, result)
    if after_release is not None and result.ok:
        after_release(result)
    _retreat(runner, result, retreat_height_m=retreat_height_m, clear_pads_m=clear_pads_m)
    return result


@dataclass(frozen=True)
class _SlideWay:
    """Where a slide goes: along ``direction`` (a unit vector in R), at most ``max_travel_m`` [m] (None: the
    configured travel), stopping axis by axis in ``axes`` (B in R; None: R's axes), bounded at ``bound``
    (a TCP position in R [m]; None: unbounded), stiff along z when ``stiff_vertical``."""

    direction: NDArray[np.float64]
    max_travel_m: float | None
    axes: NDArray[np.float64] | None
    bound: NDArray[np.float64] | None
    stiff_vertical: bool

    def motion(self, runner: CellRunner, name: str) -> ContactDetectionMotion:
        """The slide's contact-detection motion (``planning.slide_threshold_n``, the stiffness ellipsoid
        along the remaining direction, back down to its height after a reflex)."""
        planning = runner.config.planning
        return contact_motion_from_config(self.direction, planning, threshold_n=planning.slide_threshold_n,
                                          adapt_stiffness=True, name=name, max_travel_m=self.max_travel_m,
                                          axes=self.axes, keep_height=True, stiff_vertical=self.stiff_vertical,
                                          bound_point=self.bound, bound_overrun_m=planning.slide_overrun_m)


def _slide(runner: CellRunner, way: _SlideWay, result: PrimitiveResult, *, second_pass: bool,
           hover_m: float) -> None:
    """The slide of :func:`slide_and_release` (lifted ``hover_m`` [m] first), and its second pass when
    ``second_pass`` and it stopped on more than one axis; its events into ``result``, which fails with
    ``contact never found`` when the slide ended neither in contact nor at its bound."""
    if hover_m > 0.0:
        result.events.append(move_to(runner, runner.tcp_position + [0.0, 0.0, hover_m],
                                     max_speed_m_per_s=runner.config.planning.contact_speed_m_per_s))
    runner.hold(SETTLE_BEFORE_CONTACT_S)
    event = runner.execute(way.motion(runner, "slide"))
    result.events.append(event)
    if event.outcome not in (MotionOutcome.CONTACT, MotionOutcome.BOUNDED):
        result.fail(Cause.CONTACT_NEVER_FOUND.detail(event.reason))
    elif second_pass and event.contact_axes and len(event.contact_axes) + len(event.bounded_axes) > 1:
        # Beyond the paper: an axis stops for good on its first contact, even when that obstacle was
        # only passing (a neighbour's side during a diagonal slide). A second pass along u, from
        # rest, lets a freed axis go on to its real contact; axes still pressing stop at once.
        again = way.motion(runner, "slide_again")
        relax(runner)
        runner.hold(SETTLE_BEFORE_CONTACT_S)
        result.events.append(runner.execute(again))


def _seat(runner: CellRunner, seat: NDArray[np.float64], result: PrimitiveResult, *,
          axes: NDArray[np.float64] | None, bound: NDArray[np.float64] | None) -> None:
    """The seat after the slide: a short contact-detection move along ``seat`` (a unit vector in R) at
    ``planning.seat_speed_m_per_s`` up to ``planning.seat_threshold_n``, at most
    ``planning.seat_max_travel_m`` and the slide's bound; its event into ``result`` (no contact is not a
    failure)."""
    planning = runner.config.planning
    relax(runner)
    runner.hold(SETTLE_BEFORE_CONTACT_S)
    event = runner.execute(contact_motion_from_config(
        seat, planning, threshold_n=planning.seat_threshold_n, adapt_stiffness=False, name="seat",
        max_travel_m=planning.seat_max_travel_m, axes=axes, speed_m_per_s=planning.seat_speed_m_per_s,
        keep_height=True, bound_point=bound, bound_overrun_m=planning.slide_overrun_m))
    result.events.append(event)


def _keep_and_lift(runner: CellRunner, direction: NDArray[np.float64] | None, result: PrimitiveResult, *,
                   retreat_height_m: float) -> PrimitiveResult:
    """A disturbed place: keep the item, back it :data:`BACK_OFF_M` off its contacts (against
    ``direction``, in R), lift it ``retreat_height_m`` [m]; ``result`` fails with ``disturbed``."""
    runner.controller.stiffness.set_motion_direction(None)
    if direction is not None:  # off the neighbours first: lifted along their sides, it would drag them
        move_to(runner, runner.tcp_position - BACK_OFF_M * np.asarray(direction, dtype=float),
                max_speed_m_per_s=RELAX_SPEED_M_PER_S)
    result.events.append(move_to(runner, runner.tcp_position + [0.0, 0.0, retreat_height_m]))
    return result.fail(Cause.DISTURBED)


def _release(runner: CellRunner, result: PrimitiveResult) -> None:
    """Open the fingers where the hand is and wait until they have settled, the base stiffness back; a
    finger that could not open, and pushed the hand off along the fingers' axis, gets the open hand
    centred on the item (its event into ``result``)."""
    cfg = runner.config
    gripper = runner.world.gripper
    released_at = runner.tcp_position.copy()
    gripper.release(cfg.gripper.speed_m_per_s, cfg.gripper.release_opening_m)
    # Retreat only once the fingers are open: pads still touching the item would lift it with them.
    runner.wait_until(lambda: gripper.settled, cfg.gripper.timeout_s)
    runner.controller.stiffness.set_motion_direction(None)
    fingers = runner.tcp_rotation[:, 1].copy()
    fingers[2] = 0.0
    fingers /= max(float(np.linalg.norm(fingers)), 1e-9)
    pushed = float((runner.tcp_position - released_at) @ fingers)
    if abs(pushed) > FINGER_PUSHED_HAND_M:
        # A finger that could not open — its plate pressed on the neighbour the item met — pushes the hand
        # off with the servo's force, and lifted so it drags the item off its place (8 mm in a carton's
        # row). Centre the open hand on the item instead, the blocked finger where it stands.
        on_plate = -math.copysign(1.0, pushed) * fingers
        result.events.append(move_to(runner, released_at - 0.5 * cfg.gripper.release_opening_m * on_plate,
                                     max_speed_m_per_s=cfg.planning.contact_speed_m_per_s))


def _retreat(runner: CellRunner, result: PrimitiveResult, *, retreat_height_m: float, clear_pads_m: float) -> None:
    """Lift the open hand ``retreat_height_m`` [m], its first ``clear_pads_m`` [m] at the contact speed;
    the events into ``result``."""
    # The open pads stand in the gaps beside the neighbours: the first centimetres of the lift go slowly, so
    # that the pads slide off them instead of sticking and slipping (impacts the law would answer with a
    # torque step over Franka's rate limit).
    top = runner.tcp_position + [0.0, 0.0, retreat_height_m]
    result.events.append(move_to(runner, runner.tcp_position + [0.0, 0.0, clear_pads_m],
                                 max_speed_m_per_s=runner.config.planning.contact_speed_m_per_s))
    result.events.append(move_to(runner, top))

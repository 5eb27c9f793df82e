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
- :func:`cobot_fill.task.slide.slide_and_release` (its own module): the slide, the release, the retreat.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from cobot_fill import franka
from cobot_fill.planning import (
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
    # Open 1 cm wider than the item, or as wide as the hand opens (a 7 cm item: 5 mm either side).
    opened = min(item_width_m + 0.01, franka.HAND_MAX_WIDTH - 0.001)
    with runner.phase("to_pick"):
        result.events.append(move_to(runner, above, rotation))
        if not runner.wait_until(lambda: gripper.width_m > opened, cfg.gripper.timeout_s):
            return result.fail(Cause.GRIPPER_DID_NOT_OPEN)
    with runner.phase("pick_descent"):
        runner.hold(runner.config.planning.settle_before_contact_s)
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
    with runner.phase("grasp"):
        result.events.append(move_to(runner, runner.tcp_position + [0.0, 0.0, rise],
                                     max_speed_m_per_s=cfg.planning.rise_speed_m_per_s))
        gripper.grasp(item_width_m, cfg.gripper.grasp_force_n, speed_m_per_s=cfg.gripper.speed_m_per_s,
                      epsilon_inner_m=cfg.gripper.epsilon_m, epsilon_outer_m=cfg.gripper.epsilon_m)
        if while_grasping is not None and while_grasping():
            gripper.open(cfg.gripper.speed_m_per_s)
            if not runner.wait_until(lambda: gripper.width_m > opened, cfg.gripper.timeout_s):
                return result.fail(Cause.GRIPPER_DID_NOT_OPEN)
            result.events.append(move_to(runner, above, max_speed_m_per_s=cfg.planning.rise_speed_m_per_s))
            result.let_go = True
            return result
        if not runner.wait_until(lambda: (state := gripper.state()).is_grasped and abs(state.speed_m_per_s) < 1e-3,
                                 cfg.gripper.timeout_s):
            gripper.open(cfg.gripper.speed_m_per_s)
            return result.fail(Cause.GRASP_FAILED)
    with runner.phase("lift"):
        result.events.append(move_to(runner, runner.tcp_position + [0.0, 0.0, lift_height_m]))
    if not gripper.state().is_grasped:
        return result.fail(Cause.ITEM_LOST)
    return result


#: Speed at which the target is brought back to the measured pose after pressing on a contact [m/s]: the
#: force of the pressing spring fades out over a tenth of a second instead of vanishing in one tick.
RELAX_SPEED_M_PER_S = 0.1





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
    runner.hold(runner.config.planning.settle_before_contact_s)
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
    with runner.phase("to_start"):
        result.events.append(move_to(runner, above, rotation))
    if not holding():
        return result.fail(Cause.ITEM_LOST)
    with runner.phase("put_down"):
        return _lower_to_floor(runner, result, floor_tcp_z=floor_tcp_z, max_travel_m=max_travel_m, holding=holding,
                               box_rotation=box_rotation, step_m=step_m, tries=tries, tolerance_m=tolerance_m,
                               guard_m=guard_m, max_slip_m=max_slip_m, surface_m=surface_m)


def _lower_to_floor(runner: CellRunner, result: PrimitiveResult, *, floor_tcp_z: float, max_travel_m: float,
                    holding: Callable[[], bool], box_rotation: NDArray[np.float64] | None, step_m: float, tries: int,
                    tolerance_m: float, guard_m: float | None, max_slip_m: float | None,
                    surface_m: float) -> PrimitiveResult:
    """:func:`put_down` from above the start: lowered until the item touches, felt for the floor."""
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

"""Manipulation primitives built from motions and the gripper (paper 3.5): pick, lower to a surface,
slide and release. Each runs to its end in sim time and returns a :class:`PrimitiveResult` with the
motion events it consumed and, on failure, the cause.

- :func:`pick`: open, point-to-point above the item, contact-detection down (3 N) until the fingertips
  touch the surface the item stands on (which measures that surface's height), rise to the grasp
  height (``grasp_depth_m`` below the item's top), grasp with the set force, lift; a grasp that does not
  close on the item, or an item lost during the lift, is a failure.
- :func:`lower_to_surface`: contact-detection down (3 N) until the held item touches the surface.
- :func:`slide_and_release`: contact-detection along u (10 N, projected on the axes), with the
  stiffness ellipsoid along the remaining direction of motion, then release and retreat upwards.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from cobot_fill.control import CartesianTarget
from cobot_fill.planning import MotionEvent, MotionOutcome, PointToPointMotion, contact_motion_from_config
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

    def fail(self, cause: str) -> PrimitiveResult:
        self.ok = False
        self.cause = cause
        return self


def _down() -> NDArray[np.float64]:
    return np.array([0.0, 0.0, -1.0])


def move_to(runner: CellRunner, position: NDArray[np.float64], rotation: NDArray[np.float64] | None = None, *,
            max_speed_m_per_s: float | None = None) -> MotionEvent:
    """Point-to-point to a TCP pose (orientation kept when ``rotation`` is None)."""
    rotation = runner.controller.dynamics.tcp_rotation.copy() if rotation is None else rotation
    return runner.execute(PointToPointMotion(position, rotation, runner.config.planning,
                                             max_speed_m_per_s=max_speed_m_per_s))


def pick(runner: CellRunner, item_position: NDArray[np.float64], rotation: NDArray[np.float64], *,
         item_width_m: float, item_height_m: float, approach_height_m: float = 0.10,
         lift_height_m: float = 0.15) -> PrimitiveResult:
    """Pick the item standing at ``item_position`` (x, y of its axis in R; z unused but for the approach)
    with the hand at ``rotation`` (pointing down)."""
    result = PrimitiveResult("pick")
    gripper = runner.world.gripper
    cfg = runner.config
    gripper.open(cfg.gripper.speed_m_per_s)
    above = np.asarray(item_position, dtype=float) + [0.0, 0.0, item_height_m / 2 + approach_height_m]
    result.events.append(move_to(runner, above, rotation))
    if not runner.wait_until(lambda: gripper.width_m > item_width_m + 0.01, cfg.gripper.timeout_s):
        return result.fail("gripper did not open")
    runner.hold(SETTLE_BEFORE_CONTACT_S)
    down = contact_motion_from_config(_down(), cfg.planning, threshold_n=cfg.planning.down_threshold_n,
                                      name="pick_down", max_travel_m=approach_height_m + item_height_m + 0.08)
    event = runner.execute(down)
    result.events.append(event)
    if event.outcome is not MotionOutcome.CONTACT:
        return result.fail(f"contact never found: {event.reason}")
    # The fingertips touch the surface: rise until they are grasp_depth below the item's top.
    rise = item_height_m - cfg.gripper.grasp_depth_m
    if rise < 0:
        return result.fail("grasp_depth_m exceeds the item height")
    result.events.append(move_to(runner, runner.controller.dynamics.tcp_position + [0.0, 0.0, rise],
                                 max_speed_m_per_s=0.05))
    gripper.grasp(item_width_m, cfg.gripper.grasp_force_n, speed_m_per_s=cfg.gripper.speed_m_per_s,
                  epsilon_inner_m=cfg.gripper.epsilon_m, epsilon_outer_m=cfg.gripper.epsilon_m)
    if not runner.wait_until(lambda: gripper.state().is_grasped and abs(gripper.state().speed_m_per_s) < 1e-3,
                             cfg.gripper.timeout_s):
        gripper.open(cfg.gripper.speed_m_per_s)
        return result.fail("grasp failed")
    lift = runner.controller.dynamics.tcp_position + [0.0, 0.0, lift_height_m]
    result.events.append(move_to(runner, lift))
    if not gripper.state().is_grasped:
        return result.fail("item lost")
    return result


#: Hold this long at the measured pose after a slide before letting go [s].
RELAX_BEFORE_RELEASE_S = 0.05

#: Hold this long before a contact-detection motion, so the force bias is sampled at rest [s].
SETTLE_BEFORE_CONTACT_S = 0.25


def lower_to_surface(runner: CellRunner, *, max_travel_m: float | None = None) -> PrimitiveResult:
    """Contact-detection down until what the hand holds (or the fingertips) touches a surface."""
    result = PrimitiveResult("lower_to_surface")
    cfg = runner.config.planning
    runner.hold(SETTLE_BEFORE_CONTACT_S)
    event = runner.execute(contact_motion_from_config(_down(), cfg, threshold_n=cfg.down_threshold_n,
                                                      name="lower", max_travel_m=max_travel_m))
    result.events.append(event)
    if event.outcome is not MotionOutcome.CONTACT:
        return result.fail(f"contact never found: {event.reason}")
    return result


def slide_and_release(runner: CellRunner, direction: NDArray[np.float64] | None, *, retreat_height_m: float = 0.10,
                      max_travel_m: float | None = None, axes: NDArray[np.float64] | None = None,
                      seat: NDArray[np.float64] | None = None) -> PrimitiveResult:
    """Slide along ``direction`` (a unit vector in R's xy-plane; None: just release) until contact,
    stiff along the motion and soft across it, then release and retreat. ``axes``: the frame whose axes
    stop one by one (the box's; R's when None). ``seat``: after the slide, a short contact-detection move
    along this unit vector (``planning.seat_threshold_n``, at most ``planning.seat_max_travel_m``; no
    contact there is not a failure)."""
    result = PrimitiveResult("slide_and_release")
    cfg = runner.config
    if direction is not None:
        runner.hold(SETTLE_BEFORE_CONTACT_S)
        slide = contact_motion_from_config(np.asarray(direction, dtype=float), cfg.planning,
                                           threshold_n=cfg.planning.slide_threshold_n, adapt_stiffness=True,
                                           name="slide", max_travel_m=max_travel_m, axes=axes)
        event = runner.execute(slide)
        result.events.append(event)
        if event.outcome is not MotionOutcome.CONTACT:
            result.fail(f"contact never found: {event.reason}")
        elif len(event.contact_axes) > 1:
            # Beyond the paper: an axis stops for good on its first contact, even when that obstacle was
            # only passing (a neighbour's side during a diagonal slide). A second pass along u, from
            # rest, lets a freed axis go on to its real contact; axes still pressing stop at once.
            again = contact_motion_from_config(np.asarray(direction, dtype=float), cfg.planning,
                                               threshold_n=cfg.planning.slide_threshold_n, adapt_stiffness=True,
                                               name="slide_again", max_travel_m=max_travel_m, axes=axes)
            runner.hold(SETTLE_BEFORE_CONTACT_S)
            result.events.append(runner.execute(again))
    if seat is not None and result.ok:
        runner.hold(SETTLE_BEFORE_CONTACT_S)
        result.events.append(runner.execute(contact_motion_from_config(
            np.asarray(seat, dtype=float), cfg.planning, threshold_n=cfg.planning.seat_threshold_n,
            adapt_stiffness=True, name="seat", max_travel_m=cfg.planning.seat_max_travel_m, axes=axes)))
    # Release where the hand is: the slide's target ends a little past the contact (the stop ramp), and
    # with the item let go the TCP would lunge there and shove the item and its neighbours with the pads.
    dynamics = runner.controller.dynamics
    runner.target = CartesianTarget(dynamics.tcp_position.copy(), runner.target.rotation)
    runner.hold(RELAX_BEFORE_RELEASE_S)
    gripper = runner.world.gripper
    gripper.release(cfg.gripper.speed_m_per_s, cfg.gripper.release_opening_m)
    # Retreat only once the fingers are open: pads still touching the item would lift it with them.
    runner.wait_until(lambda: gripper.settled, cfg.gripper.timeout_s)
    runner.controller.stiffness.set_motion_direction(None)
    result.events.append(move_to(runner, runner.controller.dynamics.tcp_position + [0.0, 0.0, retreat_height_m]))
    return result

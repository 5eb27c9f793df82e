"""The place's last primitive (paper 3.5): :func:`slide_and_release`, contact-detection along u (10 N,
projected on the axes) with the stiffness ellipsoid along the remaining direction of motion, then the
release where the hand stands and the retreat upwards; a guarded slide (``additions.guarded_slide``) goes
fast until it nears the contact the box's height map expects (:func:`guarded_slide_m`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cobot_fill.planning import ContactDetectionMotion, MotionOutcome, contact_motion_from_config
from cobot_fill.task.causes import Cause
from cobot_fill.task.primitives import RELAX_SPEED_M_PER_S, PrimitiveResult, move_to, relax
from cobot_fill.task.runner import CellRunner

#: How far the hand lifts slowly after letting go, for its pads to leave the neighbours' sides [m].
CLEAR_PADS_M = 0.02

#: How far the opening fingers may push the hand along their axis before one counts as blocked [m].
FINGER_PUSHED_HAND_M = 0.001

#: How far a disturbed place backs the held item off its contacts (against u) before it lifts it [m].
BACK_OFF_M = 0.003


def slide_and_release(runner: CellRunner, direction: NDArray[np.float64] | None, *, retreat_height_m: float = 0.10,
                      max_travel_m: float | None = None, axes: NDArray[np.float64] | None = None,
                      seat: NDArray[np.float64] | None = None, second_pass: bool = True,
                      bound: NDArray[np.float64] | None = None,
                      disturbed: Callable[[], bool] | None = None,
                      clear_pads_m: float = CLEAR_PADS_M, stiff_vertical: bool = False,
                      hover_m: float = 0.0, expected: NDArray[np.float64] | None = None,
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
    ``expected``: the TCP where the item meets its expected contact (in R): the slide is a guarded one, at
    ``planning.slide_approach_speed_m_per_s`` until each axis is ``planning.slide_guard_m`` short of it
    (:func:`guarded_slide_m`). ``after_release``: what the open hand does before the retreat (closing a
    finger plate's gap)."""
    result = PrimitiveResult("slide_and_release")
    with runner.phase("slide"):
        if direction is not None:
            slide = _SlideWay(np.asarray(direction, dtype=float), max_travel_m, axes, bound, stiff_vertical, expected)
            _slide(runner, slide, result, second_pass=second_pass, hover_m=hover_m)
        if seat is not None and result.ok:
            _seat(runner, np.asarray(seat, dtype=float), result, axes=axes, bound=bound)
    with runner.phase("release"):
        # Release where the hand is: the slide's target ends past the contact (pressing with the threshold
        # force), and with the item let go the TCP would lunge there and shove the item and its neighbours
        # with the pads.
        relax(runner)
        if disturbed is not None and disturbed():
            return _keep_and_lift(runner, direction, result, retreat_height_m=retreat_height_m)
        _release(runner, result)
    if after_release is not None and result.ok:
        with runner.phase("close_finger_gap"):
            after_release(result)
    with runner.phase("retreat"):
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
    expected: NDArray[np.float64] | None = None
    """Where the TCP is when the item meets its expected contact (in R; None: no guarded slide)."""

    def motion(self, runner: CellRunner, name: str, *, guarded: bool = False) -> ContactDetectionMotion:
        """The slide's contact-detection motion (``planning.slide_threshold_n``, the stiffness ellipsoid
        along the remaining direction, back down to its height after a reflex); ``guarded``: fast until
        :func:`guarded_slide_m` of the way from here."""
        planning = runner.config.planning
        approach = 0.0
        if guarded and self.expected is not None:
            approach = guarded_slide_m(runner.tcp_position, self.expected, self.direction,
                                       np.eye(3) if self.axes is None else self.axes, planning.slide_guard_m)
        return contact_motion_from_config(self.direction, planning, threshold_n=planning.slide_threshold_n,
                                          adapt_stiffness=True, name=name, max_travel_m=self.max_travel_m,
                                          axes=self.axes, keep_height=True, stiff_vertical=self.stiff_vertical,
                                          bound_point=self.bound, bound_overrun_m=planning.slide_overrun_m,
                                          approach_m=approach,
                                          approach_speed_m_per_s=planning.slide_approach_speed_m_per_s)


def guarded_slide_m(tcp: NDArray[np.float64], expected: NDArray[np.float64], direction: NDArray[np.float64],
                    axes: NDArray[np.float64], guard_m: float) -> float:
    """How far a slide from ``tcp`` along ``direction`` (unit, in R) may go fast: until each of its axes
    (``axes``' columns, in R, that it moves along) is ``guard_m`` short of ``expected``, the TCP where the
    item meets its expected contact [m] (0 when one already is, or the slide moves away from it)."""
    along = axes.T @ direction
    ahead = axes.T @ (np.asarray(expected, dtype=float) - tcp)
    moving = np.abs(along) > 1e-3
    if not moving.any() or np.any(ahead[moving] * along[moving] <= 0.0):
        return 0.0
    return float(max(0.0, np.min((np.abs(ahead[moving]) - guard_m) / np.abs(along[moving]))))


def _slide(runner: CellRunner, way: _SlideWay, result: PrimitiveResult, *, second_pass: bool,
           hover_m: float) -> None:
    """The slide of :func:`slide_and_release` (lifted ``hover_m`` [m] first), and its second pass when
    ``second_pass`` and it stopped on more than one axis; its events into ``result``, which fails with
    ``contact never found`` when the slide ended neither in contact nor at its bound."""
    if hover_m > 0.0:
        result.events.append(move_to(runner, runner.tcp_position + [0.0, 0.0, hover_m],
                                     max_speed_m_per_s=runner.config.planning.contact_speed_m_per_s))
    runner.hold(runner.config.planning.settle_before_contact_s)
    event = runner.execute(way.motion(runner, "slide", guarded=True))
    result.events.append(event)
    if event.outcome not in (MotionOutcome.CONTACT, MotionOutcome.BOUNDED):
        result.fail(Cause.CONTACT_NEVER_FOUND.detail(event.reason))
    elif second_pass and event.contact_axes and len(event.contact_axes) + len(event.bounded_axes) > 1:
        # Beyond the paper: an axis stops for good on its first contact, even when that obstacle was
        # only passing (a neighbour's side during a diagonal slide). A second pass along u, from
        # rest, lets a freed axis go on to its real contact; axes still pressing stop at once.
        again = way.motion(runner, "slide_again")
        relax(runner)
        runner.hold(runner.config.planning.settle_before_contact_s)
        result.events.append(runner.execute(again))


def _seat(runner: CellRunner, seat: NDArray[np.float64], result: PrimitiveResult, *,
          axes: NDArray[np.float64] | None, bound: NDArray[np.float64] | None) -> None:
    """The seat after the slide: a short contact-detection move along ``seat`` (a unit vector in R) at
    ``planning.seat_speed_m_per_s`` up to ``planning.seat_threshold_n``, at most
    ``planning.seat_max_travel_m`` and the slide's bound; its event into ``result`` (no contact is not a
    failure)."""
    planning = runner.config.planning
    relax(runner)
    runner.hold(runner.config.planning.settle_before_contact_s)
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
                                 max_speed_m_per_s=runner.config.planning.clear_pads_speed_m_per_s))
    result.events.append(move_to(runner, top))


__all__ = ["BACK_OFF_M", "CLEAR_PADS_M", "FINGER_PUSHED_HAND_M", "guarded_slide_m", "slide_and_release"]

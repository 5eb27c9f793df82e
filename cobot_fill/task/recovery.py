"""An item lost on the way to the box (``docs/faults.md``): seen when it slips, looked for where it fell and
picked up again when the robot can reach and see it.

:class:`CarryWatch` watches the carry from the grasp to the put-down every tick, with what a real Franka Hand
reports: its fingers' width against the grasped item's (``is_grasped`` of franka_gripper, a grasp tolerance
either way), from the grasp's lift on. Three ticks out of it in a row, the fingers still told to grasp, are a
slip, seen at once (:class:`~cobot_fill.task.events.SlipEvent`) where the TCP then was; the FSM ends the carry
at its next step and goes back to pick. There
:class:`RecoveryHandlers` looks for the item on the bench near where it fell
(:func:`~cobot_fill.perception.dropped_item.find_dropped`) and picks it, as from the belt; an item it cannot see
there (it fell into the box, onto the belt, off the bench) or cannot reach is reported and left.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cobot_fill.perception.dropped_item import find_dropped, room_for_fingers, turned_across
from cobot_fill.planning import ContactDetectionMotion
from cobot_fill.task.causes import Cause
from cobot_fill.task.events import SlipEvent
from cobot_fill.task.held_item import HeldItem, held_item_for
from cobot_fill.task.poses import DOWN, hand_rotation
from cobot_fill.task.primitives import pick
from cobot_fill.task.record import Iteration

#: Ticks in a row the fingers' width must be out of the grasp's tolerance to be a slip.
SLIP_TICKS = 3
#: How far the sizes of what is found on the bench may be from the carried item's [m] (the camera sees a
#: fallen item's sides, and it may lean).
SIZE_TOLERANCE_M = 0.015
#: The farthest from the robot's base axis an item on the bench is picked again [m] (inside the reach).
PICK_REACH_M = 0.80


@dataclass(frozen=True)
class Slip:
    """A slip the robot saw: when [s], where the TCP was (in R [m]), and the item it carried (None: unknown)."""

    time_s: float
    tcp_xy: tuple[float, float]
    held: HeldItem | None = None


class CarryWatch:
    """A tick hook that sees a slip when it happens: armed by every grasp that closes on an item (the gripper's
    ``is_grasped`` turning true: from the lift at the pick on), disarmed at the put-down (:meth:`disarm`) and
    by any command that opens the fingers."""

    def __init__(self, runner, notify, held=lambda: None) -> None:
        """``held()``: the item the task believes it carries (the slip's record of what to look for)."""
        self.runner, self.notify, self.held = runner, notify, held
        self.gripper = runner.world.gripper
        self.armed = False
        self._was_grasped = False
        self._out = 0
        self.slip: Slip | None = None
        """The last slip seen and not yet looked for (:meth:`take`)."""
        self.pending = False
        """A slip seen whose carry the FSM has not ended yet."""
        runner.tick_hooks.append(self)

    def disarm(self) -> None:
        """The carry ends here (the item is at the box): the place watches it from now."""
        self.armed = False

    def __call__(self) -> None:
        if self.pending:  # lowering or sliding nothing, until the FSM ends the carry: stop there
            motion = self.runner.motion
            if isinstance(motion, ContactDetectionMotion):
                motion.stop("the held item slipped from the fingers")
        grasped = self.gripper.grasped
        if grasped and not self._was_grasped:  # a new carry (a slip still pending is over: reorganize mode)
            self.armed, self._out, self.pending = True, 0, False
        self._was_grasped = grasped
        if not self.armed:
            return
        if grasped:
            self._out = 0
            return
        if self.gripper.state().mode.value != "grasp":  # told to open: a release, not a slip
            self.armed = False
            return
        self._out += 1
        if self._out >= SLIP_TICKS:
            now = self.runner.now
            x, y = self.runner.tcp_position[:2]
            self.slip = Slip(now, (float(x), float(y)), self.held())
            self.armed, self.pending = False, True
            self.notify(SlipEvent(now, "the fingers' width left the grasped item's"))

    def take(self) -> Slip | None:
        slip, self.slip = self.slip, None
        return slip


class RecoveryHandlers:
    """Measuring the item on the belt (the marker looked for again from home, for up to
    ``perception.look_again_s``, when something covers it) and picking up a dropped item again (mixed into the
    box-filling task)."""

    def _measured_on_belt(self):
        """The item on the belt as measured at the pick station, or None after a retry (or giving up)."""
        detection, measured = self.look.belt()
        if detection is None:
            if np.linalg.norm(self.runner.tcp_position - self.home_position) > 0.005:
                self._go_home()  # straight from the last place: the arm may hide the marker
            detection, measured = self.look.belt(keep_looking=True, wait_s=self.config.task.retry_wait_s)
        for key, missing, cause in (("marker", detection is None, Cause.MARKER_NOT_FOUND),
                                    ("item", measured is None, Cause.ITEM_NOT_SEEN)):
            if missing:
                self.record.iterations.pop()
                self._retry_or_give_up(key, cause, "retry_pick")
                return None
            self._retries[key] = 0
        if self.perception.match_kind(measured) is None:  # two items touching: the one at the station alone
            front = self.look.perceive(self.perception.measure_front_item, self.look.last_frame, detection)
            if front is not None:
                self._note(f"items touching at the station: the one there measured alone ({front[0].length_m:.3f} "
                           f"x {front[0].width_m:.3f} m)")
                return front[0]
        return measured

    def _kind_of(self, measured):
        """The catalogue kind of an item measured on the belt or the bench (None, noted: its sizes are used)."""
        kind = self.perception.match_kind(measured)
        if kind is None:
            self._note(f"a {measured.shape} of {measured.length_m:.3f} x {measured.width_m:.3f} x "
                       f"{measured.height_m:.3f} m matches no kind: its measured sizes are used")
        return kind

    def _slipped(self) -> bool:
        """Whether the carried item slipped (the carry watch saw it): then the item is given up as lost here
        (:meth:`_item_lost`) and looked for from the next pick."""
        if not self.carry.pending:
            return False
        self._item_lost()
        return True

    def _pick_dropped(self) -> bool:
        """Look for the item that slipped and pick it up again; True when it is in the hand again (the FSM then
        carries it on as if picked from the belt)."""
        slip = self.carry.take()
        if slip is None:
            return False
        cfg = self.config
        self._go_home()
        frame = self.look.frame(rgb=False)
        box = self.perception.last_box
        station = self.look.last_station
        found = self.look.perceive(lambda: find_dropped(
            frame, slip.tcp_xy, box_in_robot=None if box is None else box.box_in_robot,
            box=self.box_geometry, pick_in_robot=None if station is None else station.pick_in_robot,
            belt_length_m=cfg.scene.conveyor.length_m, belt_width_m=cfg.scene.conveyor.width_m,
            max_height_m=max(max(k.length_m, k.height) for k in cfg.scene.items.item_kinds) + 0.02))
        if found is not None and slip.held is not None and not _same_sizes(found, slip.held):
            found = None  # something else lies there: not the item that fell
        if found is None:
            self._fail(Cause.DROPPED_NOT_FOUND)
            self._note("a dropped item was not seen on the bench: left where it fell")
            return False
        if math.hypot(*found.top_center_in_robot[:2]) > PICK_REACH_M:
            self._fail(Cause.DROPPED_OUT_OF_REACH)
            self._note("a dropped item lies out of reach: left where it fell")
            return False
        depth = None
        if found.lying and not room_for_fingers(frame, found):  # its ends against a wall: held across instead
            found, depth = turned_across(found)
            self._note("a dropped item lies with an end against something: held across its round side")
        held = held_item_for(cfg, found, self._kind_of(found))
        depth = held.grasp_depth_m(cfg) if depth is None else depth
        self.record.iterations.append(Iteration(self.now))
        self.perception.begin_iteration()
        rotation = hand_rotation(held.finger_axis(held.yaw_rad)) if held.is_carton else DOWN
        result = pick(self.runner, held.center_in_robot, rotation, item_width_m=held.width_m,
                      item_height_m=held.height_m, grasp_depth_m=depth, guard_m=self._guard_m())
        if not result.ok:
            self.record.iterations.pop()
            self._fail(Cause.DROPPED_NOT_PICKED)
            self._note(f"a dropped item could not be picked again ({result.cause}): left where it fell")
            self.gripper.open()
            return False
        self._held = held
        self._note(f"picked a dropped item up again {self.now - slip.time_s:.1f} s after it slipped")
        self.recoveries.append(self.now - slip.time_s)
        self._go_home()
        return True


def _same_sizes(found, held: HeldItem) -> bool:
    """Whether what was found on the bench has the carried item's sizes, whichever side it lies on (within
    :data:`SIZE_TOLERANCE_M`, its extents sorted)."""
    seen = sorted((found.length_m, found.width_m, found.height_m))
    known = sorted((held.length_m, held.width_m, held.height_m))
    return all(abs(a - b) <= SIZE_TOLERANCE_M for a, b in zip(seen, known, strict=True))


__all__ = ["PICK_REACH_M", "SLIP_TICKS", "CarryWatch", "RecoveryHandlers", "Slip"]

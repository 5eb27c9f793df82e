"""An item lost on the way to the box (``docs/faults.md``): seen when it slips, looked for where it fell (on the
bench, then in the box) and picked up again when the robot can reach and see it.

:class:`CarryWatch` watches the carry from the grasp to the put-down every tick, with what a real Franka Hand
reports: its fingers' width against the grasped item's (``is_grasped`` of franka_gripper, a grasp tolerance either
way), from the grasp's lift on, and the load on the hand the external-wrench observer gives (the held item's
weight, F_ext z). Three ticks out of the grasp in a row, the fingers still told to grasp, are a slip; so are three
ticks with the load under :data:`LOAD_FRACTION` of the load held and the fingers :data:`WIDTH_MOVED_M` closer or
wider than they held it, in a free motion in which the hand held the load (a push on the arm moves no finger; an
item set down on something bears its weight): the load falls within 40 ms of the grip giving way, the width leaves
the grasp's tolerance only when the fingers have closed on nothing, 0.25 s later. Either is seen at once
(:class:`~cobot_fill.task.events.SlipEvent`) where the TCP then was; the FSM ends the carry at its next step and
goes back to pick. There :class:`RecoveryHandlers` looks for the item on the bench near where it fell
(:func:`~cobot_fill.perception.dropped_item.find_dropped`; from home, the observe position and with the arm turned
aside), and in the box (what rose there since the last look at it before the slip,
:func:`~cobot_fill.perception.dropped_item.find_in_box`), and picks it, as from the belt (in the box: the fingers
turned clear of its neighbours, or, standing on other items, landing on them). One it cannot see, reach or find
room for the fingers beside is reported and left."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from cobot_fill import franka
from cobot_fill.perception.dropped_item import (
    find_dropped,
    find_in_box,
    room_for_fingers,
    turned_across,
)
from cobot_fill.perception.presence import non_robot_points
from cobot_fill.planning import ContactDetectionMotion, PointToPointMotion
from cobot_fill.strategy.grid_geometry import pick_clearance_m, pick_finger_axis
from cobot_fill.task.causes import Cause
from cobot_fill.task.events import SlipEvent
from cobot_fill.task.held_item import HeldItem, held_item_for
from cobot_fill.task.poses import DOWN, hand_rotation
from cobot_fill.task.primitives import pick
from cobot_fill.task.record import Iteration
from cobot_fill.task.safety import ROBOT_FILTER_RADIUS_M
from cobot_fill.task.sighting import (
    Sighting,
    closing_across,
    on_items,
    same_pose,
    same_sizes,
    turned_with_room,
)

#: Ticks in a row the fingers' width must be out of the grasp's tolerance (or the load gone, below) to be a slip.
SLIP_TICKS = 3
#: The load on the hand (F_ext z) under this fraction of the load held, with the fingers moved, is a slip.
LOAD_FRACTION = 0.3
#: The load, as a fraction of the load held, that says the hand holds it in a motion.
HELD_FRACTION = 0.7
#: The least load held that the load cue watches [N] (about 50 g: lighter, only the width says).
LOAD_MIN_N = 0.5
#: How far the fingers must have moved from the width they held the item at, with the load gone [m].
WIDTH_MOVED_M = 0.001
#: The time constant the load held is followed with [s] (the lift's and the carry's accelerations averaged).
LOAD_TAU_S = 0.2
#: What each cue's slip says (:class:`~cobot_fill.task.events.SlipEvent`'s cause).
WIDTH_CUE = "the fingers' width left the grasped item's"
LOAD_CUE = "the load on the hand fell and the fingers moved"
#: The farthest from the robot's base axis an item on the bench is picked again [m] (inside the reach).
PICK_REACH_M = 0.80
#: How far above the box's floor what a fallen item rests on must be for it to lie on other items [m].
ON_ITEMS_M = 0.01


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
        self._held_n = 0.0  # the load held, followed slowly [N]
        self._held_width: float | None = None  # the fingers' width once the load is held [m]
        self._loaded_motion = None  # the free motion in which the hand last held the load
        self._alpha = runner.timestep_s / LOAD_TAU_S
        self.seen: list[tuple[float, str]] = []
        """Every slip seen: when [s], and by which cue."""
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
            self._held_n, self._held_width = 0.0, None
        self._was_grasped = grasped
        if not self.armed:
            return
        if grasped:
            if self._load_gone():
                self._out += 1
                if self._out >= SLIP_TICKS:
                    self._seen(LOAD_CUE)
                return
            self._out = 0
            return
        if self.gripper.state().mode.value != "grasp":  # told to open: a release, not a slip
            self.armed = False
            return
        self._out += 1
        if self._out >= SLIP_TICKS:
            self._seen(WIDTH_CUE)

    def _load_gone(self) -> bool:
        """Whether the load on the hand fell under :data:`LOAD_FRACTION` of the load held, with the fingers
        moved, during a free motion (a point-to-point faster than the box's approach speed, no reflex) in which
        the hand held the load (the load held followed while it lasts). Not in a contact motion, a reflex, a
        hold or a slow motion, nor in a motion that began with the item resting on something (the go up after a
        put-down stopped on an obstacle): an item set on the floor or on another bears its own weight."""
        runner = self.runner
        motion = runner.motion
        if not (isinstance(motion, PointToPointMotion) and motion.free) or runner.controller.release is not None:
            self._loaded_motion = None
            return False
        load = float(runner.controller.external_wrench()[2])
        width = self.gripper.width_m
        if self._held_n >= LOAD_MIN_N and load < LOAD_FRACTION * self._held_n:
            return (motion is self._loaded_motion and self._held_width is not None
                    and abs(width - self._held_width) >= WIDTH_MOVED_M)
        if self._held_n >= LOAD_MIN_N and load >= HELD_FRACTION * self._held_n:
            self._loaded_motion = motion
        self._held_n += self._alpha * (load - self._held_n)
        if self._held_n >= LOAD_MIN_N and self._held_width is None:
            self._held_width = width
        return False

    def _seen(self, why: str) -> None:
        now = self.runner.now
        x, y = self.runner.tcp_position[:2]
        self.slip = Slip(now, (float(x), float(y)), self.held())
        self.armed, self.pending = False, True
        self.seen.append((now, why))
        self.notify(SlipEvent(now, why))

    def take(self) -> Slip | None:
        slip, self.slip = self.slip, None
        return slip


class RecoveryHandlers:
    """Measuring the item on the belt (the marker looked for again from home, for up to
    ``perception.look_again_s``, when something covers it) and picking up a dropped item again (mixed into the
    box-filling task)."""

    def _measured_on_belt(self):
        """The item on the belt as measured at the pick station (in a frame taken once the belt stopped it), or
        None after a retry (or giving up)."""
        detection, measured = self.look.belt(since_s=self.conveyor.item_at_rest_since())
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

    def _lying_cylinder(self, found, slip: Slip, depth_m: float | None) -> HeldItem | None:
        """A lying item picked up again as the carried cylinder on its side (:attr:`HeldItem.rolls`), or None (not
        a cylinder's kind: its measured sizes are used). (Measured, a cylinder on its side matches no kind: taken
        for a carton, it was pushed after its release to close the plate's gap, and rolled; as the cylinder, its
        fingers were turned along a box diagonal, and its square outline with them.)"""
        held = slip.held
        if held is None or held.kind is None or held.shape != "cylinder":
            return None
        return HeldItem.lying_cylinder(self.config.scene.items.item_kinds[held.kind], found, depth_m)

    def _slipped(self) -> bool:
        """Whether the carried item slipped (the carry watch saw it): then the item is given up as lost here
        (:meth:`_item_lost`) and looked for from the next pick."""
        if not self.carry.pending:
            return False
        self._item_lost()
        return True

    def _pick_dropped(self) -> bool:
        """Look for the item that slipped and pick it up again: on the bench from home, then from the observe
        position on the bench and in the box, then on the bench with the arm turned aside. True when it is in the
        hand again (the FSM then carries it on as if picked from the belt)."""
        slip = self.carry.take()
        if slip is None:
            return False
        self._go_home()
        self._bench_no_room = False  # (set by a look that saw it on the bench with no room either way)
        seen = self._dropped_on_bench(slip, self.look.frame(rgb=False))
        if seen is None:
            seen = self._dropped_seen_from_observe(slip)
        if seen is None:
            seen = self._dropped_seen_from_aside(slip)
        if not isinstance(seen, Sighting):
            cause, where = seen or (
                (Cause.DROPPED_NO_ROOM_BENCH, "on the bench with no room for the fingers") if self._bench_no_room
                else (Cause.DROPPED_NOT_FOUND, "not seen on the bench or in the box"))
            self._fail(cause)
            self._note(f"a dropped item was {where}: left where it fell")
            return False
        if not self._pick_seen(slip, seen):
            return False
        where = "from the box" if seen.in_box else "from the bench"
        self._note(f"picked a dropped item up again {where} {self.now - slip.time_s:.1f} s after it slipped")
        self.recoveries.append(self.now - slip.time_s)
        self._go_to(self.home_position, DOWN)  # the hand at its default yaw: turned, it would hide the box
        return True

    def _pick_seen(self, slip: Slip, seen: Sighting) -> bool:
        """Pick the dropped item as ``seen``; True when it is in the hand (False: the failure noted)."""
        cfg, found = self.config, seen.item
        if math.hypot(*found.top_center_in_robot[:2]) > PICK_REACH_M:
            self._fail(Cause.DROPPED_OUT_OF_REACH)
            self._note("a dropped item lies out of reach: left where it fell")
            return False
        held = self._lying_cylinder(found, slip, seen.depth_m) if found.lying else None
        held = held or held_item_for(cfg, found, self._kind_of(found))
        depth = held.grasp_depth_m(cfg) if seen.depth_m is None else seen.depth_m
        self.record.iterations.append(Iteration(self.now))
        self.perception.begin_iteration()
        rotation = seen.rotation
        if rotation is None:
            rotation = hand_rotation(held.finger_axis(held.yaw_rad)) if held.is_carton else DOWN
        guard = self._guard_m()  # slowed before the hand's body meets the top of an item taller than the fingers
        guard = None if guard is None else guard + max(0.0, held.height_m - franka.HAND_OVER_FINGERTIPS_M)
        # At the box's approach speed wherever it lies: at 0.25 m/s (the TCP lagging its braking target, 0.13-0.16
        # m/s where the approach ends) a lying item's round top tripped the collision reflex.
        result = pick(self.runner, held.center_in_robot, rotation, item_width_m=held.width_m,
                      item_height_m=held.height_m, grasp_depth_m=depth, guard_m=guard, in_box=True)
        if not result.ok:
            self.record.iterations.pop()
            self.carry.pending = False  # (a slip in the lift)
            self._fail(Cause.DROPPED_NOT_PICKED)
            self._note(f"a dropped item could not be picked again ({result.cause}): left where it fell")
            self.gripper.open()
            self._go_up()
            return False
        self._held = held
        if seen.in_box:
            self.look.early = None  # the fingers went into the box since
        return True

    def _dropped_on_bench(self, slip: Slip, frame) -> Sighting | None:
        """The slipped item on the bench near where it fell, in ``frame``, or None."""
        cfg = self.config
        box = self.perception.last_box
        station = self.look.last_station
        found = self.look.perceive(lambda: find_dropped(
            frame, slip.tcp_xy, box_in_robot=None if box is None else box.box_in_robot,
            box=self.box_geometry, pick_in_robot=None if station is None else station.pick_in_robot,
            belt_length_m=cfg.scene.conveyor.length_m, belt_width_m=cfg.scene.conveyor.width_m,
            max_height_m=self._tallest_m()))
        if found is None or (slip.held is not None and not same_sizes(found, slip.held)):
            return None  # none, or something else lies there: not the item that fell
        points = self._not_the_robot(frame)  # from home the arm stands over the bench beside the box
        if found.lying:
            if room_for_fingers(frame, found, hand=True, points=points):
                return Sighting(found, closing_across(found), None, in_box=False)
            turned, depth = turned_across(found)  # its ends against something
            if room_for_fingers(frame, turned, hand=True, points=points):
                self._note("a dropped item lies with an end against something: held across its round side")
                return Sighting(turned, closing_across(turned), depth, in_box=False)
            self._bench_no_room = True  # (another look, from elsewhere, may see more of what is beside it)
            return None
        turned = turned_with_room(frame, found, 0.0, in_box=False, points=points) if found.shape == "circle" else None
        return turned or Sighting(found, None, None, in_box=False)  # (a round one beside the box turned along its wall)

    def _not_the_robot(self, frame):
        """``frame``'s valid points (in R) the robot's self-filter keeps (off the controller model's skeleton)."""
        skeleton = self.runner.controller.dynamics.skeleton()
        return non_robot_points(frame, -math.inf, min_height_m=0.0, robot_skeleton=skeleton,
                                robot_radius_m=ROBOT_FILTER_RADIUS_M)

    def _dropped_seen_from_observe(self, slip: Slip) -> Sighting | tuple[str, str] | None:
        """The slipped item seen from the observe position (the arm out of the camera's view of the box): on the
        bench (from home the arm may hide it), or in the box, what rose there since the last look at the box
        before it fell (:func:`~cobot_fill.perception.dropped_item.find_in_box`), with the hand's rotation that
        keeps the fingers clear of its neighbours and the walls (on other items: landing on them); (cause, why)
        when it lies in the box with no room for the fingers; None when not seen."""
        seen = self.look.box_from_observe(lambda position: self._go_to(position, DOWN), self.home_position,
                                          self.box_geometry, lambda: None)
        if seen is None:
            return None
        frame, box = seen
        on_bench = self._dropped_on_bench(slip, frame)
        before = self.look.early or self._carry_look
        if on_bench is not None or before is None:
            return on_bench  # (no look at the box since the last item went in: nothing to compare with)
        if not same_pose(box.box_in_robot, before.box.box_in_robot, self.box_geometry.size_xy):
            return None  # moved since: the two frames do not compare (the monitor's stops and pauses do not
            # say: the falling item itself makes them)
        found = self.look.perceive(lambda: find_in_box(before.frames[-1], frame, slip.tcp_xy,
                                                       box_in_robot=box.box_in_robot, box=self.box_geometry,
                                                       max_height_m=self._tallest_m()))
        if found is None or (slip.held is not None and not same_sizes(found, slip.held)):
            return None
        no_room = (Cause.DROPPED_NO_ROOM, "in the box with no room for the fingers")
        rest_z = float(found.top_center_in_robot[2] - found.height_m)  # what it lies on: the floor, or items
        on_others = rest_z > float(box.box_in_robot[2, 3]) + ON_ITEMS_M
        if found.lying:
            if room_for_fingers(frame, found, floor_z=rest_z, landing=on_others):
                return Sighting(found, closing_across(found), None, in_box=True)
            turned, depth = turned_across(found)
            if room_for_fingers(frame, turned, floor_z=rest_z, landing=on_others):
                return Sighting(turned, closing_across(turned), depth, in_box=True)
            return no_room
        if on_others:  # standing on others: the fingers come down either side onto the tops it stands on
            return on_items(frame, found, rest_z) or no_room
        # Standing: the fingers go down between its neighbours (the items seen in the box, in a frame with its
        # RGB) to the floor.
        to_box = box.box_in_robot[:2, :2].T
        center = to_box @ (found.top_center_in_robot[:2] - box.box_in_robot[:2, 3])
        detected = self.look.perceive(self.perception.detect_items, self.look.frame(), box)
        others = [d.center_xy for d in detected if math.dist(d.center_xy, center) > found.width_m / 2]
        radius = max((d.radius_m for d in detected), default=0.0)
        size = self.box_geometry.size_xy
        if found.shape == "circle":
            axis = pick_finger_axis(tuple(center), others, radius, size)
        else:
            axis = to_box @ np.array([-math.sin(found.yaw_rad), math.cos(found.yaw_rad)])
        in_robot = box.box_in_robot[:2, :2] @ axis
        turned = replace(found, yaw_rad=math.atan2(-in_robot[0], in_robot[1]))  # its width across that axis
        # The depth must agree that the fingers go down to the floor there: the detector can miss a neighbour
        # (seed 2 of a 10 % slip run: one 5 mm off, unseen, took a finger on its top), and then another turn.
        if pick_clearance_m(tuple(center), axis, others, radius, size) < 0.0 or not room_for_fingers(
                frame, turned, floor_z=rest_z, landing=True):
            return turned_with_room(frame, found, rest_z, in_box=True) or no_room
        return Sighting(found, hand_rotation(in_robot), None, in_box=True)

    def _dropped_seen_from_aside(self, slip: Slip) -> Sighting | None:
        """The slipped item on the bench seen with the arm turned a quarter turn about the base axis from home, to
        the side farther from where it fell (fallen under the arm's way home, the arm there hides it)."""
        home = self.home_position
        sides = [np.array([home[1] * -s, home[0] * s, home[2]]) for s in (1.0, -1.0)]  # +90, -90 deg
        aside = max(sides, key=lambda p: math.dist(p[:2], slip.tcp_xy))
        if np.linalg.norm(self.runner.tcp_position - aside) < 0.005:
            return None  # the observe position's look was this one
        self._go_home()  # (the other side's straight line to it would pass the base axis)
        self._go_to(aside, DOWN)
        return self._dropped_on_bench(slip, self.look.frame(rgb=False))

    def _tallest_m(self) -> float:
        """How high over its floor a fallen item may read [m]: the longest side of any kind, and 2 cm."""
        return max(max(k.length_m, k.height) for k in self.config.scene.items.item_kinds) + 0.02


__all__ = ["PICK_REACH_M", "SLIP_TICKS", "CarryWatch", "RecoveryHandlers", "Slip"]

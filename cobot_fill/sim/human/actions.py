"""The human's actions, one small generator each (:data:`PROGRAMS`, by ``HumanActionConfig.action``): each
yields the commands of :mod:`.commands` (move, grab, let go, wait ...) and returns an
:class:`~cobot_fill.sim.human.commands.ActionResult`. They read the scene (:class:`Job.scene`) and where the
hand is meant to be; they do not touch MuJoCo.

Reaches go through a transit height above the bench and come down vertically, so the hand enters the
camera's view well before it is over the box; before reaching into the box from outside it the hand stops
at its edge (:func:`transit_to`). The numbers are ``human.timing``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from cobot_fill.config.human import HumanActionConfig, HumanConfig
from cobot_fill.config.human_timing import HumanTimingConfig
from cobot_fill.sim import names
from cobot_fill.sim.human import queries
from cobot_fill.sim.human.body import HAND, HAND_GRIP_GAP_M
from cobot_fill.sim.human.commands import (
    ActionResult,
    Aim,
    Collide,
    Command,
    ForgetContact,
    Freeze,
    Grab,
    Idle,
    LetGo,
    Move,
    NoGivingUp,
    Note,
    Rest,
    Wait,
)
from cobot_fill.sim.human.view import SceneView

#: Heights within this of the transit height count as at it [m] (a geometric epsilon).
_LEVEL_M = 1e-6
#: ``remove_item`` with ``near_robot``: the item whose centre is within this of the robot's TCP, in B's xy,
#: is the one in the robot's hand, not one to take [m].
ROBOT_HELD_M = 0.03
#: While he waits for the robot's hand to leave his spot he looks at the box again this often [s] (and once
#: more when it has left: the robot may have put an item there).
LOOK_PERIOD_S = 0.1

Program = Generator[Command, None, ActionResult]


class Supply:
    """The human's items on the bench (names, taken in order) and how many he has set aside."""

    def __init__(self, item_names: Sequence[str]) -> None:
        self._names = list(item_names)
        self.reset()

    def reset(self) -> None:
        self.left = list(self._names)
        self.set_aside = 0


class HandState(Protocol):
    """What an action reads of the hand (the :class:`~cobot_fill.sim.human.hand.Hand`'s attributes): where
    he means its grip point to be (in R [m]), its yaw [rad], what it holds."""

    target: NDArray[np.float64]
    yaw: float
    carrying: str | None

    @property
    def velocity(self) -> NDArray[np.float64]: ...

    def facing_yaw(self, position: NDArray[np.float64]) -> float: ...


@dataclass
class Job:
    """What an action works with: the action, the hand (read only: it acts on commands), the scene, the
    human's config, his supply, the random draws, the tick [s], whether he feels the robot (``stopped``:
    he has reacted to a touch; ``contact_force_n``: the contact force of the last tick [N]) and what he sees
    the robot's arm do (``robot_activity``: ``CellRunner.activity``)."""

    action: HumanActionConfig
    hand: HandState
    scene: SceneView
    human: HumanConfig
    supply: Supply
    rng: np.random.Generator
    dt: float
    stopped: Callable[[], bool]
    contact_force_n: Callable[[], float]
    robot_activity: Callable[[], str] = lambda: "hold"

    @property
    def timing(self) -> HumanTimingConfig:
        return self.human.timing

    @property
    def speed(self) -> float | None:
        """The action's peak hand speed [m/s] (None: the human's)."""
        return self.action.speed_m_per_s


# ----- the moves the actions share -----

def _up(job: Job, speed: float | None) -> Generator[Command, None, None]:
    """Up to the transit height where the hand is, unless it is there."""
    hand, height = job.hand, job.timing.transit_height_m
    if hand.target[2] < height - _LEVEL_M:
        yield Move([*hand.target[:2], height], yaw=hand.yaw, speed_m_per_s=speed)


def transit_to(job: Job, xy, *, speed: float | None = None, yaw: float | None = None) -> Generator[Command, None, None]:
    """Up to the transit height, across, and stop above ``xy`` (once the robot's hand is clear of it); coming
    from outside the box to over it, stop at its edge first (``edge_offset_m``, ``edge_pause_s``)."""
    timing, scene = job.timing, job.scene
    yield from wait_for_robot_clear(job, xy)
    yield from _up(job, speed)
    margin = timing.over_box_margin_m
    if scene.over_box_area(xy, margin) and not scene.over_box_area(job.hand.target[:2], margin):
        edge = scene.box_edge_point(job.human.shoulder_xyz_m, timing.edge_offset_m)
        yield Move([*edge, timing.transit_height_m], yaw=yaw, speed_m_per_s=speed)
        yield Wait(timing.edge_pause_s)
    yield Move([xy[0], xy[1], timing.transit_height_m], yaw=yaw, speed_m_per_s=speed)


def wait_for_robot_clear(job: Job, xy) -> Generator[Command, None, None]:
    """While the robot's hand works over the box, hold still until it is at least ``robot_clearance_m`` (in
    xy) from where the human is about to reach, as a person waits for a co-worker's arm to move off — at
    most ``human.wait_for_robot_s``, then go anyway (the action's ``wait_for_robot``: else not at all)."""
    waited = 0.0
    while job.action.wait_for_robot and job.scene.robot_working_near(xy, job.timing.robot_clearance_m):
        if waited >= job.human.wait_for_robot_s:
            yield Note(f"went ahead after waiting {waited:.0f} s for the robot")
            return
        waited += job.dt
        yield Idle()


def go_rest(job: Job) -> Generator[Command, None, None]:
    """Back to where the hand waits between actions (``human.rest_xyz_m``), at the human's own speed."""
    rest, height = job.human.rest_xyz_m, job.timing.transit_height_m
    yield from _up(job, None)
    yield Move([*rest[:2], height])
    yield Move(rest)


def carry(job: Job, name: str, speed: float | None) -> Generator[Command, None, None]:
    """Take the item ``name`` from where it stands (grip point on its top) and lift it to the transit height."""
    hand, timing = job.hand, job.timing
    position = job.scene.item_position(name)
    yield from transit_to(job, position[:2], speed=speed)
    yield Move(position + [0.0, 0.0, job.scene.kind.height / 2], yaw=hand.yaw, speed_m_per_s=speed)
    yield Grab(name)
    yield Wait(timing.grip_settle_s)
    yield Move([*hand.target[:2], timing.transit_height_m], yaw=hand.yaw, speed_m_per_s=speed)


def put_down(job: Job, xy_b: NDArray[np.float64], speed: float | None) -> Generator[Command, None, None]:
    """Put the carried item down at ``xy_b`` in B (``set_down_gap_m`` above the floor, then let go)."""
    hand, timing = job.hand, job.timing
    target = job.scene.from_box(xy_b, job.scene.kind.height + timing.set_down_gap_m)
    yield from transit_to(job, target[:2], speed=speed)
    lower = timing.lower_speed_m_per_s
    yield Move(target, yaw=hand.yaw, speed_m_per_s=lower if speed is None else min(speed, lower))
    yield LetGo()
    yield Wait(timing.release_settle_s)
    yield Move([*hand.target[:2], timing.transit_height_m], yaw=hand.yaw, speed_m_per_s=speed)


def put_down_outside(job: Job, speed: float | None) -> Generator[Command, None, None]:
    """Put the carried item on the bench beside the supply, out of the camera's view."""
    timing = job.timing
    x0, y0 = job.human.supply_xy_m
    job.supply.set_aside += 1
    spot = np.array([x0 + timing.set_aside_pitch_m * (job.supply.set_aside - 1), y0 + timing.set_aside_offset_m,
                     job.scene.kind.height + timing.set_down_gap_m])
    yield from transit_to(job, spot[:2], speed=speed)
    yield Move(spot, yaw=job.hand.yaw, speed_m_per_s=speed)
    yield LetGo()
    yield Wait(timing.set_aside_settle_s)


# ----- the actions -----

def add_item(job: Job) -> Program:
    """Take the next item of the supply and put it at ``cell`` (or the first free spot), once the robot's
    hand is clear of it (looking again meanwhile: the robot may have filled it)."""
    action, scene, hand, speed = job.action, job.scene, job.hand, job.speed
    if not job.supply.left:
        return ActionResult("no item left in the supply")

    def choose():
        if action.cell is not None:
            return scene.clear_spot(scene.cell_center(action.cell), hand.carrying)
        return scene.free_spot(hand.carrying)

    if choose() is None:
        return ActionResult("no free spot")
    name = job.supply.left.pop(0)
    yield from carry(job, name, speed)
    spot = choose()
    waited, looked, stepped_back = 0.0, 0.0, False
    while spot is not None and action.wait_for_robot and waited < job.human.wait_for_robot_s:
        if not scene.robot_working_near(scene.from_box(spot), job.timing.robot_clearance_m):
            fresh = choose()  # the robot has left it: still free? (it may have put an item there)
            if fresh is None or np.array_equal(fresh, spot):
                spot = fresh
                break
            spot = fresh
            continue
        if job.human.wait_at_rest and not stepped_back:
            stepped_back = True
            yield from go_rest(job)
        waited += job.dt
        yield Idle()
        if waited - looked >= LOOK_PERIOD_S - 1e-9:  # he glances at the box again, not every millisecond
            looked, spot = waited, choose()
    if spot is None:
        yield from put_down_outside(job, speed)
        return ActionResult("no free spot")
    noisy = scene.clear_spot(spot + job.rng.normal(0.0, job.human.placement_noise_m, 2), hand.carrying)
    spot = spot if noisy is None else noisy
    yield from put_down(job, spot, speed)
    return ActionResult(f"{name} at ({spot[0]:.3f}, {spot[1]:.3f}) in B", items_added=1)


def remove_item(job: Job) -> Program:
    """Take an item out of the box (at ``cell``; nearest the robot's hand with ``near_robot``; else nearest
    the far corner) and set it aside."""
    action, scene, speed = job.action, job.scene, job.speed
    box = scene.box
    items = scene.items_in_box(job.hand.carrying)
    where: NDArray[np.float64] | tuple[float, float]
    if action.near_robot:
        # The one the robot slides towards: nearest its hand, but not the one in its hand.
        where = scene.to_box(scene.tcp())[:2]
        items = {n: c for n, c in items.items() if float(np.linalg.norm(c[:2] - where)) > ROBOT_HELD_M}
    elif action.cell is not None:
        where = scene.cell_center(action.cell)
    else:
        where = (box.inner_length_m, box.inner_width_m)
    name = queries.nearest_item(items, where)
    if name is None:
        return ActionResult("no item in the box")
    yield from carry(job, name, speed)
    yield from put_down_outside(job, speed)
    return ActionResult(f"{name} out of the box", items_removed=1)


def move_item(job: Job) -> Program:
    """Move the item nearest ``from_xy_m`` to ``to_xy_m`` (in B; nowhere free: back where it was)."""
    action, scene, speed = job.action, job.scene, job.speed
    name = queries.nearest_item(scene.items_in_box(job.hand.carrying), action.from_xy_m)
    if name is None:
        return ActionResult("no item in the box")
    was = scene.to_box(scene.item_position(name))[:2]
    yield from carry(job, name, speed)
    spot = scene.clear_spot(np.asarray(action.to_xy_m), job.hand.carrying)
    if spot is None:
        yield from put_down(job, was, speed)
        return ActionResult("no free spot")
    yield from put_down(job, spot, speed)
    return ActionResult(f"{name} to ({spot[0]:.3f}, {spot[1]:.3f}) in B")


def move_box(job: Job) -> Program:
    """Grip the middle of the box's wall on the human's side (+y of B) at its top, lift the box a little,
    carry it to ``to_xy_m`` (its centre in R) turned to ``to_yaw_rad``, set it down."""
    action, scene, hand, timing, speed = job.action, job.scene, job.hand, job.timing, job.speed
    assert action.to_xy_m is not None  # the config's validation: move_box needs it
    box = scene.box
    origin, rotation = scene.box_frame()
    center = scene.box_center()
    yaw_now = math.atan2(rotation[1, 0], rotation[0, 0])
    yaw_new = yaw_now if action.to_yaw_rad is None else action.to_yaw_rad
    # The hand's y along B's y.
    grip = origin + rotation @ np.array([box.inner_length_m / 2, box.inner_width_m + box.wall_thickness_m / 2,
                                         box.wall_height_m])
    yield from transit_to(job, grip[:2], speed=speed, yaw=yaw_now)
    yield Move(grip, yaw=yaw_now, speed_m_per_s=speed)
    yield Grab(names.BOX_BODY)
    yield Wait(timing.box_grip_settle_s)
    lift = np.array([0.0, 0.0, timing.box_lift_m])
    yield Move(hand.target + lift, yaw=yaw_now, speed_m_per_s=timing.box_lift_speed_m_per_s)
    # Where the grip goes when the box stands at its new pose.
    dyaw = yaw_new - yaw_now
    c, s = math.cos(dyaw), math.sin(dyaw)
    offset = grip - center
    new_center = np.array([action.to_xy_m[0], action.to_xy_m[1], center[2]])
    new_grip = new_center + np.array([c * offset[0] - s * offset[1], s * offset[0] + c * offset[1], offset[2]])
    yield Move(new_grip + lift, yaw=yaw_now + dyaw, speed_m_per_s=job.human.carry_box_speed_m_per_s)
    yield Move(new_grip + np.array([0.0, 0.0, timing.box_release_m]), yaw=yaw_now + dyaw,
               speed_m_per_s=timing.box_lift_speed_m_per_s)
    yield LetGo()
    yield Wait(timing.box_release_settle_s)
    return ActionResult(f"box to ({action.to_xy_m[0]:.3f}, {action.to_xy_m[1]:.3f}), yaw {yaw_new:.3f} rad")


def reach_into_box(job: Job) -> Program:
    """Hold the hand ``reach_above_items_m`` above the items at ``cell`` (or the box's middle) for ``stay_s``."""
    action, scene, hand, timing, speed = job.action, job.scene, job.hand, job.timing, job.speed
    box = scene.box
    xy = scene.cell_center(action.cell) if action.cell is not None else np.array(
        [box.inner_length_m / 2, box.inner_width_m / 2])
    target = scene.from_box(xy, scene.kind.height + timing.reach_above_items_m)
    yield from transit_to(job, target[:2], speed=speed)
    yield Move(target, yaw=hand.yaw, speed_m_per_s=speed)
    yield Wait(action.stay_s)
    yield Move([*hand.target[:2], timing.transit_height_m], yaw=hand.yaw, speed_m_per_s=speed)
    return ActionResult(f"stayed {action.stay_s:.1f} s")


def reach_to_robot(job: Job) -> Program:
    """Come level with the robot's body from the human's side, ``push_stand_off_m`` short of it, then push:
    the hand is meant for where the body is now, every tick (the arm may be moving), at the push speed,
    until ``push_m`` past first touch (or the human reacts to the contact), at most ``push_max_s``. The push
    is the hand's servo pulling towards that point: bounded by ``human.push_force_n``."""
    action, scene, hand, timing, speed = job.action, job.scene, job.hand, job.timing, job.speed
    shoulder = np.asarray(job.human.shoulder_xyz_m)
    drop = np.array([0.0, 0.0, HAND_GRIP_GAP_M + HAND.radius_m])
    reach = HAND.radius_m + HAND.half_length_m

    def aim() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        point = scene.robot_body(action.robot_body)
        approach = point - shoulder
        approach[2] = 0.0
        approach /= max(float(np.linalg.norm(approach)), 1e-9)
        return point - drop, approach

    point, approach = aim()
    yield Move(point - approach * timing.push_stand_off_m, speed_m_per_s=speed, stop_on_contact=True)
    push_speed = timing.push_speed_m_per_s if action.speed_m_per_s is None else action.speed_m_per_s
    dt = job.dt
    pushed = 0.0
    touched = False
    for _ in range(int(timing.push_max_s / dt)):
        if job.stopped() or pushed >= action.push_m:
            break
        point, approach = aim()
        goal = point - approach * (reach - action.push_m)
        delta = goal - hand.target
        distance = float(np.linalg.norm(delta))
        if distance < 1e-6:
            break
        step = min(push_speed * dt, distance)
        position = hand.target + delta / distance * step
        touched = touched or job.contact_force_n() > 0.0
        if touched:
            pushed += step
        yield Aim(position)
    yield Freeze()
    yield Idle(int(timing.push_hold_s / dt))
    yield ForgetContact()
    yield NoGivingUp()  # pulling the hand back is never given up
    yield Move(hand.target - approach * timing.push_back_m, yaw=hand.yaw, speed_m_per_s=speed)
    return ActionResult(f"pushed {action.robot_body}")


#: With ``leave = "robot_stopped"`` he takes the hand away once the robot, having pressed on it, does this.
ROBOT_STOPPED = ("reflex", "hold")


def rest_place(job: Job) -> tuple[NDArray[np.float64], float]:
    """Where the hand rests (its grip point's xy in R) and at what yaw [rad]: ``where = "path"``: at
    ``to_xy_m`` (R); ``"box"``: at ``cell`` or ``to_xy_m`` (B), else under the robot's hand if it is over
    the box, else the box's middle."""
    action, scene = job.action, job.scene
    if action.where == "path":
        assert action.to_xy_m is not None  # the config's validation
        xy = np.asarray(action.to_xy_m, dtype=float)
    elif action.cell is not None or action.to_xy_m is not None:
        local = scene.cell_center(action.cell) if action.cell is not None else np.asarray(action.to_xy_m, float)
        xy = scene.from_box(local)[:2]
    elif scene.over_box_area(scene.tcp()[:2], 0.0):
        xy = scene.tcp()[:2].copy()
    else:
        xy = scene.from_box([scene.box.inner_length_m / 2, scene.box.inner_width_m / 2])[:2]
    yaw = job.hand.facing_yaw(np.array([xy[0], xy[1], 0.0])) if action.to_yaw_rad is None else action.to_yaw_rad
    return xy, float(yaw)


def _footprint(xy: NDArray[np.float64], yaw: float) -> list[tuple[NDArray[np.float64], float]]:
    """Points under the resting hand's capsule (xy in R) with how far its underside is above its lowest line
    there [m]: along its axis (the fingers' way, ``(-sin yaw, cos yaw)``) and across it."""
    along = np.array([-math.sin(yaw), math.cos(yaw)])
    across = np.array([along[1], -along[0]])
    r, h = HAND.radius_m, HAND.half_length_m
    return [(xy + s * along + side * across, r - math.sqrt(r * r - side * side))
            for s in np.linspace(-h, h, 5) for side in (-0.7 * r, 0.0, 0.7 * r)]


def rest_hand(job: Job) -> Program:
    """Lay the hand flat at :func:`rest_place` on what is there (the box's floor, items, the bench, the belt,
    the rim), let it go limp — no pull of his: its weight lies there, a weak spring keeps it flat — and leave
    it there for ``stay_s`` from when it lies still (``leave = "robot_stopped"``: less, once the robot has
    pressed on it and then stopped), not reacting to the robot's touch; then take it up. From before he
    lays it down until it is back up the hand collides with the world as well as with the robot."""
    action, scene, hand, timing, speed = job.action, job.scene, job.hand, job.timing, job.speed
    xy, yaw = rest_place(job)
    yield from transit_to(job, xy, speed=speed, yaw=yaw)
    under = [(z - raised, what) for point, raised in _footprint(xy, yaw)
             for z, what in [scene.surface_under([point], timing.transit_height_m)]]
    bottom, what = max(under)
    yield Collide(True)
    lower = timing.lower_speed_m_per_s if speed is None else min(speed, timing.lower_speed_m_per_s)
    yield Move([xy[0], xy[1], bottom + timing.rest_drop_m - HAND_GRIP_GAP_M], yaw=yaw, speed_m_per_s=lower)
    yield Rest(True)
    settle = 0.0
    while settle < timing.rest_settle_max_s and (settle < timing.min_move_s or float(
            np.linalg.norm(hand.velocity)) > timing.rest_still_m_per_s):
        settle += job.dt
        yield Idle()
    yield Note(f"resting on {what} at z {bottom:.3f} m")
    pressed, rested = False, 0.0
    while rested < action.stay_s:
        pressed = pressed or job.contact_force_n() >= timing.notice_force_n
        if action.leave == "robot_stopped" and pressed and job.robot_activity() in ROBOT_STOPPED:
            break
        rested += job.dt
        yield Idle()
    yield Rest(False)
    yield ForgetContact()
    # Out from under whatever may press on it — back towards the shoulder, just off what it lay on — then up.
    back = np.asarray(job.human.shoulder_xyz_m[:2]) - hand.target[:2]
    back *= timing.withdraw_m / max(float(np.linalg.norm(back)), 1e-9)
    yield Move([*(hand.target[:2] + back), hand.target[2] + timing.rest_drop_m], yaw=hand.yaw,
               speed_m_per_s=timing.withdraw_speed_m_per_s)
    yield Move([*hand.target[:2], timing.transit_height_m], yaw=hand.yaw, speed_m_per_s=speed)
    yield Collide(False)
    return ActionResult(f"rested {rested:.1f} s on {what}" + (", pressed by the robot" if pressed else ""))


#: The program of each action kind (``HumanActionConfig.action``).
PROGRAMS: dict[str, Callable[[Job], Program]] = {
    "add_item": add_item, "remove_item": remove_item, "move_item": move_item, "move_box": move_box,
    "reach_into_box": reach_into_box, "reach_to_robot": reach_to_robot, "rest_hand": rest_hand,
}

__all__ = ["PROGRAMS", "ROBOT_HELD_M", "ROBOT_STOPPED", "HandState", "Job", "Program", "Supply", "carry", "go_rest",
           "put_down", "put_down_outside", "rest_hand", "rest_place", "transit_to", "wait_for_robot_clear"]

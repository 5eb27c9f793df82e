"""The human section (``[human]``): the scripted co-worker, his scripted actions (``[[human.actions]]``)
and his timing (``[human.timing]``, :mod:`cobot_fill.config.human_timing`)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from cobot_fill.config.base import Finite, NonNegative, Positive, StrictModel
from cobot_fill.config.human_timing import HumanTimingConfig

HumanActionKind = Literal["add_item", "remove_item", "move_item", "move_box", "reach_into_box", "reach_to_robot",
                          "rest_hand"]
"""What a scripted action does (``[[human.actions]]``, ``action``)."""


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
    """``move_item``: put it here, in B [m]; ``move_box``: the box's new centre in R [m]; ``rest_hand``: where
    the hand rests (its grip point), in B with ``where = "box"``, in R with ``where = "path"`` [m]."""
    to_yaw_rad: Finite | None = None
    """``move_box``: the box's new yaw in R [rad] (None: keep it); ``rest_hand``: the resting hand's yaw in R
    (its fingers along -sin, cos of it) [rad] (None: facing away from the shoulder)."""
    stay_s: NonNegative = 2.0
    """``reach_into_box``: how long the hand stays in the box [s]; ``rest_hand``: how long it rests, at most,
    from when it lies still [s]."""
    where: Literal["box", "path"] = "box"
    """``rest_hand``: ``"box"``: in the box, on its floor or on the items there — at ``cell`` or ``to_xy_m``
    (in B), else under the robot's hand as it is when he starts (where it is about to put an item down),
    else the box's middle; ``"path"``: at ``to_xy_m`` (in R) on whatever is there (the bench, the belt, the
    box's rim), under a motion's path."""
    leave: Literal["after_stay", "robot_stopped"] = "after_stay"
    """``rest_hand``: when he takes the hand away. ``"after_stay"``: ``stay_s`` after it came to rest,
    whatever the robot does (he does not react to being pressed: the worst case); ``"robot_stopped"``: as
    soon as the robot, having pressed on it, stops — its arm in a reflex or holding still — or after
    ``stay_s``."""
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
        if self.action == "rest_hand" and self.where == "path" and self.to_xy_m is None:
            raise ValueError('rest_hand with where = "path" needs to_xy_m (where the hand rests, in R)')
        if self.action == "rest_hand" and self.where == "path" and self.cell is not None:
            raise ValueError('rest_hand with where = "path" rests at to_xy_m, not at a cell of the box')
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
    """Where the hand waits between actions, out of the top camera's view, in R [m]. With the safety camera
    (``scene.safety_camera``) it must rest farther: (0.55, 0.95, 0.30), at his side beyond the bench's edge.
    Here it is 0.54 m from the arm placing in the box's far row, inside S_p at rest, and a monitor that sees
    it there stops the arm for good."""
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
    wait_at_rest: bool = False
    """He waits for the robot's hand with his own at rest (``rest_xyz_m``), out of the arm's way, not where
    he took the item. With the safety camera (``scene.safety_camera``) a hand waiting over his supply is
    inside S_p of the arm he waits for, which then stops for him: both would wait."""
    actions: tuple[HumanActionConfig, ...] = ()
    timing: HumanTimingConfig = HumanTimingConfig()
    """How fast he moves and how long he waits (``docs/human.md``)."""


__all__ = ["HumanActionConfig", "HumanActionKind", "HumanConfig"]

"""The words a run uses for what went wrong and why it ended, one enum each (``docs/report.md``).

:class:`Cause` is a failure the FSM met (recovered or not): the primitives return one, the FSM counts them
(the report's ``failures``), a run that gives up ends with ``gave up: <cause>``. :class:`EndReason` is why a
run ended (the report's ``end_reason``). :class:`PlacementFailure` is the ground-truth judge's kind of a
failed placement (the report's ``placement_failures``). They are ``str`` enums: a member is its report
string, so a report, a sweep's summary and a test compare them with plain strings.

A primitive's cause may carry a detail after a colon, the motion's own reason (``contact never found:
travel limit``); :func:`cause_of` gives the cause of such a string.
"""

from __future__ import annotations

from enum import StrEnum


class Cause(StrEnum):
    """A failure the FSM met (the report's ``failures`` keys; a detail may follow ``: ``)."""

    BOX_NOT_FOUND = "box not found"
    COLLISION_REFLEX = "collision reflex"
    CONTACT_NEVER_FOUND = "contact never found"
    DISTURBED = "disturbed"
    DROPPED_NOT_FOUND = "dropped item not seen on the bench or in the box"
    DROPPED_NO_ROOM = "dropped item in the box with no room for the fingers"
    DROPPED_NO_ROOM_BENCH = "dropped item on the bench with no room for the fingers"
    DROPPED_NOT_PICKED = "dropped item not picked again"
    DROPPED_OUT_OF_REACH = "dropped item out of reach"
    GOAL_GIVEN_UP = "goal given up"
    GRASP_DEEPER_THAN_ITEM = "grasp_depth_m exceeds the item height"
    GRASP_FAILED = "grasp failed"
    GRIPPER_DID_NOT_OPEN = "gripper did not open"
    ITEM_LOST = "item lost"
    ITEM_NOT_SEEN = "item not seen on the belt"
    ITEM_SLID_IN_HAND = "item slid in the hand"
    ITEM_SLIPPED = "item slipped from the fingers"
    ITEM_TOO_WIDE = "item wider than the hand opens"
    JAM = "jam"
    MARKER_NOT_FOUND = "marker not found"
    NOT_PICKED_PASSED_ON = "item not picked, passed on"
    START_POSE_BLOCKED = "start pose blocked"

    def detail(self, reason: str) -> str:
        """This cause with the reason that made it (``contact never found: travel limit``)."""
        return f"{self.value}: {reason}" if reason else self.value


def cause_of(text: str) -> Cause | None:
    """The cause a failure string names (a detail after ``: `` left out), None when it names none."""
    try:
        return Cause(text.split(": ", 1)[0])
    except ValueError:
        return None


class EndReason(StrEnum):
    """Why a run ended (the report's ``end_reason``); a run that gave up ends with :func:`gave_up`."""

    BOX_FULL = "box full"
    EVERY_ITEM_REORGANIZED = "every item reorganized"
    NO_MORE_ITEMS = "no more items"
    REQUESTED_COUNT = "placed the requested number of items"
    SCENE_NEVER_STATIC = "scene never became static"
    SIM_TIME_LIMIT = "sim time limit"


#: The prefix of an end reason that is a failure the FSM gave up on.
GAVE_UP = "gave up"


def gave_up(cause: str) -> str:
    """The end reason of a run that gave up on ``cause``."""
    return f"{GAVE_UP}: {cause}"


def ended_normally(end_reason: str) -> bool:
    """Whether a run ended as a run should (no more items, the box full, the requested count, every item
    reorganized): not by giving up nor at the sim time limit."""
    return not end_reason.startswith(GAVE_UP) and end_reason != EndReason.SIM_TIME_LIMIT


class PlacementFailure(StrEnum):
    """The judge's kind of a failed placement, the first that applies (the report's ``placement_failures``)."""

    JAM = "jam"
    SLIDE_FAILED = "slide failed"
    NO_ITEM_UNDER_THE_HAND = "no item under the hand"
    OFF_THE_GOAL = "off the goal"
    OUTSIDE_THE_FOOTPRINT = "outside the footprint"
    TILTED = "tilted"
    NOT_ON_ITS_SURFACE = "not on its surface"
    TURNED = "turned"


__all__ = ["Cause", "EndReason", "GAVE_UP", "PlacementFailure", "cause_of", "ended_normally", "gave_up"]

"""Where a dropped item was seen, and how the hand is to hold it there (``docs/faults.md``): the turn of the
hand that gives both fingers room beside it, the rotation that closes them across it, and whether what was
found is the item that fell. Pure: frames and measurements in, no simulator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from cobot_fill.perception.belt_item import BeltItem
from cobot_fill.perception.dropped_item import finger_footprints, room_for_fingers
from cobot_fill.task.held_item import HeldItem
from cobot_fill.task.poses import hand_rotation

#: How far the sizes of what is found on the bench may be from the carried item's [m] (the camera sees a
#: fallen item's sides, and it may lean).
SIZE_TOLERANCE_M = 0.015
#: How many turns of the hand, half a turn in all, are tried for a round item standing beside something.
ON_ITEMS_TURNS = 12


def on_items(frame, found: BeltItem, rest_z: float) -> Sighting | None:
    """A slipped item standing on other items in the box (its bottom at ``rest_z`` in R [m]): the hand turned
    so that both fingers have room beside it and come down on what it stands on, or None."""
    return turned_with_room(frame, found, rest_z, in_box=True)


def turned_with_room(frame, found: BeltItem, rest_z: float, *, in_box: bool,
                      points: NDArray[np.float64] | None = None) -> Sighting | None:
    """A standing item (its bottom at ``rest_z`` in R [m]) with the hand turned so that both fingers have room
    beside it (:func:`~cobot_fill.perception.dropped_item.room_for_fingers`; on items in the box: and come
    down on what it stands on; on the bench: and the hand's body clear of the box): a round item one of
    :data:`ON_ITEMS_TURNS` turns (on the bench the first from the hand's default that has; on items the one
    whose footprints the camera sees most of and that land best), a carton across its width; None when none
    has."""
    turns = [found.yaw_rad] if found.shape != "circle" else [
        k * math.pi / ON_ITEMS_TURNS for k in range(ON_ITEMS_TURNS)]
    if points is None:  # once, for every turn
        points = frame.camera.deproject(frame.depth, frame.depth > 0.0)
    fits = [turned for turned in (replace(found, yaw_rad=yaw) for yaw in turns)
            if room_for_fingers(frame, turned, floor_z=rest_z, landing=in_box, hand=not in_box, points=points)]
    if not fits:
        return None

    def lands(turned: BeltItem) -> tuple[int, float]:
        seen = [f for f in finger_footprints(frame, turned, floor_z=rest_z, points=points) if f.seen]
        return len(seen), min((f.landing for f in seen), default=0.0)

    best = max(fits, key=lands) if in_box else fits[0]
    return Sighting(best, closing_across(best), None, in_box=in_box)


def closing_across(item: BeltItem) -> NDArray[np.float64]:
    """The hand's rotation whose fingers close across ``item``'s width (at its yaw; a lying item's width is
    along its axis, its flat ends, unless :func:`~cobot_fill.perception.dropped_item.turned_across`)."""
    return hand_rotation(np.array([-math.sin(item.yaw_rad), math.cos(item.yaw_rad)]))


@dataclass(frozen=True)
class Sighting:
    """A dropped item seen where it fell: as measured, the hand's rotation to pick it (None: the held item's
    own), how far below its top the fingertips close (None: its kind's), and whether it lies in the box."""

    item: BeltItem
    rotation: NDArray[np.float64] | None
    depth_m: float | None
    in_box: bool


def same_pose(a: NDArray[np.float64], b: NDArray[np.float64], size_xy: tuple[float, float], *,
               tolerance_m: float = 0.005) -> bool:
    """Whether two detections of a box of inner ``size_xy`` [m] put it at the same place (its inner floor's
    corners within ``tolerance_m``)."""
    corners = np.array([[x, y, 0.0, 1.0] for x in (0.0, size_xy[0]) for y in (0.0, size_xy[1])])
    return float(np.abs((corners @ a.T - corners @ b.T)[:, :3]).max()) <= tolerance_m


def same_sizes(found, held: HeldItem) -> bool:
    """Whether what was found on the bench has the carried item's sizes, whichever side it lies on (within
    :data:`SIZE_TOLERANCE_M`, its extents sorted)."""
    seen = sorted((found.length_m, found.width_m, found.height_m))
    known = sorted((held.length_m, held.width_m, held.height_m))
    return all(abs(a - b) <= SIZE_TOLERANCE_M for a, b in zip(seen, known, strict=True))


__all__ = ["ON_ITEMS_TURNS", "SIZE_TOLERANCE_M", "Sighting", "closing_across", "on_items", "same_pose", "same_sizes",
           "turned_with_room"]

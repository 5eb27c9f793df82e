"""An item that fell (``docs/faults.md``), found near where it fell and measured as the belt's items are
(:class:`~cobot_fill.perception.belt_item.BeltItemDetector`, on another plane than the belt's):

- on the bench (:func:`find_dropped`), in one depth frame, on the bench plane z = 0 of R. What is not the bench
  is masked out first: the box (its outer outline, from its detection, grown by a margin) and the belt (a
  rectangle along it from the pick station the marker gives), whose tops would read as items on the bench;
- in the box (:func:`find_in_box`), from two frames of the fixed camera, one from before it fell and one
  after: the pixels over the box's inner floor that read at least :data:`MIN_RISE_M` higher than before, the
  blob of them nearest where it fell, are the fallen item's, measured above what it came to rest on (the
  surface the camera saw under it before: the box's floor, or the tops of the items it fell on).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import cv2
import numpy as np
from numpy.typing import NDArray

from cobot_fill import franka
from cobot_fill.perception.belt_item import BeltItem, BeltItemDetector, wrap_half_turn
from cobot_fill.perception.camera import RGBDFrame
from cobot_fill.strategy import BoxGeometry

#: How far from where it fell the item is looked for [m] (it may bounce and roll).
SEARCH_RADIUS_M = 0.25
#: The margins around the box's outline (its detection is good to a few millimetres; an item lying against
#: the box must keep its outline) and around the belt masked out with them [m].
BOX_MASK_MARGIN_M = 0.006
MASK_MARGIN_M = 0.02
#: How far past the pick station the belt's mask reaches [m]: the belt's end and the marker's stand.
BELT_DOWNSTREAM_M = 0.30
#: How much higher than before a pixel must read to be the fallen item's [m]: the depth's noise is a
#: millimetre or two, the lowest item lying down 3 cm and more.
MIN_RISE_M = 0.012
#: How far beyond an item's side a finger of the open hand reaches [m]: the hand opens 5 mm wider than the
#: item on each side, the plate is 5 mm thick (``models/panda/panda.xml``), and 5 mm for the item's measure.
FINGER_REACH_M = 0.015
#: How far either side of the grasp a finger plate reaches [m]: half its width (20 mm,
#: ``models/panda/panda.xml``) and 5 mm for the item's measure.
FINGER_BESIDE_M = 0.015
#: How many of a frame's points in a finger's footprint make something there (the depth's noise makes no
#: lone point a centimetre high).
MIN_POINTS = 3
#: How far below the surface an item rests on a point may read and still be that surface [m] (the depth's
#: noise), and the fraction of a finger's footprint that must be that surface for the finger to land on it.
LANDING_M = 0.005
LANDING_FRACTION = 0.9
#: The hand's body over the fingers (``models/panda/panda.xml``, ``hand_col``: 50 x 180 mm, its long side
#: along the fingers' axis) [m], and a margin for the hand's yaw and the item's measure.
HAND_HALF_LENGTH_M = 0.09
HAND_HALF_WIDTH_M = 0.025
HAND_MARGIN_M = 0.005


def masked(frame: RGBDFrame, *, box_in_robot: NDArray[np.float64] | None, box: BoxGeometry,
           pick_in_robot: NDArray[np.float64] | None, belt_length_m: float, belt_width_m: float) -> RGBDFrame:
    """``frame`` with the depth over the box and the belt set invalid (0)."""
    depth = frame.depth
    valid = depth > 0.0
    rays = frame.camera.rays.reshape(-1, 3)
    camera = frame.camera.camera_in_robot
    world = (rays * depth.reshape(-1, 1)) @ camera[:3, :3].T + camera[:3, 3]
    drop = np.zeros(len(world), dtype=bool)
    if box_in_robot is not None:
        wall = box.wall_thickness_m or 0.0
        local = BoxGeometry.to_box(world, box_in_robot)
        drop |= box.contains(local, wall + BOX_MASK_MARGIN_M)
    if pick_in_robot is not None:
        along = (world - pick_in_robot[:3, 3]) @ pick_in_robot[:3, :3]
        drop |= ((along[:, 0] > -belt_length_m) & (along[:, 0] < BELT_DOWNSTREAM_M)
                 & (np.abs(along[:, 1]) < belt_width_m / 2 + MASK_MARGIN_M))
    out = np.where(valid & ~drop.reshape(depth.shape), depth, np.float32(0.0)).astype(np.float32)
    return replace(frame, depth=out)


def find_dropped(frame: RGBDFrame, near_xy: tuple[float, float], *, box_in_robot: NDArray[np.float64] | None,
                 box: BoxGeometry, pick_in_robot: NDArray[np.float64] | None, belt_length_m: float,
                 belt_width_m: float, max_height_m: float) -> BeltItem | None:
    """The item lying on the bench within :data:`SEARCH_RADIUS_M` of ``near_xy`` (in R [m]), measured, or None
    when none is seen there (off the box and the belt)."""
    clean = masked(frame, box_in_robot=box_in_robot, box=box, pick_in_robot=pick_in_robot,
                   belt_length_m=belt_length_m, belt_width_m=belt_width_m)
    detector = BeltItemDetector(search_radius_m=SEARCH_RADIUS_M, max_height_m=max_height_m)
    bench = np.eye(4)
    bench[:2, 3] = near_xy
    return detector.detect(nearest_blob(clean, near_xy, min_height_m=detector.min_height,
                                        max_height_m=max_height_m, min_pixels=detector.min_pixels), bench)


def nearest_blob(frame: RGBDFrame, near_xy: tuple[float, float], *, min_height_m: float, max_height_m: float,
                 min_pixels: int, floor_z: float = 0.0) -> RGBDFrame:
    """``frame`` with the depth kept only on the blob (the image's connected pixels between ``min_height_m`` and
    ``max_height_m`` above the floor at z = ``floor_z`` in R, the bench's 0, of ``min_pixels`` or more) whose
    centre lies nearest ``near_xy`` (in R [m]); the rest invalid (0). The edge of something taller (the robot's
    base, a link low over the bench) reads in that band too, and would join the item otherwise."""
    heights = frame.camera.height_image(frame.depth) - floor_z
    band = (heights > min_height_m) & (heights < max_height_m)  # NaN: out
    keep = _nearest_component(frame, band, near_xy, min_pixels)
    return replace(frame, depth=np.where(keep, frame.depth, np.float32(0.0)).astype(np.float32))


def _nearest_component(frame: RGBDFrame, mask: NDArray[np.bool_], near_xy: tuple[float, float],
                       min_pixels: int) -> NDArray[np.bool_]:
    """The connected part of ``mask`` (8-connected, ``min_pixels`` or more) whose points' centre (in R, from the
    frame's depth) lies nearest ``near_xy``; all False when none is that large."""
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    best, best_distance = 0, math.inf
    for label in range(1, count):
        if stats[label, cv2.CC_STAT_AREA] < min_pixels:
            continue
        center = frame.camera.deproject(frame.depth, labels == label)[:, :2].mean(axis=0)
        distance = math.dist(center, near_xy)
        if distance < best_distance:
            best, best_distance = label, distance
    return (labels == best) if best else np.zeros(labels.shape, dtype=bool)


def find_in_box(before: RGBDFrame, after: RGBDFrame, near_xy: tuple[float, float], *,
                box_in_robot: NDArray[np.float64], box: BoxGeometry, max_height_m: float) -> BeltItem | None:
    """The item that fell into the box at ``box_in_robot`` (T_B^R, origin on its inner floor) between the
    frames ``before`` and ``after`` of the same camera, within :data:`SEARCH_RADIUS_M` of ``near_xy`` (in R
    [m]), measured above what it came to rest on: the median height, in ``before``, of the surface under the
    pixels that rose (the floor, or the tops of the items it fell on; never below the floor). Its
    ``top_center_in_robot`` z less its ``height_m`` is that surface. None when nothing there rose by
    :data:`MIN_RISE_M`. Another item that moved since (pushed by the fall) rises too: the blob nearest where
    it fell is taken."""
    if before.depth.shape != after.depth.shape:
        raise ValueError(f"frames of different sizes: {before.depth.shape} and {after.depth.shape}")
    camera = after.camera
    under = camera.height_image(before.depth)
    rose = (camera.height_image(after.depth) - under) >= MIN_RISE_M  # NaN: False
    inside = np.zeros(rose.shape, dtype=bool)
    inside[rose] = box.contains(BoxGeometry.to_box(camera.deproject(after.depth, rose), box_in_robot), -0.002)
    detector = BeltItemDetector(search_radius_m=SEARCH_RADIUS_M, max_height_m=max_height_m)
    blob = _nearest_component(after, inside, near_xy, detector.min_pixels)
    if not blob.any():
        return None
    floor_z = float(box_in_robot[2, 3])
    rest = under[blob]
    rest = rest[np.isfinite(rest)]
    support = box_in_robot.copy()  # the plane it rests on, B's axes
    support[:3, 3] = (*near_xy, max(float(np.median(rest)), floor_z) if len(rest) else floor_z)
    return detector.detect(replace(after, depth=np.where(blob, after.depth, np.float32(0.0)).astype(np.float32)),
                           support)


@dataclass(frozen=True)
class Footprint:
    """What a frame shows where one finger of the open hand comes down beside an item (its plate's footprint:
    from 3 mm to :data:`FINGER_REACH_M` beyond the item's side, :data:`FINGER_BESIDE_M` either side of the
    grasp): how many points (in R) it holds, how many of them stand higher than the surface the item rests on
    allows, what fraction of them read at that surface (within :data:`LANDING_M` below it; NaN: no point), and
    how many points beyond the item under that half of the hand's body stand as high as the hand's underside
    comes down to (``franka.HAND_OVER_FINGERTIPS_M`` over the surface, the fingertips on it; the item's top,
    when it stands taller than that: the hand's body meets it first)."""

    points: int
    high: int
    landing: float
    under_hand: int = 0

    @property
    def seen(self) -> bool:
        """Whether the camera sees it (the item itself may hide it, seen from the side)."""
        return self.points >= MIN_POINTS


def finger_footprints(frame: RGBDFrame, item: BeltItem, *, floor_z: float, above_m: float = 0.01,
                      points: NDArray[np.float64] | None = None) -> tuple[Footprint, Footprint]:
    """The two fingers' :class:`Footprint` either side of ``item`` across its width (where they close), the
    surface it lies on at z = ``floor_z`` in R (the bench's 0, the box's inner floor, or the tops of the items
    it fell on), a point more than ``above_m`` over it standing high. ``points``: the frame's valid points in R,
    when the caller deprojected them already (one frame, several turns of the hand)."""
    c, s = math.cos(item.yaw_rad), math.sin(item.yaw_rad)
    across, along = np.array([-s, c]), np.array([c, s])
    if points is None:
        points = frame.camera.deproject(frame.depth, frame.depth > 0.0)
    # The pick's descent stops at its first contact: the fingertips on the surface, or, on an item taller than
    # the fingers are long, the hand's body on the item's top.
    underside = max(floor_z + franka.HAND_OVER_FINGERTIPS_M, float(item.top_center_in_robot[2]))
    offset = points[:, :2] - item.top_center_in_robot[:2]
    out, beside = offset @ across, np.abs(offset @ along)
    near = item.width_m / 2 + 0.003  # off the item's side (its measure)
    sides = []
    for side in (-1.0, 1.0):
        z = points[(side * out >= near) & (side * out <= item.width_m / 2 + FINGER_REACH_M)
                   & (beside <= FINGER_BESIDE_M), 2]
        landing = float(np.mean(z >= floor_z - LANDING_M)) if len(z) else math.nan
        hand = ((side * out > near) & (side * out <= HAND_HALF_LENGTH_M + HAND_MARGIN_M)
                & (beside <= HAND_HALF_WIDTH_M + HAND_MARGIN_M)
                & (points[:, 2] > underside - HAND_MARGIN_M))
        sides.append(Footprint(len(z), int((z > floor_z + above_m).sum()), landing, int(hand.sum())))
    return sides[0], sides[1]


def room_for_fingers(frame: RGBDFrame, item: BeltItem, *, above_m: float = 0.01, floor_z: float = 0.0,
                     landing: bool = False, hand: bool = False, points: NDArray[np.float64] | None = None) -> bool:
    """Whether the fingers have room either side of ``item`` (:func:`finger_footprints`): fewer than
    :data:`MIN_POINTS` points standing high in either footprint (a wall or a neighbour there would stop a
    finger). ``landing``: and, in each footprint the camera sees, :data:`LANDING_FRACTION` of the points at the
    surface the item lies on (on items, a finger over a gap between them would go down past the item's
    bottom; a footprint the item itself hides cannot say). ``hand``: and nothing under the hand's body as high
    as its underside comes (the pick's fast approach down to the bench would run it into the box's wall or
    the items in it; in the box the approach is slow, and a contact there only stops the descent). ``points``:
    as :func:`finger_footprints`'s."""
    sides = finger_footprints(frame, item, floor_z=floor_z, above_m=above_m, points=points)
    if any(f.high >= MIN_POINTS or (hand and f.under_hand >= MIN_POINTS) for f in sides):
        return False
    return not landing or all(f.landing >= LANDING_FRACTION for f in sides if f.seen)


def turned_across(item: BeltItem, pad_m: float = 0.005) -> tuple[BeltItem, float]:
    """A lying item (``BeltItem.lying``) to be held across its round side instead of by its ends: (the item as
    the fingers then see it, a quarter turn away and as wide as its diameter, the grasp depth below its top
    that puts the fingertips ``pad_m`` below its axis). Squeezed above its axis a round side pushes the fingers
    up; at the axis it holds."""
    radius = item.height_m / 2
    depth = radius + pad_m
    chord = 2.0 * math.sqrt(max(radius ** 2 - pad_m ** 2, 0.0))
    turned = replace(item, length_m=item.width_m, width_m=chord, yaw_rad=wrap_half_turn(item.yaw_rad + math.pi / 2))
    return turned, depth


__all__ = ["MIN_RISE_M", "SEARCH_RADIUS_M", "Footprint", "find_dropped", "find_in_box", "finger_footprints",
           "masked", "nearest_blob",
           "room_for_fingers", "turned_across"]

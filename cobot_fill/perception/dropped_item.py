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
from dataclasses import replace

import cv2
import numpy as np
from numpy.typing import NDArray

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


def room_for_fingers(frame: RGBDFrame, item: BeltItem, *, clearance_m: float = 0.02, above_m: float = 0.01,
                     floor_z: float = 0.0, landing: bool = False) -> bool:
    """Whether the fingers have room either side of ``item`` across its width (where they close): nothing
    higher than ``above_m`` over the surface it lies on (z = ``floor_z`` in R: the bench's 0, the box's inner
    floor, or the tops of the items it fell on) in the frame's depth at ``clearance_m`` beyond each side (the
    box's wall or a neighbour would stop a finger). ``landing``: and the surface there, as most of a finger's
    footprint reads it, within ``above_m`` below it too (on items, a finger over a gap between them would go
    down past the item's bottom)."""
    c, s = math.cos(item.yaw_rad), math.sin(item.yaw_rad)
    across = np.array([-s, c])
    center = item.top_center_in_robot[:2]
    points = np.array([[*(center + side * (item.width_m / 2 + clearance_m) * across), floor_z] for side in (-1, 1)])
    pixels = np.round(frame.camera.project(points)).astype(int)
    heights = frame.camera.height_image(frame.depth)
    height, width = heights.shape
    for u, v in pixels:
        if not (0 <= u < width and 0 <= v < height):
            return False
        patch = heights[max(v - 2, 0):v + 3, max(u - 2, 0):u + 3]
        if np.nanmax(patch, initial=-np.inf) > floor_z + above_m:
            return False
        if landing and not (np.isfinite(patch).any() and float(np.nanmedian(patch)) >= floor_z - above_m):
            return False
    return True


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


__all__ = ["MIN_RISE_M", "SEARCH_RADIUS_M", "find_dropped", "find_in_box", "masked", "nearest_blob",
           "room_for_fingers", "turned_across"]

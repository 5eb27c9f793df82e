"""An item that fell on the bench (``docs/faults.md``): found in one depth frame near where it fell, and
measured as the belt's items are (:class:`~cobot_fill.perception.belt_item.BeltItemDetector`, on the bench
plane z = 0 of R instead of the belt's).

What is not the bench is masked out first: the box (its outer outline, from its detection, grown by a margin)
and the belt (a rectangle along it from the pick station the marker gives), whose tops would read as items
standing on the bench.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from cobot_fill.perception.belt_item import BeltItem, BeltItemDetector
from cobot_fill.perception.camera import RGBDFrame
from cobot_fill.strategy import BoxGeometry

#: How far from where it fell the item is looked for [m] (it may bounce and roll).
SEARCH_RADIUS_M = 0.25
#: The margin around the box's outline and the belt masked out with them [m].
MASK_MARGIN_M = 0.02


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
        drop |= box.contains(local, wall + MASK_MARGIN_M)
    if pick_in_robot is not None:
        along = (world - pick_in_robot[:3, 3]) @ pick_in_robot[:3, :3]
        drop |= ((along[:, 0] > -belt_length_m) & (along[:, 0] < 0.15)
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
    bench = np.eye(4)
    bench[:2, 3] = near_xy
    return BeltItemDetector(search_radius_m=SEARCH_RADIUS_M, max_height_m=max_height_m).detect(clean, bench)


__all__ = ["SEARCH_RADIUS_M", "find_dropped", "masked"]

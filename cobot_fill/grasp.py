"""How the Franka Hand holds an item in this cell, and what its fingers and body must clear.

The hand grasps an item by its top, across its width (a cylinder's diameter), and slides it along the
box's floor with the fingertips :func:`grasp_depth_m` below the item's top. The rules here are the cell's
choices on the hand's published numbers (:mod:`cobot_fill.franka`: its 80 mm stroke, the body's height over
the fingertips), not Franka's own, which is why they are not in that module: the widest item it grasps,
how far the fingertips pass over the walls, how far the hand's body passes over them in a layered box, and
the shallowest grasp that still holds. The scenario's validators (:mod:`cobot_fill.config`) reject a
scenario that breaks one, and the task and the planner hold items by :func:`grasp_depth_m`.

Plain floats; this module imports :mod:`cobot_fill.franka` only (no config, no simulator, no task).
Lengths in metres.
"""

from __future__ import annotations

from cobot_fill import franka

#: The widest item the Franka Hand grasps across: its 80 mm stroke less 2.5 mm of opening either side [m].
GRASP_MAX_WIDTH_M = franka.HAND_MAX_WIDTH - 0.005
#: The fingertips stay this far above the box's wall tops while an item slides against a wall [m].
FINGERTIP_OVER_WALL_M = 0.002
#: In a layered box, the hand's body stays this far above the wall tops with an item on the floor [m].
HAND_OVER_WALL_M = 0.005
#: The shallowest grasp (fingertips below an item's top) that still holds an item [m].
MIN_GRASP_DEPTH_M = 0.006
#: Rounding slack of the rules' comparisons [m]: a value on a bound passes.
SLACK_M = 1e-12


def grasp_depth_m(item_height_m: float, gripper_depth_m: float, wall_height_m: float) -> float:
    """How far below an item's top the fingertips close [m]: ``gripper.grasp_depth_m``, or less for an item
    so low that the fingertips would not clear the walls (:data:`FINGERTIP_OVER_WALL_M` above their top)
    while it slides against one."""
    return min(gripper_depth_m, item_height_m - wall_height_m - FINGERTIP_OVER_WALL_M)


def hand_grasps(width_m: float) -> bool:
    """Whether the hand closes on an item ``width_m`` across [m] (at most :data:`GRASP_MAX_WIDTH_M`)."""
    return width_m <= GRASP_MAX_WIDTH_M + SLACK_M


def grasp_holds(depth_m: float) -> bool:
    """Whether fingertips ``depth_m`` below an item's top [m] hold it (at least :data:`MIN_GRASP_DEPTH_M`)."""
    return depth_m >= MIN_GRASP_DEPTH_M - SLACK_M


def hand_over_floor_m(item_height_m: float, gripper_depth_m: float) -> float:
    """How high above the box's floor the hand's body stands [m] holding an item of ``item_height_m`` [m]
    that stands on the floor, the fingers ``gripper_depth_m`` [m] below its top (``gripper.grasp_depth_m``;
    in a layered box the fingers need not clear the walls)."""
    return franka.hand_bottom_over_item_bottom_m(item_height_m, grasp_depth_m(item_height_m, gripper_depth_m, 0.0))


def hand_clears_walls(hand_over_floor: float, wall_height_m: float) -> bool:
    """Whether the hand's body, ``hand_over_floor`` [m] above the floor (:func:`hand_over_floor_m`), passes
    :data:`HAND_OVER_WALL_M` over walls ``wall_height_m`` [m] high."""
    return hand_over_floor >= wall_height_m + HAND_OVER_WALL_M - SLACK_M


__all__ = [
    "FINGERTIP_OVER_WALL_M",
    "GRASP_MAX_WIDTH_M",
    "HAND_OVER_WALL_M",
    "MIN_GRASP_DEPTH_M",
    "SLACK_M",
    "grasp_depth_m",
    "grasp_holds",
    "hand_clears_walls",
    "hand_grasps",
    "hand_over_floor_m",
]

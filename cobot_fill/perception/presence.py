"""Is someone in the box area? The presence monitor's test on one depth frame (``docs/human.md``: what
rises far above the items is transient, a human arm; the robot pauses while it is there).

A pixel counts when its point lies over the box's inner floor grown by a margin, higher above the floor
than the items plus a margin, and away from the robot itself: the arm is in view while it places, so its
links are filtered out with the robot's own kinematics (a skeleton of segments with a radius, from the
controller's model — what a real cell's robot self-filter does).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cobot_fill.perception.camera import RGBDFrame


def segment_distance(points: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[
        np.float64]:
    """Distance of each point (N x 3) to the segment from ``a`` to ``b`` [m]."""
    ab = b - a
    length2 = float(ab @ ab)
    t = np.zeros(len(points)) if length2 < 1e-12 else np.clip((points - a) @ ab / length2, 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * ab), axis=1)


def presence_pixels(frame: RGBDFrame, box_in_robot: NDArray[np.float64], inner_size_m: tuple[float, float], *,
                    min_height_m: float, margin_m: float, robot_skeleton: NDArray[np.float64] | None = None,
                    robot_radius_m: float = 0.13) -> int:
    """Pixels of ``frame`` showing something that is not the robot over the box area: inside the inner
    floor of the box at ``box_in_robot`` (T_B^R) grown by ``margin_m``, at least ``min_height_m`` above
    the floor, and farther than ``robot_radius_m`` from the segments joining consecutive points of
    ``robot_skeleton`` (K x 3, in R)."""
    camera = frame.camera
    floor_z = float(box_in_robot[2, 3])
    heights = camera.height_image(frame.depth)
    with np.errstate(invalid="ignore"):
        high = heights > floor_z + min_height_m
    if not high.any():
        return 0
    points = camera.deproject(frame.depth, high)
    local = (points - box_in_robot[:3, 3]) @ box_in_robot[:3, :3]
    length, width = inner_size_m
    inside = ((local[:, 0] > -margin_m) & (local[:, 0] < length + margin_m) & (local[:, 1] > -margin_m)
              & (local[:, 1] < width + margin_m))
    points = points[inside]
    if robot_skeleton is not None and len(points):
        near = np.zeros(len(points), dtype=bool)
        for a, b in zip(robot_skeleton[:-1], robot_skeleton[1:], strict=True):
            near |= segment_distance(points, a, b) < robot_radius_m
        points = points[~near]
    return int(len(points))


__all__ = ["presence_pixels", "segment_distance"]

"""Is someone in the box area? The presence monitor's test on one depth frame (``docs/human.md``: what
rises far above the items is transient, a human arm; the robot pauses while it is there).

A pixel counts when its point lies over the box's inner floor grown by a margin, higher above the floor
than the items plus a margin, and away from the robot itself: the arm is in view while it places, so its
links are filtered out with the robot's own kinematics (a skeleton of segments with a radius, from the
controller's model — what a real cell's robot self-filter does).

Speed and separation monitoring (ISO 10218-2) measures, in the same frame, the distance from the arm to the
nearest of those points over the whole view (:func:`separation_m`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from cobot_fill.jit import njit
from cobot_fill.perception.camera import RGBDFrame
from cobot_fill.strategy.box import BoxGeometry, as_box


def segment_distance(points: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[
        np.float64]:
    """Distance of each point (N x 3) to the segment from ``a`` to ``b`` [m]."""
    ab = b - a
    length2 = float(ab @ ab)
    t = np.zeros(len(points)) if length2 < 1e-12 else np.clip((points - a) @ ab / length2, 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * ab), axis=1)


def non_robot_points(frame: RGBDFrame, floor_z_m: float, *, min_height_m: float,
                     robot_skeleton: NDArray[np.float64] | None = None,
                     robot_radius_m: float = 0.13) -> NDArray[np.float64]:
    """The points of ``frame`` (N x 3, in R) at least ``min_height_m`` above ``floor_z_m`` and farther than
    ``robot_radius_m`` from the segments joining consecutive points of ``robot_skeleton`` (K x 3, in R)."""
    camera = frame.camera
    heights = camera.height_image(frame.depth)
    with np.errstate(invalid="ignore"):
        high = heights > floor_z_m + min_height_m
    if not high.any():
        return np.zeros((0, 3))
    points = camera.deproject(frame.depth, high)
    if robot_skeleton is not None and len(points):
        points = points[skeleton_distance(points, robot_skeleton) >= robot_radius_m]
    return points


def skeleton_distance(points: NDArray[np.float64], skeleton: NDArray[np.float64]) -> NDArray[np.float64]:
    """Distance of each point (N x 3) to the nearest segment of the skeleton (K x 3 points) [m]: the
    minimum of :func:`segment_distance` over the segments, compiled (a monitor's frame holds thousands of
    points, the arm's own among them)."""
    distance = np.empty(len(points))
    _skeleton_distance(np.ascontiguousarray(points, dtype=np.float64),
                       np.ascontiguousarray(skeleton, dtype=np.float64), distance)
    return distance


@njit
def _skeleton_distance(points, skeleton, out):
    for n in range(points.shape[0]):
        px, py, pz = points[n, 0], points[n, 1], points[n, 2]
        best = math.inf
        for k in range(skeleton.shape[0] - 1):
            ax, ay, az = skeleton[k, 0], skeleton[k, 1], skeleton[k, 2]
            bx, by, bz = skeleton[k + 1, 0] - ax, skeleton[k + 1, 1] - ay, skeleton[k + 1, 2] - az
            rx, ry, rz = px - ax, py - ay, pz - az
            length2 = bx * bx + by * by + bz * bz
            t = 0.0 if length2 < 1e-12 else min(max((rx * bx + ry * by + rz * bz) / length2, 0.0), 1.0)
            dx, dy, dz = rx - t * bx, ry - t * by, rz - t * bz
            best = min(best, dx * dx + dy * dy + dz * dz)
        out[n] = math.sqrt(best)


def in_zone(points: NDArray[np.float64], box_in_robot: NDArray[np.float64],
            box: BoxGeometry | tuple[float, float], margin_m: float | NDArray[np.float64]) -> NDArray[np.bool_]:
    """Which points (N x 3, in R) lie over the inner floor of ``box`` (a BoxGeometry, or its (inner length,
    inner width) [m]) at ``box_in_robot`` (T_B^R), grown by ``margin_m`` (one for all, or one per point),
    its edges excluded."""
    return as_box(box).contains(BoxGeometry.to_box(points, box_in_robot), margin_m, edges="open")


def presence_pixels(frame: RGBDFrame, box_in_robot: NDArray[np.float64], box: BoxGeometry | tuple[float, float], *,
                    min_height_m: float, margin_m: float, robot_skeleton: NDArray[np.float64] | None = None,
                    robot_radius_m: float = 0.13) -> int:
    """Pixels of ``frame`` showing something that is not the robot over the box area: inside the inner
    floor of ``box`` (:func:`in_zone`) at ``box_in_robot`` (T_B^R) grown by ``margin_m``, at least
    ``min_height_m`` above the floor, and farther than ``robot_radius_m`` from the robot's skeleton
    (:func:`non_robot_points`)."""
    points = non_robot_points(frame, float(box_in_robot[2, 3]), min_height_m=min_height_m,
                              robot_skeleton=robot_skeleton, robot_radius_m=robot_radius_m)
    return int(in_zone(points, box_in_robot, box, margin_m).sum()) if len(points) else 0


def separation_m(points: NDArray[np.float64], skeleton: NDArray[np.float64], *, surface_radius_m: float,
                 min_points: int) -> float:
    """Speed and separation monitoring's distance: from the arm's surface (its skeleton less
    ``surface_radius_m``) to the ``min_points``-th nearest of ``points`` (what is not the robot: fewer
    than that are noise) [m]; inf when there are fewer."""
    if len(points) < min_points:
        return math.inf
    distance = skeleton_distance(points, skeleton)
    return float(np.partition(distance, min_points - 1)[min_points - 1]) - surface_radius_m


__all__ = ["in_zone", "non_robot_points", "presence_pixels", "segment_distance", "separation_m",
           "skeleton_distance"]

"""Placements into the robot frame (paper eq. 10): T_I^R = T_C^R T_B^C T_I^B.

T_C^R is the camera's calibration, T_B^C the box pose perception found, T_I^B the item frame at a
placement point in B (translation only: x, y in the grid frame, z above the inner floor).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cobot_fill.strategy.placement import Placement


@dataclass(frozen=True)
class PlacementTargets:
    """A placement in R: start and goal item positions [m] and the slide direction (unit 3-vector in R's
    xy-plane of the box, or None)."""

    start_position: NDArray[np.float64]
    goal_position: NDArray[np.float64]
    direction: NDArray[np.float64] | None
    box_rotation: NDArray[np.float64]
    """Rotation of B in R (3x3): the item's orientation when it is aligned with the box."""


def _check_transform(transform: NDArray[np.float64], name: str) -> NDArray[np.float64]:
    transform = np.asarray(transform, dtype=float)
    if transform.shape != (4, 4) or not np.all(np.isfinite(transform)):
        raise ValueError(f"{name} must be a finite 4x4 homogeneous transform")
    rotation = transform[:3, :3]
    if not np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-6) or np.linalg.det(rotation) < 0:
        raise ValueError(f"{name} must have a proper rotation part")
    return transform


def placement_in_robot_frame(placement: Placement, *, box_in_camera: NDArray[np.float64],
                             camera_in_robot: NDArray[np.float64], height_m: float = 0.0) -> PlacementTargets:
    """Eq. 10 for the start and goal of ``placement``; ``height_m`` is the item frame's height above B's
    floor (e.g. half the item height for its centre)."""
    t_b_r = _check_transform(camera_in_robot, "camera_in_robot") @ _check_transform(box_in_camera, "box_in_camera")

    def to_robot(xy: tuple[float, float]) -> NDArray[np.float64]:
        t_i_b = np.eye(4)
        t_i_b[:3, 3] = (xy[0], xy[1], height_m)
        return (t_b_r @ t_i_b)[:3, 3]

    direction = None
    if placement.direction is not None:
        direction = t_b_r[:3, :3] @ np.array([placement.direction[0], placement.direction[1], 0.0])
    return PlacementTargets(to_robot(placement.start_xy), to_robot(placement.goal_xy), direction, t_b_r[:3, :3].copy())

"""Poses of the hand and of the arm seen from above, in R (pure NumPy): the TCP pointing down with a
chosen finger axis, and whether the arm at some TCP position hides part of the box from the camera.
"""

from __future__ import annotations

import math

import numpy as np

from cobot_fill.strategy.box import BoxGeometry, as_box

#: The TCP pointing down with the Franka Hand's default yaw (finger axis along -y of R).
DOWN = np.diag([1.0, -1.0, -1.0])
DOWN.setflags(write=False)  # shared: a caller that needs to change it copies it


#: The arm seen from above at home: a band this wide on either side of the line from the base to the
#: TCP (the hand is about 0.2 m across its fingers), ending this far past the TCP [m].
ARM_HALF_WIDTH_M = 0.11
HAND_PAST_TCP_M = 0.03


def box_under_arm(box_in_robot: np.ndarray, box: BoxGeometry | tuple[float, float], tcp_xy: np.ndarray) -> bool:
    """Whether some of the inner floor of ``box`` (a BoxGeometry, or its (inner length, inner width) [m])
    at ``box_in_robot`` (T_B^R) lies under the arm when the TCP is at ``tcp_xy`` — in the band from the
    base to just past the TCP, in xy — so that the camera would see the arm over the box."""
    length, width = as_box(box).size_xy
    u, v = np.meshgrid(np.linspace(0.0, length, 31), np.linspace(0.0, width, 25))
    points = BoxGeometry.to_robot(np.column_stack([u.ravel(), v.ravel()]), box_in_robot)
    reach = float(np.linalg.norm(tcp_xy))
    along_axis = np.asarray(tcp_xy, dtype=float) / reach
    along = points @ along_axis
    across = np.abs(points @ np.array([-along_axis[1], along_axis[0]]))
    return bool(np.any((along > 0.0) & (along < reach + HAND_PAST_TCP_M) & (across < ARM_HALF_WIDTH_M)))


def observe_position(home: np.ndarray, box_in_robot: np.ndarray | None, box: BoxGeometry | tuple[float, float]
                     ) -> np.ndarray:
    """Where the TCP waits while the camera looks at the box: ``home``, or — when ``box`` (as in
    :func:`box_under_arm`; at T_B^R ``box_in_robot``, as last detected) lies under the arm at home — home
    turned 90 deg about the base axis, to the side farther from the box."""
    if box_in_robot is None or not box_under_arm(box_in_robot, box, home[:2]):
        return home
    center = BoxGeometry.to_robot(np.array(as_box(box).center_xy), box_in_robot)  # in R's xy
    sides = [np.array([home[1] * -s, home[0] * s, home[2]]) for s in (1.0, -1.0)]  # +90, -90 deg
    return max(sides, key=lambda p: float(np.linalg.norm(p[:2] - center)))


def hand_rotation(finger_axis_xy: np.ndarray | None) -> np.ndarray:
    """TCP rotation pointing down with the finger axis (hand y) along ``finger_axis_xy`` (either sign),
    the yaw kept within +-90 deg of the default so joint 7 stays in range."""
    if finger_axis_xy is None:
        return DOWN.copy()
    # hand y = Rz(psi) (0, -1, 0) = (sin psi, -cos psi)
    psi = math.atan2(finger_axis_xy[0], -finger_axis_xy[1])
    psi = (psi + math.pi / 2) % math.pi - math.pi / 2
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ DOWN


__all__ = ["DOWN", "box_under_arm", "hand_rotation", "observe_position"]

"""Motions for the impedance controller (paper 3.4; ``docs/motions.md``). No MuJoCo here.

Point-to-point (quintic or Ruckig) and contact-detection motions run tick by tick on controller-side
feedback and end with a :class:`MotionEvent`.
"""

from cobot_fill.planning.motions import (
    AXIS_NAMES,
    ContactDetectionMotion,
    Motion,
    MotionEvent,
    MotionFeedback,
    MotionOutcome,
    PointToPointMotion,
    contact_motion_from_config,
)
from cobot_fill.planning.point_to_point import PointToPoint, quintic_time_scaling
from cobot_fill.planning.ruckig_profile import CartesianLimits, RuckigPointToPoint

__all__ = [
    "AXIS_NAMES",
    "CartesianLimits",
    "ContactDetectionMotion",
    "Motion",
    "MotionEvent",
    "MotionFeedback",
    "MotionOutcome",
    "PointToPoint",
    "PointToPointMotion",
    "RuckigPointToPoint",
    "contact_motion_from_config",
    "quintic_time_scaling",
]

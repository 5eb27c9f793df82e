"""Motions for the impedance controller (paper 3.4; ``docs/motions.md``). No MuJoCo here.

Point-to-point (quintic or Ruckig, :mod:`~cobot_fill.planning.motions`) and contact-detection motions
(:mod:`~cobot_fill.planning.contact_detection`, configured by a :class:`ContactSettings`) run tick by tick
on controller-side feedback and end with a :class:`MotionEvent`.
"""

from cobot_fill.planning.contact_detection import (
    ContactDetectionMotion,
    ContactSettings,
    contact_motion_from_config,
)
from cobot_fill.planning.motions import (
    AXIS_NAMES,
    Motion,
    MotionEvent,
    MotionFeedback,
    MotionOutcome,
    PointToPointMotion,
)
from cobot_fill.planning.point_to_point import PointToPoint
from cobot_fill.planning.ruckig_profile import CartesianLimits, RuckigPointToPoint
from cobot_fill.time_law import quintic_time_scaling

__all__ = [
    "AXIS_NAMES",
    "CartesianLimits",
    "ContactDetectionMotion",
    "ContactSettings",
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

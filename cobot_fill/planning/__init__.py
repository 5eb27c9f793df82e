"""Motions for the impedance controller (paper 3.4): point-to-point between poses.

No MuJoCo here. A motion is sampled at the control rate and yields
:class:`~cobot_fill.control.CartesianTarget` objects.
"""

from cobot_fill.planning.point_to_point import PointToPoint, quintic_time_scaling

__all__ = ["PointToPoint", "quintic_time_scaling"]

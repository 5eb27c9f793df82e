"""The controller: Pinocchio dynamics, Cartesian impedance (paper eqs. 4-7), the external-force observer.

No MuJoCo here: the controller sees what a real Panda's FCI gives (q, dq, measured joint torques, time)
and returns joint torques, so a real robot bridge can replace :mod:`cobot_fill.sim`.
"""

from cobot_fill.control.dynamics import PandaDynamics
from cobot_fill.control.exceptions import ControlError, GainError
from cobot_fill.control.gains import cartesian_gains_from_config, damping_from_stiffness
from cobot_fill.control.impedance import CartesianImpedanceController, CartesianTarget
from cobot_fill.control.loop import ControlLoop
from cobot_fill.control.observer import MomentumObserver
from cobot_fill.control.rotations import orientation_error

__all__ = [
    "CartesianImpedanceController",
    "CartesianTarget",
    "ControlError",
    "ControlLoop",
    "GainError",
    "MomentumObserver",
    "PandaDynamics",
    "cartesian_gains_from_config",
    "damping_from_stiffness",
    "orientation_error",
]

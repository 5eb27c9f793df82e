"""cobot-fill: collaborative robotic box-filling with a self-tuning Cartesian impedance controller.

Layers (see docs/architecture.md): ``control``, ``planning``, ``strategy`` and ``perception`` never
import MuJoCo; only :mod:`cobot_fill.sim` touches ``MjModel``/``MjData``.
"""

__version__ = "0.1.0"

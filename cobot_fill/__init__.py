"""cobot-fill: collaborative robotic box-filling with a self-tuning Cartesian impedance controller.

Layers (see docs/architecture.md): ``control``, ``planning``, ``strategy`` and ``perception`` never
import MuJoCo; only :mod:`cobot_fill.sim` touches ``MjModel``/``MjData``.
"""

import os as _os
import sys as _sys

__version__ = "0.1.0"

# MuJoCo picks its OpenGL backend when it is first imported: on a machine without a display, use EGL
# (Mesa) for headless rendering. Importing cobot_fill before mujoco is enough.
if _sys.platform.startswith("linux") and not _os.environ.get("DISPLAY"):
    _os.environ.setdefault("MUJOCO_GL", "egl")

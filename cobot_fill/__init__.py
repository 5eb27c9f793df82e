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

# Mesa's software rasterizer (llvmpipe, what EGL renders with where there is no GPU) starts a rasterizing
# thread per core. The camera renders on a thread of its own while the simulation runs on another, so on
# a machine of two cores those rasterizers take the simulation's core: there, the render thread
# rasterizes alone (0 threads); with more cores, it has all but the simulation's (docs/performance.md).
if _sys.platform.startswith("linux"):
    _cores = len(_os.sched_getaffinity(0))
    _os.environ.setdefault("LP_NUM_THREADS", str(0 if _cores <= 2 else _cores - 1))

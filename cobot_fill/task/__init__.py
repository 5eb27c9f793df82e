"""The task layer: the only layer that joins the simulated cell and the controller.

:class:`CellRunner` runs the deterministic loop in sim time: each 1 ms tick reads the robot state, runs
the controller and commands torques, then steps the physics.
"""

from cobot_fill.task.runner import CellRunner, TickRecord

__all__ = ["CellRunner", "TickRecord"]

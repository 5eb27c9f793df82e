"""Errors injected into perception's output, to measure how robust the placing method is to them
(``perception.error``; ``docs/perception.md``).

A wrong estimate holds for a while, so each error is drawn once per iteration (one pick-and-place cycle)
and applied to everything perception reports in it:

- the box pose: an offset along R's x and y and a yaw about the box's centre, applied to the detected
  T_B^R (and its centre, yaw and corners) that the robot acts on. What is *in* the box stays as seen:
  the occupancy grid and the items in it are fused in the box as measured (:class:`Perception` keeps
  the pair). The error is where the robot believes the box is, as a hand-eye calibration error or a box
  nudged after it was seen would make it; were the grid fused in the wrong frame too, the walls would
  show in it and give the error away;
- the grid: a share of the cells whose belief the strategy sees flipped (p -> 1 - p);
- the pick pose: an offset of the marker-located pick pose along R's x and y.

The generator is seeded by the scenario's seed on a stream of its own, so switching errors on leaves the
camera's noise as it was. Nothing here sees ground truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from cobot_fill.config.models import PerceptionErrorConfig
from cobot_fill.perception.aruco import MarkerDetection
from cobot_fill.perception.box_detection import BoxDetection

#: Tag of the error generator's stream (``np.random.default_rng([seed, STREAM])``).
STREAM = 0x5EED_E440


@dataclass(frozen=True)
class InjectedError:
    """What one iteration's perception got wrong on purpose."""

    iteration: int
    box_dxy_m: tuple[float, float]
    box_dyaw_rad: float
    marker_dxy_m: tuple[float, float]
    flipped_cells: int


def _rotation_z(angle: float) -> NDArray[np.float64]:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class PerceptionErrors:
    """Draws an iteration's errors (:meth:`begin_iteration`) and applies them to detections and grids."""

    def __init__(self, config: PerceptionErrorConfig, seed: int, grid_shape: tuple[int, int]) -> None:
        self.config = config
        self.grid_shape = grid_shape
        self.rng = np.random.default_rng([int(seed), STREAM])
        self.drawn: list[InjectedError] = []
        self._flip = np.zeros(grid_shape, dtype=bool)

    @property
    def current(self) -> InjectedError | None:
        return self.drawn[-1] if self.drawn else None

    def begin_iteration(self) -> InjectedError:
        """Draw the errors of a new iteration (all zero, and nothing drawn, for a zero deviation)."""
        cfg, rng = self.config, self.rng

        def normal(std: float, size: int | None = None):
            return rng.normal(0.0, std, size) if std > 0 else (np.zeros(size) if size else 0.0)

        box_dxy = normal(cfg.box_xy_std_m, 2)
        box_dyaw = float(normal(cfg.box_yaw_std_rad))
        marker_dxy = normal(cfg.marker_xy_std_m, 2)
        if cfg.grid_flip_fraction > 0:
            self._flip = rng.random(self.grid_shape) < cfg.grid_flip_fraction
        injected = InjectedError(len(self.drawn), (float(box_dxy[0]), float(box_dxy[1])), box_dyaw,
                                 (float(marker_dxy[0]), float(marker_dxy[1])), int(self._flip.sum()))
        self.drawn.append(injected)
        return injected

    def box(self, detection: BoxDetection) -> BoxDetection:
        """The detection moved by the iteration's box offset (rotated about the box's centre)."""
        error = self.current
        if error is None or (error.box_dxy_m == (0.0, 0.0) and error.box_dyaw_rad == 0.0):
            return detection
        center = np.array([*detection.center_xy, 0.0])
        shift = np.array([*error.box_dxy_m, 0.0])
        rotation = _rotation_z(error.box_dyaw_rad)
        moved = detection.box_in_robot.copy()
        moved[:3, :3] = rotation @ moved[:3, :3]
        moved[:3, 3] = rotation @ (moved[:3, 3] - center) + center + shift
        corners = (rotation[:2, :2] @ (np.asarray(detection.corners_xy) - center[:2]).T).T + center[:2] + shift[:2]
        yaw = (detection.yaw_rad + error.box_dyaw_rad + math.pi) % (2 * math.pi) - math.pi
        return replace(detection, box_in_robot=moved, center_xy=(float(center[0] + shift[0]),
                                                                 float(center[1] + shift[1])),
                       yaw_rad=float(yaw), corners_xy=corners)

    def marker(self, detection: MarkerDetection) -> MarkerDetection:
        """The detection with the pick pose (and the marker pose) moved by the iteration's offset."""
        error = self.current
        if error is None or error.marker_dxy_m == (0.0, 0.0):
            return detection
        shift = np.array([*error.marker_dxy_m, 0.0])
        pick, marker = detection.pick_in_robot.copy(), detection.marker_in_robot.copy()
        pick[:3, 3] += shift
        marker[:3, 3] += shift
        return replace(detection, pick_in_robot=pick, marker_in_robot=marker)

    def grid(self, probabilities: NDArray[np.float64]) -> NDArray[np.float64]:
        """The belief the strategy sees: the iteration's flipped cells read 1 - p."""
        if not self._flip.any():
            return probabilities
        return np.where(self._flip, 1.0 - probabilities, probabilities)


__all__ = ["InjectedError", "PerceptionErrors", "STREAM"]

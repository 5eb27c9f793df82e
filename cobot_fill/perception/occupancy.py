"""Occupancy grid of the box floor (paper eqs. 1-3, its eq. 3 with the sign fixed; ``docs/perception.md``),
in log-odds, from depth frames.

Cells cover the inner floor in B at ``resolution_m`` (default 1 cm): ``probabilities[r, c]`` with rows
along B's y and columns along B's x. Each frame's valid depth pixels are deprojected into B; pixels
inside the inner floor rectangle (a few millimetres off the walls) vote per cell: floor (below
``min_height_m``), content (between it and ``transient_height_m``) or too high (a human arm, a hand).
A cell with enough votes is *occupied* when at least half of its floor-or-content votes are content,
else *observed free*; cells nobody sees (occluded) are not updated.

Update (eq. 2, prior 0.5): l <- l + log(p_hit / (1 - p_hit)) for an occupied observation and
l <- l + log(p_miss / (1 - p_miss)) for a free one, clamped to [-l_max, l_max] so the map can follow a
human removing an item. Belief (the paper's eq. 3 with its sign fixed): p = 1 - 1 / (1 + exp(l)).

A request fuses several frames. Cells that rise above ``transient_height_m`` in any frame, or whose
content fraction changes strongly between the frames, are *transient*: they are excluded from the update
and make the scene "not static" (the robot pauses).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cobot_fill.perception.camera import RGBDFrame, box_image_region
from cobot_fill.strategy.box import BoxGeometry


@dataclass(frozen=True)
class GridUpdate:
    """What one fused request saw: whether the scene was static, the transient cells, and how many cells
    were observed (occupied or free) in at least one frame."""

    static: bool
    transient: NDArray[np.bool_]
    observed: NDArray[np.bool_]
    frames: int


def log_odds(p: float) -> float:
    return math.log(p / (1.0 - p))


def belief(log_odds_grid: NDArray[np.float64]) -> NDArray[np.float64]:
    """Eq. 3, corrected: p = 1 - 1 / (1 + exp(l))."""
    return 1.0 - 1.0 / (1.0 + np.exp(log_odds_grid))


class OccupancyGrid:
    """Log-odds occupancy grid over the inner floor of a box of known size."""

    def __init__(self, *, box: BoxGeometry, item_height_m: float, resolution_m: float = 0.01, p_hit: float = 0.75,
                 p_miss: float = 0.25, log_odds_max: float = 3.0, min_height_m: float = 0.012,
                 top_band_m: float = 0.008, transient_margin_m: float = 0.03, wall_margin_m: float = 0.003,
                 min_votes: int = 4, change_threshold: float = 0.6,
                 max_item_height_m: float | None = None) -> None:
        """A grid over the inner floor of ``box`` on its whole cells of ``resolution_m``
        (:meth:`~cobot_fill.strategy.box.BoxGeometry.grid_shape`). ``item_height_m``: the lowest item's
        height (its top makes a cell content); ``max_item_height_m`` (default: the same) the tallest's
        (above it, plus ``transient_margin_m``, is transient)."""
        if not (0.5 < p_hit < 1.0 and 0.0 < p_miss < 0.5):
            raise ValueError("need 0.5 < p_hit < 1 and 0 < p_miss < 0.5")
        self.box = box
        self.resolution = resolution_m
        self.rows, self.cols = box.grid_shape(resolution_m)
        self.l_hit = log_odds(p_hit)
        self.l_miss = log_odds(p_miss)
        self.l_max = log_odds_max
        self.min_height = min_height_m
        self.content_height = max(min_height_m, item_height_m - top_band_m)
        self.transient_height = (item_height_m if max_item_height_m is None else max_item_height_m) + transient_margin_m
        self.wall_margin = wall_margin_m
        self.min_votes = min_votes
        self.change_threshold = change_threshold
        self.log_odds = np.zeros((self.rows, self.cols))

    @property
    def shape(self) -> tuple[int, int]:
        return (self.rows, self.cols)

    @property
    def probabilities(self) -> NDArray[np.float64]:
        """Occupancy probability of each cell (eq. 3)."""
        return belief(self.log_odds)

    def reset(self) -> None:
        self.log_odds[:] = 0.0

    def votes(self, frame: RGBDFrame, box_in_robot: NDArray[np.float64]) -> tuple[NDArray[np.int64], ...]:
        """Per-cell counts (floor, content, side, high, clear) of one frame's pixels, each (rows, cols).

        *clear* counts, at the point where a pixel's ray crosses the plane of the items' tops, the rays
        that go on below that plane before they hit a surface: no item top is where they cross. It sees
        past the items' sides into the floor they hide from the camera.
        """
        camera = frame.camera
        # Only the pixels of the box's image region: project the inner floor's corners (at the floor and
        # above it) and take their bounding rectangle.
        region = box_image_region(camera, box_in_robot, self.box, self.transient_height)
        if region is None:
            return tuple(np.zeros(self.shape, dtype=np.int64) for _ in range(5))
        depth = frame.depth[region]
        valid = depth > 0
        # C -> B in one affine map: p_B = R_B^T R_C p_C + R_B^T (t_C - t_B).
        box_from_camera = BoxGeometry.frame_in_box(camera.camera_in_robot, box_in_robot)
        directions = camera.rays[region][valid] @ box_from_camera[:3, :3].T
        measured = depth[valid]
        origin = box_from_camera[:3, 3]
        local = directions * measured[:, None] + origin
        with np.errstate(divide="ignore", invalid="ignore"):
            t_plane = (self.content_height - origin[2]) / directions[:, 2]
        crossing = directions * t_plane[:, None] + origin
        passes_plane = (t_plane > 0) & (measured > t_plane + 0.004)
        x, y, z = local[:, 0], local[:, 1], local[:, 2]
        m = self.wall_margin
        inside = self.box.contains(local, -m, edges="open")  # a few millimetres off the walls
        x, y, z = x[inside], y[inside], z[inside]
        col = np.minimum((x / self.resolution).astype(np.int64), self.cols - 1)
        row = np.minimum((y / self.resolution).astype(np.int64), self.rows - 1)
        flat = row * self.cols + col
        size = self.rows * self.cols
        high = z >= self.transient_height
        content = (z >= self.content_height) & ~high
        floor = z < self.min_height
        side = ~(high | content | floor)
        counts = [np.bincount(flat[mask], minlength=size).reshape(self.rows, self.cols)
                  for mask in (floor, content, side, high)]
        crossing = crossing[passes_plane]
        cx, cy = crossing[:, 0], crossing[:, 1]
        inside_c = self.box.contains(crossing, -m, edges="open")
        clear_flat = (np.minimum((cy[inside_c] / self.resolution).astype(np.int64), self.rows - 1) * self.cols
                      + np.minimum((cx[inside_c] / self.resolution).astype(np.int64), self.cols - 1))
        clear = np.bincount(clear_flat, minlength=size).reshape(self.rows, self.cols)
        return counts[0], counts[1], counts[2], counts[3], clear

    def pixels_per_cell(self, frame: RGBDFrame, box_in_robot: NDArray[np.float64], height_m: float) -> float:
        """How many pixels one cell spans at ``height_m`` above the floor (at the box's centre)."""
        center = BoxGeometry.to_robot([*self.box.center_xy, height_m], box_in_robot)
        distance = float((np.linalg.inv(frame.camera.camera_in_robot) @ np.append(center, 1.0))[2])
        return (self.resolution * frame.camera.intrinsics[0, 0] / distance) ** 2

    def update(self, frames: Sequence[RGBDFrame], box_in_robot: NDArray[np.float64]) -> GridUpdate:
        """Fuse ``frames`` (all showing the box at ``box_in_robot`` = T_B^R) into the grid."""
        if not frames:
            raise ValueError("frames must not be empty")
        fractions = []
        observed_any = np.zeros(self.shape, dtype=bool)
        transient = np.zeros(self.shape, dtype=bool)
        hits = np.zeros(self.shape)
        misses = np.zeros(self.shape)
        for frame in frames:
            floor, content, side, high, clear = self.votes(frame, box_in_robot)
            transient |= high >= self.min_votes
            top_pixels = self.pixels_per_cell(frame, box_in_robot, self.content_height)
            floor_pixels = self.pixels_per_cell(frame, box_in_robot, 0.0)
            coverage = np.minimum(content / top_pixels, 1.0)
            occupied = coverage >= 0.5
            observed = occupied | ((floor + content + side) >= max(self.min_votes, 0.5 * floor_pixels))
            # A cell the camera cannot see the floor of (behind an item's side) is still free when the
            # rays across it pass the items' top plane: no item top stands there.
            observed |= clear >= max(self.min_votes, 0.5 * top_pixels)
            fractions.append(np.where(observed, coverage, np.nan))
            hits += occupied
            misses += observed & ~occupied
            observed_any |= observed
        stack = np.array(fractions)
        spread = np.fmax.reduce(stack, axis=0) - np.fmin.reduce(stack, axis=0)  # NaN where never observed
        transient |= np.nan_to_num(spread, nan=0.0) > self.change_threshold
        update = hits * self.l_hit + misses * self.l_miss
        self.log_odds = np.where(transient, self.log_odds, np.clip(self.log_odds + update, -self.l_max, self.l_max))
        return GridUpdate(static=not transient.any(), transient=transient, observed=observed_any, frames=len(frames))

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

An arm moves, is wide, and rises out of the box to a shoulder. What rises above ``transient_height_m`` but
no higher than an item can stand (``still_height_m``: one lying or leaning on the others' tops), on no more
cells than an item covers (``still_size_m``), and has stood there unchanged (its top within
``still_change_m``, on the same cells) for ``still_s`` of frame time, is an item, *still*:
an item that slipped from the hand and leans on its neighbours and a wall would otherwise keep the scene
"not static" for good. Still cells are occupied, not transient (``docs/perception.md``, "What stands above
the items").
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from cobot_fill.perception.camera import RGBDFrame, box_image_region
from cobot_fill.strategy.box import BoxGeometry


@dataclass(frozen=True)
class GridUpdate:
    """What one fused request saw: whether the scene was static, the transient cells, the cells observed
    (occupied or free) in at least one frame, and the still ones (standing above the items, unchanged)."""

    static: bool
    transient: NDArray[np.bool_]
    observed: NDArray[np.bool_]
    frames: int
    still: NDArray[np.bool_] | None = None


class Votes(NamedTuple):
    """One frame's pixels per cell, each (rows, cols): the counts of floor, content, side (between them),
    high (above the transient height) and clear (see :meth:`OccupancyGrid.votes`) points, and the highest of
    the cell's high points above the floor (NaN: none) [m]."""

    floor: NDArray[np.int64]
    content: NDArray[np.int64]
    side: NDArray[np.int64]
    high: NDArray[np.int64]
    clear: NDArray[np.int64]
    high_top: NDArray[np.float64]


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
                 max_item_height_m: float | None = None, still_height_m: float | None = None,
                 still_size_m: tuple[float, float] = (0.0, 0.0), still_s: float = 3.0,
                 still_change_m: float = 0.01) -> None:
        """A grid over the inner floor of ``box`` on its whole cells of ``resolution_m``
        (:meth:`~cobot_fill.strategy.box.BoxGeometry.grid_shape`). ``item_height_m``: the lowest item's
        height (its top makes a cell content); ``max_item_height_m`` (default: the same) the tallest's
        (above it, plus ``transient_margin_m``, is transient). ``still_height_m``: the highest an item may
        stand above the floor [m] (None: nothing high is ever still), ``still_size_m`` the largest rectangle
        it may cover seen from above (its longest extent, its widest) [m]; ``still_s`` [s], ``still_change_m``
        [m]: how long, and how unchanged, it must have stood to be still."""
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
        for name, value in (("still_height_m", still_height_m), ("still_s", still_s),
                            ("still_change_m", still_change_m)):
            if value is not None and not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive finite number, got {value}")
        self.still_height, self.still_s, self.still_change = still_height_m, still_s, still_change_m
        # The cells such a rectangle touches at any yaw: its area, a cell's diagonal along its perimeter, and
        # a cell at each corner.
        length, width = still_size_m
        self.still_cells = math.ceil(length * width / resolution_m ** 2
                                     + 2 * math.sqrt(2) * (length + width) / resolution_m + 4)
        self._high_since = np.full(self.shape, np.nan)  # when each high blob's cells began to stand still [s]
        self._high_top = np.full(self.shape, np.nan)  # and the blob's top then [m]

    @property
    def shape(self) -> tuple[int, int]:
        return (self.rows, self.cols)

    @property
    def probabilities(self) -> NDArray[np.float64]:
        """Occupancy probability of each cell (eq. 3)."""
        return belief(self.log_odds)

    def reset(self) -> None:
        self.log_odds[:] = 0.0
        self._high_since[:] = np.nan
        self._high_top[:] = np.nan

    def votes(self, frame: RGBDFrame, box_in_robot: NDArray[np.float64]) -> Votes:
        """One frame's pixels counted per cell (:class:`Votes`).

        *clear* counts, at the point where a pixel's ray crosses the plane of the items' tops, the rays
        that go on below that plane before they hit a surface: no item top is where they cross. It sees
        past the items' sides into the floor they hide from the camera.
        """
        camera = frame.camera
        # Only the pixels of the box's image region: project the inner floor's corners (at the floor and
        # above it, as high as an item may stand) and take their bounding rectangle.
        region = box_image_region(camera, box_in_robot, self.box, max(self.transient_height, self.still_height or 0.0))
        if region is None:
            none = np.zeros(self.shape, dtype=np.int64)
            return Votes(none, none, none, none, none, np.full(self.shape, np.nan))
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
        m = self.wall_margin
        inside = self.box.contains(local, -m, edges="open")  # a few millimetres off the walls
        z = local[inside, 2]
        flat = self._cells(local[inside])
        size = self.rows * self.cols
        high = z >= self.transient_height
        content = (z >= self.content_height) & ~high
        floor = z < self.min_height
        side = ~(high | content | floor)
        counts = [np.bincount(flat[mask], minlength=size).reshape(self.rows, self.cols)
                  for mask in (floor, content, side, high)]
        crossing = crossing[passes_plane]
        clear_flat = self._cells(crossing[self.box.contains(crossing, -m, edges="open")])
        clear = np.bincount(clear_flat, minlength=size).reshape(self.rows, self.cols)
        top = np.full(size, -np.inf)
        np.maximum.at(top, flat[high], z[high])
        top = np.where(np.isfinite(top), top, np.nan).reshape(self.rows, self.cols)
        return Votes(*counts, clear, top)

    def _cells(self, points: NDArray[np.float64]) -> NDArray[np.int64]:
        """The flat index ``row * cols + col`` of the cell each point (in B, over the inner floor) lies over
        (past the last whole cell: that cell)."""
        col = np.minimum((points[:, 0] / self.resolution).astype(np.int64), self.cols - 1)
        row = np.minimum((points[:, 1] / self.resolution).astype(np.int64), self.rows - 1)
        return row * self.cols + col

    def pixels_per_cell(self, frame: RGBDFrame, box_in_robot: NDArray[np.float64], height_m: float) -> float:
        """How many pixels one cell spans at ``height_m`` above the floor (at the box's centre)."""
        center = BoxGeometry.to_robot([*self.box.center_xy, height_m], box_in_robot)
        distance = float((np.linalg.inv(frame.camera.camera_in_robot) @ np.append(center, 1.0))[2])
        return (self.resolution * frame.camera.intrinsics[0, 0] / distance) ** 2

    def update(self, frames: Sequence[RGBDFrame], box_in_robot: NDArray[np.float64]) -> GridUpdate:
        """Fuse ``frames`` (all showing the box at ``box_in_robot`` = T_B^R) into the grid."""
        if not frames:
            raise ValueError("frames must not be empty")
        votes = [self.votes(frame, box_in_robot) for frame in frames]
        high = np.array([v.high >= self.min_votes for v in votes])
        still = self._still(frames, high, np.array([v.high_top for v in votes]))
        fractions = []
        observed_any = np.zeros(self.shape, dtype=bool)
        transient = high.any(axis=0) & ~still
        hits = np.zeros(self.shape)
        misses = np.zeros(self.shape)
        for frame, (floor, content, side, _, clear, _) in zip(frames, votes, strict=True):
            top_pixels = self.pixels_per_cell(frame, box_in_robot, self.content_height)
            floor_pixels = self.pixels_per_cell(frame, box_in_robot, 0.0)
            coverage = np.where(still, 1.0, np.minimum(content / top_pixels, 1.0))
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
        return GridUpdate(static=not transient.any(), transient=transient, observed=observed_any, frames=len(frames),
                          still=still)

    def _still(self, frames: Sequence[RGBDFrame], high: NDArray[np.bool_], tops: NDArray[np.float64]
               ) -> NDArray[np.bool_]:
        """The still cells of this request (see the module's note), from each frame's high cells and their
        tops (frames x rows x cols); it keeps when each high blob began to stand as it stands now."""
        since = np.full(self.shape, np.nan)
        top_now = np.full(self.shape, np.nan)
        if self.still_height is not None and high.any():
            labels, count = ndimage.label(high.any(axis=0), structure=np.ones((3, 3), dtype=bool))
            for k in range(1, count + 1):
                cells = labels == k
                with np.errstate(invalid="ignore"):
                    per_frame = np.array([np.nanmax(np.where(cells, t, np.nan)) if (h & cells).any() else np.nan
                                          for t, h in zip(tops, high, strict=True)])
                if not np.isfinite(per_frame).all() or per_frame.max() > self.still_height:
                    continue  # gone in a frame (moving), or higher than an item stands (an arm)
                if cells.sum() > self.still_cells:
                    continue  # wider than an item (a hand, an arm)
                if per_frame.max() - per_frame.min() > self.still_change:
                    continue
                top = float(per_frame.max())
                before = self._high_since[cells]
                same = np.isfinite(before) & (np.abs(self._high_top[cells] - top) <= self.still_change)
                since[cells] = np.min(before[same]) if 2 * same.sum() >= cells.sum() else frames[0].time_s
                top_now[cells] = top
        self._high_since, self._high_top = since, top_now
        return np.isfinite(since) & (frames[-1].time_s - since >= self.still_s)

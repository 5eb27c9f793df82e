"""A height map of the box: the highest surface over each small square of the inner floor, from depth.

Each valid depth pixel of the box's image region is deprojected into the box frame B (origin at the
inner floor's corner, z up); the map's cell at (row, col) covers ``y in [row, row + 1) * resolution`` and
``x in [col, col + 1) * resolution`` and holds the largest z of the points that fall in it: from a
camera above, a cell's highest point is the surface there, and the lower points in it are an item's side
seen edge-on. Cells no pixel falls into (the floor hidden behind an item, a missing pixel) are NaN.

The default 2 mm is finer than the pixels (the default camera's are about 2.2 mm apart at the items'
tops, 1 m below it), so a third of the cells get none: each such hole seen on both sides takes the
median of its neighbours (``fill_holes``), and an item's top face is a solid patch of the map.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from cobot_fill.perception.camera import RGBDFrame, box_image_region
from cobot_fill.strategy.box import BoxGeometry


@dataclass(frozen=True)
class Heightmap:
    """Heights [m] above the inner floor in B, (rows, cols) = along B's y, along B's x; NaN where unseen."""

    heights: NDArray[np.float64]
    resolution_m: float

    @property
    def shape(self) -> tuple[int, int]:
        return self.heights.shape

    def cell_centers(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(x, y) [m] of every cell's centre in B, each (rows, cols)."""
        rows, cols = self.shape
        x = (np.arange(cols) + 0.5) * self.resolution_m
        y = (np.arange(rows) + 0.5) * self.resolution_m
        return np.meshgrid(x, y)


def box_points(frame: RGBDFrame, box_in_robot: NDArray[np.float64], box: BoxGeometry, *,
               max_height_m: float) -> NDArray[np.float64]:
    """The frame's valid depth pixels of the image region of ``box`` at ``box_in_robot`` (T_B^R; up to
    ``max_height_m`` above its floor) deprojected into B, (n, 3) [m]."""
    camera = frame.camera
    region = box_image_region(camera, box_in_robot, box, max_height_m)
    if region is None:
        return np.zeros((0, 3))
    depth = frame.depth[region]
    valid = depth > 0
    return BoxGeometry.from_frame(camera.rays[region][valid] * depth[valid][:, None], camera.camera_in_robot,
                                  box_in_robot)


def cell_indices(points: NDArray[np.float64], shape: tuple[int, int], resolution_m: float, box: BoxGeometry, *,
                 margin_m: float = 0.0) -> tuple[NDArray[np.bool_], NDArray[np.int64]]:
    """(which of the ``points`` (in B) lie at least ``margin_m`` inside the inner floor's rectangle of
    ``box`` (its far edges excluded), the flat index ``row * cols + col`` of the cell of ``shape`` each of
    those falls in; cells past the last whole one fold into it)."""
    rows, cols = shape
    x, y = points[:, 0], points[:, 1]
    inside = box.contains(points, -margin_m, edges="half_open")
    col = np.minimum((x[inside] / resolution_m).astype(np.int64), cols - 1)
    row = np.minimum((y[inside] / resolution_m).astype(np.int64), rows - 1)
    return inside, row * cols + col


def cell_maxima(points: NDArray[np.float64], shape: tuple[int, int], resolution_m: float, box: BoxGeometry, *,
                margin_m: float = 0.0, skip_highest: bool = False) -> NDArray[np.float64]:
    """The largest z of the ``points`` (in B) over each cell of ``shape`` (rows along y), the points at
    least ``margin_m`` inside the inner floor's rectangle of ``box`` (:func:`cell_indices`; cells past the
    last whole one fold into it); NaN where none fell. ``skip_highest``: the second largest in a cell of
    three points or more (one noisy pixel does not lift a cell)."""
    rows, cols = shape
    inside, flat = cell_indices(points, shape, resolution_m, box, margin_m=margin_m)
    z = points[inside, 2]
    heights = np.full(rows * cols, np.nan)
    if not skip_highest:
        heights[:] = -np.inf
        np.maximum.at(heights, flat, z)
        heights = np.where(np.isfinite(heights), heights, np.nan)
        return heights.reshape(rows, cols)
    order = np.lexsort((z, flat))  # by cell, then by height
    counts = np.bincount(flat, minlength=rows * cols)
    last = np.cumsum(counts) - 1  # the index (in order) of each cell's highest point
    seen = counts > 0
    pick = np.where(counts >= 3, last - 1, last)
    heights[seen] = z[order[pick[seen]]]
    return heights.reshape(rows, cols)


def box_heightmap(frame: RGBDFrame, box_in_robot: NDArray[np.float64], box: BoxGeometry, *, max_height_m: float,
                  resolution_m: float = 0.002, fill_holes: bool = True) -> Heightmap:
    """The height map of the inner floor of ``box`` at ``box_in_robot`` (T_B^R) seen in ``frame``, up to
    ``max_height_m`` above the floor (the image region searched spans the box up to that height), on the
    cells that cover the floor, a partial one along the far walls included
    (:meth:`~cobot_fill.strategy.box.BoxGeometry.cover_shape`)."""
    shape = box.cover_shape(resolution_m)
    points = box_points(frame, box_in_robot, box, max_height_m=max_height_m)
    heights = cell_maxima(points[points[:, 2] <= max_height_m], shape, resolution_m, box)
    if fill_holes:
        heights = filled(heights)
    return Heightmap(heights, resolution_m)


@dataclass(frozen=True)
class HeightUpdate:
    """What one fused request of the height map saw: whether it was static, and its transient cells."""

    static: bool
    transient: NDArray[np.bool_]


class FusedHeightmap:
    """The box's surface height per cell of the occupancy grid, fused over frames, with a confidence
    (``docs/perception.md``, "Height map").

    Each frame gives a cell the largest height of its points (the surface there, seen from above; NaN
    when no point falls in it: the floor hidden behind an item's side). A request's frames are fused one
    by one: a cell whose estimate the frame agrees with (within ``tolerance_m``) takes the confidence-
    weighted mean and gains confidence (at most ``confidence_max``); one it disagrees with loses a unit,
    and at zero the frame's height replaces the estimate at confidence 1 (the map follows an item added
    or taken away, as the log-odds grid does). As in the occupancy grid, a cell is *transient* — left out of
    the request and the scene not static — when ``min_votes`` of a frame's points stand above
    ``max_height_m`` (an arm over the box) or its frames' heights spread by more than ``change_m``.
    """

    def __init__(self, *, box: BoxGeometry, max_height_m: float, resolution_m: float = 0.01,
                 tolerance_m: float = 0.005, confidence_max: int = 3, change_m: float = 0.02,
                 wall_margin_m: float = 0.003, min_votes: int = 4) -> None:
        """A map of ``box``'s inner floor on its whole cells of ``resolution_m`` (the occupancy grid's)."""
        for name, value in (("max_height_m", max_height_m), ("resolution_m", resolution_m),
                            ("tolerance_m", tolerance_m), ("change_m", change_m)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive finite number, got {value}")
        if confidence_max < 1:
            raise ValueError(f"confidence_max must be >= 1, got {confidence_max}")
        self.box, self.max_height = box, max_height_m
        self.resolution = resolution_m
        self.shape = box.grid_shape(resolution_m)
        self.tolerance, self.confidence_max, self.change = tolerance_m, confidence_max, change_m
        self.wall_margin, self.min_votes = wall_margin_m, min_votes
        self.heights = np.full(self.shape, np.nan)
        """The fused surface height of each cell above the inner floor [m] (NaN: never seen)."""
        self.confidence = np.zeros(self.shape, dtype=np.int64)
        """How many frames in a row, net, agreed with it (0: never seen)."""

    def reset(self) -> None:
        self.heights[:] = np.nan
        self.confidence[:] = 0

    def frame_heights(self, frame: RGBDFrame, box_in_robot: NDArray[np.float64],
                      still: NDArray[np.bool_] | None = None) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """(each cell's height in this frame, NaN where no point fell; the cells ``min_votes`` of whose points
        stand above ``max_height_m``, bar the ``still`` ones: an item standing there, its points kept)."""
        # The image region of the box up to max_height_m, as the occupancy grid's: the arm waiting out of
        # the camera's view of the box may still stand higher in the image.
        points = box_points(frame, box_in_robot, self.box, max_height_m=self.max_height)
        high = points[:, 2] > self.max_height
        if still is not None and still.any():
            inside, flat = cell_indices(points[high], self.shape, self.resolution, self.box, margin_m=self.wall_margin)
            keep = np.flatnonzero(high)[inside][still.reshape(-1)[flat]]
            high[keep] = False
        heights = cell_maxima(points[~high], self.shape, self.resolution, self.box, margin_m=self.wall_margin,
                              skip_highest=True)
        _, flat = cell_indices(points[high], self.shape, self.resolution, self.box, margin_m=self.wall_margin)
        votes = np.bincount(flat, minlength=self.shape[0] * self.shape[1]).reshape(self.shape)
        return heights, votes >= self.min_votes

    def update(self, frames, box_in_robot: NDArray[np.float64],
               transient: NDArray[np.bool_] | None = None, *, still: NDArray[np.bool_] | None = None) -> HeightUpdate:
        """Fuse ``frames`` (all showing the box at ``box_in_robot`` = T_B^R) into the map; ``transient``:
        cells already known to be transient, ``still``: cells an item stands still in above ``max_height_m``
        (the occupancy grid's, on the same cells)."""
        if not frames:
            raise ValueError("frames must not be empty")
        measured = []
        transient = np.zeros(self.shape, dtype=bool) if transient is None else transient.copy()
        for frame in frames:
            heights, high = self.frame_heights(frame, box_in_robot, still)
            measured.append(heights)
            transient |= high
        stack = np.array(measured)
        with np.errstate(invalid="ignore"):
            spread = np.fmax.reduce(stack, axis=0) - np.fmin.reduce(stack, axis=0)
        # A cell changing between the frames, as seen over its 3 x 3 neighbourhood (a cell on an item's
        # side, its highest point now on the top's edge, now lower on the side, is not a change).
        changing = ndimage.minimum_filter(np.nan_to_num(spread, nan=0.0), size=3, mode="nearest") > self.change
        transient |= changing
        for heights in measured:
            seen = np.isfinite(heights) & ~transient
            known = self.confidence > 0
            with np.errstate(invalid="ignore"):
                agree = seen & known & (np.abs(heights - self.heights) <= self.tolerance)
            weight = self.confidence[agree]
            self.heights[agree] = (self.heights[agree] * weight + heights[agree]) / (weight + 1)
            self.confidence[agree] = np.minimum(weight + 1, self.confidence_max)
            disagree = seen & known & ~agree
            self.confidence[disagree] -= 1
            replace = seen & (self.confidence <= 0)
            self.heights[replace] = heights[replace]
            self.confidence[replace] = 1
        return HeightUpdate(static=not transient.any(), transient=transient)


def contact_heights(heightmap: Heightmap, *, wall_margin_m: float = 0.003) -> NDArray[np.float64]:
    """The heights a slid item meets [m]: the map's one-cell holes closed (a 3 x 3 grey closing: it fills
    the cells no pixel fell in and moves no straight edge), unseen cells 0 (floor: an item there would
    show its top), and the cells within ``wall_margin_m`` of a wall 0 (the camera sees the inner faces of
    the walls it looks at, edge-on, in them). Give it a map without its holes filled
    (``fill_holes=False``): a hole at an item's edge filled with its neighbours' median can take the top's
    height, and the item grows by a cell."""
    heights = np.nan_to_num(heightmap.heights, nan=0.0).astype(np.float32)
    heights = cv2.morphologyEx(heights, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8)).astype(np.float64)
    band = int(math.ceil(wall_margin_m / heightmap.resolution_m - 1e-9))
    if band:
        heights[:band, :] = heights[-band:, :] = 0.0
        heights[:, :band] = heights[:, -band:] = 0.0
    return heights


def filled(heights: NDArray[np.float64]) -> NDArray[np.float64]:
    """``heights`` with each sampling hole filled: a NaN cell seen on both sides of it (the two neighbours
    across it in a row, a column or a diagonal) takes the median of its seen neighbours. The floor hidden
    behind an item's side (a band two or more cells wide) stays NaN."""
    padded = np.pad(heights, 1, constant_values=np.nan)
    rows, cols = heights.shape

    def shifted(dr: int, dc: int) -> NDArray[np.float64]:
        return padded[1 + dr:1 + dr + rows, 1 + dc:1 + dc + cols]

    seen = {(dr, dc): np.isfinite(shifted(dr, dc)) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc}
    across = np.zeros(heights.shape, dtype=bool)
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        across |= seen[(dr, dc)] & seen[(-dr, -dc)]
    holes = np.isnan(heights) & across
    neighbours = np.stack([shifted(dr, dc) for dr, dc in seen])
    out = heights.copy()
    out[holes] = np.nanmedian(neighbours[:, holes], axis=0)
    return out


__all__ = ["FusedHeightmap", "HeightUpdate", "Heightmap", "box_heightmap", "box_points", "cell_indices",
           "cell_maxima", "contact_heights", "filled"]

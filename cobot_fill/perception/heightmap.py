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

from cobot_fill.perception.camera import RGBDFrame, box_image_region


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


def box_heightmap(frame: RGBDFrame, box_in_robot: NDArray[np.float64], *, inner_length_m: float,
                  inner_width_m: float, max_height_m: float, resolution_m: float = 0.002,
                  fill_holes: bool = True) -> Heightmap:
    """The height map of the inner floor of the box at ``box_in_robot`` (T_B^R) seen in ``frame``, up to
    ``max_height_m`` above the floor (the image region searched spans the box up to that height)."""
    if not (resolution_m > 0 and math.isfinite(resolution_m)):
        raise ValueError(f"resolution_m must be a positive finite number, got {resolution_m}")
    cols = int(math.ceil(inner_length_m / resolution_m - 1e-9))
    rows = int(math.ceil(inner_width_m / resolution_m - 1e-9))
    heights = np.full(rows * cols, -np.inf)
    camera = frame.camera
    region = box_image_region(camera, box_in_robot, inner_length_m, inner_width_m, max_height_m)
    if region is not None:
        depth = frame.depth[region]
        valid = depth > 0
        box_from_camera = np.linalg.inv(box_in_robot) @ camera.camera_in_robot
        points = (camera.rays[region][valid] * depth[valid][:, None]) @ box_from_camera[:3, :3].T
        points += box_from_camera[:3, 3]
        x, y, z = points[:, 0], points[:, 1], points[:, 2]
        inside = (x >= 0) & (x < inner_length_m) & (y >= 0) & (y < inner_width_m) & (z <= max_height_m)
        col = np.minimum((x[inside] / resolution_m).astype(np.int64), cols - 1)
        row = np.minimum((y[inside] / resolution_m).astype(np.int64), rows - 1)
        np.maximum.at(heights, row * cols + col, z[inside])
    heights = heights.reshape(rows, cols)
    heights = np.where(np.isfinite(heights), heights, np.nan)
    if fill_holes:
        heights = filled(heights)
    return Heightmap(heights, resolution_m)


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


__all__ = ["Heightmap", "box_heightmap", "contact_heights", "filled"]

"""Item footprints on the grid: the subgrid size D and the cells an item covers.

Circular items use their diameter as d, square items their side; a non-convex item uses the side of
the smallest square that contains it (paper 3.2). D = ceil(d / resolution), computed with a relative
tolerance of 1e-9 so that, e.g., 0.07 m at 0.01 m is 7 cells, not 8 (0.07 / 0.01 = 7.000000000000001).
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import NDArray

Shape = Literal["circle", "square"]
_CEIL_TOLERANCE = 1e-9
_TOUCH_TOLERANCE_M = 1e-6


def check_positive(value: float, name: str) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be a positive finite number, got {value}")
    return value


def subgrid_size(item_size: float, resolution: float) -> int:
    """D: the smallest number of cells that spans ``item_size`` [m] at ``resolution`` [m/cell]."""
    item_size = check_positive(item_size, "item_size")
    resolution = check_positive(resolution, "resolution")
    return max(1, math.ceil(item_size / resolution * (1.0 - _CEIL_TOLERANCE)))


def item_cells(inner_length_m: float, inner_width_m: float, item_size: float, resolution: float) -> tuple[int, int]:
    """(rows, cols) of D x D item subgrids that fit a box floor of ``inner_length_m`` (along x: columns)
    by ``inner_width_m`` (along y: rows) in a grid of ``resolution`` (the box's capacity is their product)."""
    size = subgrid_size(item_size, resolution)
    return (int(math.floor(inner_width_m / resolution + 1e-9) // size),
            int(math.floor(inner_length_m / resolution + 1e-9) // size))


def footprint_cells(shape_rc: tuple[int, int], resolution: float, center_xy: tuple[float, float],
                    item_size: float, *, shape: Shape = "circle") -> NDArray[np.bool_]:
    """Mask of the cells whose square intersects the item's footprint (a disc of diameter ``item_size``
    or an axis-aligned square of that side) centred at ``center_xy`` [m] in the grid frame. Touching is
    not intersecting: a footprint tangent to a cell (within 1 um) does not cover it."""
    rows, cols = shape_rc
    resolution = check_positive(resolution, "resolution")
    half = 0.5 * check_positive(item_size, "item_size") - _TOUCH_TOLERANCE_M
    x0 = np.arange(cols) * resolution  # cell left edges
    y0 = np.arange(rows) * resolution
    cx, cy = center_xy
    # Distance from the centre to the nearest point of each cell, per axis.
    dx = np.maximum(0.0, np.maximum(x0 - cx, cx - (x0 + resolution)))
    dy = np.maximum(0.0, np.maximum(y0 - cy, cy - (y0 + resolution)))
    if shape == "circle":
        return dy[:, None] ** 2 + dx[None, :] ** 2 < half * half
    if shape == "square":
        return (dy[:, None] < half) & (dx[None, :] < half)
    raise ValueError(f"shape must be 'circle' or 'square', got {shape!r}")

"""Item footprints on the grid: the subgrid size and the cells an item covers.

An item's footprint is a circle (a cylinder standing up: its diameter d) or an axis-aligned rectangle (a
carton standing on its largest face: length x width). A subgrid of Dy x Dx cells holds it, Dy rows along
the box's y and Dx columns along its x, with D = ceil(extent / resolution) per axis, computed with a
relative tolerance of 1e-9 so that, e.g., 0.07 m at 0.01 m is 7 cells, not 8 (0.07 / 0.01 =
7.000000000000001). A circle and a square take D x D cells (paper 3.2); a non-convex item uses the side
of the smallest square that contains it.

A rectangle that is not a square has two orientations in the box frame B: yaw 0 (its length along B's x)
and yaw pi/2 (its length along B's y). They are tried in that order (:attr:`Footprint.orientations`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from cobot_fill.strategy.box import BoxGeometry

Shape = Literal["circle", "square", "rectangle"]
Outline = Literal["circle", "rectangle"]
_CEIL_TOLERANCE = 1e-9
_TOUCH_TOLERANCE_M = 1e-6
QUARTER_TURN = math.pi / 2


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


def extent_xy(item_size: float | tuple[float, float]) -> tuple[float, float]:
    """(extent along B's x, along B's y) [m] of a footprint given as one size (a circle's diameter, a
    square's side) or as an (x, y) pair (an axis-aligned rectangle)."""
    if isinstance(item_size, (tuple, list, np.ndarray)):
        if len(item_size) != 2:
            raise ValueError(f"item_size must be one size or an (x, y) pair, got {item_size!r}")
        return (check_positive(item_size[0], "item_size[0]"), check_positive(item_size[1], "item_size[1]"))
    size = check_positive(item_size, "item_size")
    return (size, size)


def subgrid_shape(item_size: float | tuple[float, float], resolution: float) -> tuple[int, int]:
    """(Dy, Dx): the rows and columns of the subgrid that holds a footprint (see :func:`extent_xy`)."""
    x, y = extent_xy(item_size)
    return (subgrid_size(y, resolution), subgrid_size(x, resolution))


@dataclass(frozen=True)
class Footprint:
    """What an item covers of the floor, in its own frame: ``length_m`` along its x, ``width_m`` along its
    y, and its ``outline``: a circle (length = width = the diameter) or a rectangle (e.g. a carton and
    the fingers that hold it across its width: its width may then exceed its length)."""

    length_m: float
    width_m: float
    outline: Outline = "circle"

    def __post_init__(self) -> None:
        check_positive(self.length_m, "length_m")
        check_positive(self.width_m, "width_m")
        if self.outline not in ("circle", "rectangle"):
            raise ValueError(f"outline must be 'circle' or 'rectangle', got {self.outline!r}")
        if self.outline == "circle" and self.width_m != self.length_m:
            raise ValueError("a circle's length_m and width_m are both its diameter")

    @classmethod
    def circle(cls, diameter_m: float) -> Footprint:
        return cls(diameter_m, diameter_m, "circle")

    @classmethod
    def rectangle(cls, length_m: float, width_m: float) -> Footprint:
        return cls(length_m, width_m, "rectangle")

    @property
    def orientations(self) -> tuple[float, ...]:
        """The yaws in B [rad] to try, in order: a circle or a square has one; a rectangle its x (its
        length) along B's x (0), then along B's y (pi/2)."""
        return (0.0,) if self.length_m == self.width_m else (0.0, QUARTER_TURN)

    def extent_in_box(self, yaw: float = 0.0) -> tuple[float, float]:
        """(extent along B's x, along B's y) [m] at ``yaw`` (0 or pi/2)."""
        if math.isclose(yaw % math.pi, 0.0, abs_tol=1e-9) or math.isclose(yaw % math.pi, math.pi, abs_tol=1e-9):
            return (self.length_m, self.width_m)
        if math.isclose(yaw % math.pi, QUARTER_TURN, abs_tol=1e-9):
            return (self.width_m, self.length_m)
        raise ValueError(f"yaw must be a multiple of pi/2 (the footprint stays on the grid's axes), got {yaw}")

    def item_size(self, yaw: float = 0.0) -> float | tuple[float, float]:
        """The size argument of :func:`~cobot_fill.strategy.plan_placement` and :func:`footprint_cells`:
        the diameter of a circle, the (x, y) extent of a rectangle."""
        return self.length_m if self.outline == "circle" else self.extent_in_box(yaw)

    @property
    def area_m2(self) -> float:
        if self.outline == "circle":
            return math.pi * self.length_m ** 2 / 4
        return self.length_m * self.width_m


def item_cells(inner_length_m: float, inner_width_m: float, item_size: float | tuple[float, float],
               resolution: float) -> tuple[int, int]:
    """(rows, cols) of item subgrids (D x D, or Dy x Dx for an (x, y) size) that fit a box floor of
    ``inner_length_m`` (along x: columns) by ``inner_width_m`` (along y: rows) in a grid of ``resolution``,
    on its whole cells (:meth:`~cobot_fill.strategy.box.BoxGeometry.grid_shape`; the box's capacity is their
    product)."""
    size_r, size_c = subgrid_shape(item_size, resolution)
    rows, cols = BoxGeometry(inner_length_m, inner_width_m).grid_shape(resolution)
    return (rows // size_r, cols // size_c)


def footprint_cells(shape_rc: tuple[int, int], resolution: float, center_xy: tuple[float, float],
                    item_size: float | tuple[float, float], *, shape: Shape = "circle") -> NDArray[np.bool_]:
    """Mask of the cells whose square intersects the item's footprint centred at ``center_xy`` [m] in the
    grid frame: a disc of diameter ``item_size``, an axis-aligned square of that side, or an axis-aligned
    rectangle of (x, y) extent ``item_size``. Touching is not intersecting: a footprint tangent to a cell
    (within 1 um) does not cover it."""
    rows, cols = shape_rc
    resolution = check_positive(resolution, "resolution")
    if shape == "circle" and isinstance(item_size, (tuple, list, np.ndarray)):
        raise ValueError("a circle's item_size is its diameter, not an (x, y) pair")
    extent_x, extent_y = extent_xy(item_size)
    half_x, half_y = 0.5 * extent_x - _TOUCH_TOLERANCE_M, 0.5 * extent_y - _TOUCH_TOLERANCE_M
    x0 = np.arange(cols) * resolution  # cell left edges
    y0 = np.arange(rows) * resolution
    cx, cy = center_xy
    # Distance from the centre to the nearest point of each cell, per axis.
    dx = np.maximum(0.0, np.maximum(x0 - cx, cx - (x0 + resolution)))
    dy = np.maximum(0.0, np.maximum(y0 - cy, cy - (y0 + resolution)))
    if shape == "circle":
        return dy[:, None] ** 2 + dx[None, :] ** 2 < half_x * half_x
    if shape in ("square", "rectangle"):
        return (dy[:, None] < half_y) & (dx[None, :] < half_x)
    raise ValueError(f"shape must be 'circle', 'square' or 'rectangle', got {shape!r}")

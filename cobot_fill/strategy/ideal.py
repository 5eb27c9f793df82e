"""Idealized execution of a placement, for experiments and tests (no physics).

The item is put down at the start and slid along u until its footprint would touch a blocked cell or
leave the grid, stopping per axis as the paper's contact-detection motion does (iteration 6): when the
combined motion is blocked, the motion continues along the axis that is still free.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from cobot_fill.strategy.footprint import Shape, extent_xy, footprint_cells


def footprint_is_free(grid: NDArray[np.float64], resolution: float, center_xy: tuple[float, float],
                      item_size: float | tuple[float, float], *, free_below: float = 0.2,
                      shape: Shape = "circle") -> bool:
    """Whether the item at ``center_xy`` lies inside the grid and covers no blocked cell; ``item_size``: a
    diameter or side, or the (x, y) extent of a rectangle (``shape="rectangle"``)."""
    rows, cols = grid.shape
    half_x, half_y = (v / 2 for v in extent_xy(item_size))
    x, y = center_xy
    eps = 1e-12
    if (x < half_x - eps or y < half_y - eps or x > cols * resolution - half_x + eps
            or y > rows * resolution - half_y + eps):
        return False
    mask = footprint_cells(grid.shape, resolution, center_xy, item_size, shape=shape)
    return bool(np.all(grid[mask] < free_below))


def slide_until_contact(grid: NDArray[np.float64], resolution: float, start_xy: tuple[float, float],
                        direction: tuple[float, float] | None, item_size: float | tuple[float, float], *,
                        free_below: float = 0.2,
                        shape: Shape = "circle", step_m: float | None = None,
                        max_travel_m: float = 10.0,
                        is_free: Callable[[float, float], bool] | None = None) -> tuple[float, float]:
    """Final centre [m] of an item slid from ``start_xy`` along ``direction`` with per-axis stops.
    ``is_free(x, y)``: whether the item may stand with its centre there (default: its footprint on the
    grid, :func:`footprint_is_free`)."""
    if direction is None:
        return start_xy
    step = step_m if step_m is not None else resolution / 10
    x, y = start_xy
    ux, uy = direction
    axes = [(ux, uy)]
    if abs(ux) > 1e-9 and abs(uy) > 1e-9:  # diagonal: after contact on one axis, go on along the other
        axes += [(math.copysign(1.0, ux), 0.0), (0.0, math.copysign(1.0, uy))]

    def free(px: float, py: float) -> bool:
        if is_free is not None:
            return is_free(px, py)
        return footprint_is_free(grid, resolution, (px, py), item_size, free_below=free_below, shape=shape)

    travelled = 0.0
    while travelled < max_travel_m:
        for ax, ay in axes:
            advance = _longest_free_advance(free, x, y, ax, ay, step)
            if advance > 0.0:
                x, y = x + ax * advance, y + ay * advance
                travelled += advance
                break
        else:
            break  # blocked on every axis: contact
    return (x, y)


def _longest_free_advance(free, x: float, y: float, ax: float, ay: float, step: float,
                          tolerance: float = 1e-8) -> float:
    """How far (up to ``step``) the item can move along (ax, ay) from (x, y), to within ``tolerance``."""
    if free(x + ax * step, y + ay * step):
        return step
    low, high = 0.0, step
    while high - low > tolerance:
        middle = 0.5 * (low + high)
        if free(x + ax * middle, y + ay * middle):
            low = middle
        else:
            high = middle
    return low if low > tolerance else 0.0

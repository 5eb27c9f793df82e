"""The hand's body over what stands in a box filled in layers (``docs/strategy.md``, "Layers").

The hand holds an item by its fingers, and its body — a box 0.18 m long along the finger axis and 0.05 m
across it (``models/panda/panda.xml``, ``hand_col``) — stands :data:`~cobot_fill.franka.HAND_OVER_FINGERTIPS_M`
above the fingertips. Put down on a surface at h, an item of height H held g below its top brings the
body's bottom to h + H - g + 55 mm. Beside a stack taller than that (a carton on the floor next to two
cartons stacked), the body lands on the stack's top before the item reaches the floor, and the fingers
jam between them. So, on every surface, a position is admissible for the item only where the height map
under the body's outline, centred on the item and turned with the finger axis, stays ``margin_m`` below
the body's bottom; the walls are the config's to clear (``scene.box.wall_height_m``).

The finger axis of a carton is across its width (its length at yaw 0 along B's x: the fingers along B's
y); a cylinder's is one of the box diagonals, chosen once its goal is known, so both must be clear.
Pure numpy: no simulator, no perception.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cobot_fill.strategy.footprint import check_positive, subgrid_shape

#: The hand's body seen from above (``models/panda/panda.xml``, ``hand_col``: half sizes 0.025 x 0.09 m):
#: its length along the finger axis and its width across it [m].
HAND_BODY_LENGTH_M = 0.18
HAND_BODY_WIDTH_M = 0.05
#: The box diagonals, a cylinder's finger axes (:func:`~cobot_fill.strategy.grid_geometry.finger_axis_in_box`).
DIAGONALS = ((1.0 / math.sqrt(2), -1.0 / math.sqrt(2)), (1.0 / math.sqrt(2), 1.0 / math.sqrt(2)))


@dataclass(frozen=True)
class HandOutline:
    """The hand's body as a place carries it with the held item: ``bottom_over_item_m`` [m], how far its
    bottom stands above the held item's bottom (H - g + 55 mm), its outline (``length_m`` along the finger
    axis, ``width_m`` across it [m]) and ``margin_m`` [m], how far above what stands under it the bottom
    must stay."""

    bottom_over_item_m: float
    length_m: float = HAND_BODY_LENGTH_M
    width_m: float = HAND_BODY_WIDTH_M
    margin_m: float = 0.005

    def __post_init__(self) -> None:
        check_positive(self.bottom_over_item_m, "bottom_over_item_m")
        check_positive(self.length_m, "length_m")
        check_positive(self.width_m, "width_m")
        if not (math.isfinite(self.margin_m) and self.margin_m >= 0.0):
            raise ValueError(f"margin_m must be >= 0, got {self.margin_m}")

    def ceiling_m(self, surface_m: float) -> float:
        """The highest anything under the body may stand while the item is on a surface at ``surface_m``."""
        return surface_m + self.bottom_over_item_m - self.margin_m


def finger_axes(*, circle: bool, yaw_rad: float = 0.0) -> tuple[tuple[float, float], ...]:
    """The finger axes (unit 2-vectors in B) the hand may hold an item with: a carton's across its width
    at ``yaw_rad``, a cylinder's along either box diagonal."""
    return DIAGONALS if circle else ((-math.sin(yaw_rad), math.cos(yaw_rad)),)


def body_offsets(resolution: float, axis: tuple[float, float], hand: HandOutline, *,
                 centre_on_corner: tuple[bool, bool]) -> NDArray[np.int64]:
    """The (row, column) offsets of the cells the body's outline covers, from the cell at the item's
    centre (when the centre is on a cell corner along an axis, ``centre_on_corner``: from the cell after
    it): the cells of points sampled over the outline a quarter of a cell apart, its edges included (a
    cell the outline only clips, by less than a quarter of a cell at a corner of a turned outline, may be
    left out)."""
    ax, ay = axis
    # A micrometre inside the outline: a cell it only touches along an edge is not under it.
    half_l, half_w = hand.length_m / 2 - 1e-6, hand.width_m / 2 - 1e-6
    s = np.linspace(-half_l, half_l, math.ceil(2 * half_l / (resolution / 4)) + 1)
    t = np.linspace(-half_w, half_w, math.ceil(2 * half_w / (resolution / 4)) + 1)
    along, across = np.meshgrid(s, t, indexing="ij")
    x = (along * ax - across * ay).ravel()
    y = (along * ay + across * ax).ravel()
    # The centre's own cell [0, res) (or, on a corner, the cell after it) holds offset 0.
    x0 = 0.0 if centre_on_corner[0] else resolution / 2
    y0 = 0.0 if centre_on_corner[1] else resolution / 2
    cols = np.floor((x + x0) / resolution + 1e-9).astype(np.int64)
    rows = np.floor((y + y0) / resolution + 1e-9).astype(np.int64)
    return np.unique(np.stack([rows, cols], axis=1), axis=0)


def _max_under(heights: NDArray[np.float64], offsets: NDArray[np.int64], rows: NDArray[np.int64],
               cols: NDArray[np.int64]) -> NDArray[np.float64]:
    """The highest finite height under ``offsets`` from each (rows[i], cols[i]) (cells beyond the map and
    unseen ones count as -inf)."""
    n_r, n_c = heights.shape
    values = np.where(np.isfinite(heights), heights, -np.inf)
    r = rows[:, None] + offsets[None, :, 0]
    c = cols[:, None] + offsets[None, :, 1]
    inside = (r >= 0) & (r < n_r) & (c >= 0) & (c < n_c)
    under = np.where(inside, values[np.clip(r, 0, n_r - 1), np.clip(c, 0, n_c - 1)], -np.inf)
    return under.max(axis=1) if under.shape[1] else np.full(len(rows), -np.inf)


def hand_clear_subgrids(heights: NDArray[np.float64], surface_m: float, item_size: float | tuple[float, float],
                        resolution: float, hand: HandOutline, axes: tuple[tuple[float, float], ...]
                        ) -> NDArray[np.bool_]:
    """For every subgrid position (its top-left cell) of an item of ``item_size`` on the surface at
    ``surface_m``: whether the body's outline about its centre, along each of the finger ``axes``, covers
    nothing higher than :meth:`HandOutline.ceiling_m` (the module docstring). ``heights``: the box's height
    map [m] above its floor on the grid's cells (NaN where unseen)."""
    heights = np.asarray(heights, dtype=float)
    size_r, size_c = subgrid_shape(item_size, resolution)
    n_r, n_c = heights.shape[0] - size_r + 1, heights.shape[1] - size_c + 1
    if n_r <= 0 or n_c <= 0:
        return np.zeros((max(n_r, 0), max(n_c, 0)), dtype=bool)
    r, c = np.meshgrid(np.arange(n_r), np.arange(n_c), indexing="ij")
    # The centre of the subgrid at (r, c) lies in cell (r + Dy // 2, c + Dx // 2), on its corner for even D.
    rows, cols = (r + size_r // 2).ravel(), (c + size_c // 2).ravel()
    clear = np.ones(n_r * n_c, dtype=bool)
    for axis in axes:
        offsets = body_offsets(resolution, axis, hand, centre_on_corner=(size_c % 2 == 0, size_r % 2 == 0))
        clear &= _max_under(heights, offsets, rows, cols) <= hand.ceiling_m(surface_m) + 1e-9
    return clear.reshape(n_r, n_c)


__all__ = ["DIAGONALS", "HAND_BODY_LENGTH_M", "HAND_BODY_WIDTH_M", "HandOutline", "body_offsets", "finger_axes",
           "hand_clear_subgrids"]

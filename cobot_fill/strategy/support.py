"""The support rule of a layered box (``docs/strategy.md``, "Layers"): where an item may stand on the items
below it.

A layer is a surface at height h above the inner floor (the floor is h = 0). On a height map of the box
(heights [m] above the floor per grid cell, NaN where unseen), a cell

- *supports* at h when its height is within ``tolerance_m`` of h,
- *stands above* h when it is higher than h + ``tolerance_m`` (the layer's occupancy: an item there
  blocks the footprint), and is otherwise free at h (lower: a gap between the items below, or unseen).

A footprint (its top-left cell (r, c), its outline's cells in the Dy x Dx subgrid) is *supported* at h,
as the dense-packing stability test has it, when

1. the share of its outline's cells that support at h is at least ``min_share``, and
2. its centre (the item's centre of mass, over a homogeneous item) lies inside the convex hull of those
   cells' squares, at least ``com_margin_m`` inside it (the support polygon).

The floor supports everywhere: on it the rule always holds, and layer 0 is the paper's Alg. 1 as before.
Pure numpy and OpenCV geometry: no simulator, no perception.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from cobot_fill.strategy.footprint import check_positive, footprint_cells, subgrid_shape


@dataclass(frozen=True)
class SupportRule:
    """The thresholds of the support rule (the module docstring)."""

    min_share: float = 0.75
    """Least share of the footprint's outline cells on a surface at the layer's height."""
    tolerance_m: float = 0.008
    """How far a cell's height may be from the layer's and still support it [m]; higher than the layer by
    more, it stands above it."""
    com_margin_m: float = 0.0
    """How far inside the support polygon the footprint's centre must lie [m]."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.min_share) and 0.0 < self.min_share <= 1.0):
            raise ValueError(f"min_share must be in (0, 1], got {self.min_share}")
        check_positive(self.tolerance_m, "tolerance_m")
        if not (math.isfinite(self.com_margin_m) and self.com_margin_m >= 0.0):
            raise ValueError(f"com_margin_m must be >= 0, got {self.com_margin_m}")


def supporting(heights: NDArray[np.float64], layer_m: float, tolerance_m: float) -> NDArray[np.bool_]:
    """The cells that support at ``layer_m`` (unseen cells do not)."""
    with np.errstate(invalid="ignore"):
        return np.abs(heights - layer_m) <= tolerance_m


def standing_above(heights: NDArray[np.float64], layer_m: float, tolerance_m: float) -> NDArray[np.bool_]:
    """The cells whose surface stands above the layer at ``layer_m`` (unseen cells do not)."""
    with np.errstate(invalid="ignore"):
        return heights > layer_m + tolerance_m


def outline_mask(item_size: float | tuple[float, float], resolution: float, *, circle: bool) -> NDArray[np.bool_]:
    """The cells of a Dy x Dx subgrid that a footprint centred in it covers (a disc, or all of them for a
    rectangle)."""
    size = subgrid_shape(item_size, resolution)
    if not circle:
        return np.ones(size, dtype=bool)
    center = (size[1] * resolution / 2, size[0] * resolution / 2)
    return footprint_cells(size, resolution, center, item_size, shape="circle")


def support_share(heights: NDArray[np.float64], layer_m: float, item_size: float | tuple[float, float],
                  resolution: float, *, circle: bool, tolerance_m: float) -> NDArray[np.float64]:
    """For every subgrid position (its top-left cell), the share of the footprint's outline cells that
    support at ``layer_m``; shape (rows - Dy + 1, cols - Dx + 1)."""
    return _shares(supporting(heights, layer_m, tolerance_m), outline_mask(item_size, resolution, circle=circle))


def _shares(support: NDArray[np.bool_], outline: NDArray[np.bool_]) -> NDArray[np.float64]:
    """:func:`support_share` on the map's support mask and the footprint's outline cells."""
    windows = np.lib.stride_tricks.sliding_window_view(support.astype(np.float64), outline.shape)
    return np.tensordot(windows, outline.astype(np.float64), axes=((2, 3), (0, 1))) / outline.sum()


def centre_over_support(heights: NDArray[np.float64], layer_m: float, cell: tuple[int, int],
                        item_size: float | tuple[float, float], resolution: float, *, circle: bool,
                        tolerance_m: float, margin_m: float = 0.0) -> bool:
    """Whether the centre of the footprint in the subgrid at ``cell`` lies at least ``margin_m`` inside the
    convex hull of the squares of its outline cells that support at ``layer_m``."""
    outline = outline_mask(item_size, resolution, circle=circle)
    return _centre_over(supporting(heights, layer_m, tolerance_m), outline, cell, resolution, margin_m)


def _centre_over(support: NDArray[np.bool_], outline: NDArray[np.bool_], cell: tuple[int, int], resolution: float,
                 margin_m: float) -> bool:
    """:func:`centre_over_support` on the map's support mask and the footprint's outline cells."""
    r, c = cell
    rows, cols = np.nonzero(support[r:r + outline.shape[0], c:c + outline.shape[1]] & outline)
    if not len(rows):
        return False
    corners = np.array([(cc + dx, rr + dy) for rr, cc in zip(rows, cols, strict=True)
                        for dx in (0, 1) for dy in (0, 1)], dtype=np.float32) * np.float32(resolution)
    hull = cv2.convexHull(corners)
    centre = (outline.shape[1] * resolution / 2, outline.shape[0] * resolution / 2)
    return cv2.pointPolygonTest(hull, (float(centre[0]), float(centre[1])), True) >= margin_m - 1e-9


def supported_subgrids(heights: NDArray[np.float64], layer_m: float, item_size: float | tuple[float, float],
                       resolution: float, rule: SupportRule, *, circle: bool,
                       candidates: NDArray[np.bool_] | None = None) -> NDArray[np.bool_]:
    """The subgrid positions (top-left cells) where a footprint of ``item_size`` is supported at
    ``layer_m`` (the module docstring); all of them on the floor (``layer_m`` within the tolerance of 0).
    ``candidates`` (same shape): test only these (the centre test costs a convex hull each)."""
    heights = np.asarray(heights, dtype=float)
    outline = outline_mask(item_size, resolution, circle=circle)
    shape = (heights.shape[0] - outline.shape[0] + 1, heights.shape[1] - outline.shape[1] + 1)
    if shape[0] <= 0 or shape[1] <= 0:
        return np.zeros((max(shape[0], 0), max(shape[1], 0)), dtype=bool)
    if layer_m <= rule.tolerance_m:
        return np.ones(shape, dtype=bool)
    support = supporting(heights, layer_m, rule.tolerance_m)
    ok = _shares(support, outline) >= rule.min_share - 1e-12
    if candidates is not None:
        ok &= candidates
    for r, c in np.argwhere(ok):
        ok[r, c] = _centre_over(support, outline, (int(r), int(c)), resolution, rule.com_margin_m)
    return ok


__all__ = ["SupportRule", "centre_over_support", "outline_mask", "standing_above",
           "support_share", "supported_subgrids", "supporting"]

"""What the human knows of the box, as pure functions of its size and the items in it (box frame B, [m]):
where the item-sized cells are, a free spot, a spot nudged clear of its neighbours, the item nearest a
point. No MuJoCo: the agent hands in ground truth, the tests hand in numbers.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

#: Clearance the human leaves between items he puts down [m].
SPACING_M = 0.0005


def cell_center(cell: tuple[int, int], inner_size_m: tuple[float, float], shape: tuple[int, int]) -> NDArray[
        np.float64]:
    """The centre of item-sized cell (row, col) in B: the box's slack spread evenly between the cells (as a
    person spaces items by eye), not all left at the far walls. Raises ValueError off the box."""
    rows, cols = shape
    row, col = cell
    if not (0 <= row < rows and 0 <= col < cols):
        raise ValueError(f"cell {cell} is not inside the box ({rows} x {cols} cells)")
    length, width = inner_size_m
    return np.array([(col + 0.5) * length / cols, (row + 0.5) * width / rows])


def clear_spot(spot, others: Sequence[NDArray[np.float64]], *, diameter_m: float,
               inner_size_m: tuple[float, float]) -> NDArray[np.float64] | None:
    """``spot`` nudged off the items around it (centres ``others``) by half a millimetre of clearance and
    kept in the box; None if 20 rounds of nudging do not settle it."""
    need = diameter_m + 0.0002
    lo = np.full(2, diameter_m / 2 + SPACING_M)
    hi = np.asarray(inner_size_m, dtype=float) - diameter_m / 2 - SPACING_M
    spot = np.clip(np.asarray(spot, dtype=float), lo, hi)
    for _ in range(20):
        moved = False
        for other in others:
            delta = spot - other[:2]
            distance = float(np.linalg.norm(delta))
            if distance < need:
                direction = delta / distance if distance > 1e-9 else np.array([1.0, 0.0])
                spot = np.clip(spot + direction * (need - distance + 1e-4), lo, hi)
                moved = True
        if not moved:
            return spot
    return None


def free_spot(others: Sequence[NDArray[np.float64]], *, diameter_m: float, inner_size_m: tuple[float, float],
              shape: tuple[int, int]) -> NDArray[np.float64] | None:
    """The first free item-sized spot from the box's far corner, column by column (the far column first,
    from the far wall), packed against the far walls and the items there with :data:`SPACING_M` between
    neighbours — the box's slack stays on the robot's side, where it slides. None: the box is full."""
    rows, cols = shape
    length, width = inner_size_m
    pitch = diameter_m + SPACING_M
    # The candidates in their order (far column first, far row first), and which are clear of every item.
    back = np.arange(cols * rows)
    centers = np.stack([length - SPACING_M - diameter_m / 2 - (back // rows) * pitch,
                        width - SPACING_M - diameter_m / 2 - (back % rows) * pitch], axis=1)
    if len(others):
        xy = np.array([o[:2] for o in others])
        gaps = np.hypot(centers[:, None, 0] - xy[None, :, 0], centers[:, None, 1] - xy[None, :, 1])
        open_ = (gaps > 0.75 * pitch).all(axis=1)
    else:
        open_ = np.ones(len(centers), dtype=bool)
    for k in np.flatnonzero(open_):
        spot = clear_spot(centers[k], others, diameter_m=diameter_m, inner_size_m=inner_size_m)
        if spot is not None:
            return spot
    return None


def nearest_item(items: Mapping[str, NDArray[np.float64]], xy) -> str | None:
    """The name of the item (centres in B) nearest ``xy``; None when there is none."""
    if not items:
        return None
    return min(items, key=lambda n: float(np.linalg.norm(items[n][:2] - np.asarray(xy))))


def edge_point(center_xy: NDArray[np.float64], box_rotation_2d: NDArray[np.float64], half_outer_m: NDArray[np.float64],
               towards_xy: NDArray[np.float64], offset_m: float) -> NDArray[np.float64]:
    """The point ``offset_m`` outside the box's outer edge (half sizes ``half_outer_m`` in B) on the line from
    its centre ``center_xy`` towards ``towards_xy`` (xy in R; ``box_rotation_2d``: B's xy axes in R)."""
    direction = np.asarray(towards_xy[:2], dtype=float) - center_xy[:2]
    direction /= max(float(np.linalg.norm(direction)), 1e-9)
    local = box_rotation_2d.T @ direction
    with np.errstate(divide="ignore"):
        to_edge = float(np.min(np.where(np.abs(local) > 1e-9, half_outer_m / np.abs(local), np.inf)))
    return center_xy[:2] + direction * (to_edge + offset_m)


__all__ = ["SPACING_M", "cell_center", "clear_spot", "edge_point", "free_spot", "nearest_item"]

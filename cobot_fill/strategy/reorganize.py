"""Items reorganizing strategy (paper Alg. 2; ``docs/strategy.md``).

OG* is OG without the cells of every detected item; the items already reorganized are added back; the
next detected item that is not reorganized is moved with Alg. 1 on OG*. Its final pose then joins the
reorganized list (the caller keeps that list). A detection matches a reorganized pose when their centres
are within ``match_tolerance``; each reorganized pose matches at most one detection, so an item that a
human moved away from its reorganized pose counts as not reorganized and is moved again.

The cells of an item are those its footprint (disc or square of side ``item_size``) intersects
(:func:`~cobot_fill.strategy.footprint.footprint_cells`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cobot_fill.strategy.footprint import Shape, check_positive, footprint_cells
from cobot_fill.strategy.placement import GoalPolicy, Placement, plan_placement, validate_grid


@dataclass(frozen=True)
class ReorganizationStep:
    """Move detected item ``item_index`` (centre ``item_xy`` [m] in the grid frame) with ``placement``;
    ``grid`` is the OG* it was planned on."""

    item_index: int
    item_xy: tuple[float, float]
    placement: Placement
    grid: NDArray[np.float64]


def match_reorganized(detected_items: Sequence[tuple[float, float]], reorganized_items: Sequence[tuple[float, float]],
                      match_tolerance: float) -> list[bool]:
    """For each detection, whether it is one of the reorganized items (greedy nearest-first matching)."""
    pairs = sorted(
        (math.dist(d, o), i, j)
        for i, d in enumerate(detected_items)
        for j, o in enumerate(reorganized_items)
        if math.dist(d, o) <= match_tolerance
    )
    matched = [False] * len(detected_items)
    used = set()
    for _, i, j in pairs:
        if not matched[i] and j not in used:
            matched[i] = True
            used.add(j)
    return matched


def reorganization_grid(probabilities: NDArray[np.float64], resolution: float, item_size: float,
                        detected_items: Sequence[tuple[float, float]], reorganized_items: Sequence[tuple[float, float]],
                        *, match_tolerance: float, shape: Shape = "circle", keep_unreorganized: bool = False,
                        free_below: float = 0.2) -> tuple[NDArray[np.float64], list[bool]]:
    """OG* of Alg. 2 and, per detection, whether it is a reorganized item.

    OG* is OG without the cells of every detected item, the reorganized ones added back (OP = 1).
    ``keep_unreorganized`` (beyond the paper): the cells of the items not yet reorganized keep their OG
    values, so a plan never puts an item where another still stands."""
    grid, _ = validate_grid(probabilities, resolution, item_size, free_below)
    match_tolerance = check_positive(match_tolerance, "match_tolerance")
    for name, items in (("detected_items", detected_items), ("reorganized_items", reorganized_items)):
        for item in items:
            if len(item) != 2 or not all(math.isfinite(v) for v in item):
                raise ValueError(f"{name} must hold finite (x, y) pairs, got {item!r}")
    matched = match_reorganized(detected_items, reorganized_items, match_tolerance)
    og_star = grid.copy()
    masks = [footprint_cells(grid.shape, resolution, xy, item_size, shape=shape) for xy in detected_items]
    for mask, is_reorganized in zip(masks, matched, strict=True):  # removeOGPortions(OG*, detectedItems)
        if not (keep_unreorganized and not is_reorganized):
            og_star[mask] = 0.0
    for mask, is_reorganized in zip(masks, matched, strict=True):  # addOGPortion for reorganized items
        if is_reorganized:
            og_star[mask] = 1.0
    return og_star, matched


def plan_reorganization(probabilities: NDArray[np.float64], resolution: float, item_size: float,
                        detected_items: Sequence[tuple[float, float]], reorganized_items: Sequence[tuple[float, float]],
                        *, match_tolerance: float, free_below: float = 0.2, shape: Shape = "circle",
                        goal_policy: GoalPolicy | str = GoalPolicy.SCAN, start_offset_m: float | None = None,
                        others_as_obstacles: bool = False) -> ReorganizationStep | None:
    """The next reorganizing move, or None when every detected item is reorganized (or OG* has no room).

    ``detected_items``: item centres (x, y) [m] in the grid frame from perception; ``reorganized_items``:
    the final centres of the items moved so far. ``others_as_obstacles`` (beyond the paper): keep the
    cells of the not-yet-reorganized items other than the one to move in OG*, so the goal and start never
    lie on an item that is still physically there; the paper (default) removes every detected item.
    """
    grid, _ = validate_grid(probabilities, resolution, item_size, free_below)
    og_star, matched = reorganization_grid(grid, resolution, item_size, detected_items, reorganized_items,
                                           match_tolerance=match_tolerance, shape=shape, free_below=free_below)
    masks = [footprint_cells(grid.shape, resolution, xy, item_size, shape=shape) for xy in detected_items]
    for index, is_reorganized in enumerate(matched):
        if is_reorganized:
            continue
        if others_as_obstacles:
            for other, (mask, other_reorganized) in enumerate(zip(masks, matched, strict=True)):
                if other != index and not other_reorganized:
                    og_star[mask] = np.maximum(og_star[mask], grid[mask])
        placement = plan_placement(og_star, resolution, item_size, free_below=free_below, goal_policy=goal_policy,
                                   start_offset_m=start_offset_m)
        if placement is None:
            return None
        return ReorganizationStep(index, tuple(detected_items[index]), placement, og_star)
    return None

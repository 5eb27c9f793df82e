"""Filling in layers (``docs/strategy.md``, "Layers"): Alg. 1 on each surface of the box in turn.

The surfaces of a box are the floor (h = 0) and the heights its height map shows, clustered: the finite
cell heights above the support tolerance, sorted, split wherever two neighbours differ by more than the
tolerance; each cluster is a surface at its median height. A surface at h is on layer
``round(h / layer_step_m)`` (at least 1), where ``layer_step_m`` is the lowest item's height: in a box of
5 and 6 cm cartons both their tops are layer 1.

An item goes to the lowest surface, in ascending order, on which Alg. 1 finds a goal for it:

- the floor (layer 0) plans on the fused log-odds occupancy grid, as on one layer;
- a surface at h > 0 plans on its own grid — a cell is occupied when the height map shows something
  standing above h (:func:`~cobot_fill.strategy.support.standing_above`) — and a goal or a start subgrid
  is admissible only where the support rule holds (:mod:`cobot_fill.strategy.support`).

The layer rises when no surface below has an admissible goal for the item. A surface is not tried when
its layer is ``max_layers`` or more, or when the item standing on it would pass the fill height (the
wall tops, unless the box is filled above them) by more than the tolerance: then the box is full for
that item.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cobot_fill.strategy.footprint import Footprint, check_positive
from cobot_fill.strategy.placement import Placement, plan_item_placement
from cobot_fill.strategy.support import SupportRule, standing_above, supported_subgrids


@dataclass(frozen=True)
class Layering:
    """How a box is filled in layers: how high the items may stand [m] (its walls', or above them), the
    most layers, the height of one layer (the lowest item's [m]) and the support rule."""

    fill_height_m: float
    max_layers: int
    layer_step_m: float
    rule: SupportRule = SupportRule()

    def __post_init__(self) -> None:
        check_positive(self.fill_height_m, "fill_height_m")
        check_positive(self.layer_step_m, "layer_step_m")
        if int(self.max_layers) != self.max_layers or self.max_layers < 1:
            raise ValueError(f"max_layers must be an integer >= 1, got {self.max_layers}")

    def layer_of(self, surface_m: float) -> int:
        """The layer a surface at ``surface_m`` above the floor is on (0: the floor)."""
        if surface_m <= self.rule.tolerance_m:
            return 0
        return max(1, int(round(surface_m / self.layer_step_m)))

    def fits_under_fill_height(self, surface_m: float, item_height_m: float) -> bool:
        return surface_m + item_height_m <= self.fill_height_m + self.rule.tolerance_m


@dataclass(frozen=True)
class LayerPlacement:
    """A placement on a surface: Alg. 1's placement, the surface's height above the floor [m], its layer
    and the grid it was planned on."""

    placement: Placement
    surface_m: float
    layer: int
    grid: NDArray[np.float64]


def surfaces(heights: NDArray[np.float64], tolerance_m: float) -> list[float]:
    """The floor (0.0) and the surfaces of the height map ``heights`` (the module docstring), ascending."""
    values = np.sort(np.asarray(heights, dtype=float)[np.isfinite(heights)])
    values = values[values > tolerance_m]
    found = [0.0]
    if not len(values):
        return found
    splits = np.nonzero(np.diff(values) > tolerance_m)[0] + 1
    found += [float(np.median(cluster)) for cluster in np.split(values, splits)]
    return found


def layer_grid(heights: NDArray[np.float64], surface_m: float, tolerance_m: float) -> NDArray[np.float64]:
    """The occupancy of the surface at ``surface_m``: 1.0 where something stands above it, else 0.0."""
    return standing_above(np.asarray(heights, dtype=float), surface_m, tolerance_m).astype(np.float64)


def plan_on_layers(floor_grid: NDArray[np.float64], heights: NDArray[np.float64], resolution: float,
                   footprint: Footprint, item_height_m: float, layering: Layering, **options
                   ) -> LayerPlacement | None:
    """The placement of an item of ``footprint`` and ``item_height_m`` on the lowest surface that has an
    admissible goal for it (the module docstring); None when none has (the box is full for it).
    ``floor_grid``: the occupancy probabilities of the floor; ``heights``: the box's height map on the same
    cells [m] (NaN where unseen); ``options``: :func:`~cobot_fill.strategy.plan_item_placement`'s."""
    if np.shape(heights) != np.shape(floor_grid):
        raise ValueError(f"heights {np.shape(heights)} and floor_grid {np.shape(floor_grid)} must be on the same cells")
    rule = layering.rule
    circle = footprint.outline == "circle"
    for surface in surfaces(heights, rule.tolerance_m):
        layer = layering.layer_of(surface)
        if layer >= layering.max_layers or not layering.fits_under_fill_height(surface, item_height_m):
            break
        if layer == 0:
            grid, admissible_for = floor_grid, None
        else:
            grid = layer_grid(heights, surface, rule.tolerance_m)

            def admissible_for(size, surface=surface):
                return supported_subgrids(heights, surface, size, resolution, rule, circle=circle)

        placement = plan_item_placement(grid, resolution, footprint, admissible_for=admissible_for, **options)
        if placement is not None:
            return LayerPlacement(placement, surface, layer, grid)
    return None


__all__ = ["LayerPlacement", "Layering", "layer_grid", "plan_on_layers", "surfaces"]

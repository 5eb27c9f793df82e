"""The greedy reference packer behind ``fill_vs_greedy``: our own Alg. 1 on a perfectly known grid, a
bottom-left fill of the same item stream on the strategy's own footprints. It measures our execution
against our own planner, not the packing: the bound on what fits is :mod:`cobot_fill.strategy.bound`'s.

The box floor is the strategy's grid, its whole cells (:meth:`~cobot_fill.strategy.box.BoxGeometry.grid_shape`).
Items come in stream order; each goes to the subgrid the task's placing rule would choose as its goal on a
perfectly known grid (:func:`~cobot_fill.strategy.rules.plan_with_rule`; the paper's: the first empty
subgrid in scan order, over the footprint's orientations in their stated order), and its whole Dy x Dx
subgrid is marked occupied. There
is no slide and no error: the items stand exactly on their subgrids. The fill stops at the first item that
fits nowhere, as the robot's run does (the belt brings the items in order; the box is full for that item),
or, with ``pass_misfits`` (the task's ``additions.pass_unfit_items``), passes that item over and goes on.

With a :class:`~cobot_fill.strategy.layers.Layering` (a box filled in layers) the packer keeps a perfect
height map on the same cells too: each item goes where :func:`~cobot_fill.strategy.layers.plan_on_layers`
puts it (the lowest surface with a supported goal), and the cells of its outline take its top's height.

``fill_vs_greedy`` = items the robot placed / :attr:`PackResult.placed`. The area fraction is the
footprints' area over the inner floor's (above 1 with layers).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cobot_fill.strategy.box import BoxGeometry
from cobot_fill.strategy.footprint import Footprint, check_positive
from cobot_fill.strategy.layers import Layering, plan_on_layers
from cobot_fill.strategy.placement import Placement
from cobot_fill.strategy.rules import DEFAULT_SCORING, Rule, Scoring, plan_with_rule
from cobot_fill.strategy.support import outline_mask


@dataclass(frozen=True)
class PackResult:
    """What the reference packer placed: one placement per item in stream order (up to the first misfit, or
    of every item that fitted when misfits are passed over),
    the grid at the end (1: occupied) and the area fraction of the inner floor the items cover."""

    placements: tuple[Placement, ...]
    grid: NDArray[np.float64]
    area_fraction: float
    layers: tuple[int, ...] = ()
    """The layer of each placement (0: the floor); empty without layering."""
    heights: NDArray[np.float64] | None = None
    """The height map at the end [m] (with layering)."""

    @property
    def placed(self) -> int:
        return len(self.placements)


def reference_pack(stream: Sequence[Footprint], *, box: BoxGeometry, resolution: float,
                   layering: Layering | None = None, item_heights_m: Sequence[float] | None = None,
                   rule: Rule | str = Rule.PAPER, scoring: Scoring = DEFAULT_SCORING,
                   pass_misfits: bool = False) -> PackResult:
    """Bottom-left fill of ``stream`` in the empty ``box`` (the module docstring), on its grid of whole cells
    of ``resolution`` [m]; with ``layering``, in layers (``item_heights_m``: each item's height [m]); each
    goal by ``rule`` (:mod:`cobot_fill.strategy.rules`: the task's own)."""
    options = dict(rule=rule, scoring=scoring)
    grid = np.zeros(box.grid_shape(check_positive(resolution, "resolution")))
    if layering is not None and (item_heights_m is None or len(item_heights_m) != len(stream)):
        raise ValueError("item_heights_m must give one height per item of the stream when packing in layers")
    heights = None if layering is None else np.zeros_like(grid)
    placements: list[Placement] = []
    layers: list[int] = []
    area = 0.0
    for k, footprint in enumerate(stream):
        surface, layer = 0.0, 0
        if heights is None:
            placement = plan_with_rule(grid, resolution, footprint, **options)
        else:
            on_layer = plan_on_layers(grid, heights, resolution, footprint, item_heights_m[k], layering, **options)
            placement = None if on_layer is None else on_layer.placement
            if on_layer is not None:
                surface, layer = on_layer.surface_m, on_layer.layer
        if placement is None:
            if pass_misfits:
                continue
            break
        (r, c), (size_r, size_c) = placement.goal_cell, placement.size_rc
        if layer == 0:
            grid[r:r + size_r, c:c + size_c] = 1.0
        if heights is not None:
            outline = outline_mask(footprint.item_size(placement.yaw_rad), resolution,
                                   circle=footprint.outline == "circle")
            heights[r:r + size_r, c:c + size_c][outline] = surface + item_heights_m[k]
            layers.append(layer)
        placements.append(placement)
        area += footprint.area_m2
    return PackResult(tuple(placements), grid, area / box.area_m2, tuple(layers), heights)


def fill_vs_greedy(placed: int, reference: PackResult) -> float:
    """Items placed over the items the reference packer places (1.0 when both are 0)."""
    if placed < 0:
        raise ValueError(f"placed must be >= 0, got {placed}")
    return 1.0 if reference.placed == 0 and placed == 0 else placed / max(reference.placed, 1)


__all__ = ["PackResult", "fill_vs_greedy", "reference_pack"]

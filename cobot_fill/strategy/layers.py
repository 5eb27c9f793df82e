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

On a surface above the floor the support rule holds along the whole slide, not only at the goal and the
start (:func:`supported_slide`). The slide does not end at the goal: it goes on along u until the item
meets what stands above the surface, and a gap between the items below is free on the layer's grid. So

- every position the item passes from the start to the goal is supported (its centre sampled every half
  cell; a position between the grid's subgrid positions is supported when every subgrid position next to
  it is), or that slide is not admissible: the item goes down at its goal without one (start = goal, the
  paper's drop when no start is free; ``additions.clear_sweep`` does the same for a start whose way
  crosses a position that is not admissible);
- beyond the goal, the slide's predicted end is where the item first meets what stands or, before that,
  the support's edge (the last supported position): there the slide is bounded
  (:attr:`SupportedSlide.bounded`), and the task stops it there.

On every surface, the floor's included, the hand's body must pass over what stands beside the item, at
every one of those positions (:mod:`cobot_fill.strategy.hand`: beside a stack of two, a carton cannot be
put down on the floor). The positions where the item may stand are those where both hold.

The layer rises when no surface below has an admissible goal for the item. A surface is not tried when
its layer is ``max_layers`` or more, or when the item standing on it would pass the fill height (the
wall tops, unless the box is filled above them) by more than the tolerance: then the box is full for
that item.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from cobot_fill.strategy.footprint import Footprint, check_positive, subgrid_shape
from cobot_fill.strategy.hand import HandOutline, finger_axes, hand_clear_subgrids
from cobot_fill.strategy.ideal import footprint_is_free, slide_until_contact
from cobot_fill.strategy.placement import ItemSize, Placement, plan_item_placement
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
    and the grid it was planned on; above the floor, where the slide leaves the item (:class:`SupportedSlide`)."""

    placement: Placement
    surface_m: float
    layer: int
    grid: NDArray[np.float64]
    slide: SupportedSlide | None = None
    """None when nothing is checked along it (the floor, without the hand's body)."""


@dataclass(frozen=True)
class SupportedSlide:
    """The slide of a placement on a surface above the floor, on the layer's grid: where the item's centre
    is predicted to stop (``end_xy``, in B = the grid's frame [m]) and where it would stop on what stands
    alone (``contact_end_xy``); they differ on the axes where the support's edge comes first: there the
    slide is bounded."""

    end_xy: tuple[float, float]
    contact_end_xy: tuple[float, float]
    passed: tuple[tuple[float, float], ...] = field(default=(), repr=False)
    """The centres sampled from the start to the end (every half cell), all supported."""

    @property
    def bounded_axes(self) -> tuple[int, ...]:
        """The axes of B (0: x, 1: y) on which the slide stops at the support's edge."""
        return tuple(axis for axis in (0, 1) if abs(self.end_xy[axis] - self.contact_end_xy[axis]) > 1e-6)

    @property
    def bounded(self) -> bool:
        """Whether the slide stops at the support's edge on some axis, before it meets what stands."""
        return bool(self.bounded_axes)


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
                   footprint: Footprint, item_height_m: float, layering: Layering, *,
                   hand: HandOutline | None = None, **options) -> LayerPlacement | None:
    """The placement of an item of ``footprint`` and ``item_height_m`` on the lowest surface that has an
    admissible goal for it (the module docstring); None when none has (the box is full for it).
    ``floor_grid``: the occupancy probabilities of the floor; ``heights``: the box's height map on the same
    cells [m] (NaN where unseen); ``hand``: the hand's body, which must pass over what stands at every
    position of the place, on every surface (:mod:`cobot_fill.strategy.hand`; None: not checked);
    ``options``: :func:`~cobot_fill.strategy.plan_item_placement`'s."""
    if np.shape(heights) != np.shape(floor_grid):
        raise ValueError(f"heights {np.shape(heights)} and floor_grid {np.shape(floor_grid)} must be on the same cells")
    rule = layering.rule
    for surface in surfaces(heights, rule.tolerance_m):
        layer = layering.layer_of(surface)
        if layer >= layering.max_layers or not layering.fits_under_fill_height(surface, item_height_m):
            break
        grid = floor_grid if layer == 0 else layer_grid(heights, surface, rule.tolerance_m)
        found = _plan_on_surface(grid, heights, surface, layer, resolution, footprint, rule, hand, options)
        if found is not None:
            placement, slide = found
            return LayerPlacement(placement, surface, layer, grid, slide)
    return None


def _plan_on_surface(grid: NDArray[np.float64], heights: NDArray[np.float64], surface_m: float, layer: int,
                     resolution: float, footprint: Footprint, rule: SupportRule, hand: HandOutline | None,
                     options: dict) -> tuple[Placement, SupportedSlide | None] | None:
    """Alg. 1 on ``grid``, the surface at ``surface_m``'s, with the positions where the item may stand
    (the support rule above the floor, the hand's body clear) at the goal, the start and along the slide
    (the module docstring): the placement and its slide (None on the floor when nothing is checked);
    None when no goal is admissible."""
    if layer == 0 and hand is None:  # the paper's Alg. 1: the floor supports everywhere
        return (placement, None) if (placement := plan_item_placement(grid, resolution, footprint, **options)) else None
    circle = footprint.outline == "circle"
    standing: dict[ItemSize, NDArray[np.bool_]] = {}
    yaw_of = {footprint.item_size(yaw): yaw for yaw in footprint.orientations}

    def admissible_for(size: ItemSize) -> NDArray[np.bool_]:
        if size not in standing:
            ok = (supported_subgrids(heights, surface_m, size, resolution, rule, circle=circle) if layer > 0
                  else np.ones(_positions(grid.shape, size, resolution), dtype=bool))
            if hand is not None:
                ok &= hand_clear_subgrids(heights, surface_m, size, resolution, hand,
                                          finger_axes(circle=circle, yaw_rad=yaw_of[size]))
            standing[size] = ok
        return standing[size]

    placement = plan_item_placement(grid, resolution, footprint, admissible_for=admissible_for, **options)
    if placement is None:
        return None
    size = footprint.item_size(placement.yaw_rad)
    slide = supported_slide(grid, admissible_for(size), resolution, placement, size, circle=circle)
    if slide is None:  # the way from the start leaves the support: down at the goal, the paper's drop
        placement = replace(placement, start_cell=placement.goal_cell, start_xy=placement.goal_xy, direction=None)
        slide = SupportedSlide(placement.goal_xy, placement.goal_xy, (placement.goal_xy,))
    return placement, slide


def _positions(shape: tuple[int, int], size: ItemSize, resolution: float) -> tuple[int, int]:
    """The number of subgrid positions (rows, columns) of an item of ``size`` on a grid of ``shape``."""
    size_r, size_c = subgrid_shape(size, resolution)
    return (shape[0] - size_r + 1, shape[1] - size_c + 1)


def supported_at(supported: NDArray[np.bool_], size_rc: tuple[int, int], resolution: float,
                 center_xy: tuple[float, float]) -> bool:
    """Whether an item whose subgrid is ``size_rc`` (Dy, Dx) cells, its centre at ``center_xy`` (in B [m]),
    is supported: every subgrid position (top-left cell) next to it is inside the grid and supported
    (``supported``: :func:`~cobot_fill.strategy.support.supported_subgrids`); at a subgrid's own position,
    that one."""
    eps = 1e-6
    r = center_xy[1] / resolution - size_rc[0] / 2
    c = center_xy[0] / resolution - size_rc[1] / 2
    rows = {math.floor(r + eps), math.ceil(r - eps)}
    cols = {math.floor(c + eps), math.ceil(c - eps)}
    n_r, n_c = supported.shape
    return all(0 <= rr < n_r and 0 <= cc < n_c and bool(supported[rr, cc]) for rr in rows for cc in cols)


def supported_slide(grid: NDArray[np.float64], supported: NDArray[np.bool_], resolution: float,
                    placement: Placement, item_size: ItemSize, *, circle: bool) -> SupportedSlide | None:
    """The slide of ``placement`` on a layer's ``grid`` (1.0 where something stands above the surface)
    with the support rule along it (the module docstring): None when a position between the start and
    the goal is not supported (the goal is not admissible); else where the item stops beyond the goal, on
    what stands or at the support's edge. ``supported``: the supported subgrid positions for
    ``item_size`` (:func:`~cobot_fill.strategy.support.supported_subgrids`)."""
    size_rc = subgrid_shape(item_size, resolution)
    shape = "circle" if circle else "rectangle"
    start, goal = placement.start_xy, placement.goal_xy
    steps = max(1, math.ceil(math.dist(start, goal) / (resolution / 2) - 1e-9))
    passed = [(start[0] + (goal[0] - start[0]) * k / steps, start[1] + (goal[1] - start[1]) * k / steps)
              for k in range(steps + 1)]
    if not all(supported_at(supported, size_rc, resolution, xy) for xy in passed):
        return None
    if placement.direction is None:
        return SupportedSlide(goal, goal, tuple(passed[-1:]))

    def stands(xy: tuple[float, float]) -> bool:
        return footprint_is_free(grid, resolution, xy, item_size, free_below=0.5, shape=shape)

    def on_support(xy: tuple[float, float]) -> bool:
        return supported_at(supported, size_rc, resolution, xy)

    def slide(is_free) -> tuple[float, float]:
        return slide_until_contact(grid, resolution, goal, placement.direction, item_size, shape=shape,
                                   step_m=resolution / 2, is_free=lambda x, y: is_free((x, y)))

    contact_end = slide(stands)
    end = slide(lambda xy: stands(xy) and on_support(xy))
    beyond = max(1, math.ceil(math.dist(goal, end) / (resolution / 2) - 1e-9))
    passed += [(goal[0] + (end[0] - goal[0]) * k / beyond, goal[1] + (end[1] - goal[1]) * k / beyond)
               for k in range(1, beyond + 1)]
    return SupportedSlide(end, contact_end, tuple(passed))


__all__ = ["LayerPlacement", "Layering", "SupportedSlide", "layer_grid", "plan_on_layers", "supported_at",
           "supported_slide", "surfaces"]

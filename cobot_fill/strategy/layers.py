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
put down on the floor). The positions where the item may stand are those where both hold, and the slide
is checked, and bounded, against them on every surface: on the floor it stops where the hand's body would
meet a stack beside the item's way.

The layer rises when no surface below has an admissible goal for the item. A surface is not tried when
its layer is ``max_layers`` or more, or when the item standing on it would pass the fill height (the
wall tops, unless the box is filled above them) by more than the tolerance: then the box is full for
that item.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from cobot_fill.strategy.footprint import Footprint, check_positive, subgrid_shape
from cobot_fill.strategy.hand import HandOutline, finger_axes, hand_clear_subgrids
from cobot_fill.strategy.ideal import footprint_is_free, slide_until_contact
from cobot_fill.strategy.placement import ItemSize, Placement
from cobot_fill.strategy.rules import DEFAULT_SCORING, Penalty, Rule, plan_with_rule, scored_places
from cobot_fill.strategy.support import SupportRule, standing_above, supported_subgrids

SupportTest = Callable[[NDArray[np.float64], float, ItemSize], NDArray[np.bool_]]
"""(heights [m], surface [m], item size) -> the subgrid positions where the item may stand on that surface."""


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
    """None when nothing is checked along it (the floor without the hand's body: the paper's Alg. 1)."""


@dataclass(frozen=True)
class SupportedSlide:
    """The slide of a placement checked along its way (the module docstring), on the surface's grid: where
    the item's centre is predicted to stop (``end_xy``, in B = the grid's frame [m]) and where it would stop
    on what stands alone (``contact_end_xy``); they differ on the axes where the edge of the positions the
    item may stand at (supported, the hand's body clear) comes first: there the slide is bounded.
    ``standing``: those positions (top-left cells of subgrids of ``size_rc`` cells), for :meth:`stands_at`."""

    end_xy: tuple[float, float]
    contact_end_xy: tuple[float, float]
    standing: NDArray[np.bool_] = field(repr=False)
    size_rc: tuple[int, int]
    resolution: float

    @property
    def bounded_axes(self) -> tuple[int, ...]:
        """The axes of B (0: x, 1: y) on which the slide stops at that edge."""
        return tuple(axis for axis in (0, 1) if abs(self.end_xy[axis] - self.contact_end_xy[axis]) > 1e-6)

    @property
    def bounded(self) -> bool:
        """Whether the slide stops at that edge on some axis, before it meets what stands."""
        return bool(self.bounded_axes)

    def stands_at(self, center_xy: tuple[float, float], *, nearest: bool = False) -> bool:
        """Whether the item may stand with its centre at ``center_xy`` (in B [m]): :func:`supported_at`
        (``nearest``: at the subgrid position nearest to it, for a put-down point moved by less than the
        grid's cells, its subgrid's own)."""
        return supported_at(self.standing, self.size_rc, self.resolution, center_xy, nearest=nearest)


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
                   hand: HandOutline | None = None, support_for: SupportTest | None = None,
                   **options) -> LayerPlacement | None:
    """The placement of an item of ``footprint`` and ``item_height_m`` on the lowest surface that has an
    admissible goal for it (the module docstring); None when none has (the box is full for it).
    ``floor_grid``: the occupancy probabilities of the floor; ``heights``: the box's height map on the same
    cells [m] (NaN where unseen); ``hand``: the hand's body, which must pass over what stands at every
    position of the place, on every surface (:mod:`cobot_fill.strategy.hand`; None: not checked);
    ``support_for``: where the item may stand on a surface above the floor, (heights, surface [m], item
    size) -> the admissible subgrid positions, in place of the layering's support rule (a benchmark's
    stability rule); ``options``: :func:`~cobot_fill.strategy.rules.plan_with_rule`'s. With the scored rule
    (``rule="scored"``) every surface's best candidate competes, its score less ``scoring.height`` times its
    height over the fill height (``docs/strategy.md``, "Rules"); with the paper's, the lowest surface with a
    goal wins."""
    if np.shape(heights) != np.shape(floor_grid):
        raise ValueError(f"heights {np.shape(heights)} and floor_grid {np.shape(floor_grid)} must be on the same cells")
    rule = layering.rule
    scored = Rule(options.get("rule", Rule.PAPER)) is Rule.SCORED
    height_weight = options.get("scoring", DEFAULT_SCORING).height
    best: tuple[float, LayerPlacement] | None = None
    for surface in surfaces(heights, rule.tolerance_m):
        layer = layering.layer_of(surface)
        if layer >= layering.max_layers or not layering.fits_under_fill_height(surface, item_height_m):
            break
        grid = floor_grid if layer == 0 else layer_grid(heights, surface, rule.tolerance_m)
        found = _plan_on_surface(grid, heights, surface, layer, resolution, footprint, rule, hand, support_for,
                                 options)
        if found is None:
            continue
        placement, slide = found
        chosen = LayerPlacement(placement, surface, layer, grid, slide)
        if not scored:
            return chosen
        score = _surface_score(placement, surface, layering, height_weight)
        if best is None or score > best[0]:
            best = (score, chosen)
    return None if best is None else best[1]


def _plan_on_surface(grid: NDArray[np.float64], heights: NDArray[np.float64], surface_m: float, layer: int,
                     resolution: float, footprint: Footprint, rule: SupportRule, hand: HandOutline | None,
                     support_for: SupportTest | None, options: dict) -> tuple[Placement, SupportedSlide | None] | None:
    """Alg. 1 on ``grid``, the surface at ``surface_m``'s, with the positions where the item may stand
    (the support rule above the floor, the hand's body clear) at the goal, the start and along the slide
    (the module docstring): the placement and its slide (None on the floor when nothing is checked);
    None when no goal is admissible."""
    if layer == 0 and hand is None:  # the paper's Alg. 1: the floor supports everywhere
        return (placement, None) if (placement := plan_with_rule(grid, resolution, footprint, **options)) else None
    admissible_for, penalty_for = _surface_tests(heights, surface_m, layer, resolution, footprint, rule, hand,
                                                 support_for, options)
    placement = plan_with_rule(grid, resolution, footprint, admissible_for=admissible_for, penalty_for=penalty_for,
                               **options)
    if placement is None:
        return None
    circle = footprint.outline == "circle"
    size = footprint.item_size(placement.yaw_rad)
    slide = supported_slide(grid, admissible_for(size), resolution, placement, size, circle=circle)
    if slide is None:  # the way from the start leaves where the item may stand: down at the goal, no slide
        placement = placement.dropped_at_goal()
        slide = supported_slide(grid, admissible_for(size), resolution, placement, size, circle=circle)
    return placement, slide


def _surface_tests(heights: NDArray[np.float64], surface_m: float, layer: int, resolution: float,
                   footprint: Footprint, rule: SupportRule, hand: HandOutline | None, support_for: SupportTest | None,
                   options: dict) -> tuple[Callable[[ItemSize], NDArray[np.bool_]], Penalty | None]:
    """On the surface at ``surface_m``: where an item of each size may stand (the support rule or
    ``support_for`` above the floor, the hand's body clear), and, for the scored rule above the floor, what
    a position loses for the gaps under it (``scoring.void``)."""
    circle = footprint.outline == "circle"
    standing: dict[ItemSize, NDArray[np.bool_]] = {}
    yaw_of = {footprint.item_size(yaw): yaw for yaw in footprint.orientations}

    def admissible_for(size: ItemSize) -> NDArray[np.bool_]:
        if size not in standing:
            if support_for is not None and layer > 0:
                ok = support_for(heights, surface_m, size)
            else:
                ok = supported_subgrids(heights, surface_m, size, resolution, rule, circle=circle)  # the floor: all
            if hand is not None:
                ok &= hand_clear_subgrids(heights, surface_m, size, resolution, hand,
                                          finger_axes(circle=circle, yaw_rad=yaw_of[size]))
            standing[size] = ok
        return standing[size]

    void_weight = options.get("scoring", DEFAULT_SCORING).void
    penalty_for = None if layer == 0 or not void_weight else (
        lambda size: void_weight * gaps_under(heights, surface_m, size, resolution, rule.tolerance_m))
    return admissible_for, penalty_for


def places_on_layers(floor_grid: NDArray[np.float64], heights: NDArray[np.float64], resolution: float,
                     footprint: Footprint, item_height_m: float, layering: Layering, *, count: int,
                     hand: HandOutline | None = None, support_for: SupportTest | None = None,
                     **options) -> list[LayerPlacement]:
    """The scored rule's ``count`` best places for the item over every surface (:func:`plan_on_layers`'s
    arguments), best first, without their slides (for a lookahead: what each leaves for the next item)."""
    found: list[tuple[float, LayerPlacement]] = []
    height_weight = options.get("scoring", DEFAULT_SCORING).height
    for surface in surfaces(heights, layering.rule.tolerance_m):
        layer = layering.layer_of(surface)
        if layer >= layering.max_layers or not layering.fits_under_fill_height(surface, item_height_m):
            break
        grid = floor_grid if layer == 0 else layer_grid(heights, surface, layering.rule.tolerance_m)
        admissible_for, penalty_for = _surface_tests(heights, surface, layer, resolution, footprint, layering.rule,
                                                     hand, support_for, options)
        for placement in scored_places(grid, resolution, footprint, count=count, admissible_for=admissible_for,
                                       penalty_for=penalty_for, **options):
            found.append((_surface_score(placement, surface, layering, height_weight),
                          LayerPlacement(placement, surface, layer, grid)))
    found.sort(key=lambda k: -k[0])
    return [place for _, place in found[:count]]


def _surface_score(placement: Placement, surface_m: float, layering: Layering, height_weight: float) -> float:
    """The scored rule's score of a placement on the surface at ``surface_m``, less ``height_weight`` times
    that surface's height over the fill height."""
    return float(placement.score) - height_weight * surface_m / layering.fill_height_m


def gaps_under(heights: NDArray[np.float64], surface_m: float, item_size: ItemSize, resolution: float,
               tolerance_m: float) -> NDArray[np.float64]:
    """The share of an item's subgrid over a gap (its cells lower than ``surface_m`` by more than the
    tolerance, or unseen) at every subgrid position (top-left cell), on a surface's height map."""
    size_r, size_c = subgrid_shape(item_size, resolution)
    with np.errstate(invalid="ignore"):
        low = ~(np.asarray(heights, dtype=float) >= surface_m - tolerance_m)
    windows = np.lib.stride_tricks.sliding_window_view(low, (size_r, size_c))
    return windows.sum(axis=(2, 3)) / float(size_r * size_c)


def supported_at(supported: NDArray[np.bool_], size_rc: tuple[int, int], resolution: float,
                 center_xy: tuple[float, float], *, nearest: bool = False) -> bool:
    """Whether an item whose subgrid is ``size_rc`` (Dy, Dx) cells, its centre at ``center_xy`` (in B [m]),
    may stand there: every subgrid position (top-left cell) next to it is (``supported``, e.g.
    :func:`~cobot_fill.strategy.support.supported_subgrids`); at a subgrid's own position, that one. A
    centre nearer a wall than the subgrid's half (an item smaller than its subgrid, against the wall) takes
    the subgrid against that wall. ``nearest``: only the subgrid position nearest to the centre."""
    eps = 1e-6
    n_r, n_c = supported.shape
    if n_r == 0 or n_c == 0:
        return False
    r = min(max(center_xy[1] / resolution - size_rc[0] / 2, 0.0), n_r - 1.0)
    c = min(max(center_xy[0] / resolution - size_rc[1] / 2, 0.0), n_c - 1.0)
    if nearest:
        rows, cols = {math.floor(r + 0.5)}, {math.floor(c + 0.5)}
    else:
        rows = {math.floor(r + eps), math.ceil(r - eps)}
        cols = {math.floor(c + eps), math.ceil(c - eps)}
    return all(bool(supported[rr, cc]) for rr in rows for cc in cols)


def supported_slide(grid: NDArray[np.float64], standing: NDArray[np.bool_], resolution: float,
                    placement: Placement, item_size: ItemSize, *, circle: bool) -> SupportedSlide | None:
    """The slide of ``placement`` on the surface's ``grid`` (a layer's: 1.0 where something stands above the
    surface; the floor's occupancy probabilities) with ``standing``, the subgrid positions where the item
    may stand for ``item_size`` (the support rule, the hand's body clear), checked along it (the module
    docstring): None when a position between the start and the goal is not one of them (that slide is not
    admissible); else where the item stops beyond the goal, on what stands or at their edge. What stands
    is what the task's own prediction of a slide's end meets: cells at 0.5 and over
    (:func:`~cobot_fill.strategy.grid_geometry.expected_center_in_box`)."""
    size_rc = subgrid_shape(item_size, resolution)
    shape = "circle" if circle else "rectangle"
    start, goal = placement.start_xy, placement.goal_xy

    def on_standing(xy: tuple[float, float]) -> bool:
        return supported_at(standing, size_rc, resolution, xy)

    steps = max(1, math.ceil(math.dist(start, goal) / (resolution / 2) - 1e-9))
    if not all(on_standing((start[0] + (goal[0] - start[0]) * k / steps, start[1] + (goal[1] - start[1]) * k / steps))
               for k in range(steps + 1)):
        return None
    if placement.direction is None:
        return SupportedSlide(goal, goal, standing, size_rc, resolution)

    def stands(xy: tuple[float, float]) -> bool:
        return footprint_is_free(grid, resolution, xy, item_size, free_below=0.5, shape=shape)

    def slide(is_free) -> tuple[float, float]:
        return slide_until_contact(grid, resolution, goal, placement.direction, item_size, shape=shape,
                                   step_m=resolution / 2, is_free=lambda x, y: is_free((x, y)))

    end = slide(lambda xy: stands(xy) and on_standing(xy))
    return SupportedSlide(end, slide(stands), standing, size_rc, resolution)


__all__ = ["LayerPlacement", "Layering", "SupportTest", "SupportedSlide", "gaps_under", "layer_grid",
           "places_on_layers", "plan_on_layers", "supported_at", "supported_slide", "surfaces"]

"""Our planner on a published online 3D packing benchmark, without physics (``docs/strategy.md``, "Rules").

The setting is setting 1 of Zhao et al., "Learning Efficient Online 3D Bin Packing on Packing
Configuration Trees" (ICLR 2022), as their repository (``givenData.py``, ``pct_envs/PctDiscrete0``) has it:

- a bin of 10 x 10 x 10 units; items drawn uniformly from the 125 boxes of sides 1..5 (each side an
  integer), one at a time, known only when it arrives;
- an item may turn about the vertical (2 orientations), not tip over; it is dropped at a position and
  rests on the highest thing under it;
- stability: an item on the floor is stable; one higher up must have its centre (a box of uniform
  density) inside the convex hull of its contact with the items whose tops it rests on, shrunk by 10 %
  towards the hull's vertices' mean. Their rule goes on to carry each item's load down to the items under
  it and to check each of those in turn; ours checks the item itself only, which accepts a few positions
  theirs would not (the figure below is, if anything, kind to us).
- an episode ends at the first item that fits nowhere; its space utilisation is the items' volume over
  the bin's.

Our side: the same planner the robot uses (:func:`~cobot_fill.strategy.layers.plan_on_layers`, the rule
of ``strategy.rule``) on a perfect height map at one cell per unit, with the stability rule above as the
``support_for`` test, the hand's body not checked (no robot here), and the item put at the goal the
planner chose. Lookahead (``lookahead=1``) weighs the best :data:`LOOKAHEAD_CANDIDATES` places of this item by
what is then left for the next one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cobot_fill.jit import njit
from cobot_fill.strategy.footprint import Footprint
from cobot_fill.strategy.layers import Layering, LayerPlacement, places_on_layers, plan_on_layers
from cobot_fill.strategy.rules import Rule, Scoring
from cobot_fill.strategy.support import SupportRule

BIN = (10, 10, 10)
#: The 125 item sizes (x, y, z) of setting 1: every side 1..5.
ITEM_SET: tuple[tuple[int, int, int], ...] = tuple((x, y, z) for x in range(1, 6) for y in range(1, 6)
                                                   for z in range(1, 6))
#: The published space utilisations of setting 1 (Zhao et al. 2022, Table 1): PCT, and the best of their
#: classical heuristics (deepest-bottom-left).
PUBLISHED = {"PCT (Zhao et al. 2022)": 0.760, "deepest-bottom-left heuristic (ibid.)": 0.605}
#: The scored rule's weights here: a higher surface weighed by 1 per bin height (no hand must pass over
#: the stacks beside a place, as on the robot, whose default is 10).
BENCH_SCORING = Scoring(height=1.0)
#: With lookahead: how many of this item's best places are weighed by the next item's best.
LOOKAHEAD_CANDIDATES = 4
_HULL_SHRINK = 0.1


@njit
def _cross(o: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


@njit
def _centre_in_shrunk_hull(points: NDArray[np.float64], centre: NDArray[np.float64], shrink: float) -> bool:
    """Whether ``centre`` lies strictly inside the convex hull of ``points`` (n x 2) shrunk by ``shrink``
    towards the mean of the hull's vertices (monotone chain)."""
    order = np.argsort(points[:, 0] * 1048576.0 + points[:, 1], kind="mergesort")  # by x, then y (cells < 2**20)
    pts = points[order]
    n = pts.shape[0]
    hull = np.empty((2 * n, 2))
    k = 0
    for i in range(n):  # lower hull
        while k >= 2 and _cross(hull[k - 2], hull[k - 1], pts[i]) <= 0:
            k -= 1
        hull[k] = pts[i]
        k += 1
    lower = k + 1
    for i in range(n - 2, -1, -1):  # upper hull
        while k >= lower and _cross(hull[k - 2], hull[k - 1], pts[i]) <= 0:
            k -= 1
        hull[k] = pts[i]
        k += 1
    k -= 1  # the last point is the first
    if k < 3:
        return False
    mean = np.zeros(2)
    for i in range(k):
        mean += hull[i]
    mean /= k
    for i in range(k):
        hull[i] = hull[i] - (hull[i] - mean) * shrink
    for i in range(k):  # counter-clockwise: the centre left of every edge
        if _cross(hull[i], hull[(i + 1) % k], centre) <= 0:
            return False
    return True


@njit
def _stable_positions(heights: NDArray[np.float64], surface: float, dy: int, dx: int,
                      shrink: float) -> NDArray[np.bool_]:
    n_r, n_c = heights.shape[0] - dy + 1, heights.shape[1] - dx + 1
    out = np.zeros((max(n_r, 0), max(n_c, 0)), dtype=np.bool_)
    points = np.empty((4 * dy * dx, 2))
    centre = np.empty(2)
    for r in range(n_r):
        for c in range(n_c):
            n = 0
            top = -np.inf
            for i in range(r, r + dy):
                for j in range(c, c + dx):
                    top = max(top, heights[i, j])
                    if heights[i, j] == surface:
                        for di in range(2):
                            for dj in range(2):
                                points[n, 0] = j + dj
                                points[n, 1] = i + di
                                n += 1
            if top != surface or n == 0:
                continue  # it would rest higher, or on nothing at this surface
            if n == 4 * dy * dx:
                out[r, c] = True
                continue
            centre[0] = c + dx / 2.0
            centre[1] = r + dy / 2.0
            out[r, c] = _centre_in_shrunk_hull(points[:n], centre, shrink)
    return out


def stable_positions(heights: NDArray[np.float64], surface: float, item_size: tuple[float, float]) -> NDArray[np.bool_]:
    """Where an item of (x, y) extent ``item_size`` [cells] resting on ``surface`` is stable by the
    setting's rule (the module docstring), per subgrid position (top-left cell); 0 is the floor."""
    dx, dy = int(round(item_size[0])), int(round(item_size[1]))
    heights = np.ascontiguousarray(heights, dtype=np.float64)
    if surface == 0.0:
        return _window_max(heights, dy, dx) == 0.0
    return _stable_positions(heights, float(surface), dy, dx, _HULL_SHRINK)


def _window_max(values: NDArray[np.float64], dy: int, dx: int) -> NDArray[np.float64]:
    windows = np.lib.stride_tricks.sliding_window_view(values, (dy, dx))
    return windows.max(axis=(2, 3))


@dataclass
class Episode:
    """One packed sequence: the items placed (x, y, z extents and their corner), its utilisation, the
    planner's time [s]."""

    placed: list[tuple[int, int, int, int, int, int]]
    utilisation: float
    planner_s: float


class OnlineBin:
    """The bin's height map and the planner's view of it."""

    def __init__(self, rule: Rule | str, scoring: Scoring = BENCH_SCORING) -> None:
        self.heights = np.zeros(BIN[:2][::-1], dtype=np.float64)  # rows along y, columns along x
        self.options = dict(rule=Rule(rule), scoring=scoring)
        self.layering = Layering(float(BIN[2]), 100, 1.0, SupportRule(min_share=1.0, tolerance_m=0.5))

    def plan(self, item: tuple[int, int, int], heights: NDArray[np.float64] | None = None) -> LayerPlacement | None:
        heights = self.heights if heights is None else heights
        floor = (heights > 0).astype(np.float64)
        return plan_on_layers(floor, heights, 1.0, Footprint.rectangle(float(item[0]), float(item[1])), float(item[2]),
                              self.layering, support_for=stable_positions, **self.options)

    def places(self, item: tuple[int, int, int], count: int) -> list[LayerPlacement]:
        """The scored rule's ``count`` best places for ``item``
        (:func:`~cobot_fill.strategy.layers.places_on_layers`)."""
        floor = (self.heights > 0).astype(np.float64)
        footprint = Footprint.rectangle(float(item[0]), float(item[1]))
        return places_on_layers(floor, self.heights, 1.0, footprint, float(item[2]), self.layering, count=count,
                                support_for=stable_positions, **self.options)

    @staticmethod
    def placed(heights: NDArray[np.float64], chosen: LayerPlacement,
               item: tuple[int, int, int]) -> NDArray[np.float64]:
        """The height map with ``item`` put at ``chosen``'s goal (checked: it rests on its surface)."""
        (r, c), (dy, dx) = chosen.placement.goal_cell, chosen.placement.size_rc
        under = heights[r:r + dy, c:c + dx]
        if under.max() != chosen.surface_m or chosen.surface_m + item[2] > BIN[2]:
            raise AssertionError(f"the planner's goal {chosen} does not rest on its surface inside the bin")
        after = heights.copy()
        after[r:r + dy, c:c + dx] = chosen.surface_m + item[2]
        return after


def pack_sequence(rule: Rule | str, rng: np.random.Generator, *, lookahead: int = 0,
                  scoring: Scoring = BENCH_SCORING) -> Episode:
    """Pack items drawn from :data:`ITEM_SET` by ``rng`` until one fits nowhere (the module docstring);
    ``lookahead`` 0 or 1: the next item is known when this one is placed (it is drawn in advance)."""
    if lookahead not in (0, 1):
        raise ValueError(f"lookahead must be 0 or 1, got {lookahead}")
    bin_ = OnlineBin(rule, scoring)
    queue = [ITEM_SET[int(rng.integers(len(ITEM_SET)))] for _ in range(1 + lookahead)]
    placed: list[tuple[int, int, int, int, int, int]] = []
    spent = 0.0
    while True:
        item = queue.pop(0)
        queue.append(ITEM_SET[int(rng.integers(len(ITEM_SET)))])
        t0 = time.perf_counter()
        chosen = bin_.plan(item) if not lookahead else _plan_ahead(bin_, item, queue[0])
        spent += time.perf_counter() - t0
        if chosen is None:
            break
        bin_.heights = OnlineBin.placed(bin_.heights, chosen, item)
        (r, c), (dy, dx) = chosen.placement.goal_cell, chosen.placement.size_rc
        placed.append((dx, dy, item[2], c, r, int(chosen.surface_m)))
    volume = sum(x * y * z for x, y, z, *_ in placed)
    return Episode(placed, volume / float(np.prod(BIN)), spent)


def _plan_ahead(bin_: OnlineBin, item: tuple[int, int, int], following: tuple[int, int, int]) -> LayerPlacement | None:
    """Of this item's :data:`LOOKAHEAD_CANDIDATES` best places, the one that leaves the next item the best
    place: the sum of both scores (a next item that fits nowhere scores -2)."""
    best: tuple[float, LayerPlacement] | None = None
    for chosen in bin_.places(item, LOOKAHEAD_CANDIDATES):
        then = bin_.plan(following, OnlineBin.placed(bin_.heights, chosen, item))
        total = _score(chosen, bin_) + (-2.0 if then is None else _score(then, bin_))
        if best is None or total > best[0]:
            best = (total, chosen)
    return None if best is None else best[1]


def _score(chosen: LayerPlacement, bin_: OnlineBin) -> float:
    return float(chosen.placement.score) - bin_.options["scoring"].height * chosen.surface_m / BIN[2]


__all__ = ["BENCH_SCORING", "BIN", "ITEM_SET", "LOOKAHEAD_CANDIDATES", "PUBLISHED", "Episode", "OnlineBin",
           "pack_sequence", "stable_positions"]

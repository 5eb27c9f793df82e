"""Online placing rules behind one interface (``docs/strategy.md``, "Rules"): where the next item goes.

- ``paper``: Alg. 1 as the paper has it (:func:`~cobot_fill.strategy.placement.plan_item_placement`): the
  first empty subgrid in scan order, a rectangle's two orientations tried in turn, the earlier goal kept.
- ``scored``: every empty admissible subgrid position of every orientation is a candidate, scored by
  :func:`goal_scores`; the best goal for which Alg. 1's start search finds a start to slide from wins (of
  the :data:`STARTS_TRIED` best, the first with a start; none with one: the best, put down at its goal).
  The start is Alg. 1's for that goal, with the same options, so the robot can execute what is chosen.

A candidate's score (higher is better):

``contact * C - waste * W - corner * (row + column) / (rows + columns)``

- C: the share of the subgrid's side cells against a wall or an item (a disc's: of its 4 sides touching
  one, at one point either way);
- W: the free cells left trapped between its sides and what stands, in gaps narrower than
  ``min_gap_cells``, per cell of the item (a disc's gaps of one cell are not counted: beside a disc the
  corner cells of its subgrid stay free whatever stands there);
- rows and columns: of the subgrid positions (the pull to the origin corner, where the paper's scan begins).

A gap is measured per row or column from each side of the subgrid to the next blocked cell; a gap of
g cells with 0 < g < ``min_gap_cells`` counts g cells. Ties go to the earlier position in scan order,
then the earlier orientation. On a box filled in layers the candidates of every surface compete, their
score less ``height * surface / fill height`` (:func:`~cobot_fill.strategy.layers.plan_on_layers`).
Pure numpy: no simulator, no perception.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from enum import StrEnum
from itertools import islice

import numpy as np
from numpy.typing import NDArray

from cobot_fill.strategy.footprint import Footprint
from cobot_fill.strategy.placement import (
    ItemSize,
    Placement,
    _window_rect_sums,
    fits_grid,
    plan_item_placement,
    plan_placement,
    validate_grid,
)

Penalty = Callable[[ItemSize], NDArray[np.float64]]
"""item size -> what each of its subgrid positions (by top-left cell) loses of its score."""

#: How many of the best candidates the start search is asked about before the best is put down at its goal.
STARTS_TRIED = 6


class Rule(StrEnum):
    """The online placing rule (``strategy.rule``)."""

    PAPER = "paper"
    SCORED = "scored"


@dataclass(frozen=True)
class Scoring:
    """The weights of the scored rule (the module docstring)."""

    contact: float = 1.0
    waste: float = 1.0
    corner: float = 0.3
    """The pull towards the box's origin corner, where the paper's scan begins: a candidate loses this much
    times (row + column) / (rows + columns) of its position (the bottom-left of deepest-bottom-left; in a box
    of equal discs it keeps the rows the scan would make)."""
    height: float = 10.0
    """On a box filled in layers: how much a candidate loses per fill height it stands above the floor. The
    default makes the lowest surface with a place win, as the paper's layering does: the robot's hand must
    pass over the stacks beside a place, and a carton put on a layer first shuts the floor beside it
    (``tools/bench_packing.py``, without a hand, weighs it 1)."""
    void: float = 1.0
    """On a box filled in layers: how much a candidate loses per share of its footprint over a gap (cells
    lower than its surface: room under it lost for good)."""
    min_gap_cells: int | None = None
    """A gap narrower than this many cells is trapped; None: the item's own smaller side (Dy or Dx)."""

    def __post_init__(self) -> None:
        for name in ("contact", "waste", "corner", "height", "void"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"Scoring.{name} must be a finite number >= 0, got {value}")
        if self.min_gap_cells is not None and self.min_gap_cells < 1:
            raise ValueError(f"Scoring.min_gap_cells must be >= 1, got {self.min_gap_cells}")


#: The scored rule's default weights.
DEFAULT_SCORING = Scoring()


def _padded(values: NDArray[np.int64], border: int) -> NDArray[np.int64]:
    """``values`` inside a one-cell border of ``border`` (numpy.pad, without its overhead)."""
    out = np.full((values.shape[0] + 2, values.shape[1] + 2), border, dtype=np.int64)
    out[1:-1, 1:-1] = values
    return out


def _free_runs(free: NDArray[np.bool_]) -> NDArray[np.int64]:
    """runs[i, j]: how many free cells end at row i of column j, counted upwards (0 when (i, j) is blocked)."""
    runs = np.zeros(free.shape, dtype=np.int64)
    for i in range(free.shape[0]):
        runs[i] = np.where(free[i], (runs[i - 1] if i else 0) + 1, 0)
    return runs


def _trapped(free: NDArray[np.bool_], min_gap: int, least: int) -> tuple[NDArray[np.int64], ...]:
    """Per cell, the gap it opens onto, when trapped (``least`` <= g < ``min_gap``, else 0): the free cells
    from it to the next blocked cell or wall, upwards (-y), downwards (+y), leftwards (-x) and rightwards
    (+x)."""
    def trapped(runs: NDArray[np.int64]) -> NDArray[np.int64]:
        return np.where((runs >= least) & (runs < min_gap), runs, 0)

    up = trapped(_free_runs(free))
    down = trapped(_free_runs(free[::-1])[::-1])
    left = trapped(_free_runs(free.T).T)
    right = trapped(_free_runs(free.T[::-1])[::-1].T)
    return up, down, left, right


def goal_scores(blocked: NDArray[np.bool_], empty: NDArray[np.bool_], size_rc: tuple[int, int],
                scoring: Scoring = DEFAULT_SCORING, *, circle: bool = False) -> NDArray[np.float64]:
    """The score (the module docstring) of every subgrid position of ``size_rc`` (Dy, Dx) cells by its
    top-left cell; -inf where ``empty`` is False. ``blocked``: the grid's cells that hold something.
    ``circle``: a disc touches what stands beside a side at one point, a wall or a neighbour alike: its
    contact is the share of its 4 sides with anything blocked beside them."""
    dy, dx = size_rc
    n_r, n_c = empty.shape
    if blocked.shape != (n_r + dy - 1, n_c + dx - 1):
        raise ValueError(f"empty {empty.shape} does not match blocked {blocked.shape} for a {dy} x {dx} subgrid")
    walled = _padded(blocked.astype(np.int64), 1)
    rows = _window_rect_sums(walled, 1, dx)
    cols = _window_rect_sums(walled, dy, 1)
    sides = (rows[:n_r, 1:1 + n_c], rows[dy + 1:dy + 1 + n_r, 1:1 + n_c], cols[1:1 + n_r, :n_c],
             cols[1:1 + n_r, dx + 1:dx + 1 + n_c])
    if circle:
        contact = sum((side > 0).astype(float) for side in sides) / 4.0
    else:
        contact = sum(sides) / (2.0 * (dx + dy))
    min_gap = scoring.min_gap_cells or min(dy, dx)
    # Beside a disc, the cells of its subgrid's corners stay free whatever stands there: not room lost.
    up, down, left, right = (_padded(t, 0) for t in _trapped(~blocked, min_gap, 2 if circle else 1))
    # The gap a side opens onto is read on the row (column) just outside it, in the padded frame.
    waste = (_window_rect_sums(up, 1, dx)[:n_r, 1:1 + n_c]
             + _window_rect_sums(down, 1, dx)[dy + 1:dy + 1 + n_r, 1:1 + n_c]
             + _window_rect_sums(left, dy, 1)[1:1 + n_r, :n_c]
             + _window_rect_sums(right, dy, 1)[1:1 + n_r, dx + 1:dx + 1 + n_c])
    rows_cols = np.add.outer(np.arange(n_r), np.arange(n_c)) / float(n_r + n_c)
    score = scoring.contact * contact - scoring.waste * waste / float(dx * dy) - scoring.corner * rows_cols
    return np.where(empty, score, -np.inf)


def _candidates(probabilities: NDArray[np.float64], resolution: float, footprint: Footprint,
                admissible_for: Callable[[ItemSize], NDArray[np.bool_]] | None, free_below: float,
                scoring: Scoring, penalty_for: Penalty | None) -> list[tuple[float, int, int, int, float]]:
    """Every empty admissible goal of every orientation: (score, row, column, orientation index, yaw),
    best first (ties: scan order, then orientation)."""
    found = []
    for index, yaw in enumerate(footprint.orientations):
        size = footprint.item_size(yaw)
        if not fits_grid(probabilities, resolution, size):
            continue
        grid, size_rc = validate_grid(probabilities, resolution, size, free_below)
        blocked = ~(grid < free_below)
        empty = _window_rect_sums(blocked, *size_rc) == 0
        if admissible_for is not None:
            empty &= admissible_for(size)
        scores = goal_scores(blocked, empty, size_rc, scoring, circle=footprint.outline == "circle")
        if penalty_for is not None:
            scores = scores - penalty_for(size)
        for r, c in zip(*np.nonzero(empty), strict=True):
            found.append((float(scores[r, c]), int(r), int(c), index, yaw))
    found.sort(key=lambda k: (-k[0], k[1], k[2], k[3]))
    return found


def _placements(probabilities: NDArray[np.float64], resolution: float, footprint: Footprint,
                admissible_for: Callable[[ItemSize], NDArray[np.bool_]] | None, scoring: Scoring,
                penalty_for: Penalty | None, options: dict) -> Iterator[Placement]:
    """The candidates best first (:func:`_candidates`), each as a placement with Alg. 1's start for its goal
    and its ``score`` and yaw set. ``options``: :func:`~cobot_fill.strategy.placement.plan_placement`'s
    (the paper rule's goal policy and push-back, and the rule itself, are not used)."""
    options = {k: v for k, v in options.items() if k not in ("goal_policy", "push_back_cells", "rule")}
    free_below = float(options.get("free_below", 0.2))
    for score, r, c, _, yaw in _candidates(probabilities, resolution, footprint, admissible_for, free_below, scoring,
                                           penalty_for):
        size = footprint.item_size(yaw)
        admissible = None if admissible_for is None else admissible_for(size)
        placement = plan_placement(probabilities, resolution, size, admissible=admissible, goal_cell=(r, c), **options)
        yield replace(placement, yaw_rad=yaw, score=score)


def plan_scored(probabilities: NDArray[np.float64], resolution: float, footprint: Footprint, *,
                admissible_for: Callable[[ItemSize], NDArray[np.bool_]] | None = None,
                scoring: Scoring = DEFAULT_SCORING, penalty_for: Penalty | None = None, **options) -> Placement | None:
    """The scored rule (the module docstring): the placement, its ``score`` set; None when no orientation
    has an empty admissible goal. ``penalty_for``: what each subgrid position of an item size loses besides
    (a layer's gaps under it); ``options``: :func:`~cobot_fill.strategy.placement.plan_placement`'s (its
    goal policy and push-back are the paper rule's and are not used)."""
    tried = list(islice(_placements(probabilities, resolution, footprint, admissible_for, scoring, penalty_for,
                                    options), STARTS_TRIED))
    return next((p for p in tried if p.direction is not None), tried[0] if tried else None)


def scored_places(probabilities: NDArray[np.float64], resolution: float, footprint: Footprint, *, count: int,
                  admissible_for: Callable[[ItemSize], NDArray[np.bool_]] | None = None,
                  scoring: Scoring = DEFAULT_SCORING, penalty_for: Penalty | None = None, **options) -> list[Placement]:
    """The scored rule's ``count`` best goals (fewer when fewer are free), best first, each with Alg. 1's
    start for it (:func:`plan_scored`'s arguments)."""
    return list(islice(_placements(probabilities, resolution, footprint, admissible_for, scoring, penalty_for,
                                   options), count))


def plan_with_rule(probabilities: NDArray[np.float64], resolution: float, footprint: Footprint, *,
                   rule: Rule | str = Rule.PAPER, scoring: Scoring = DEFAULT_SCORING,
                   admissible_for: Callable[[ItemSize], NDArray[np.bool_]] | None = None,
                   penalty_for: Penalty | None = None, **options) -> Placement | None:
    """The placement of an item of ``footprint`` by ``rule`` (the module docstring); ``options`` are
    :func:`~cobot_fill.strategy.placement.plan_placement`'s."""
    if Rule(rule) is Rule.PAPER:
        return plan_item_placement(probabilities, resolution, footprint, admissible_for=admissible_for, **options)
    return plan_scored(probabilities, resolution, footprint, admissible_for=admissible_for, scoring=scoring,
                       penalty_for=penalty_for, **options)


__all__ = ["DEFAULT_SCORING", "STARTS_TRIED", "Penalty", "Rule", "Scoring", "goal_scores", "plan_scored",
           "plan_with_rule", "scored_places"]

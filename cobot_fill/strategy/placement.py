"""Items placing strategy (paper Alg. 1), made exact (``docs/strategy.md``), and beyond.

- D = ceil(d / res). Scan r = 0..rows-D, c = 0..cols-D in that order; the first D x D subgrid whose
  cells all have OP < ``free_below`` (0.2) is the goal. None empty: the box is full (return None).
- Border grids: the 8 D x D subgrids offset by (dr, dc) in {-D, 0, D}^2 \\ (0, 0), in the order
  :data:`BORDER_ORDER`; those fully inside the grid and empty are candidates (the list is rebuilt for
  every goal: the paper's pseudo-code forgets to reset it).
- Weight of a candidate: the sum of OP over the ring of cells just outside it, cells outside the grid
  counting 1.0 (that is what makes the paper's iteration 1 pick the diagonal start). Lowest weight wins;
  ties go to the earlier one in :data:`BORDER_ORDER`.
- No candidate: start = goal and ``direction`` is None (a peg-in-hole drop).
- Centres: a subgrid at (r, c) has its centre at x = (c + D/2) res, y = (r + D/2) res.

Rectangular footprints (cartons): the subgrid is Dy x Dx cells (rows x columns), the border grids are
offset by (dr Dy, dc Dx), and everything above holds with D read per axis. :func:`plan_item_placement`
tries a footprint's orientations in their stated order (:attr:`Footprint.orientations`: length along B's x,
then along B's y) and keeps the one whose goal comes first in the paper's scan order, the earlier
orientation on a tie.

Two implementations with identical results: :func:`plan_placement_reference` mirrors the paper's loops
and is the test oracle; :func:`plan_placement` (summed-area tables) is used at run time. Ring weights
are summed with ``math.fsum`` in both, so equal rings give bit-identical weights and ties break alike.

Beyond the paper (each selectable and off by default here; the task turns ``clear_sweep`` on through
``additions.clear_sweep``, ``docs/additions.md``):

- ``goal_policy="contact"``: among all empty goal subgrids, the one with the most blocked ring cells
  (occupied, or outside the grid: walls) wins, ties by scan order: a deepest-bottom-left-fill style score
  that packs tighter than the first empty subgrid in scan order.
- ``clear_sweep``: only starts from which the item reaches the goal without crossing occupied cells
  (the paper's weights can pick a diagonal start past a neighbour, and the slide then shoves it); when
  no candidate is clear, start = goal (the peg-in-hole drop the paper makes when it has no candidate),
  not a slide through a neighbour.
- ``start_offset_m``: the start may be further than one D from the goal, up to this distance between
  the centres, when the start subgrid and every subgrid on the way to the adjacent position are empty; this is
  the paper's human-inspired safety margin (0.05 m with eyes open, 0.16 m blindfolded) made a function
  of perception uncertainty. The largest feasible offset is used in each direction.
- ``near_start``: with no border grid free (or, with ``clear_sweep``, none clear), a start nearer than
  one subgrid, overlapping the goal, on its +x or +y side, as far from it as the free cells allow: the
  item is still slid into contact instead of being dropped at the goal.
- ``push_back_cells`` (scan order only): a goal subgrid that a displaced neighbour overlaps by at most
  this many rows (columns) on its -y (-x) side counts as free when the rows (columns) behind that
  neighbour, one subgrid further on, are free and the subgrid on the opposite side is an empty start; the
  straight slide from there pushes the neighbour back (:func:`_push_back_goals`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from cobot_fill.strategy.footprint import Footprint, check_positive, subgrid_shape, subgrid_size

#: The 8 border directions, as multiples of the offset, in the tie-breaking order of the module docstring.
BORDER_ORDER: tuple[tuple[int, int], ...] = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))

#: The directions a near start (``near_start``) may lie in from the goal: +x and +y only, so that the
#: slide ends against the goal's -x and -y sides, which the scan order fills first (from -x, the slide
#: would shove whatever stands unbacked on the goal's +x side).
NEAR_START_ORDER: tuple[tuple[int, int], ...] = ((0, 1), (1, 0), (1, 1))

ItemSize = float | tuple[float, float]
"""A footprint for Alg. 1: a circle's diameter or a square's side [m], or the (x, y) extent in B of an
axis-aligned rectangle [m]."""


class GoalPolicy(StrEnum):
    """How the goal subgrid is chosen among the empty ones."""

    SCAN = "scan"
    """The paper: the first empty subgrid in row-major scan order from cell (0, 0)."""
    CONTACT = "contact"
    """The empty subgrid with the most blocked ring cells (items or walls); ties by scan order."""


@dataclass(frozen=True)
class Placement:
    """Where to put an item: goal and start subgrids (top-left cells (r, c)), their centres in the grid
    frame [m], the unit 2-vector (x, y) from start to goal (None when start == goal), the subgrids'
    size and the item's yaw in B (0: its length along B's x; pi/2: along B's y)."""

    goal_cell: tuple[int, int]
    start_cell: tuple[int, int]
    goal_xy: tuple[float, float]
    start_xy: tuple[float, float]
    direction: tuple[float, float] | None
    size_rc: tuple[int, int]
    """(Dy, Dx): rows and columns of both subgrids."""
    yaw_rad: float = 0.0
    score: float | None = None
    """The scored rule's score of the goal (:mod:`cobot_fill.strategy.rules`); None: the paper's rule."""

    def dropped_at_goal(self) -> Placement:
        """This placement without its slide: start = goal, no direction (the paper's drop when it has no
        start; the peg-in-hole baseline)."""
        return replace(self, start_cell=self.goal_cell, start_xy=self.goal_xy, direction=None)

    @property
    def size_cells(self) -> int:
        """D, the side of a square subgrid (ValueError for a rectangular one: use :attr:`size_rc`)."""
        if self.size_rc[0] != self.size_rc[1]:
            raise ValueError(f"the subgrid is {self.size_rc[0]} x {self.size_rc[1]} cells, not square: use size_rc")
        return self.size_rc[0]


def fits_grid(probabilities: NDArray[np.float64], resolution: float, item_size: ItemSize) -> bool:
    """Whether the subgrid of ``item_size`` fits inside the grid at all (an orientation that does not, e.g. a
    carton turned along a box's short side, has no goal; the other orientation may)."""
    rows, cols = subgrid_shape(item_size, check_positive(resolution, "resolution"))
    return rows <= np.shape(probabilities)[0] and cols <= np.shape(probabilities)[1]


def validate_grid(probabilities: NDArray[np.float64], resolution: float, item_size: ItemSize,
                  free_below: float) -> tuple[NDArray[np.float64], tuple[int, int]]:
    """Check the inputs; return the grid as a float array and (Dy, Dx). Raises ValueError naming the
    argument."""
    if not isinstance(probabilities, np.ndarray) or probabilities.ndim != 2:
        raise ValueError("probabilities must be a 2-D numpy array")
    grid = probabilities.astype(float, copy=False)
    if grid.size == 0:
        raise ValueError("probabilities must not be empty")
    if not np.all(np.isfinite(grid)) or grid.min() < 0.0 or grid.max() > 1.0:
        raise ValueError("probabilities must be finite and within [0, 1]")
    resolution = check_positive(resolution, "resolution")
    size = subgrid_shape(item_size, resolution)
    if not (math.isfinite(free_below) and 0.0 < free_below <= 1.0):
        raise ValueError(f"free_below must be in (0, 1], got {free_below}")
    rows, cols = grid.shape
    if size[0] > rows or size[1] > cols:
        raise ValueError(f"item_size: the item spans {size[0]} x {size[1]} cells, larger than the {rows} x {cols} "
                         "grid")
    return grid, size


def _as_rc(size: int | tuple[int, int]) -> tuple[int, int]:
    return (size, size) if isinstance(size, (int, np.integer)) else (int(size[0]), int(size[1]))


def subgrid_center(cell: tuple[int, int], size: int | tuple[int, int], resolution: float) -> tuple[float, float]:
    """(x, y) [m] of the centre of the subgrid whose top-left cell is (r, c); ``size``: D or (Dy, Dx)."""
    r, c = cell
    size_r, size_c = _as_rc(size)
    return ((c + size_c / 2) * resolution, (r + size_r / 2) * resolution)


def _make_placement(goal: tuple[int, int], start: tuple[int, int], size: tuple[int, int],
                    resolution: float) -> Placement:
    goal_xy = subgrid_center(goal, size, resolution)
    start_xy = subgrid_center(start, size, resolution)
    dx, dy = goal_xy[0] - start_xy[0], goal_xy[1] - start_xy[1]
    norm = math.hypot(dx, dy)
    direction = None if start == goal else (dx / norm, dy / norm)
    return Placement(goal, start, goal_xy, start_xy, direction, size)


# ----- the reference: the paper's loops, literally -----

def _empty_grid_loops(grid: NDArray[np.float64], r: int, c: int, size: tuple[int, int], free_below: float) -> bool:
    for i in range(r, r + size[0]):
        for j in range(c, c + size[1]):
            if not grid[i, j] < free_below:
                return False
    return True


def _outer_cells_op_loops(grid: NDArray[np.float64], r: int, c: int, size: tuple[int, int]) -> float:
    rows, cols = grid.shape
    values = []
    for i in range(r - 1, r + size[0] + 1):
        for j in range(c - 1, c + size[1] + 1):
            if r <= i < r + size[0] and c <= j < c + size[1]:
                continue  # inside the subgrid, not on its ring
            values.append(float(grid[i, j]) if 0 <= i < rows and 0 <= j < cols else 1.0)
    return math.fsum(values)


def plan_placement_reference(probabilities: NDArray[np.float64], resolution: float, item_size: ItemSize, *,
                             free_below: float = 0.2, admissible: NDArray[np.bool_] | None = None
                             ) -> Placement | None:
    """Alg. 1 with the paper's loops (the module docstring); the oracle of :func:`plan_placement`."""
    grid, size = validate_grid(probabilities, resolution, item_size, free_below)
    rows, cols = grid.shape
    _check_admissible(admissible, (rows - size[0] + 1, cols - size[1] + 1))

    def free(r: int, c: int) -> bool:
        return _empty_grid_loops(grid, r, c, size, free_below) and (admissible is None or bool(admissible[r, c]))

    for r in range(rows - size[0] + 1):
        for c in range(cols - size[1] + 1):
            if not free(r, c):
                continue
            candidates: list[tuple[float, tuple[int, int]]] = []  # reset for every goal
            for dr, dc in BORDER_ORDER:
                rs, cs = r + dr * size[0], c + dc * size[1]
                inside = 0 <= rs <= rows - size[0] and 0 <= cs <= cols - size[1]
                if inside and free(rs, cs):
                    candidates.append((_outer_cells_op_loops(grid, rs, cs, size), (rs, cs)))
            start = (r, c)
            if candidates:
                best = candidates[0]
                for candidate in candidates[1:]:
                    if candidate[0] < best[0]:  # strict: ties keep the earlier one
                        best = candidate
                start = best[1]
            return _make_placement((r, c), start, size, resolution)
    return None


def _check_admissible(admissible: NDArray[np.bool_] | None, shape: tuple[int, int]) -> None:
    if admissible is not None and np.shape(admissible) != shape:
        raise ValueError(f"admissible must have one entry per subgrid position, {shape}, got {np.shape(admissible)}")


# ----- the fast implementation -----

def _ring_weight(padded: NDArray[np.float64], r: int, c: int, size: tuple[int, int]) -> float:
    """Sum of OP on the ring around the subgrid at (r, c); ``padded`` is the grid with a 1-cell border
    of 1.0 (cells outside the grid)."""
    block = padded[r:r + size[0] + 2, c:c + size[1] + 2]
    return math.fsum(np.concatenate([block[0], block[-1], block[1:-1, 0], block[1:-1, -1]]).tolist())


def _push_back_goals(blocked: NDArray[np.bool_], empty: NDArray[np.bool_], size: tuple[int, int],
                     push_cells: int) -> dict[tuple[int, int], tuple[int, int]]:
    """Goals whose subgrid a displaced neighbour overlaps by at most ``push_cells`` rows (columns) on its
    -y (-x) side, with room behind that neighbour to be pushed back (the ``push_cells`` rows (columns)
    one subgrid further on free and inside the grid) and an empty start on the opposite side: goal ->
    start. The straight slide from there pushes the neighbour home (``additions.push_back``)."""
    found: dict[tuple[int, int], tuple[int, int]] = {}
    for transpose in (False, True):  # -y: rows, then -x: columns
        mask = blocked.T if transpose else blocked
        free_start = empty.T if transpose else empty
        along, across = (size[1], size[0]) if transpose else size  # the subgrid in the (maybe) transposed grid
        rows, cols = mask.shape
        for k in range(1, min(push_cells, along - 1) + 1):
            rest = _window_rect_sums(mask, along - k, across) == 0  # rows r+k.. r+along-1 free
            band = _window_rect_sums(mask, k, across) > 0  # rows r.. r+k-1 hold something
            for r in range(along, rows - 2 * along + 1):  # room behind: rows r-along.. r-along+k-1
                for c in range(cols - across + 1):
                    if not (band[r, c] and rest[r + k, c] and free_start[r + along, c]):
                        continue
                    if mask[r - along:r - along + k, c:c + across].any():
                        continue
                    goal, start = ((c, r), (c, r + along)) if transpose else ((r, c), (r + along, c))
                    found.setdefault(goal, start)
    return found


def _window_rect_sums(mask: NDArray[np.bool_] | NDArray[np.int64], height: int, width: int) -> NDArray[np.int64]:
    """Number of True cells (or sum of integer values) in every height x width window, indexed by its
    top-left cell."""
    sat = np.zeros((mask.shape[0] + 1, mask.shape[1] + 1), dtype=np.int64)
    np.cumsum(mask, axis=0, out=sat[1:, 1:])
    np.cumsum(sat[1:, 1:], axis=1, out=sat[1:, 1:])
    return sat[height:, width:] - sat[:-height, width:] - sat[height:, :-width] + sat[:-height, :-width]


def _extra_offset_cells(size: tuple[int, int], dr: int, dc: int, start_offset_m: float, resolution: float) -> int:
    """How many cells further than one subgrid a start may lie in direction (dr, dc): the fewest k with
    the centres' distance, |(dr (Dy + k), dc (Dx + k))| res, reaching ``start_offset_m`` (rounded up, as
    D is); 0 when one subgrid is already as far."""
    if size[0] == size[1]:  # the same as the loop below, in closed form
        return max(0, subgrid_size(start_offset_m / math.hypot(dr, dc), resolution) - size[0])
    reach = start_offset_m / resolution * (1.0 - 1e-9)
    k = 0
    while math.hypot(dr * (size[0] + k), dc * (size[1] + k)) < reach:
        k += 1
    return k


def _sweep_cells(r: int, c: int, offset_r: int, offset_c: int) -> list[tuple[int, int]]:
    """The subgrids an item passes, cell by cell, from its start (offset_r, offset_c) cells away to the
    goal at (r, c): for a rectangle on a diagonal, the cells either side of the straight line."""
    steps = max(abs(offset_r), abs(offset_c))
    cells = []
    for t in range(1, steps):
        fr, fc = offset_r * t / steps, offset_c * t / steps
        for rr in {math.floor(fr), math.ceil(fr)}:
            for cc in {math.floor(fc), math.ceil(fc)}:
                cells.append((r + rr, c + cc))
    return cells


def plan_placement(probabilities: NDArray[np.float64], resolution: float, item_size: ItemSize, *,
                   free_below: float = 0.2, goal_policy: GoalPolicy | str = GoalPolicy.SCAN,
                   start_offset_m: float | None = None, clear_sweep: bool = False,
                   push_back_cells: int = 0, near_start: bool = False,
                   admissible: NDArray[np.bool_] | None = None,
                   goal_cell: tuple[int, int] | None = None) -> Placement | None:
    """Alg. 1 (the module docstring): the goal and start subgrids for an item of size ``item_size``.

    ``probabilities``: occupancy probabilities (rows along the box's y, columns along its x);
    ``resolution`` [m/cell]; ``item_size``: the diameter of a circular item or the side of a square one
    [m], or the (x, y) extent in B of a rectangular one [m]. Returns None when no subgrid is empty (the
    box is full). ``goal_policy`` and ``start_offset_m`` select the behaviours beyond the paper (see the
    module docstring); ``clear_sweep`` keeps only start candidates from which the item's footprint, moved
    cell by cell to the goal, crosses no occupied cell (a diagonal start past a neighbour would push it);
    with none clear the item goes down at the goal (start = goal). ``push_back_cells``: see the module
    docstring (0: off). ``near_start``: with no border grid to start from, a start nearer than one,
    overlapping the goal (:func:`_nearest_start`), so that the item still slides into place.
    ``admissible`` (one entry per subgrid position, by top-left cell): only these may be the goal or the
    start (a layer's supported positions, :func:`~cobot_fill.strategy.support.supported_subgrids`); None:
    all. ``goal_cell``: the goal a rule chose (:mod:`cobot_fill.strategy.rules`; it must be empty and
    admissible), the start found for it as above; None: ``goal_policy``'s.
    """
    grid, size = validate_grid(probabilities, resolution, item_size, free_below)
    policy = GoalPolicy(goal_policy)
    rows, cols = grid.shape
    blocked = ~(grid < free_below)
    empty = _window_rect_sums(blocked, *size) == 0  # empty[r, c]: the subgrid at (r, c) is free
    _check_admissible(admissible, empty.shape)
    if admissible is not None:
        empty &= admissible
    pushed = _push_back_goals(blocked, empty, size, push_back_cells) if push_back_cells and goal_cell is None else {}
    if not empty.any() and not (pushed and policy is GoalPolicy.SCAN):
        return None
    if goal_cell is not None:
        if not empty[goal_cell]:
            raise ValueError(f"goal_cell {goal_cell} is not an empty admissible subgrid position")
        flat = goal_cell[0] * empty.shape[1] + goal_cell[1]
    elif policy is GoalPolicy.SCAN:
        flat = int(np.argmax(empty)) if empty.any() else empty.size
        first_pushed = min(pushed, default=None)
        if first_pushed is not None and (not empty.any() or first_pushed < divmod(flat, cols - size[1] + 1)):
            return _make_placement(first_pushed, pushed[first_pushed], size, resolution)
    else:
        ring_blocked = _window_rect_sums(np.pad(blocked, 1, constant_values=True), size[0] + 2, size[1] + 2)
        flat = int(np.argmax(np.where(empty, ring_blocked, -1)))
    r, c = divmod(flat, cols - size[1] + 1)

    if start_offset_m is not None:
        start_offset_m = check_positive(start_offset_m, "start_offset_m")
    padded = np.pad(grid, 1, constant_values=1.0)
    best: tuple[float, tuple[int, int]] | None = None
    best_clear: tuple[float, tuple[int, int]] | None = None
    n_r, n_c = empty.shape
    for dr, dc in BORDER_ORDER:
        extra = 0 if start_offset_m is None else _extra_offset_cells(size, dr, dc, start_offset_m, resolution)
        start = _farthest_free_start(empty, r, c, dr, dc, size, extra)
        if start is None:
            continue
        weight = _ring_weight(padded, start[0], start[1], size)
        if best is None or weight < best[0]:
            best = (weight, start)
        if clear_sweep and (best_clear is None or weight < best_clear[0]) and _clear_path(
                empty, r, c, dr * size[0], dc * size[1]):
            best_clear = (weight, start)
    if clear_sweep:
        best = best_clear
    if best is None and near_start:
        best = _nearest_start(empty, padded, r, c, size, clear_sweep)
    return _make_placement((r, c), (r, c) if best is None else best[1], size, resolution)


def _clear_path(empty: NDArray[np.bool_], r: int, c: int, offset_r: int, offset_c: int) -> bool:
    """Whether every subgrid between a start (offset_r, offset_c) cells from the goal at (r, c) and the
    goal is inside the grid and empty."""
    n_r, n_c = empty.shape
    return all(0 <= rr < n_r and 0 <= cc < n_c and empty[rr, cc] for rr, cc in _sweep_cells(r, c, offset_r, offset_c))


def _nearest_start(empty: NDArray[np.bool_], padded: NDArray[np.float64], r: int, c: int, size: tuple[int, int],
                   clear_sweep: bool) -> tuple[float, tuple[int, int]] | None:
    """``near_start``: the start nearer than a border grid, overlapping the goal, at the largest fraction
    k / n (n = max(Dy, Dx), k = n - 1 .. 1) of a border grid's offset at which a start in one of the
    directions :data:`NEAR_START_ORDER` is inside and empty (and, with ``clear_sweep``, its way to the goal
    clear); of those at that fraction, the lowest ring weight, ties to the earlier direction."""
    n_r, n_c = empty.shape
    n = max(size)
    for k in range(n - 1, 0, -1):
        best: tuple[float, tuple[int, int]] | None = None
        for dr, dc in NEAR_START_ORDER:
            offset_r, offset_c = math.floor(dr * size[0] * k / n + 0.5), math.floor(dc * size[1] * k / n + 0.5)
            rs, cs = r + offset_r, c + offset_c
            if (offset_r, offset_c) == (0, 0) or not (0 <= rs < n_r and 0 <= cs < n_c) or not empty[rs, cs]:
                continue
            if clear_sweep and not _clear_path(empty, r, c, offset_r, offset_c):
                continue
            weight = _ring_weight(padded, rs, cs, size)
            if best is None or weight < best[0]:
                best = (weight, (rs, cs))
        if best is not None:
            return best
    return None


def plan_item_placement(probabilities: NDArray[np.float64], resolution: float, footprint: Footprint, *,
                        admissible_for: Callable[[ItemSize], NDArray[np.bool_]] | None = None,
                        **options) -> Placement | None:
    """Alg. 1 for an item of ``footprint``, over its orientations (the module docstring): the placement
    whose goal comes first in scan order, the earlier orientation on a tie, with the item's yaw in B set;
    None when no orientation fits. ``admissible_for``: the ``admissible`` positions for an orientation's
    item size (a layer's support); ``options`` are :func:`plan_placement`'s."""
    best: Placement | None = None
    for yaw in footprint.orientations:
        size = footprint.item_size(yaw)
        if not fits_grid(probabilities, resolution, size):
            continue
        admissible = None if admissible_for is None else admissible_for(size)
        placement = plan_placement(probabilities, resolution, size, admissible=admissible, **options)
        if placement is not None and (best is None or placement.goal_cell < best.goal_cell):
            best = replace(placement, yaw_rad=yaw)
    return best


def border_candidates(probabilities: NDArray[np.float64], goal_cell: tuple[int, int], size: int | tuple[int, int],
                      *, free_below: float = 0.2) -> list[tuple[tuple[int, int], tuple[int, int], float]]:
    """The paper's candidate start grids around a goal: (offset direction, start cell, ring weight) for
    each of the 8 border grids that is inside and empty, in :data:`BORDER_ORDER` (for tests and plots);
    ``size``: D or (Dy, Dx)."""
    grid = np.asarray(probabilities, dtype=float)
    rows, cols = grid.shape
    r, c = goal_cell
    size = _as_rc(size)
    result = []
    for dr, dc in BORDER_ORDER:
        rs, cs = r + dr * size[0], c + dc * size[1]
        if (0 <= rs <= rows - size[0] and 0 <= cs <= cols - size[1]
                and np.all(grid[rs:rs + size[0], cs:cs + size[1]] < free_below)):
            result.append(((dr, dc), (rs, cs), _outer_cells_op_loops(grid, rs, cs, size)))
    return result


def _farthest_free_start(empty: NDArray[np.bool_], r: int, c: int, dr: int, dc: int, size: tuple[int, int],
                         extra: int) -> tuple[int, int] | None:
    """The start subgrid in direction (dr, dc) at the largest offset (dr (Dy + k), dc (Dx + k)), k in
    [0, extra], that is inside the grid and empty, with every subgrid between it and k = 0 empty too."""
    n_r, n_c = empty.shape
    feasible = None
    for k in range(extra + 1):
        rs, cs = r + dr * (size[0] + k), c + dc * (size[1] + k)
        if not (0 <= rs < n_r and 0 <= cs < n_c) or not empty[rs, cs]:
            break  # blocked here: nothing further along this direction is reachable
        feasible = (rs, cs)
    return feasible

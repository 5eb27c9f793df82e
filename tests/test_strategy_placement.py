"""Alg. 1 (items placing strategy), exact per docs/strategy.md, fast == reference, and the extensions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import random_occupancy
from hypothesis import given, settings
from hypothesis import strategies as st

from cobot_fill.strategy import (
    BORDER_ORDER,
    border_candidates,
    plan_placement,
    plan_placement_reference,
    subgrid_size,
)

RES = 0.01
ITEM = 0.06  # D = 6 cells


def test_empty_grid_goal_at_origin_and_diagonal_start():
    """The paper's iteration 1: goal at (0, 0); of the 3 feasible starts, the two next to the border weigh
    D + 2 each (their outer ring leaves the grid), the diagonal one weighs 0 and wins."""
    grid = np.zeros((24, 30))
    placement = plan_placement(grid, RES, ITEM)
    assert placement.goal_cell == (0, 0)
    assert placement.start_cell == (6, 6)
    assert placement.goal_xy == pytest.approx((0.03, 0.03))
    assert placement.start_xy == pytest.approx((0.09, 0.09))
    assert placement.direction == pytest.approx((-math.sqrt(0.5), -math.sqrt(0.5)))
    candidates = border_candidates(grid, (0, 0), 6)
    assert [(offset, weight) for offset, _, weight in candidates] == [((0, 1), 8.0), ((1, 0), 8.0), ((1, 1), 0.0)]
    assert placement == plan_placement_reference(grid, RES, ITEM)


def test_single_free_spot_is_a_peg_in_hole_drop():
    grid = np.ones((20, 20))
    grid[7:13, 5:11] = 0.0
    placement = plan_placement(grid, RES, ITEM)
    assert placement.goal_cell == placement.start_cell == (7, 5)
    assert placement.direction is None
    assert placement == plan_placement_reference(grid, RES, ITEM)


def test_full_grid_is_none():
    grid = np.full((24, 30), 0.9)
    assert plan_placement(grid, RES, ITEM) is None
    assert plan_placement_reference(grid, RES, ITEM) is None
    # A grid with free cells, but no free 6 x 6 subgrid, is full too.
    grid = np.zeros((24, 30))
    grid[:, ::5] = 1.0
    assert plan_placement(grid, RES, ITEM) is None


def test_figure_5_like_grid():
    """Fig. 5 illustrates a grid with items in it, the 8 border grids around the goal, and the subset that
    are empty candidates. Rebuilt: a 20 x 24 grid (D = 4, 4 cm items at 1 cm), items at the origin corner
    and above it, so the first empty goal is (0, 4); its border grids (-4, *) leave the grid, (0, 0) and
    (4, 0) hold items, so the candidates are (0, 8), (4, 4) and (4, 8) with hand-computed weights."""
    grid = np.zeros((20, 24))
    grid[0:4, 0:4] = 1.0  # item A at the corner
    grid[4:8, 0:4] = 0.95  # item B on top of it
    grid[5, 12] = 0.6  # a doubtful cell right of the goal, on the ring of (4, 8)
    placement = plan_placement(grid, RES, 0.04)
    assert placement.goal_cell == (0, 4)
    candidates = border_candidates(grid, (0, 4), 4)
    cells = [cell for _, cell, _ in candidates]
    assert cells == [(0, 8), (4, 4), (4, 8)]
    weights = {cell: weight for _, cell, weight in candidates}
    # (0, 8): ring row -1 outside (6 cells x 1.0); row 4 cols 7..12 free.
    assert weights[(0, 8)] == pytest.approx(6.0)
    # (4, 4): ring column 3, rows 3..8: row 3 is item A (1.0), rows 4..7 item B (0.95 x 4), row 8 free.
    assert weights[(4, 4)] == pytest.approx(1.0 + 4 * 0.95)
    # (4, 8): cell (5, 12) is on its ring.
    assert weights[(4, 8)] == pytest.approx(0.6)
    assert placement.start_cell == (4, 8)
    assert placement == plan_placement_reference(grid, RES, 0.04)


def test_ties_go_to_the_earlier_border_grid():
    grid = np.zeros((30, 30))
    grid[0:6, 0:6] = 1.0  # an item at the corner: the goal is (0, 6)
    placement = plan_placement(grid, RES, ITEM)
    assert placement.goal_cell == (0, 6)
    weights = {cell: w for _, cell, w in border_candidates(grid, (0, 6), 6)}
    best = min(weights.values())
    first_best = next(cell for _, cell, w in border_candidates(grid, (0, 6), 6) if w == best)
    assert placement.start_cell == first_best == (6, 12)


@st.composite
def grids(draw):
    rows = draw(st.integers(4, 28))
    cols = draw(st.integers(4, 28))
    size_cells = draw(st.integers(1, min(rows, cols)))
    item = size_cells * RES - draw(st.sampled_from([0.0, 0.3 * RES, 0.9 * RES]))
    fill = draw(st.floats(0.0, 0.6))
    return random_occupancy(draw(st.integers(0, 2**32 - 1)), (rows, cols), fill), item


@settings(max_examples=300, deadline=None)
@given(grids())
def test_fast_and_reference_agree_and_obey_the_rules(case):
    grid, item = case
    fast = plan_placement(grid, RES, item)
    reference = plan_placement_reference(grid, RES, item)
    assert fast == reference
    if fast is None:
        return
    size = subgrid_size(item, RES)
    (rg, cg), (rs, cs) = fast.goal_cell, fast.start_cell
    assert np.all(grid[rg:rg + size, cg:cg + size] < 0.2)
    assert np.all(grid[rs:rs + size, cs:cs + size] < 0.2)
    offset = ((rs - rg) // size, (cs - cg) // size) if fast.direction is not None else (0, 0)
    assert offset == (0, 0) or (offset in BORDER_ORDER and (rs - rg) % size == 0 and (cs - cg) % size == 0)
    if fast.direction is None:
        assert fast.start_cell == fast.goal_cell
    else:
        assert math.hypot(*fast.direction) == pytest.approx(1.0, abs=1e-12)


@settings(max_examples=150, deadline=None)
@given(grids(), st.floats(0.02, 0.3))
def test_contact_policy_and_start_offset_stay_on_free_cells(case, offset_m):
    grid, item = case
    size = subgrid_size(item, RES)
    scan = plan_placement(grid, RES, item)
    contact = plan_placement(grid, RES, item, goal_policy="contact")
    far = plan_placement(grid, RES, item, start_offset_m=offset_m)
    assert (scan is None) == (contact is None) == (far is None)
    if scan is None:
        return
    assert far.goal_cell == scan.goal_cell
    for placement in (contact, far):
        for r, c in (placement.goal_cell, placement.start_cell):
            assert np.all(grid[r:r + size, c:c + size] < 0.2)
    # The far start is at least as far as the paper's and at most the requested distance (rounded up).
    if far.direction is not None:
        distance = math.dist(far.goal_xy, far.start_xy)
        assert distance >= size * RES - 1e-12
        assert distance <= max(math.sqrt(2) * size * RES, offset_m + math.sqrt(2) * RES) + 1e-12


def test_contact_policy_packs_into_a_pocket_the_scan_order_skips():
    """A bottom band of items (rows 0-5, cols 0-17) and two items on it leave a 6-cell pocket at (6, 6).
    The paper's scan takes the first empty subgrid, (0, 18) beside the band (15 blocked ring cells);
    'contact' takes the pocket, blocked on three sides (20 ring cells)."""
    grid = np.zeros((24, 30))
    grid[0:6, 0:18] = 1.0
    grid[6:12, 0:6] = 1.0
    grid[6:12, 12:18] = 1.0
    scan = plan_placement(grid, RES, ITEM)
    contact = plan_placement(grid, RES, ITEM, goal_policy="contact")
    assert scan.goal_cell == (0, 18)
    assert contact.goal_cell == (6, 6)
    assert contact.start_cell == (12, 6)  # the only free border grid: straight down into the pocket
    assert contact.direction == pytest.approx((0.0, -1.0))


def test_start_offset_moves_the_start_away_when_space_allows():
    grid = np.zeros((24, 30))
    near = plan_placement(grid, RES, ITEM)
    far = plan_placement(grid, RES, ITEM, start_offset_m=0.16)  # the paper's blindfolded subjects
    assert far.goal_cell == near.goal_cell == (0, 0)
    assert far.direction == pytest.approx(near.direction)
    assert math.dist(far.goal_xy, far.start_xy) >= 0.16
    # No space: the start falls back to the adjacent subgrid.
    grid[12:, :] = 1.0
    grid[:, 12:] = 1.0
    assert plan_placement(grid, RES, ITEM, start_offset_m=0.16) == plan_placement(grid, RES, ITEM)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"probabilities": np.zeros(10)}, "probabilities"),
        ({"probabilities": np.full((10, 10), np.nan)}, "probabilities"),
        ({"probabilities": np.full((10, 10), 1.5)}, "probabilities"),
        ({"probabilities": [[0.0] * 10] * 10}, "probabilities"),
        ({"resolution": 0.0}, "resolution"),
        ({"resolution": float("inf")}, "resolution"),
        ({"item_size": -0.06}, "item_size"),
        ({"item_size": 0.2}, "item_size"),
        ({"free_below": 0.0}, "free_below"),
    ],
)
def test_bad_inputs_name_the_argument(kwargs, name):
    arguments = {"probabilities": np.zeros((10, 10)), "resolution": RES, "item_size": ITEM} | kwargs
    free_below = arguments.pop("free_below", 0.2)
    for function in (plan_placement, plan_placement_reference):
        with pytest.raises(ValueError, match=name):
            function(arguments["probabilities"], arguments["resolution"], arguments["item_size"],
                     free_below=free_below)


def test_subgrid_size_is_robust_to_float_division():
    assert subgrid_size(0.07, 0.01) == 7
    assert subgrid_size(0.06, 0.01) == 6
    assert subgrid_size(0.061, 0.01) == 7
    assert subgrid_size(0.06, 0.001) == 60


def grid_with_items(shape, *cells, size=6):
    grid = np.zeros(shape)
    for r, c in cells:
        grid[r:r + size, c:c + size] = 0.95
    return grid


def test_clear_sweep_takes_the_start_that_reaches_the_goal_past_no_neighbour():
    """The last goal of a row: the paper's ring weights choose the diagonal start (6, 6) (weight 15 against
    16), whose slide would sweep the item across its neighbour at (0, 6); ``clear_sweep`` takes the start
    straight below (6, 12) instead."""
    grid = grid_with_items((12, 18), (0, 0), (0, 6))
    paper = plan_placement(grid, RES, ITEM)
    assert paper == plan_placement_reference(grid, RES, ITEM)
    assert paper.goal_cell == (0, 12) and paper.start_cell == (6, 6)
    ours = plan_placement(grid, RES, ITEM, clear_sweep=True)
    assert ours.goal_cell == (0, 12) and ours.start_cell == (6, 12)
    assert ours.direction == pytest.approx((0.0, -1.0))


def test_clear_sweep_with_no_clear_start_goes_down_at_the_goal():
    """A pocket whose only free border grid is a diagonal one past a neighbour: the paper slides from it
    (shoving the neighbour); ``clear_sweep`` puts the item down at the goal, as the paper does when it has
    no candidate at all."""
    grid = grid_with_items((12, 12), (0, 0), (6, 6))
    paper = plan_placement(grid, RES, ITEM)
    assert paper.goal_cell == (0, 6) and paper.start_cell == (6, 0)
    ours = plan_placement(grid, RES, ITEM, clear_sweep=True)
    assert ours.goal_cell == (0, 6) and ours.start_cell == (0, 6) and ours.direction is None


def _first_row_with_a_displaced_item(rows_up: int, room_behind: bool = True):
    """A 25 x 31 grid: the first row of 6-cell items along y = 0 and three of the second, the item at
    columns 18-23 of the first row pushed ``rows_up`` rows off the wall (``room_behind``: the cells it
    left are free)."""
    grid = np.zeros((25, 31))
    for c in (0, 6, 12, 24):
        grid[0:6, c:c + 6] = 1.0
    grid[rows_up:rows_up + 6, 18:24] = 1.0
    if not room_behind:
        grid[0:rows_up, 18:24] = 1.0
    for c in (0, 6, 12):
        grid[6:12, c:c + 6] = 1.0
    return grid


def test_push_back_takes_the_goal_a_displaced_neighbour_overlaps_and_slides_into_it():
    grid = _first_row_with_a_displaced_item(2)
    paper = plan_placement(grid, 0.01, 0.06, clear_sweep=True)
    assert paper.goal_cell == (6, 24)  # the slot next to the displaced item is lost
    pushed = plan_placement(grid, 0.01, 0.06, clear_sweep=True, push_back_cells=2)
    assert pushed.goal_cell == (6, 18) and pushed.start_cell == (12, 18) and pushed.direction == (0.0, -1.0)
    # Along x: in the first row, the fourth item pushed 2 cells along +x off its neighbour.
    row = np.zeros((25, 37))
    for c in (0, 6, 12, 20):
        row[0:6, c:c + 6] = 1.0
    assert plan_placement(row, 0.01, 0.06, clear_sweep=True).goal_cell == (0, 26)
    along_x = plan_placement(row, 0.01, 0.06, clear_sweep=True, push_back_cells=2)
    assert along_x.goal_cell == (0, 24) and along_x.start_cell == (0, 30) and along_x.direction == (-1.0, 0.0)


@pytest.mark.parametrize("rows_up, room_behind", [(3, True), (2, False)])
def test_push_back_needs_room_behind_and_at_most_its_cells(rows_up, room_behind):
    grid = _first_row_with_a_displaced_item(rows_up, room_behind)
    assert plan_placement(grid, 0.01, 0.06, clear_sweep=True, push_back_cells=2).goal_cell == (6, 24)

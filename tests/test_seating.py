"""Beyond the paper: which sides of a goal subgrid are blocked, and where an item is seated after its
slide (``additions.seat``)."""

from __future__ import annotations

import numpy as np
import pytest

from cobot_fill.strategy import Placement
from cobot_fill.strategy.grid_geometry import blocked_sides, seat_direction_in_box

D = 6


def placement(goal, start):
    direction = None
    if goal != start:
        d = np.array([goal[1] - start[1], goal[0] - start[0]], dtype=float)
        direction = tuple(d / np.linalg.norm(d))
    return Placement(goal, start, ((goal[1] + 3) * 0.01, (goal[0] + 3) * 0.01), ((start[1] + 3) * 0.01,
                     (start[0] + 3) * 0.01), direction, (D, D))


def grid_with(*cells, shape=(24, 30)):
    grid = np.full(shape, 0.1)
    for r, c in cells:
        grid[r:r + D, c:c + D] = 0.9
    return grid


def test_walls_and_neighbours_block_sides():
    empty = grid_with()
    assert blocked_sides(empty, placement((0, 0), (0, 6))) == (True, False, True, False)
    assert blocked_sides(empty, placement((18, 24), (12, 24))) == (False, True, False, True)
    assert blocked_sides(empty, placement((3, 6), (3, 6))) == (False, False, False, False)
    # A neighbour on the left, rows 0-5: the goal at (0, 6) is blocked on -x (and by the wall on -y).
    assert blocked_sides(grid_with((0, 0)), placement((0, 6), (6, 6))) == (True, False, True, False)
    # A sliver of one occupied cell in the ring column is not a neighbour.
    sliver = grid_with()
    sliver[2, 5] = 0.9
    assert blocked_sides(sliver, placement((0, 6), (6, 6)))[0] is False


@pytest.mark.parametrize(("goal", "start", "cells", "expected"), [
    ((0, 0), (0, 6), (), (0.0, -1.0)),            # along the wall y = 0: seat against it
    ((0, 6), (6, 6), ((0, 0),), (-1.0, 0.0)),     # down to the wall: seat against the left neighbour
    ((6, 0), (6, 6), ((0, 0), (0, 6)), (0.0, -1.0)),  # second row: seat against the first
    ((0, 24), (6, 24), ((0, 18),), None),         # neighbour left, wall right: both blocked
    ((0, 0), (6, 6), (), None),                   # diagonal: u reaches both sides itself
])
def test_seat_goes_across_u_towards_the_one_blocked_side(goal, start, cells, expected):
    seat = seat_direction_in_box(grid_with(*cells), placement(goal, start))
    if expected is None:
        assert seat is None
    else:
        np.testing.assert_allclose(seat, expected)


def test_a_drop_in_a_corner_seats_diagonally():
    grid = grid_with((0, 0), (0, 6), (0, 12), (6, 0))
    seat = seat_direction_in_box(grid, placement((6, 6), (6, 6)))
    # Left (6, 0) and below (0, 6) are blocked, right and above are free.
    np.testing.assert_allclose(seat, np.array([-1.0, -1.0]) / np.sqrt(2))

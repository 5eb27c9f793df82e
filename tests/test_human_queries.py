"""The co-worker's spot finding (sim/human/queries.py): the free spot he fills next, in B."""

from __future__ import annotations

import numpy as np
import pytest

from cobot_fill.sim.human.queries import SPACING_M, free_spot

D = 0.05
INNER = (0.16, 0.11)  # 3 columns by 2 rows of 5 cm items
SHAPE = (2, 3)


def _far(k: int) -> np.ndarray:
    """The k-th spot from the far corner, column by column."""
    pitch = D + SPACING_M
    return np.array([INNER[0] - SPACING_M - D / 2 - (k // 2) * pitch, INNER[1] - SPACING_M - D / 2 - (k % 2) * pitch])


def test_the_spots_fill_from_the_far_corner_column_by_column_and_a_full_box_has_none():
    others: list[np.ndarray] = []
    for k in range(6):
        spot = free_spot(others, diameter_m=D, inner_size_m=INNER, shape=SHAPE)
        assert spot == pytest.approx(_far(k), abs=1e-9)
        others.append(np.append(spot, 0.02))
    assert free_spot(others, diameter_m=D, inner_size_m=INNER, shape=SHAPE) is None
    # An item taken from the middle leaves that spot, the first one free, for the next.
    assert free_spot(others[:3] + others[4:], diameter_m=D, inner_size_m=INNER, shape=SHAPE) == pytest.approx(
        _far(3), abs=1e-9)


def test_an_item_off_its_spot_pushes_the_next_one_clear_of_it():
    item = _far(0) + np.array([-0.004, -0.02])  # nudged towards the next spot of the column
    spot = free_spot([item], diameter_m=D, inner_size_m=INNER, shape=SHAPE)
    assert spot is not None and np.linalg.norm(spot - item) >= D

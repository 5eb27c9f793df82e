"""The online placing rules (strategy/rules.py) and the published benchmark they are measured on
(experiments/online_packing.py): scores by hand, the rule's choices, the stability rule both ways."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_occupancy
from hypothesis import given, settings
from hypothesis import strategies as st

from cobot_fill.experiments.online_packing import ITEM_SET, OnlineBin, pack_sequence, stable_positions
from cobot_fill.strategy import Footprint, plan_item_placement
from cobot_fill.strategy.placement import _window_rect_sums
from cobot_fill.strategy.rules import DEFAULT_SCORING, Rule, Scoring, goal_scores, plan_with_rule

RES = 0.01


def _scores(grid: np.ndarray, size_rc: tuple[int, int], scoring: Scoring = DEFAULT_SCORING, *,
            circle: bool = False) -> np.ndarray:
    blocked = grid >= 0.2
    return goal_scores(blocked, _window_rect_sums(blocked, *size_rc) == 0, size_rc, scoring, circle=circle)


def test_scores_by_hand_contact_and_trapped_gap():
    """A 2 x 2 item in a 6 x 8 box with a 2 x 3 block at the origin corner: in the corner beside the block
    it touches the top wall (2 of its 8 side cells) and the block (2): 0.5; one cell further it touches the
    wall only and leaves a 1-cell gap of 2 cells beside the block, narrower than its side: 0.25 - 0.5."""
    grid = np.zeros((6, 8))
    grid[0:2, 0:3] = 1.0
    flat = Scoring(corner=0.0)
    scores = _scores(grid, (2, 2), flat)
    assert scores[0, 3] == pytest.approx(0.5)
    assert scores[0, 4] == pytest.approx(0.25 - 2 / 4)
    assert scores[4, 6] == pytest.approx(0.5)  # the far corner: two walls
    assert np.isneginf(scores[0, 0]) and np.isneginf(scores[1, 2])  # not empty
    assert _scores(grid, (2, 2), Scoring(waste=0.0, corner=0.0))[0, 4] == pytest.approx(0.25)
    # The pull to the origin corner: (row + column) / (rows + columns) of the 5 x 7 positions.
    assert _scores(grid, (2, 2))[4, 6] == pytest.approx(0.5 - 0.3 * 10 / 12)


def test_a_disc_counts_the_sides_it_touches():
    """A disc's neighbour fills its subgrid's side only in the middle: beside it, a disc touches it as it
    touches a wall. Next to a disc in the top row (a wall and the disc) it has the far corners' contact (two
    walls): the corner cells left free beside the disc are the discs' own (1-cell gaps, not counted as
    room lost for a disc; for a square they are), and the pull to the origin corner keeps the row the
    paper's scan makes."""
    grid = np.zeros((24, 30))
    grid[1:5, 0:6] = 1.0
    grid[0:6, 1:5] = 1.0  # a 6-cell disc's cells, roughly
    scores = _scores(grid, (6, 6), Scoring(corner=0.0), circle=True)
    assert scores[0, 6] == pytest.approx(0.5)
    assert scores[0, 24] == pytest.approx(0.5) and scores[18, 0] == pytest.approx(0.5)
    placement = plan_with_rule(grid, RES, Footprint.circle(0.06), rule="scored")
    assert placement.goal_cell == (0, 6)
    square = goal_scores(grid >= 0.2, _window_rect_sums(grid >= 0.2, 6, 6) == 0, (6, 6), Scoring(corner=0.0))
    assert square[0, 6] == pytest.approx(10 / 24 - 2 / 36)  # as a square: 4 of its 6 left cells


def test_scores_reject_mismatched_shapes():
    with pytest.raises(ValueError, match="does not match"):
        goal_scores(np.zeros((6, 8), bool), np.ones((4, 4), bool), (2, 2))
    with pytest.raises(ValueError, match="waste"):
        Scoring(waste=-1.0)


def test_scored_rule_turns_a_carton_into_the_slot_that_fits_it():
    """A slot 3 cells wide at the box's -x wall under a strip 3 rows deep and 8 columns wide: the paper's
    rule takes the first free subgrid in scan order (the strip's corner, yaw 0, leaving a 2-column gap);
    the scored one turns the 6 x 3 carton down into the slot's end (yaw pi/2: two walls and the block on
    15 of its 18 side cells)."""
    grid = np.ones((12, 16))
    grid[0:3, 0:8] = 0.0  # the strip
    grid[3:12, 0:3] = 0.0  # the slot
    footprint = Footprint.rectangle(0.06, 0.03)
    paper = plan_item_placement(grid, RES, footprint)
    scored = plan_with_rule(grid, RES, footprint, rule="scored")
    assert paper.goal_cell == (0, 0) and paper.yaw_rad == 0.0
    assert scored.goal_cell == (6, 0) and scored.yaw_rad == pytest.approx(np.pi / 2)
    assert scored.score == pytest.approx(15 / 18 - 0.3 * 6 / (7 + 14))
    assert scored.direction is not None  # it slides in from the slot's open end


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), fill=st.floats(0.0, 0.6))
def test_scored_goal_is_free_and_no_better_free_goal_exists(seed, fill):
    """On any grid: the scored goal's subgrid is free, and no free subgrid of either orientation scores
    higher (the rule's promise); the paper's rule finds a goal exactly when the scored one does."""
    grid = random_occupancy(seed, (14, 18), fill)
    footprint = Footprint.rectangle(0.05, 0.03)
    scored = plan_with_rule(grid, RES, footprint, rule=Rule.SCORED)
    paper = plan_with_rule(grid, RES, footprint, rule=Rule.PAPER)
    assert (scored is None) == (paper is None)
    if scored is None:
        return
    (r, c), (dy, dx) = scored.goal_cell, scored.size_rc
    assert np.all(grid[r:r + dy, c:c + dx] < 0.2)
    best = max(np.max(_scores(grid, footprint_rc)) for footprint_rc in ((3, 5), (5, 3)))
    # The best with a start wins; it may give way to a startless better one only by the start rule.
    assert scored.score <= best + 1e-12
    if scored.direction is None:
        assert scored.start_cell == scored.goal_cell


def test_item_set_of_setting_one():
    assert len(ITEM_SET) == 125 and min(min(s) for s in ITEM_SET) == 1 and max(max(s) for s in ITEM_SET) == 5


def test_stability_rule_both_ways():
    """A 2 x 2 block 3 high at the corner. On it: a 2 x 2 item is stable; a 3 x 2 item (centre x = 1.5,
    the hull [0, 2] shrunk by 10 % to [0.1, 1.9]) is; a 4 x 2 one (centre on the block's edge) is not; a
    5 x 2 one is not, until a third column stands under it (hull [0, 3] shrunk to [0.15, 2.85], centre
    2.5). A position resting on nothing at that height is not; the floor is stable where it is clear."""
    heights = np.zeros((10, 10))
    heights[0:2, 0:2] = 3.0
    assert stable_positions(heights, 3.0, (2, 2))[0, 0]
    assert stable_positions(heights, 3.0, (3, 2))[0, 0]
    assert not stable_positions(heights, 3.0, (4, 2))[0, 0]
    assert not stable_positions(heights, 3.0, (5, 2))[0, 0]
    heights[0:2, 2:3] = 3.0
    assert stable_positions(heights, 3.0, (5, 2))[0, 0]
    assert not stable_positions(heights, 3.0, (2, 2))[5, 5]  # on the floor, not at 3
    assert stable_positions(heights, 0.0, (2, 2))[5, 5] and not stable_positions(heights, 0.0, (2, 2))[0, 0]


def test_placed_refuses_a_goal_off_its_surface():
    """The benchmark's own check on the planner: an item put where it would not rest on its surface."""
    bin_ = OnlineBin("scored")
    chosen = bin_.plan((2, 2, 2))
    assert chosen is not None and chosen.surface_m == 0.0
    raised = bin_.heights.copy()
    (r, c) = chosen.placement.goal_cell
    raised[r, c] = 1.0
    with pytest.raises(AssertionError, match="does not rest"):
        OnlineBin.placed(raised, chosen, (2, 2, 2))


@pytest.mark.parametrize("rule", ["paper", "scored"])
def test_episodes_are_physical_and_repeatable(rule):
    """Every item of an episode inside the bin, on the floor or on what stands under it, overlapping
    nothing; the same seed gives the same episode."""
    episode = pack_sequence(rule, np.random.default_rng(3))
    again = pack_sequence(rule, np.random.default_rng(3))
    assert episode.placed == again.placed and episode.utilisation == again.utilisation
    occupied = np.zeros((10, 10, 10), bool)
    for dx, dy, dz, x, y, z in episode.placed:
        assert 0 <= x and x + dx <= 10 and 0 <= y and y + dy <= 10 and 0 <= z and z + dz <= 10
        assert not occupied[z:z + dz, y:y + dy, x:x + dx].any()
        assert z == 0 or occupied[z - 1, y:y + dy, x:x + dx].any()
        occupied[z:z + dz, y:y + dy, x:x + dx] = True
    assert episode.utilisation == pytest.approx(occupied.sum() / 1000)
    assert 0.3 < episode.utilisation <= 1.0

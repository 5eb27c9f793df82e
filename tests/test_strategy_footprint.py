"""Alg. 1 on rectangular footprints (cartons): the Dy x Dx subgrid, its border grids, the orientation
rule, fast == reference (docs/strategy.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cobot_fill.strategy import (
    BORDER_ORDER,
    Footprint,
    footprint_cells,
    plan_item_placement,
    plan_placement,
    plan_placement_reference,
)
from cobot_fill.strategy.footprint import QUARTER_TURN, subgrid_shape

RES = 0.01
CARTON = Footprint.rectangle(0.10, 0.06)  # 10 x 6 cells


def test_a_carton_takes_dx_by_dy_cells_and_its_border_grids_are_offset_by_its_own_sides():
    grid = np.zeros((24, 30))
    placement = plan_placement(grid, RES, (0.10, 0.06))
    assert placement.size_rc == (6, 10)
    assert placement.goal_cell == (0, 0)
    assert placement.start_cell == (6, 10)  # the diagonal border grid, offset by (Dy, Dx)
    assert placement.goal_xy == pytest.approx((0.05, 0.03))
    assert placement.start_xy == pytest.approx((0.15, 0.09))
    assert placement == plan_placement_reference(grid, RES, (0.10, 0.06))
    with pytest.raises(ValueError, match="not square"):
        _ = placement.size_cells


def test_the_orientation_is_the_one_whose_goal_comes_first_in_scan_order():
    grid = np.zeros((24, 30))
    # Empty box: both orientations fit at (0, 0); the stated order keeps the length along x.
    first = plan_item_placement(grid, RES, CARTON)
    assert (first.goal_cell, first.yaw_rad, first.size_rc) == ((0, 0), 0.0, (6, 10))
    # Columns 0-21 of the first 6 rows taken: lengthwise along x (10 columns) the first goal is row 6;
    # turned (6 columns, 10 rows) it is (0, 22), earlier in scan order.
    grid[0:6, 0:22] = 1.0
    turned = plan_item_placement(grid, RES, CARTON)
    assert (turned.goal_cell, turned.yaw_rad, turned.size_rc) == ((0, 22), QUARTER_TURN, (10, 6))
    assert plan_placement(grid, RES, (0.10, 0.06)).goal_cell == (6, 0)
    # Full for both: None.
    assert plan_item_placement(np.ones((24, 30)), RES, CARTON) is None
    # A circle has one orientation.
    assert plan_item_placement(np.zeros((24, 30)), RES, Footprint.circle(0.06)).yaw_rad == 0.0


def test_the_orientation_rule_fails_when_the_order_is_reversed():
    """The check of the rule itself: a chooser that prefers the turned carton gives another goal."""
    grid = np.zeros((24, 30))
    reversed_first = min((plan_placement(grid, RES, CARTON.item_size(yaw)) for yaw in CARTON.orientations[::-1]),
                         key=lambda p: p.goal_cell)
    assert reversed_first.size_rc == (10, 6)
    assert plan_item_placement(grid, RES, CARTON).size_rc != reversed_first.size_rc


def test_rectangle_footprint_cells():
    mask = footprint_cells((24, 30), RES, (0.05, 0.03), (0.10, 0.06), shape="rectangle")
    assert mask.sum() == 60 and mask[:6, :10].all()
    turned = footprint_cells((24, 30), RES, (0.03, 0.05), (0.06, 0.10), shape="rectangle")
    assert turned.sum() == 60 and turned[:10, :6].all()
    with pytest.raises(ValueError, match="diameter"):
        footprint_cells((24, 30), RES, (0.05, 0.03), (0.10, 0.06), shape="circle")
    assert subgrid_shape((0.10, 0.061), RES) == (7, 10)


def test_footprint_validation():
    with pytest.raises(ValueError, match="must not exceed"):
        Footprint(0.05, 0.06, "rectangle")
    with pytest.raises(ValueError, match="diameter"):
        Footprint(0.06, 0.05, "circle")
    assert Footprint.rectangle(0.06, 0.10) == CARTON
    assert Footprint.rectangle(0.06, 0.06).orientations == (0.0,)
    assert CARTON.area_m2 == pytest.approx(0.006)
    with pytest.raises(ValueError, match="multiple of pi/2"):
        CARTON.extent_in_box(0.3)


@st.composite
def rect_grids(draw):
    rows = draw(st.integers(4, 30))
    cols = draw(st.integers(4, 30))
    size_r = draw(st.integers(1, min(rows, 12)))
    size_c = draw(st.integers(1, min(cols, 12)))
    shave = draw(st.sampled_from([0.0, 0.3 * RES, 0.9 * RES]))
    item = (size_c * RES - shave, size_r * RES - shave)
    fill = draw(st.floats(0.0, 0.6))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    values = rng.choice([0.0, 0.05, 0.1999, 0.2, 0.5, 0.95, 1.0], size=(rows, cols),
                        p=[0.4, 0.1, 0.05, 0.05, 0.1, 0.1, 0.2])
    blank = rng.random((rows, cols)) > fill
    values[blank] = rng.choice([0.0, 0.1], size=int(blank.sum()))
    return values, item


@settings(max_examples=300, deadline=None)
@given(rect_grids())
def test_fast_and_reference_agree_on_rectangles_and_obey_the_rules(case):
    grid, item = case
    fast = plan_placement(grid, RES, item)
    reference = plan_placement_reference(grid, RES, item)
    assert fast == reference
    if fast is None:
        return
    h, w = subgrid_shape(item, RES)
    assert fast.size_rc == (h, w)
    (rg, cg), (rs, cs) = fast.goal_cell, fast.start_cell
    assert np.all(grid[rg:rg + h, cg:cg + w] < 0.2)
    assert np.all(grid[rs:rs + h, cs:cs + w] < 0.2)
    # No earlier empty subgrid in scan order.
    for r in range(grid.shape[0] - h + 1):
        for c in range(grid.shape[1] - w + 1):
            if (r, c) >= (rg, cg):
                break
            assert not np.all(grid[r:r + h, c:c + w] < 0.2)
    if fast.direction is None:
        assert fast.start_cell == fast.goal_cell
    else:
        assert ((rs - rg) % h, (cs - cg) % w) == (0, 0)
        assert ((rs - rg) // h, (cs - cg) // w) in BORDER_ORDER
        assert math.hypot(*fast.direction) == pytest.approx(1.0, abs=1e-12)


@settings(max_examples=150, deadline=None)
@given(rect_grids(), st.floats(0.02, 0.3), st.booleans())
def test_rectangle_options_stay_on_free_cells(case, offset_m, clear):
    grid, item = case
    h, w = subgrid_shape(item, RES)
    scan = plan_placement(grid, RES, item)
    far = plan_placement(grid, RES, item, start_offset_m=offset_m, clear_sweep=clear, push_back_cells=2)
    contact = plan_placement(grid, RES, item, goal_policy="contact")
    assert (scan is None) == (contact is None)
    if scan is None:
        return
    r, c = contact.goal_cell
    assert np.all(grid[r:r + h, c:c + w] < 0.2)
    for placement in (far, contact):  # a pushed-back goal may hold a displaced neighbour; a start never
        r, c = placement.start_cell
        assert np.all(grid[r:r + h, c:c + w] < 0.2)
    if far.direction is not None and far.goal_cell == scan.goal_cell:
        distance = math.dist(far.goal_xy, far.start_xy)
        one = math.dist(scan.goal_xy, scan.start_xy) if scan.direction is not None else 0.0
        assert distance <= max(one, math.hypot(w * RES, h * RES), offset_m + math.sqrt(2) * RES) + 1e-12


# ----- the reference packer -----

from cobot_fill.strategy.reference_packer import fill_vs_ideal, reference_pack  # noqa: E402


def test_reference_packer_fills_the_default_box_with_its_grid_capacity():
    """Default box (0.305 x 0.245 m, 30 x 24 cells): 6 cm cylinders 5 x 4 = 20, 5 cm 6 x 4 = 24."""
    for diameter, expected in ((0.06, 20), (0.05, 24)):
        result = reference_pack([Footprint.circle(diameter)] * 40, inner_length_m=0.305, inner_width_m=0.245,
                                resolution=RES)
        assert result.placed == expected
        assert result.area_fraction == pytest.approx(expected * math.pi * diameter ** 2 / 4 / (0.305 * 0.245))
        covered = np.zeros((24, 30), dtype=int)
        for p in result.placements:
            (r, c), (h, w) = p.goal_cell, p.size_rc
            covered[r:r + h, c:c + w] += 1
        assert covered.max() == 1  # no two items on one cell


def test_reference_packer_turns_cartons_and_stops_at_the_first_misfit():
    # 30 x 24 cells: lengthwise 10 x 6 cartons fill 3 x 4 = 12; the stream's 13th fits nowhere.
    cartons = reference_pack([CARTON] * 20, inner_length_m=0.305, inner_width_m=0.245, resolution=RES)
    assert cartons.placed == 12
    assert {p.yaw_rad for p in cartons.placements} == {0.0}
    # A box 26 cells long: two lengthwise (20 columns), then the 6 columns left take turned cartons.
    mixed = reference_pack([CARTON] * 20, inner_length_m=0.265, inner_width_m=0.245, resolution=RES)
    turned = [p for p in mixed.placements if p.yaw_rad == QUARTER_TURN]
    assert turned and all(p.size_rc == (10, 6) for p in turned)
    assert mixed.placed == 8 + 2
    # The run stops at a big item even when a small one after it would fit.
    stream = [Footprint.circle(0.06)] * 20 + [Footprint.rectangle(0.20, 0.07), Footprint.circle(0.02)]
    assert reference_pack(stream, inner_length_m=0.305, inner_width_m=0.245, resolution=RES).placed == 20


def test_fill_vs_ideal():
    result = reference_pack([Footprint.circle(0.06)] * 40, inner_length_m=0.305, inner_width_m=0.245, resolution=RES)
    assert fill_vs_ideal(19, result) == pytest.approx(0.95)
    assert fill_vs_ideal(20, result) == 1.0
    with pytest.raises(ValueError):
        fill_vs_ideal(-1, result)

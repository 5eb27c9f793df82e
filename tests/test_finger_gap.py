"""Closing the finger plate's gap (task/finger_gap.py): where the plan pushes, and where it cannot; the
footprints the planner then plans cartons with (task/place_context.py)."""

from __future__ import annotations

import numpy as np
import pytest

from cobot_fill.config import parse_scenario
from cobot_fill.task.finger_gap import gap_push_in_box
from cobot_fill.task.held_item import HeldItem
from cobot_fill.task.place_context import PlaceContext, min_gap_cells, plans_with_plates

RES = 0.01
BOX = (0.305, 0.245)
CARTON = (0.100, 0.055)  # yaw 0: its length along x, the fingers along y


def _grid() -> np.ndarray:
    grid = np.zeros((24, 30))
    grid[0:6, 0:10] = 1.0  # a carton against the -y wall, y in [0, 0.055] (its last row half covered)
    return grid


def test_a_carton_let_go_a_plate_off_its_neighbour_is_pushed_towards_it():
    """Let go 5 mm off the carton at y = 0.055 (its centre at 0.0875): pushed -y; the same carton 3 cm
    further off has no gap to close."""
    push = gap_push_in_box(_grid(), RES, BOX, (0.05, 0.06 + 0.0275), CARTON, np.array([0.0, 1.0]))
    assert push == pytest.approx([0.0, -1.0])
    assert gap_push_in_box(_grid(), RES, BOX, (0.05, 0.09 + 0.0275), CARTON, np.array([0.0, 1.0])) is None


def test_a_wall_is_a_neighbour_and_no_room_for_the_paddle_is_no_push():
    """Against the +y wall (5 mm off it): pushed +y. With a neighbour 5 mm off either side the paddle has no
    room on the far side: no push. Across the fingers (along x) nothing is pushed however near it stands."""
    grid = np.zeros((24, 30))
    assert gap_push_in_box(grid, RES, BOX, (0.15, 0.245 - 0.005 - 0.0275), CARTON, np.array([0.0, 1.0])) == (
        pytest.approx([0.0, 1.0]))
    sandwich = np.zeros((24, 30))
    sandwich[0:6, 0:30] = 1.0
    sandwich[13:24, 0:30] = 1.0  # free rows 6..12: y in [0.06, 0.13), the carton at [0.065, 0.12]
    assert gap_push_in_box(sandwich, RES, BOX, (0.15, 0.0925), CARTON, np.array([0.0, 1.0])) is None
    beside = np.zeros((24, 30))
    beside[:, 0:10] = 1.0  # a neighbour at x < 0.10, the carton 5 mm off it along x
    assert gap_push_in_box(beside, RES, BOX, (0.155, 0.15), CARTON, np.array([0.0, 1.0])) is None


def test_the_gap_is_closed_on_one_layer_only_and_plans_follow():
    """With the gap closed the planner plans a 55 mm carton 1 mm larger all round (57 mm: 6 cells), not
    with its plates (a plate's 5 mm each side: 65 mm, 7 cells); in a box filled in layers, and with the
    addition off, with its plates."""
    one = parse_scenario({})
    layered = parse_scenario({"task": {"max_layers": 2}, "scene": {"box": {"wall_height_m": 0.08,
                                                                             "fill_height_m": 0.13}}})
    off = parse_scenario({"additions": {"close_finger_gap": False}})
    assert plans_with_plates(one) is False and plans_with_plates(layered) and plans_with_plates(off)
    carton = HeldItem("carton", 0.100, 0.055, 0.055)
    assert PlaceContext.of(one).footprint(carton).width_m == pytest.approx(0.057)
    assert PlaceContext.of(off).footprint(carton).width_m == pytest.approx(0.065)
    assert PlaceContext.of(layered).footprint(carton).width_m == pytest.approx(0.065)
    assert PlaceContext.of(parse_scenario({"strategy": {"carton_margin_m": None}})).footprint(carton).width_m == (
        pytest.approx(0.065))  # half a cell all round, and the gap closed
    assert min_gap_cells(one) == 6  # the default catalogue: 6 cm cylinders

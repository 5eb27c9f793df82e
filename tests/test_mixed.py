"""Mixed items in a run (docs/strategy.md, "Mixed items"): each measured on the belt and named, grasped
across its width, a carton turned in the air to the orientation Alg. 1 chose, slid into place, judged on
ground truth; fill_vs_greedy against the greedy reference packer."""

from __future__ import annotations

import pytest
from conftest import ITEM_WAIT_S

from cobot_fill.cell import Cell
from cobot_fill.config import parse_scenario
from cobot_fill.task.report import build_report

CARTONS = [{"shape": "carton", "size_m": [0.100, 0.055, 0.055], "mass_kg": 0.2, "friction": 0.5},
           {"shape": "carton", "size_m": [0.120, 0.065, 0.060], "mass_kg": 0.25, "friction": 0.5}]
CYLINDERS = [{"shape": "cylinder", "diameter_m": 0.05, "height_m": 0.06, "mass_kg": 0.2},
             {"shape": "cylinder", "diameter_m": 0.07, "height_m": 0.06, "mass_kg": 0.3}]


#: The paper's rule and its footprints, where a test is about the paper's choice (a carton turned, a goal
#: beside a neighbour) and what the place makes of it.
PAPER_RULE = {"strategy": {"rule": "paper", "carton_margin_m": None}, "additions": {"close_finger_gap": False}}


def run(kinds, count, *, order="cycle", seed=0, max_sim_s=200.0, **overrides):
    config = parse_scenario({"seed": seed, "scene": {
        "items": {"count": count, "order": order, "kinds": kinds},
        "conveyor": {"lateral_jitter_m": 0.01, "yaw_jitter_deg": 10.0}},
        "task": {"item_wait_s": ITEM_WAIT_S, "box_full_timeout_s": 0.0}, **overrides})
    task = Cell(config)
    task.run(max_sim_s=max_sim_s)
    return task, build_report(task)


# The whole runs of mixed items (cartons turned and slid, two cylinder sizes, a recording) are ``slow``; the
# planning tests below stay in the default run.


@pytest.fixture(scope="module")
def cartons():
    return run(CARTONS, 3, **PAPER_RULE)


@pytest.mark.slow
def test_cartons_are_turned_slid_and_end_within_5_mm_and_3_degrees_of_their_plan(cartons):
    task, report = cartons
    assert report.items_placed_robot == report.items_in_box == report.items_upright == 3
    assert report.placement_success == 3 and report.failures == {}
    assert report.torque_demand.within_limits
    kinds = [p.kind for p in report.placements]
    assert kinds == ["carton 100 x 55 x 55 mm", "carton 120 x 65 x 60 mm", "carton 100 x 55 x 55 mm"]
    assert {p.planned_yaw_deg for p in report.placements} == {0.0, 90.0}  # the third one is turned
    for p in report.placements:
        assert p.expected_error_m <= 0.005 and p.yaw_error_deg <= 3.0, p  # from the plan's expected pose


@pytest.mark.slow
def test_the_report_counts_the_reference_packers_fill(cartons):
    _, report = cartons
    assert report.greedy_items == 3 and report.fill_vs_greedy == 1.0
    assert report.fill_vs_bound is not None and report.fill_vs_bound <= 1.0  # never beats the bound
    assert report.compactness == pytest.approx((0.1 * 0.055 * 2 + 0.12 * 0.065) / (0.305 * 0.245))


@pytest.mark.slow
def test_cylinders_of_two_sizes_use_their_own_footprints():
    _, report = run(CYLINDERS, 2)
    assert report.items_in_box == report.items_upright == 2 and report.placement_success == 2
    assert report.fill_vs_bound is not None and report.fill_vs_bound <= 1.0  # never beats the bound
    assert [p.kind for p in report.placements] == ["cylinder 50 x 60 mm", "cylinder 70 x 60 mm"]
    assert [p.planned_yaw_deg for p in report.placements] == [None, None]
    assert [p.goal_cell for p in report.placements] == [(0, 0), (0, 5)]  # 5 cells, then 7


@pytest.mark.slow
def test_the_recording_draws_cartons_as_boxes_at_their_poses(tmp_path):
    """The rerun recording logs cylinders under world/items and cartons under world/cartons, each carton at
    its pose (ground truth at the end of the run)."""
    import numpy as np

    from cobot_fill.task.recording import record_task
    from cobot_fill.viz.reader import read_rows

    config = parse_scenario({"scene": {"items": {"count": 2, "order": "cycle", "kinds": [CYLINDERS[0], CARTONS[0]]},
                                       "conveyor": {"yaw_jitter_deg": 10.0}}, "task": {"item_wait_s": ITEM_WAIT_S}})
    task = Cell(config)
    recording = record_task(task, path=tmp_path / "run.rrd")
    task.run(max_sim_s=60.0)
    recording.close()
    centers = read_rows(tmp_path / "run.rrd", "world/cartons", "Boxes3D:centers")
    quaternions = read_rows(tmp_path / "run.rrd", "world/cartons", "Boxes3D:quaternions")
    half_sizes = read_rows(tmp_path / "run.rrd", "world/cartons", "Boxes3D:half_sizes")
    cylinders = read_rows(tmp_path / "run.rrd", "world/items", "Cylinders3D:centers")
    assert len(centers) >= 2 and len(cylinders) >= 2 and len(cylinders[-1][1]) == 1
    position, rotation = task.world.body_pose("item_1")
    np.testing.assert_allclose(centers[-1][1][0], position, atol=1e-3)
    np.testing.assert_allclose(half_sizes[-1][1][0], [0.05, 0.0275, 0.0275], atol=1e-6)
    x, y, z, w = quaternions[-1][1][0]
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    assert yaw == pytest.approx(np.arctan2(rotation[1, 0], rotation[0, 0]), abs=np.radians(0.5))


def test_a_carton_is_planned_to_stop_on_a_corner_that_overlaps_its_lane_by_two_millimetres(monkeypatch):
    """On the height map a carton, flat-sided, meets a neighbour's corner standing 2 mm into its lane (it
    stops there: no brushing past, as a disc would); the check of the rule: shrinking what stands by a
    cell, as for a disc, has the plan run on past the corner to the wall."""
    import numpy as np

    import cobot_fill.task.place_plan as place_plan
    from cobot_fill.task.held_item import HeldItem

    config = parse_scenario({"scene": {"box": {"inner_length_m": 0.305, "inner_width_m": 0.245}}, **PAPER_RULE})
    grid = np.zeros((24, 30))
    grid[:6, :10] = 0.9  # the grid has the neighbour up to x = 0.10 ...
    heights = np.zeros((122, 152))
    heights[:28, :54] = 0.055  # ... the height map up to x = 0.108, y = 0.056
    camera = np.eye(4)
    camera[:3, 3] = [0.45, -0.1, 1.1]
    carton = HeldItem("carton", 0.10, 0.055, 0.055, 0)

    def plan():
        _, planned = place_plan.plan_place(grid, config, carton, box_in_robot=np.eye(4), camera_in_robot=camera,
                                           contact_map=(heights, 0.002))
        assert planned.placement.direction == (0.0, -1.0) and planned.placement.start_xy[0] - 0.05 < 0.108
        return planned.expected_xy_b

    assert plan()[1] == pytest.approx(0.056 + 0.0275, abs=1e-3)
    shrunk = place_plan.expected_center_on_heights
    monkeypatch.setattr(place_plan, "expected_center_on_heights",
                        lambda *args, **kwargs: shrunk(*args, **{**kwargs, "graze_cells": 1}))
    assert plan()[1] == pytest.approx(0.0275, abs=1e-3)


def test_the_planned_pose_seats_no_further_than_the_seat_goes():
    """The seat's plan stops where the seating move itself would (``planning.seat_max_travel_m``, 15 mm),
    not at a contact further off: the grid has a neighbour beside the goal (the seat points at it), the
    height map nothing (it has gone), and the carton is planned 15 mm along its seat; allowed 20 cm (the
    check of the rule), the plan goes on to the wall."""
    import numpy as np

    from cobot_fill.task.held_item import HeldItem
    from cobot_fill.task.place_plan import plan_place

    grid = np.zeros((24, 30))
    grid[:6, :10] = 0.9
    heights = np.zeros((122, 152))
    camera = np.eye(4)
    camera[:3, 3] = [0.45, -0.1, 1.1]
    carton = HeldItem("carton", 0.10, 0.055, 0.055, 0)

    def planned(seat_max_travel_m):
        config = parse_scenario({"scene": {"box": {"inner_length_m": 0.305, "inner_width_m": 0.245}},
                                 "planning": {"seat_max_travel_m": seat_max_travel_m}, **PAPER_RULE})
        _, plan = plan_place(grid, config, carton, box_in_robot=np.eye(4), camera_in_robot=camera,
                             contact_map=(heights, 0.002))
        assert plan.placement.direction == (0.0, -1.0) and plan.seat_b is not None and plan.seat_b[0] < -0.99
        return plan.placement.start_xy[0], plan.expected_xy_b

    start_x, (x, y) = planned(0.015)
    assert y == pytest.approx(0.0275, abs=1e-3)  # slid to the wall
    assert start_x - x == pytest.approx(0.015, abs=1.5e-3)
    _, (far_x, _) = planned(0.2)
    assert far_x == pytest.approx(0.05, abs=1e-3)  # seated to the x = 0 wall

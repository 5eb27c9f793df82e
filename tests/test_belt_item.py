"""The item at the pick station measured from depth (perception/belt_item.py): shape, size, height,
centre and a carton's yaw within 3 mm and 2 degrees, and its kind named from the catalogue."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cobot_fill.config import parse_scenario
from cobot_fill.experiments import perception_eval as ev
from cobot_fill.perception import Perception
from cobot_fill.perception import belt_item as belt
from cobot_fill.sim import World
from cobot_fill.sim.scene import yaw_quat


@pytest.mark.parametrize("noise", [False, True])
def test_every_kind_measured_within_3_mm_and_2_degrees_and_named(noise):
    for errors in ev.eval_belt_items(3, seed=11, noise=noise):
        assert (errors.missed, errors.wrong_kind) == (0, 0), errors
        assert errors.max_size_m <= 0.003 and errors.max_height_m <= 0.003, errors
        assert errors.max_center_m <= 0.003 and errors.max_yaw_deg <= 2.0, errors


def _near_square_carton_at_yaw_zero():
    config = parse_scenario({"robot": {"initial_q_rad": list(ev.PARKED_Q)}, "scene": {
        "items": {"count": 1, "kinds": [{"shape": "carton", "size_m": [0.07, 0.065, 0.05]}]},
        "box": {"wall_height_m": 0.03}}})
    world, perception = World(config), Perception(config)
    world.conveyor.enabled = False
    station, _ = world.site_pose("pick_station")
    world.set_free_body_pose("item_0", station + [-0.0012, 0.0091, 0.025 + 1e-4], yaw_quat(0.0))
    frame = ev.fresh_frame(world)
    return perception, frame, perception.locate_conveyor(frame)


def test_a_near_square_cartons_yaw_needs_the_fourth_moments(monkeypatch):
    """The check of the yaw rule: with the second moments' axis taken for a 70 x 65 mm carton (the few side
    pixels along two adjacent sides turn it), the yaw is off by nearly 2 degrees; the fourth moments
    give a fraction of one."""
    perception, frame, marker = _near_square_carton_at_yaw_zero()
    good = perception.measure_belt_item(frame, marker)
    assert abs(math.degrees(belt.wrap_half_turn(good.yaw_rad))) < 0.6
    monkeypatch.setattr(belt, "ELONGATED_MOMENT_RATIO", 1.0)
    broken = perception.measure_belt_item(frame, marker)
    assert abs(math.degrees(belt.wrap_half_turn(broken.yaw_rad))) > 1.5


def test_no_item_and_an_unknown_item():
    perception, frame, marker = _near_square_carton_at_yaw_zero()
    item = perception.measure_belt_item(frame, marker)
    assert perception.match_kind(item) == 0
    wider = belt.BeltItem(item.shape, item.length_m + 0.007, item.width_m, item.height_m, item.top_center_in_robot,
                          item.yaw_rad, item.pixels)
    assert perception.match_kind(wider) is None  # 7 mm off: not the 70 mm carton
    circle = belt.BeltItem("circle", 0.07, 0.07, item.height_m, item.top_center_in_robot, 0.0, item.pixels)
    assert perception.match_kind(circle) is None  # the same size, the wrong shape
    empty = ev.perception_config(noise=True)
    world = World(empty)
    world.conveyor.enabled = False
    frame = ev.fresh_frame(world)
    assert Perception(empty).measure_belt_item(frame, Perception(empty).locate_conveyor(frame)) is None


def test_wrap_half_turn():
    assert belt.wrap_half_turn(math.pi) == pytest.approx(0.0, abs=1e-12)
    assert belt.wrap_half_turn(-math.pi / 2) == pytest.approx(math.pi / 2)
    assert belt.wrap_half_turn(2.0) == pytest.approx(2.0 - math.pi)
    assert np.isclose(belt.wrap_half_turn(0.3), 0.3)

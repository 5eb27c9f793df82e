"""The ground-truth force on the items (sim/item_contacts.py): what the report's place force reads."""

from __future__ import annotations

import numpy as np
import pytest
from test_gripper import runner_at_item  # noqa: F401 (a fixture)

from cobot_fill.config import parse_scenario
from cobot_fill.sim import World
from cobot_fill.sim.item_contacts import HeldItemContacts
from cobot_fill.strategy.box import BoxGeometry


def _dropped_in_box(config):
    world = World(config)
    name = world.item_names()[0]
    origin, rotation = world.site_pose("box_frame")
    box = BoxGeometry.from_config(config.scene.box)
    centre = origin + rotation @ np.array([box.size_xy[0] / 2, box.size_xy[1] / 2, 0.0])
    world.set_free_body_pose(name, centre + np.array([0.0, 0.0, config.scene.items.item_kinds[0].height / 2 + 0.01]))
    return world, name


def test_an_item_resting_on_the_floor_feels_its_weight_and_nothing_holds_it():
    config = parse_scenario({"scene": {"items": {"count": 1}}, "safety": {"monitor": False}})
    world, name = _dropped_in_box(config)
    meter = HeldItemContacts(world.model, world.data, world.item_names())
    body = world.model.body(name).id
    for _ in range(150):  # falls 1 cm and settles (before its island sleeps)
        world.step()
    force = meter.force_on(body)
    weight = float(world.model.body_subtreemass[body]) * 9.81
    assert force[2] == pytest.approx(weight, rel=0.05) and np.hypot(*force[:2]) < 0.05 * weight
    assert meter.held_item() == -1 and meter.force_n() == 0.0  # the hand touches nothing
    meter._elliptic = False  # the same sum contact by contact through mj_contactForce
    assert np.allclose(meter.force_on(body), force, rtol=1e-12, atol=1e-12)
    world.model.opt.cone = 0  # pyramidal: only mj_contactForce decodes the pyramid's edges
    world.step()
    pyramid = HeldItemContacts(world.model, world.data, world.item_names())
    assert not pyramid._elliptic and pyramid.force_on(body)[2] == pytest.approx(weight, rel=0.05)


def test_the_held_item_is_the_one_the_fingers_touch(runner_at_item):  # noqa: F811 (the fixture)
    """What is held can be told apart: nothing before the grasp, the item once squeezed; its force counts
    the box and the items only (on the bench it is 0)."""
    runner = runner_at_item
    world = runner.world
    meter = HeldItemContacts(world.model, world.data, world.item_names())
    assert meter.held_item() == -1
    world.gripper.grasp(0.06, 30.0, speed_m_per_s=0.1)
    runner.hold(0.8)
    assert meter.held_item() == world.model.body("item_0").id
    assert meter.force_n() == 0.0  # it stands on the bench, not in the box

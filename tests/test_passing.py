"""An item the box has no place for is passed on (``additions.pass_unfit_items``, task/passing.py): the
verdict, the belt that carries it on, the run that goes on with the next item, and the planner's
orientations that do not fit the grid at all."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import ITEM_WAIT_S

from cobot_fill.cell import Cell
from cobot_fill.config.loader import load_scenario
from cobot_fill.strategy import BoxGeometry, Footprint
from cobot_fill.strategy.reference_packer import reference_pack
from cobot_fill.strategy.rules import plan_with_rule
from cobot_fill.task.held_item import HeldItem
from cobot_fill.task.passing import passes_on

SMALL = HeldItem("carton", 0.100, 0.055, 0.055, 0)
LARGE = HeldItem("carton", 0.120, 0.065, 0.060, 1)
ROOT = Path(__file__).resolve().parents[1]
KINDS = load_scenario(ROOT / "scenes" / "cartons.toml").scene.items.item_kinds  # the same two cartons


def test_an_item_is_passed_on_only_when_it_has_no_place_and_another_kind_has_one():
    def plan_for(fitting):
        return lambda held: "a plan" if (held.length_m, held.width_m) in fitting else None

    assert passes_on(plan_for({(0.100, 0.055)}), LARGE, KINDS)
    assert not passes_on(plan_for({(0.100, 0.055), (0.120, 0.065)}), LARGE, KINDS)  # it has a place
    assert not passes_on(plan_for(set()), LARGE, KINDS)  # the box is full for every kind
    assert not passes_on(plan_for({(0.100, 0.055)}), SMALL, KINDS)  # it fits
    assert not passes_on(plan_for(set()), SMALL, KINDS)
    assert passes_on(plan_for({(0.120, 0.065)}), SMALL, KINDS)  # the planner's word, whatever the sizes


@pytest.mark.parametrize("rule", ["paper", "scored"])
def test_an_orientation_larger_than_the_grid_has_no_goal_and_the_other_is_planned(rule):
    """A 122 x 67 mm carton in a 13 x 12 cell box: turned along y it spans 13 rows of 12; along x it fits."""
    placement = plan_with_rule(np.zeros((12, 13)), 0.01, Footprint.rectangle(0.122, 0.067), rule=rule)
    assert placement is not None and placement.yaw_rad == 0.0 and placement.size_rc == (7, 13)


def test_the_reference_packer_passes_misfits_over_when_the_task_does():
    """Small, large, small in a box that takes two small or one large: the large one fits nowhere after the
    first small; passed over, the second small goes in."""
    box = BoxGeometry(0.13, 0.125)
    stream = [SMALL.footprint(0.01, margin_m=0.001, plates=False), LARGE.footprint(0.01, margin_m=0.001, plates=False),
              SMALL.footprint(0.01, margin_m=0.001, plates=False)]
    assert reference_pack(stream, box=box, resolution=0.01, rule="scored").placed == 1
    assert reference_pack(stream, box=box, resolution=0.01, rule="scored", pass_misfits=True).placed == 2


@pytest.mark.parametrize("on", [True, False])
def test_the_belt_carries_on_a_carton_with_no_place_and_the_next_one_is_placed(on):
    """Small, large, small cartons (scenes/cartons.toml) in a 130 x 125 mm box: after the first small one
    the large one has no place. Passed on, it leaves the pick station, out of the box and the camera's view,
    and the second small one is placed; without the addition the box is full at the large one."""
    overrides = ["scene.box.inner_length_m=0.13", "scene.box.inner_width_m=0.125", "scene.items.count=3",
                 "scene.items.order=cycle", f"additions.pass_unfit_items={str(on).lower()}",
                 f"task.item_wait_s={ITEM_WAIT_S}"]
    config = load_scenario(ROOT / "scenes" / "cartons.toml", overrides)
    cell = Cell(config)
    record = cell.run(max_sim_s=300.0)
    world = cell.runner.world
    if not on:
        assert (record.end_reason, record.placed, record.passed_on, world.conveyor.passed) == ("box full", 1, 0, [])
        return
    assert (record.end_reason, record.placed, record.passed_on, world.conveyor.passed) == ("no more items", 2, 1, [1])
    position, _ = world.body_pose("item_1")
    assert position[0] < -0.3  # behind the robot, where the feeder's slots are
    box_origin, _ = world.site_pose("box_frame")
    assert np.linalg.norm(position[:2] - box_origin[:2]) > 0.5


def test_the_planners_ceiling_passing_packs_at_least_as_many_and_never_more_than_the_bound():
    """``tools/packing_ceiling.py`` on the small box of cartons (seed 2): passing the misfits over packs more
    than stopping at the first (9 against 7 of 10 at 1 cm), and no grid packs more than the bound."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("packing_ceiling", ROOT / "tools" / "packing_ceiling.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    stopping, passing = (tool.ceiling("cartons", (0.285, 0.235), 2, "scored", 0.01, p) for p in (False, True))
    assert stopping["bound"] == passing["bound"] == 10
    assert stopping["packed"] < passing["packed"] <= passing["bound"]


def _hole_map(radius_m: float, cell: float = 0.002) -> tuple[np.ndarray, float]:
    """A 0.2 m square contact map: neighbours 60 mm high all round a free hole of ``radius_m`` at (0.1, 0.1)."""
    n = int(0.2 / cell)
    ys, xs = np.mgrid[0:n, 0:n]
    free = np.hypot((xs + 0.5) * cell - 0.1, (ys + 0.5) * cell - 0.1) < radius_m
    return np.where(free, 0.0, 0.06), cell


def _put_down_at(x: float, y: float):
    from types import SimpleNamespace
    return SimpleNamespace(start_surface_m=0.0, layer_surface_m=0.0, targets=SimpleNamespace(
        start_position=np.array([x, y, 0.2])), placement=SimpleNamespace(yaw_rad=0.0))


def test_a_put_down_lands_on_a_neighbour_within_a_few_millimetres_of_its_outline():
    """A 70 mm cylinder over a hole 2 mm wider all round lands on the rims (the grasp and the perception err
    by millimetres); over one 8 mm wider it does not; nor where no contact map was taken (its surface 0).
    A plan so crowded is no place for the verdict."""
    from cobot_fill.task.clearances import lands_on_a_neighbour
    from cobot_fill.task.passing import clear_places

    cylinder = HeldItem("cylinder", 0.070, 0.070, 0.060, 0)
    plan = _put_down_at(0.1, 0.1)
    assert lands_on_a_neighbour(plan, cylinder, _hole_map(0.037), np.eye(4))
    assert not lands_on_a_neighbour(plan, cylinder, _hole_map(0.043), np.eye(4))
    assert not lands_on_a_neighbour(plan, cylinder, None, np.eye(4))
    assert clear_places(lambda held: (plan, _hole_map(0.037)), np.eye(4), one_layer=True)(cylinder) is None
    assert clear_places(lambda held: (plan, _hole_map(0.043)), np.eye(4), one_layer=True)(cylinder) is plan
    assert clear_places(lambda held: (plan, _hole_map(0.037)), np.eye(4), one_layer=False)(cylinder) is plan

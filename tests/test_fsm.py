"""The FSM's transition table matches docs/fsm.md; the task runs end to end on a small scene."""

from __future__ import annotations

import math
import re
from pathlib import Path

import mujoco
import pytest

from cobot_fill.cell import Cell
from cobot_fill.config import parse_scenario
from cobot_fill.task.fsm import STATES, TRANSITIONS
from cobot_fill.task.report import build_report, items_in_box

DOC = Path(__file__).resolve().parents[1] / "docs" / "fsm.md"


def test_transition_table_matches_the_docs():
    rows = re.findall(r"^\| (\w+) \| (\w+) \| (\w+) \|$", DOC.read_text(), flags=re.MULTILINE)
    assert rows[0] == ("trigger", "source", "destination")
    assert tuple(rows[1:]) == TRANSITIONS
    for _, source, destination in TRANSITIONS:
        assert source in STATES and destination in STATES


def small_scene(**overrides):
    data = {"scene": {"items": {"count": 2}}, "task": {"item_wait_s": 3.0}}
    for key, value in overrides.items():
        data.setdefault(key, {}).update(value)
    return parse_scenario(data)


class CycleWatch:
    """Where the arm was when the box was looked at, and whether it came home while holding an item."""

    def __init__(self, task: Cell) -> None:
        self.task = task
        self.looks: list[tuple[str, tuple[float, float]]] = []  # (FSM state, TCP xy)
        self.home_while_holding = False
        task.observers.append(self.observe)
        task.runner.tick_hooks.append(self.tick)

    def observe(self, task, event) -> None:
        from cobot_fill.task.events import PerceptionEvent

        if isinstance(event, PerceptionEvent):
            self.looks.append((task.state, tuple(task.runner.controller.dynamics.tcp_position[:2])))

    def tick(self) -> None:
        dynamics, task = self.task.runner.controller.dynamics, self.task
        if task.world.gripper.state().is_grasped and sum((dynamics.tcp_position - task.home_position) ** 2) < 4e-4:
            self.home_while_holding = True


def watched_run(config, max_sim_s: float) -> tuple[Cell, CycleWatch]:
    task = Cell(config)
    watch = CycleWatch(task)
    task.run(max_sim_s=max_sim_s)
    return task, watch


@pytest.fixture(scope="module")
def two_item_watched():
    return watched_run(small_scene(), 200.0)


@pytest.fixture(scope="module")
def two_item_run(two_item_watched):
    return two_item_watched[0]


def test_two_items_are_picked_from_the_conveyor_and_placed_in_the_box(two_item_run):
    task = two_item_run
    assert task.state == "done"
    assert task.record.end_reason == "no more items"
    assert task.record.placed == 2
    inside, upright, _ = items_in_box(task.world, task.config)
    assert inside == upright == 2
    result = build_report(task)
    assert result.failures == {}
    assert result.torque_demand.within_limits
    assert 0.1 < max(result.torque_demand.peak_ratio) < 1.0  # the law's own torque, before saturation
    assert 0.05 < max(result.torque_demand.peak_rate_ratio) < 1.0
    assert result.peak_place_force_n > 5.0  # the slides pressed against walls and items
    assert set(result.fsm_time_s) >= {"pick_from_conveyor", "move_to_start_pose", "place"}
    assert result.config.scene.items.count == 2
    split = result.wall_time_split_s.model_dump()
    assert all(v >= 0.0 for v in split.values())
    assert split["physics"] > 0 and split["control"] > 0 and split["render"] > 0 and split["perception"] > 0
    assert sum(split.values()) == pytest.approx(result.wall_time_s, rel=0.02)
    # Placement from ground truth: the first two goals of the paper's scan, reached within millimetres.
    assert [p.goal_cell for p in result.placements] == [(0, 0), (0, 6)]
    assert result.placement_success == 2 and result.placement_success_ratio == 1.0
    for placement in result.placements:
        assert placement.success and placement.slide_ok and placement.in_goal_footprint and placement.on_floor
        assert placement.position_error_m < 0.003 and placement.tilt_deg < 1.0
        assert placement.item is not None and placement.final_xy_m is not None


def test_the_box_is_looked_at_from_the_pick_and_the_arm_never_carries_an_item_home(two_item_watched):
    """``additions.plan_during_pick`` and ``guarded_approach`` (the defaults): the box is looked at while the
    gripper closes on the conveyor, the item goes straight to its start, the descents are guarded; with
    both off (the paper's cycle; ``pass_unfit_items``, which would look from the pick for its verdict, off
    too) the arm carries the item home to look, and an item takes 5 s longer."""
    task, watch = two_item_watched
    pick_xy = (task.config.scene.conveyor.pick_x_m, task.config.scene.conveyor.pick_y_m)
    assert len(watch.looks) == 2 and not watch.home_while_holding
    assert all(state == "pick_from_conveyor" and math.dist(xy, pick_xy) < 0.03 for state, xy in watch.looks)
    fast = build_report(task).cycle_time_s.per_item
    paper_cycle = small_scene(scene={"items": {"count": 1}},
                              additions={"plan_during_pick": False, "guarded_approach": False,
                                         "pass_unfit_items": False})
    slow_task, slow = watched_run(paper_cycle, 100.0)
    assert slow_task.record.placed == 1 and slow.home_while_holding
    assert [state for state, _ in slow.looks] == ["move_to_start_pose"]
    assert math.dist(slow.looks[0][1], task.home_position[:2]) < 0.01
    slow_cycle = build_report(slow_task).cycle_time_s.per_item[0]
    assert slow_cycle > fast[0] + 5.0


def test_same_seed_same_report():
    # With injected perception errors too: they are seeded like the rest.
    errors = {"box_xy_std_m": 0.002, "box_yaw_std_rad": 0.005, "marker_xy_std_m": 0.001}

    def run():
        task = Cell(small_scene(scene={"items": {"count": 1}}, perception={"error": errors}))
        task.run(max_sim_s=100.0)
        result = build_report(task).model_dump(mode="json")
        for key in ("wall_time_s", "real_time_factor", "wall_time_split_s"):
            result.pop(key)
        return result

    first = run()
    assert first == run()
    drawn = first["perception_errors"]
    assert len(drawn) >= 1 and all(e["box_dxy_m"] != [0.0, 0.0] and e["marker_dxy_m"] != [0.0, 0.0] for e in drawn)


def test_hidden_marker_gives_bounded_retries_and_a_recorded_failure():
    # Each try looks again for 3 s (the default, 10 s, only makes the run longer).
    config = small_scene(task={"max_retries": 2}, perception={"look_again_s": 3.0})

    def cover_marker(spec):
        conveyor = config.scene.conveyor
        spec.worldbody.add_geom(name="cover", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.06, 0.06, 0.002],
                                pos=[conveyor.pick_x_m + conveyor.marker_offset_m, conveyor.pick_y_m,
                                     conveyor.height_m + 0.02], rgba=[0.3, 0.3, 0.3, 1], contype=0, conaffinity=0)

    task = Cell(config, customize=cover_marker)
    task.run(max_sim_s=120.0)
    assert task.state == "done"
    assert task.record.failures["marker not found"] == 3  # the first try and 2 retries
    assert task.record.end_reason == "gave up: marker not found"
    assert task.now < 30.0  # three tries of a 3 s look each, and the arm's ways home


def test_cli_run_writes_a_report(tmp_path, capsys):
    import json

    from cobot_fill.cli import main
    from cobot_fill.paths import scenes_dir

    out = tmp_path / "report.json"
    code = main(["run", str(scenes_dir() / "autonomous.toml"), "--set", "scene.items.count=1", "--set",
                 "task.item_wait_s=2", "--report", str(out), "--quiet", "--seed", "3"])
    assert code == 0
    result = json.loads(out.read_text())
    import jsonschema

    jsonschema.validate(result, json.loads((DOC.parent / "report.schema.json").read_text()))
    assert result["seed"] == 3 and result["items_placed_robot"] == 1
    assert result["placement_success"] == 1 and result["torque_demand"]["within_limits"]
    assert "items_in_box" in capsys.readouterr().out
    assert main(["run", str(scenes_dir() / "autonomous.toml"), "--set", "controller.k_high_n_per_m=-3"]) == 2


def test_an_item_pulled_out_of_the_gripper_is_recorded_as_lost_and_the_next_one_comes():
    """While the hand carries the first item towards the box, a 'human' yanks it out (200 N on the item
    for 0.2 s); the FSM sees it slip, looks for it on the bench and goes on with the next item."""
    task = Cell(small_scene())
    world = task.world
    item = world.model.body("item_0").id
    pulled = {"at": None}

    def yank() -> None:
        # On the way, clear of the conveyor (the item must not fall back onto the belt's pick station).
        on_the_way = world.tcp_pose()[0][1] > -0.15
        if task.state == "move_to_start_pose" and pulled["at"] is None and world.gripper.state().is_grasped \
                and on_the_way:
            pulled["at"] = world.time_s
        if pulled["at"] is not None and world.time_s - pulled["at"] < 0.2:
            world.data.xfrc_applied[item, :3] = [0.0, 0.0, -200.0]
        else:
            world.data.xfrc_applied[item, :3] = 0.0

    task.runner.tick_hooks.append(yank)
    task.run(max_sim_s=200.0)
    assert pulled["at"] is not None
    # Seen as it happened, in the carry (task/recovery.py's carry watch), not at the put-down.
    assert task.record.failures["item slipped from the fingers"] == 1 and task.record.failures["item lost"] == 0
    picked_again = len(task.task.recoveries)
    assert task.record.placed == 1 + picked_again  # the second item made it, and the first if picked up again
    inside, _, _ = items_in_box(world, task.config)
    assert inside == 1 + picked_again


def test_the_arm_waits_aside_when_the_box_is_under_it_at_home():
    import math

    import numpy as np

    from cobot_fill.task.poses import box_under_arm

    def box_at(x, y, yaw, size=(0.305, 0.245)):
        c, s = math.cos(yaw), math.sin(yaw)
        rotation = np.array([[c, -s], [s, c]])
        corner = np.array([x, y]) - rotation @ (0.5 * np.array(size))
        pose = np.eye(4)
        pose[:2, :2], pose[:2, 3] = rotation, corner
        return pose

    home = np.array([0.307, 0.0])
    size = (0.305, 0.245)
    assert not box_under_arm(box_at(0.55, 0.05, 0.3), size, home)   # the default box, in front
    assert box_under_arm(box_at(0.435, 0.036, 1.89), size, home)    # turned, its near side at x = 0.3
    assert not box_under_arm(box_at(0.435, 0.036, 1.89), size, np.array([0.0, -0.307]))  # arm turned aside


def test_the_belt_is_looked_at_in_a_frame_taken_once_the_belt_stopped_the_item():
    """The camera delivers the scene a frame late: looked at the tick the belt stops it, the item shows still
    moving, short of the station by up to 10 mm at 0.15 m/s (a pick that far off holds it off-centre across
    the finger plates, and it comes down on a neighbour's side). The look waits for a frame of the item at
    rest; the check of the check: the same look without that wait measures it 4 mm or more short."""
    import numpy as np

    def measured_on_arrival(wait: bool) -> float:
        cell = Cell(small_scene())
        conveyor = cell.world.conveyor
        assert conveyor.item_at_rest_since() == 0.0  # the first stands at the station from the start
        conveyor.pass_on()  # carried on: the belt brings the second
        assert cell.runner.wait_until(conveyor.item_waiting, 15.0)
        since = conveyor.item_at_rest_since()
        assert since is not None and cell.runner.now - since < cell.world.camera.period_s
        _, measured = cell.task.look.belt(since_s=since if wait else None)
        truth = cell.world.item_poses()[0][conveyor.current]
        return float(np.linalg.norm(measured.top_center_in_robot[:2] - truth[:2]))

    assert measured_on_arrival(True) < 0.0015
    assert measured_on_arrival(False) > 0.004

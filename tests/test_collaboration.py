"""Working with the human (issue 7): the collaborative scenario (paper Fig. 9) recorded for rerun, and the
reorganizing scenario (paper Fig. 11). Ground truth judges; the robot saw only camera frames."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rerun.chunk import RrdReader

from cobot_fill.cell import Cell
from cobot_fill.config import load_scenario
from cobot_fill.paths import scenes_dir
from cobot_fill.task.events import PerceptionEvent
from cobot_fill.task.recording import record_task
from cobot_fill.task.report import build_report, capacity, items_in_box
from cobot_fill.viz import read_images, read_series, read_states


class Run:
    def __init__(self, task, result, tcp_over_box, perceptions):
        self.task, self.report, self.tcp_over_box, self.perceptions = task, result, tcp_over_box, perceptions


@pytest.fixture(scope="module")
def collaborative(tmp_path_factory):
    config = load_scenario(scenes_dir() / "collaborative.toml")
    task = Cell(config)
    world, human = task.world, task.human
    path = tmp_path_factory.mktemp("rrd") / "collaborative.rrd"
    recording = record_task(task, path=path)
    tcp_over_box = []  # (time, TCP speed) at every tick the hand is over the box (ground truth)
    last = [world.tcp_pose()[0]]

    def watch():
        position = world.tcp_pose()[0]
        if human.hand_over_box():
            tcp_over_box.append((world.time_s, float(np.linalg.norm(position - last[0])) / world.timestep_s))
        last[0] = position

    perceptions = []
    task.runner.tick_hooks.append(watch)
    task.observers.append(lambda t, event: perceptions.append(t.now) if isinstance(event, PerceptionEvent) else None)
    initial_box = world.body_pose("box")
    task.run(max_sim_s=900.0)
    recording.close()
    run = Run(task, build_report(task), np.array(tcp_over_box), perceptions)
    run.initial_box, run.path = initial_box, path
    return run


@pytest.mark.slow
def test_the_robot_and_the_human_fill_the_box(collaborative):
    result, task = collaborative.report, collaborative.task
    print(result.summary())
    assert result.items_placed_human == 8 and result.items_placed_robot >= 10
    assert result.fill_ratio >= 0.95
    inside, upright, _ = items_in_box(task.world, task.config)
    assert inside == upright == result.items_placed_robot + result.items_placed_human
    assert result.placement_success >= 10, [p.cause for p in result.placements if not p.success]
    assert result.torque_demand.within_limits


@pytest.mark.slow
def test_the_box_move_is_followed(collaborative):
    task = collaborative.task
    (p0, r0), (p1, r1) = collaborative.initial_box, task.world.body_pose("box")
    assert np.linalg.norm(p1[:2] - p0[:2]) > 0.05
    assert abs(math.atan2(r1[1, 0], r1[0, 0]) - math.atan2(r0[1, 0], r0[0, 0])) > 0.3
    moved = next(e.time_s for e in task.human.events if e.action == "move_box" and e.detail != "start")
    after = [it for it in task.record.iterations if it.ok and it.start_s > moved]
    assert len(after) >= 5
    # Every placement after the move was released in the moved box (B from fresh perception), the next
    # one where it was planned.
    box = task.config.scene.box
    for it in after:
        x, y = it.release_xy
        assert 0.0 < x < box.inner_length_m and 0.0 < y < box.inner_width_m
    assert math.dist(after[0].release_xy, after[0].placement.goal_xy) < 0.02


@pytest.mark.slow
def test_the_robot_is_at_rest_while_the_hand_is_over_the_box(collaborative):
    over = collaborative.tcp_over_box
    assert len(over) > 5000  # the human reached into the box for more than 5 s in all
    # Stopped (a motion slowed to rest over 0.1 s, the arm settling onto it) before the hand got there.
    assert over[:, 1].max() < 0.02, over[np.argmax(over[:, 1])]
    assert np.percentile(over[:, 1], 99) < 0.005
    assert collaborative.report.pauses.count >= 4


@pytest.mark.slow
def test_the_robot_never_touches_the_human(collaborative):
    """The scenario's co-worker never pushes the arm, and the robot pauses whenever he reaches in: not a
    single tick of contact (the ISO/TS 15066 limit would allow 140 N; this scenario needs none)."""
    result = collaborative.report
    assert result.human_contact_ticks == 0
    assert result.peak_human_contact_force_n == 0.0
    assert result.human_contact_within_limit


@pytest.mark.slow
def test_the_arm_keeps_to_what_speed_and_separation_monitoring_allows(collaborative):
    """The safety camera over the cell sees him all the way in: at every look that let the arm move, the
    true separation (when the look's frames were taken) was at least S_p at the speed it allowed, less S_p's
    allowance for the monitor's error (``docs/human.md``); the arm ran slowed near him."""
    safety = collaborative.report.safety
    assert collaborative.task.config.scene.safety_camera.enabled
    assert safety.ssm_least_margin_m is not None and safety.ssm_least_margin_m >= 0.0, safety.ssm_least_margin_at
    assert safety.slowed_s > 10.0


@pytest.mark.slow
def test_the_recording_holds_the_fig9_entities(collaborative):
    task, path = collaborative.task, collaborative.path
    rows: dict[str, int] = {}
    for chunk in RrdReader(str(path)).stream():
        rows[str(chunk.entity_path).lstrip("/")] = rows.get(str(chunk.entity_path).lstrip("/"), 0) + chunk.num_rows
    ticks = task.runner.ticks
    every = task.config.viz.decimation_ticks
    series = read_series(path)
    for name in ("plots/position/desired", "plots/position/measured", "plots/force", "plots/stiffness"):
        times, values = series[name]
        assert values.shape == (ticks // every, 3), name
        assert np.all(np.diff(times) > 0) and abs(times[-1] - task.now) < every * 1e-3 + 1e-6
    # The stiffness followed the slides: k_low across some of them, k_high outside.
    stiffness = series["plots/stiffness"][1]
    assert stiffness.min() < 400.0 and stiffness.max() > 1399.0
    # The contact thresholds were drawn while contact motions ran (3 N below the bias going down).
    times, thresholds = series["plots/force/threshold"]
    assert thresholds.shape == (ticks // every, 3) and np.isfinite(thresholds[:, 2]).sum() > 100
    assert np.isnan(thresholds).all(axis=1).sum() > len(times) / 2  # nothing drawn outside them
    perceptions = len(collaborative.perceptions)
    assert rows["camera/rgb"] == rows["camera/depth"] == perceptions > 10
    assert rows["world/box"] == perceptions
    plans = rows["grid/occupancy"]
    assert plans >= task.record.placed and rows["grid/goal"] == plans and rows["grid/u"] == plans
    assert rows["camera/plan/goal"] == rows["camera/plan/u"] == plans
    assert rows["fsm/state"] >= len(task.record.transitions)
    states = [state for _, state in read_states(path)]  # the initial state, then every transition
    assert states[0] == "pick_from_conveyor"
    assert states[1:] == [state for _, state, note in task.record.transitions if not note]
    assert rows["world/robot"] > task.now / task.config.viz.scene_3d_period_s * 0.9
    # The items and the hand are logged again only when they moved: at least once a placement, but not at
    # every sample.
    assert task.record.placed <= rows["world/items"] < rows["world/robot"] * 0.9
    assert 1 < rows["world/human"] < rows["world/robot"] * 0.9
    grid_images = read_images(path, "grid/occupancy")
    assert len(grid_images) == plans and grid_images[0][1].shape == task.perception.probabilities.shape


def bounding_area(world, config, names):
    origin, rotation = world.site_pose("box_frame")
    r = config.scene.items.diameter_m / 2
    xy = np.array([(rotation.T @ (world.body_pose(n)[0] - origin))[:2] for n in names])
    span = xy.max(axis=0) - xy.min(axis=0) + 2 * r
    return float(span[0] * span[1])


@pytest.mark.slow
def test_reorganizing_compacts_the_items_while_the_human_changes_them(tmp_path):
    config = load_scenario(scenes_dir() / "reorganize.toml")
    task = Cell(config)
    world = task.world
    path = tmp_path / "reorganize.rrd"
    recording = record_task(task, path=path)
    in_box = [f"item_{k}" for k in range(len(config.scene.box_items_xy_m))]
    before = bounding_area(world, config, in_box)
    task.run(max_sim_s=600.0)
    recording.close()
    result = build_report(task)
    print(result.summary(), result.reorganized_xy_m, result.human_events)
    assert result.end_reason == "every item reorganized"
    assert result.items_placed_human == 1
    assert any(e.action == "move_item" and "to (" in e.detail for e in result.human_events)
    # Fig. 11's panels are in the recording: OG and OG* of every plan, the detected items in the image.
    og, og_star = read_images(path, "grid/occupancy"), read_images(path, "grid_star/occupancy")
    assert len(og) == len(og_star) >= 4
    assert any((a[1] != b[1]).any() for a, b in zip(og, og_star, strict=True))  # OG* is not OG
    from cobot_fill.viz import read_rows
    assert len(read_rows(path, "camera/items", "Points2D:positions")) >= 4
    names = in_box + ["item_3"]  # the human's item
    inside, upright, _ = items_in_box(world, config)
    assert inside == upright == len(names) == 4
    after = bounding_area(world, config, names)
    print("bounding rectangle", before, "->", after)
    assert after <= 0.7 * before
    assert capacity(config) == 0  # the conveyor brings nothing: the bound is of its (empty) stream

"""The typed run report: its schema in docs/ is the model's, reports validate against it (and broken ones
do not), and the ground-truth judge of placements says what it sees."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from conftest import ITEM_WAIT_S

from cobot_fill.config import parse_scenario
from cobot_fill.sim import World
from cobot_fill.strategy import BoxGeometry, plan_placement
from cobot_fill.strategy.box import pose_matrix
from cobot_fill.task.events import PlacedEvent
from cobot_fill.task.report import PlacementJudge, RunReport, report_json_schema

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "docs" / "report.schema.json"


def test_the_schema_in_docs_is_the_models():
    assert json.loads(SCHEMA.read_text()) == report_json_schema()
    tool = ROOT / "tools" / "write_report_schema.py"
    if tool.exists():
        done = subprocess.run([sys.executable, str(tool), "--check"], capture_output=True, text=True)
        assert done.returncode == 0, done.stderr


def valid_report() -> dict:
    """The smallest report the model accepts (every key, a run that did nothing)."""
    demand = {"peak_ratio": [0.1] * 7, "ticks_over_limit": 0, "peak_rate_ratio": [0.1] * 7,
              "ticks_over_rate_limit": 0, "rate_limit_nm_per_s": 1000.0, "ticks": 10, "within_limits": True}
    return {"scenario": "t", "seed": 0, "end_reason": "no more items", "mode": "fill", "items_placed_robot": 0,
            "items_placed_human": 0, "items_removed_human": 0, "items_in_box": 0, "items_upright": 0, "capacity": 20,
            "fill_ratio": 0.0, "compactness": 0.0, "placement_success": 0, "placement_success_ratio": None,
            "placements": [], "items": {"items": [], "places": {}, "unaccounted": 0, "slips": 0, "slips_seen": 0},
            "faults": {"injected": {}, "frames_rejected": {}, "frames_waited_s": 0.0, "unfit_frames_used": 0,
                       "blind_looks": 0, "marker_waits_s": [], "dropped_recovery_s": []},
            "placement_failures": {}, "failures": {},
            "cycle_time_s": {"mean": None, "max": None, "per_item": []}, "sim_time_s": 1.0, "wall_time_s": 1.0,
            "real_time_factor": 1.0, "wall_time_split_s": {k: 0.1 for k in ("physics", "control", "render",
                                                                              "perception", "strategy", "other")},
            "peak_place_force_n": 0.0, "peak_human_contact_force_n": None, "human_contact_ticks": 0,
            "human_contact_within_limit": True, "human_events": [], "pauses": {"count": 0, "paused_motion_s": 0.0,
                                                                               "slowed_motion_s": 0.0,
                                                                               "monitor_frames": 0},
            "reflexes": [], "reorganized_xy_m": [], "fsm_time_s": {}, "torque_demand": demand, "camera_renders": 0,
            "safety": {"contacts": [], "peak_transient_n": {"hand": 0.0, "forearm": 0.0},
                       "peak_quasi_static_n": {"hand": 0.0, "forearm": 0.0},
                       "quasi_static_limit_n": {"hand": 140.0, "forearm": 160.0}, "longest_contact_s": 0.0,
                       "max_reflex_latency_s": None, "unanswered_contacts": 0, "stops": [],
                       "max_stop_after_human_left_s": None, "stopped_s": 0.0, "slowed_s": 0.0,
                       "min_separation_m": None, "reflex_torque_demand": demand, "human_withdrawals": 0,
                       "human_gave_up": 0, "items_lost": 0, "within_limits": True},
            "perception_errors": [],
            "config": json.loads(parse_scenario({}).model_dump_json())}


@pytest.mark.parametrize("break_it", [
    lambda r: r.pop("torque_demand"),
    lambda r: r.update(placement_success="all"),
    lambda r: r["torque_demand"].update(within_limits="yes"),
    lambda r: r.update(surprise=1),
    lambda r: r["config"]["controller"].update(k_high_n_per_m=-1.0),
])
def test_a_broken_report_fails_the_schema(break_it):
    schema = json.loads(SCHEMA.read_text())
    report = valid_report()
    jsonschema.validate(report, schema)
    RunReport.model_validate(report)
    break_it(report)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(report, schema)


# ----- the ground-truth judge -----

@pytest.fixture(scope="module")
def judge_world():
    config = parse_scenario({"scene": {"items": {"count": 1}, "box": {"yaw_rad": 0.4}}})
    return World(config), config


def judged(world, config, *, offset_b=(0.0, 0.0), tilt_deg=0.0, slide_ok=True, flip=False, release_offset=0.0):
    """Put item_0 at the first goal's centre of the box (plus ``offset_b``, tilted about B's x), and judge
    a placement event whose perceived box is the true one (or its 180 deg twin with ``flip``)."""
    res = config.perception.grid_resolution_m
    box = BoxGeometry.from_config(config.scene.box)
    grid = np.zeros(box.grid_shape(res))
    placement = plan_placement(grid, res, config.scene.items.diameter_m)
    origin, rotation = world.site_pose("box_frame")
    center_b = np.array([*placement.goal_xy, config.scene.items.height_m / 2]) + [*offset_b, 0.0]
    half = math.radians(tilt_deg) / 2
    yaw = math.atan2(rotation[1, 0], rotation[0, 0])
    # The item tilted about B's x axis: q = q_yaw * q_tilt.
    qw, qz = math.cos(yaw / 2), math.sin(yaw / 2)
    tw, tx = math.cos(half), math.sin(half)
    quat = (qw * tw, qw * tx, qz * tx, qz * tw)
    truth = pose_matrix(rotation, origin)
    world.set_free_body_pose("item_0", BoxGeometry.to_robot(center_b, truth), quat)
    perceived = truth.copy()
    goal = placement
    if flip:  # the same box seen from its opposite corner: x and y reversed, the goal mirrored
        perceived = pose_matrix(rotation @ np.diag([-1.0, -1.0, 1.0]), BoxGeometry.to_robot([*box.size_xy, 0.0], truth))
        mirrored = (box.inner_length_m - placement.goal_xy[0], box.inner_width_m - placement.goal_xy[1])
        goal = type(placement)(placement.goal_cell, placement.start_cell, mirrored, placement.start_xy,
                               placement.direction, placement.size_rc)
    release = BoxGeometry.to_robot(center_b, truth) + [release_offset, 0.0, 0.05]
    event = PlacedEvent(1.0, 0, goal, perceived, release, slide_ok, "" if slide_ok else "contact never found")
    return PlacementJudge(world, config).judge(event)


def test_the_judge_accepts_an_item_on_its_goal(judge_world):
    result = judged(*judge_world, offset_b=(0.002, -0.001))
    assert result.success and result.failure is None and result.cause == ""
    assert result.position_error_m == pytest.approx(math.hypot(0.002, 0.001), abs=1e-6)
    assert result.in_goal_footprint and result.on_floor and result.tilt_deg < 0.01 and result.item == "item_0"


@pytest.mark.parametrize(("kwargs", "failure"), [
    ({"offset_b": (0.012, 0.012)}, "off the goal"),  # 17 mm: beyond the 15 mm tolerance
    ({"tilt_deg": 8.0}, "tilted"),
    ({"slide_ok": False}, "slide failed"),
    ({"release_offset": 0.05}, "no item under the hand"),
])
def test_the_judge_refuses_a_wrong_placement(judge_world, kwargs, failure):
    result = judged(*judge_world, **kwargs)
    assert not result.success and result.failure == failure, result


def test_the_judge_sees_through_the_box_symmetry(judge_world):
    """Perception may put B at the box's opposite corner (its 180 deg twin): the goal is the same place."""
    straight, flipped = judged(*judge_world, offset_b=(0.003, 0.0)), judged(*judge_world, offset_b=(0.003, 0.0),
                                                                          flip=True)
    assert flipped.success and flipped.position_error_m == pytest.approx(straight.position_error_m, abs=1e-9)


@pytest.mark.slow
def test_a_recording_changes_nothing_of_the_run(tmp_path):
    """Recorded, a run renders each look's RGB too (nobody else reads it) and logs it: the report is the
    same as without the recording, but for the wall time. The recording holds the looks' RGB and the 3D
    scene: the arm's skeleton at every sample, the items (as the world has them, to the half millimetre
    below which they are not logged again) when they moved."""
    from cobot_fill.cell import Cell
    from cobot_fill.config import load_scenario
    from cobot_fill.paths import scenes_dir
    from cobot_fill.task.recording import record_task
    from cobot_fill.task.report import build_report

    config = load_scenario(scenes_dir() / "autonomous.toml")
    config = config.model_copy(update={"scene": config.scene.model_copy(
        update={"items": config.scene.items.model_copy(update={"count": 2})}),
        "task": config.task.model_copy(update={"item_wait_s": ITEM_WAIT_S})})
    reports = []
    for path in (None, tmp_path / "run.rrd"):
        task = Cell(config)
        recording = record_task(task, path=path) if path is not None else None
        task.run(max_sim_s=120.0)
        if recording is not None:
            recording.close()
            assert task.world.camera.renders > 0 and path.stat().st_size > 0
        report = build_report(task).model_dump(mode="json")
        for key in ("wall_time_s", "real_time_factor", "wall_time_split_s", "camera_renders"):
            report.pop(key)
        reports.append(report)
    assert reports[0]["items_in_box"] == 2
    assert reports[0] == reports[1]
    from cobot_fill.viz.reader import read_images, read_rows

    looks = read_rows(tmp_path / "run.rrd", "camera/depth", "DepthImage:buffer")
    assert len(read_images(tmp_path / "run.rrd", "camera/rgb")) == len(looks) >= 2
    robot = read_rows(tmp_path / "run.rrd", "world/robot", "LineStrips3D:strips")
    assert len(robot) > 0.9 * task.now / config.viz.scene_3d_period_s and len(robot[-1][1][0]) == 10
    items = read_rows(tmp_path / "run.rrd", "world/items", "Cylinders3D:centers")
    radii = read_rows(tmp_path / "run.rrd", "world/items", "Cylinders3D:radii")
    assert 2 <= len(items) < len(robot) and len(radii) == len(items)
    assert radii[-1][1] == pytest.approx([config.scene.items.diameter_m / 2] * len(task.world.item_names()))
    truth = np.array([task.world.body_pose(name)[0] for name in task.world.item_names()])
    np.testing.assert_allclose(np.array(items[-1][1]), truth, atol=1e-3)

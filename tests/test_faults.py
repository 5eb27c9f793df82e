"""Faults on purpose (``[faults]``, ``docs/faults.md``): the simulator's injectors, perception's checks of its
own frames, the carry watch that sees a slip, and the item ledger that accounts for every item. Each check is
shown failing when its detection is switched off."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from cobot_fill.cell import Cell
from cobot_fill.config import ConfigError, parse_scenario
from cobot_fill.experiments import perception_eval as ev
from cobot_fill.perception import dropped_item
from cobot_fill.perception.camera import CameraModel, RGBDFrame
from cobot_fill.perception.dropped_item import find_in_box
from cobot_fill.perception.frame_check import FROZEN, HOLED, STALE, FrameCheck, without_nan
from cobot_fill.sim import World
from cobot_fill.sim.faults import CameraFaults, episodes
from cobot_fill.strategy import BoxGeometry

PERIOD = 1.0 / 30.0


def _frame(t: float, seed: int, size=(48, 64)) -> RGBDFrame:
    rng = np.random.default_rng(seed)
    depth = (1.0 + 0.01 * rng.standard_normal(size)).astype(np.float32)
    camera = CameraModel.from_fovy(45.0, size[1], size[0], np.eye(4))
    return RGBDFrame(np.full((*size, 3), 200, np.uint8), depth, t, camera)


def test_faults_are_off_by_default_and_refuse_bad_values():
    config = parse_scenario({})
    assert not config.faults.enabled
    for bad in ({"camera": {"dropped_frame_rate": 1.0}}, {"gripper": {"slip_probability": -0.1}},
                {"camera": {"hole_rate": float("nan")}}, {"camera": {"unknown": 1}}):
        with pytest.raises(ConfigError, match="faults"):
            parse_scenario({"faults": bad})


def test_the_frame_check_finds_stale_frozen_and_holed_frames_and_passes_fresh_ones():
    check = FrameCheck(PERIOD, 1, max_invalid_fraction=0.2)
    first = _frame(1.0, 0)
    assert check.verdict(first, 1.0 + 1.5 * PERIOD) is None  # a frame of latency and a part of a period old
    second = _frame(1.0 + PERIOD, 1)
    assert check.verdict(second, 1.0 + 2.5 * PERIOD) is None
    assert check.verdict(first, 1.0 + 3.5 * PERIOD) == STALE  # handed out again two periods on: dropped
    frozen = RGBDFrame(second.rgb, second.depth.copy(), 1.0 + 3 * PERIOD, second.camera)
    assert check.verdict(frozen, 1.0 + 4.0 * PERIOD) == FROZEN  # new stamp, the same pixels
    holed = _frame(1.0 + 4 * PERIOD, 2)
    holed.depth[:20, :] = np.nan  # 42 % of the pixels
    assert check.verdict(holed, 1.0 + 5.0 * PERIOD) == HOLED
    few = _frame(1.0 + 5 * PERIOD, 3)
    few.depth[:2, :2] = np.nan
    assert check.verdict(few, 1.0 + 6.0 * PERIOD) is None
    assert (without_nan(few).depth[:2, :2] == 0.0).all() and np.isfinite(without_nan(few).depth).all()
    assert check.rejected == {STALE: 1, FROZEN: 1, HOLED: 1}


def test_camera_faults_drop_freeze_hole_and_occlude_frames_reproducibly():
    config = parse_scenario({"faults": {"camera": {"dropped_frame_rate": 0.3, "hole_rate": 0.5, "frozen_per_min": 6,
                                                   "frozen_s": 1.0, "marker_occluded_per_min": 6}}}).faults.camera
    runs = []
    for _ in range(2):
        log = []
        faults = CameraFaults(config, 7, PERIOD, log, 64, marker_box_px=lambda frame: (10, 10, 20, 20))
        delivered = [faults.deliver(slot, _frame(slot * PERIOD, slot)) for slot in range(1, 1800)]
        runs.append((delivered, log))
    (delivered, log), (again, _) = runs
    assert all(np.array_equal(a.depth, b.depth, equal_nan=True) and a.time_s == b.time_s
               for a, b in zip(delivered, again, strict=True))
    kinds = {e.kind for e in log}
    assert kinds == {"frame dropped", "depth holes", "camera frozen", "marker occluded"}
    stale = sum(f.time_s < (slot + 1) * PERIOD - 1e-9 for slot, f in enumerate(delivered))
    assert 0.2 < stale / len(delivered) < 0.45  # dropped (30 % of the rest) and nothing else old
    start, end = episodes(7, 1, 6, 1.0)[0]
    inside = [f for f in delivered if start + PERIOD <= f.time_s < end]
    assert inside and all(f.depth is inside[0].depth for f in inside)  # frozen: one frame, new stamps
    occluded = episodes(7, 2, 6, 3.0)[0]
    shown = [f for f in delivered if occluded[0] <= f.time_s < occluded[1] and f.rgb is not None]
    assert any((f.rgb[10:20, 10:20] == 128).all() for f in shown)


def _looking(camera_faults: dict, **scene):
    config = parse_scenario({"scene": {"items": {"count": 1}, **scene}, "faults": {"camera": camera_faults}})
    cell = Cell(config)
    return cell, cell.task.look


def test_an_occluded_marker_is_looked_for_again_until_it_shows(monkeypatch):
    cell, look = _looking({"marker_occluded_per_min": 20, "marker_occluded_s": 3.0})
    start, end = episodes(0, 2, 20, 3.0)[0]
    cell.runner.hold(start + 0.2)
    assert look.belt() == (None, None)  # covered: not seen
    detection, measured = look.belt(keep_looking=True, wait_s=0.5)
    assert detection is not None and measured is not None and end <= cell.runner.now < end + 0.6
    assert any(e.kind == "marker occluded" for e in cell.world.faults.log)


def test_a_frozen_stream_is_seen_and_waited_out(monkeypatch):
    cell, look = _looking({"frozen_per_min": 20, "frozen_s": 1.0})
    start, end = episodes(0, 1, 20, 1.0)[0]
    cell.runner.hold(start - 0.1)
    before = look.frame(rgb=False)
    cell.runner.hold(0.3)  # inside the freeze
    fresh = look.frame(rgb=False)
    assert look.check.rejected["frozen frame"] >= 1 and fresh.time_s >= end - 0.05
    assert not np.array_equal(fresh.depth, before.depth)
    # The check of the check: without it, the frozen frame is used as it comes.
    cell2, look2 = _looking({"frozen_per_min": 20, "frozen_s": 1.0})
    monkeypatch.setattr(FrameCheck, "verdict", lambda self, frame, now: None)
    cell2.runner.hold(start - 0.1)
    before = look2.frame(rgb=False)
    cell2.runner.hold(0.3)
    assert np.array_equal(look2.frame(rgb=False).depth, before.depth)


def test_dropped_and_holed_frames_are_not_fused(monkeypatch):
    faults = {"dropped_frame_rate": 0.5, "hole_rate": 0.5, "holes_per_frame": 12, "hole_size_px": 120}
    cell, look = _looking(faults)
    cell.runner.hold(1.0)
    frames = look.frames(6)
    stamps = [f.time_s for f in frames]
    assert len(set(stamps)) == 6 and look.check.rejected["stale frame"] >= 1
    assert look.check.rejected["depth holes"] >= 1
    assert all(np.isfinite(f.depth).all() and (f.depth > 0).mean() > 0.8 for f in frames)
    monkeypatch.setattr(FrameCheck, "verdict", lambda self, frame, now: None)
    cell2, look2 = _looking(faults)
    cell2.runner.hold(1.0)
    unchecked = look2.frames(6)
    assert len({f.time_s for f in unchecked}) < 6 or min((f.depth > 0).mean() for f in unchecked) < 0.8


def _box_looks(item_height_m: float, looks: int = 10) -> tuple[int, str]:
    """How many of ``looks`` frames find the default box filled with 20 items of ``item_height_m`` standing on
    its floor. (Items whose tops are level with the rim of a box of one layer are refused by the config; a box
    filled in layers has them. The kind's height is set past that check here, for the detector alone.) And
    why the last look found none (the detector's ``miss``)."""
    from cobot_fill.perception.box_detection import BoxDetector
    from cobot_fill.sim.world import World
    from cobot_fill.strategy.box import BoxGeometry

    xy = [(0.035 + 0.06 * i, 0.035 + 0.06 * j) for j in range(4) for i in range(5)]
    base = parse_scenario({"scene": {"items": {"count": 0}, "box_items_xy_m": xy}})
    items = base.scene.items.model_copy(update={"height_m": item_height_m})
    config = base.model_copy(update={"scene": base.scene.model_copy(update={"items": items})})
    world = World(config)
    detector = BoxDetector(box=BoxGeometry.from_config(config.scene.box))
    found = 0
    for _ in range(looks):
        world.step(40)
        box = detector.detect(world.camera.capture(rgb=False))
        found += box is not None and np.hypot(box.center_xy[0] - config.scene.box.center_x_m,
                                               box.center_xy[1] - config.scene.box.center_y_m) < 0.003
    world.close()
    return found, detector.miss


def test_the_box_is_found_at_every_look_with_its_items_level_with_its_rim_or_above_it(monkeypatch):
    wall = parse_scenario({}).scene.box.wall_height_m
    for height in (wall - 0.005, wall, wall + 0.003, wall + 0.02):  # tops 5 mm under the rim, level, above
        assert _box_looks(height) == (10, ""), height
    # The check of the check: the whole cluster taken for the rim, items level with it hide the box.
    from cobot_fill.perception import box_detection

    monkeypatch.setattr(box_detection, "_outline_band", lambda xy, *args: xy)
    found, why = _box_looks(wall, looks=3)
    assert found == 0 and "on the fitted rim" in why  # the report's faults.box_misses say so


def _box_before_and_after(*poses, holding=((0.04, 0.04), (0.11, 0.04))):
    """(frame before, frames after item 0 is put at each of ``poses`` (position in B, quat), box_in_robot, box
    geometry, the kind) in a box holding items standing at ``holding`` (in B), the camera's noise on."""
    config = ev.perception_config(noise=True, items=1, box_items_xy_m=[list(xy) for xy in holding])
    world = World(config)
    world.conveyor.enabled = False
    origin, rotation = world.site_pose("box_frame")
    box_in_robot = np.eye(4)
    box_in_robot[:3, :3], box_in_robot[:3, 3] = rotation, origin
    before = ev.fresh_frame(world)
    after = []
    for position, quat in poses:
        world.set_free_body_pose("item_0", rotation @ np.asarray(position) + origin, quat)
        after.append(ev.fresh_frame(world))
    return before, after, box_in_robot, BoxGeometry.from_config(config.scene.box), config.scene.items.item_kinds[0]


def test_an_item_fallen_into_the_box_is_found_standing_or_lying_or_on_another(monkeypatch):
    kind = parse_scenario({}).scene.items.item_kinds[0]
    r, h = kind.length_m / 2, kind.height
    lying = (np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0)  # a quarter turn about B's x: its axis along y
    before, (standing, down, on_top), box_in_robot, box, kind = _box_before_and_after(
        ((0.22, 0.15, h / 2), (1.0, 0.0, 0.0, 0.0)), ((0.20, 0.15, r), lying), ((0.04, 0.04 + 0.01, h + r), lying))
    near = tuple((box_in_robot @ [0.2, 0.12, 0.0, 1.0])[:2])

    def find(after, near_xy=near):
        return find_in_box(before, after, near_xy, box_in_robot=box_in_robot, box=box, max_height_m=0.2)

    up = find(standing)
    assert up is not None and up.shape == "circle" and not up.lying
    assert abs(up.length_m - kind.length_m) < 0.004 and abs(up.height_m - h) < 0.003
    center = (box_in_robot @ [0.22, 0.15, h, 1.0])[:3]
    assert np.linalg.norm(up.top_center_in_robot[:2] - center[:2]) < 0.003
    flat = find(down)
    assert flat is not None and flat.lying
    assert abs(flat.width_m - h) < 0.008 and abs(flat.height_m - 2 * r) < 0.004  # along its axis; its diameter
    high = find(on_top, tuple((box_in_robot @ [0.04, 0.05, 0.0, 1.0])[:2]))
    # On another item: measured above it, the surface it lies on that item's top.
    assert high is not None and high.lying and abs(high.height_m - 2 * r) < 0.006
    assert abs(high.top_center_in_robot[2] - high.height_m - (box_in_robot[2, 3] + h)) < 0.006
    assert find(before) is None  # nothing rose
    # The check of the check: asking for more rise than an item has, the fallen item is not seen.
    monkeypatch.setattr(dropped_item, "MIN_RISE_M", 0.5)
    assert find(standing) is None


def test_an_item_standing_on_two_others_in_the_box_is_picked_with_both_fingers_landing_on_them(monkeypatch):
    """Fallen upright across two standing items' tops: measured above them; the hand turned so that both
    fingers come down on those tops (across the line between the two), not into the floor beside them. The
    check of the check: without the fingers' landing asked, the first turn tried (the fingers over the floor)
    would do."""
    from cobot_fill.task import sighting

    h = parse_scenario({}).scene.items.item_kinds[0].height
    before, (bridging,), box_in_robot, box, kind = _box_before_and_after(
        ((0.13, 0.10, 1.5 * h), (1.0, 0.0, 0.0, 0.0)), holding=((0.10, 0.10), (0.16, 0.10)))
    near = tuple((box_in_robot @ [0.13, 0.08, 0.0, 1.0])[:2])
    found = find_in_box(before, bridging, near, box_in_robot=box_in_robot, box=box, max_height_m=0.2)
    assert found is not None and not found.lying and abs(found.height_m - h) < 0.006
    rest_z = float(found.top_center_in_robot[2] - found.height_m)
    assert abs(rest_z - (box_in_robot[2, 3] + h)) < 0.006
    seen = sighting.on_items(bridging, found, rest_z)
    assert seen is not None and seen.in_box
    across = np.array([-np.sin(seen.item.yaw_rad), np.cos(seen.item.yaw_rad)])  # where the fingers close, in R
    assert np.allclose(seen.rotation[:2, 1] * np.sign(seen.rotation[:2, 1] @ across), across, atol=1e-6)
    # Each finger (at the clearance beyond the item's side) over a different one of the two tops, in B.
    to_box = box_in_robot[:2, :2].T
    center = to_box @ (found.top_center_in_robot[:2] - box_in_robot[:2, 3])
    fingers = [center + side * (found.width_m / 2 + 0.02) * (to_box @ across) for side in (-1, 1)]
    under = sorted(int(np.argmin([np.hypot(*(f - xy)) for xy in ((0.10, 0.10), (0.16, 0.10))])) for f in fingers)
    assert under == [0, 1]
    assert all(min(np.hypot(*(f - xy)) for xy in ((0.10, 0.10), (0.16, 0.10))) < kind.length_m / 2 for f in fingers)
    # Checks of the check: no landing asked, the fingers over the floor beside the two would do; with the
    # item in a corner (walls beside it on both axes) no turn has room.
    assert dropped_item.room_for_fingers(bridging, replace(found, yaw_rad=0.0), floor_z=rest_z)
    assert not dropped_item.room_for_fingers(bridging, replace(found, yaw_rad=0.0), floor_z=rest_z, landing=True)
    before, (cornered,), box_in_robot, box, kind = _box_before_and_after(
        ((0.03, 0.03, 1.5 * h), (1.0, 0.0, 0.0, 0.0)), holding=((0.03, 0.03),))
    found = find_in_box(before, cornered, tuple((box_in_robot @ [0.03, 0.03, 0.0, 1.0])[:2]),
                        box_in_robot=box_in_robot, box=box, max_height_m=0.2)
    assert found is not None and sighting.on_items(cornered, found, found.top_center_in_robot[2] - found.height_m) \
        is None


def test_an_item_lying_on_the_bench_under_the_arm_at_home_by_the_box_wall_is_held_by_its_ends(monkeypatch):
    """Fallen on the bench against the box's -x wall, its axis along the wall, under the arm at home (seen in a
    10 % slip run): the robot's own points (the self-filter) are no obstacle to the hand's body, so it is held by
    its flat ends; held across its round side a finger would come down on the wall, and that grip is refused.
    The checks of the check: with the arm's points kept, neither grip has room and the item is reported as
    lying with no room for the fingers."""
    from cobot_fill.task import recovery

    cell = Cell(parse_scenario({"scene": {"items": {"count": 1}}}))
    cell.world.conveyor.enabled = False
    kind = cell.config.scene.items.item_kinds[0]
    lying = (np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0)  # its axis along y
    box_x = cell.config.scene.box.center_x_m - cell.config.scene.box.inner_length_m / 2
    cell.world.set_free_body_pose("item_0", np.array([box_x - 0.044, 0.099, kind.length_m / 2]), lying)
    cell.runner.hold(0.3)  # a frame of the item where it lies; the controller model at the arm's pose (its skeleton)
    task = cell.task
    frame = task.look.frame(rgb=False)
    assert task.look.detect_box(frame) is not None
    assert np.linalg.norm(cell.runner.tcp_position[:2] - [box_x - 0.044, 0.099]) < 0.12  # the arm over it
    slip = recovery.Slip(cell.world.time_s, (box_x - 0.044, 0.099))
    task._bench_no_room = False
    seen = task._dropped_on_bench(slip, frame)
    assert seen is not None and seen.item.lying and seen.depth_m is None  # by its ends, not turned across
    assert abs(abs(seen.rotation[1, 1]) - 1.0) < 0.01  # the fingers close along y, on its flat ends
    assert not task._bench_no_room
    turned, _ = dropped_item.turned_across(seen.item)
    assert not dropped_item.room_for_fingers(frame, turned, hand=True, points=task._not_the_robot(frame))
    # The checks of the check: the arm's points kept, no grip has room.
    monkeypatch.setattr(type(task), "_not_the_robot",
                        lambda self, f: f.camera.deproject(f.depth, f.depth > 0.0))
    assert task._dropped_on_bench(slip, frame) is None and task._bench_no_room


def test_an_item_fallen_by_the_robots_base_is_measured_alone(monkeypatch):
    """The base's edge reads in the bench's height band within the search radius: the item is the blob nearest
    where it fell, measured alone (and, with every blob kept, measured together with the base)."""
    config = parse_scenario({"scene": {"items": {"count": 1}}})
    world = World(config)
    world.conveyor.enabled = False
    kind = config.scene.items.item_kinds[0]
    lying = (np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0)
    args = {"box_in_robot": None, "box": BoxGeometry.from_config(config.scene.box), "pick_in_robot": None,
            "belt_length_m": 1.0, "belt_width_m": 0.1, "max_height_m": 0.08}
    for xy in ((0.30, 0.10), (0.28, 0.10), (0.27, 0.14)):
        world.set_free_body_pose("item_0", np.array([*xy, kind.length_m / 2]), lying)
        frame = ev.fresh_frame(world)
        item = dropped_item.find_dropped(frame, (0.3, 0.0), **args)
        assert item is not None and item.lying
        assert abs(item.length_m - kind.length_m) < 0.005 and abs(item.width_m - kind.height) < 0.008
    monkeypatch.setattr(dropped_item, "nearest_blob", lambda frame, *args, **kwargs: frame)
    merged = dropped_item.find_dropped(frame, (0.3, 0.0), **args)
    assert merged is None or merged.width_m > 0.2


def test_the_box_is_found_with_an_item_standing_on_a_corner_of_its_rim(monkeypatch):
    """An item that slipped onto the rim's corner hides it: the corner covered (the depth there above the rim's
    band), the other three corners place the box; an empty corner would not do (the check of the check: the
    cover not accepted, the box is not found, and the miss says which corner)."""
    from cobot_fill.perception.box_detection import BoxDetector

    config = ev.perception_config(noise=True, items=1)
    world = World(config)
    world.conveyor.enabled = False
    origin, rotation = world.site_pose("box_frame")
    box = config.scene.box
    kind = config.scene.items.item_kinds[0]
    for corner in ((-box.wall_thickness_m / 2, -box.wall_thickness_m / 2),
                   (box.inner_length_m + box.wall_thickness_m / 2, box.inner_width_m + box.wall_thickness_m / 2)):
        on_rim = [*corner, box.wall_height_m + kind.height / 2 + 1e-4]
        world.set_free_body_pose("item_0", rotation @ np.array(on_rim) + origin)
        frame = ev.fresh_frame(world)
        detector = BoxDetector(box=BoxGeometry.from_config(box))
        found = detector.detect(frame)
        assert found is not None, detector.miss
        assert np.hypot(found.center_xy[0] - box.center_x_m, found.center_xy[1] - box.center_y_m) < 0.003
    monkeypatch.setattr(BoxDetector, "_covered", lambda self, frame, corner: False)
    assert detector.detect(frame) is None and "a corner without rim points" in detector.miss

"""Faults on purpose in whole runs (``docs/faults.md``): a slip seen in the carry and the item picked up again,
an item arriving on its side, two arriving touching, a gap in the belt, fingers that do not close, an item
knocked in the box; each, where it has one, with its detection switched off to show the check fails."""

from __future__ import annotations

import math
from dataclasses import replace

import cv2
import numpy as np
import pytest
from conftest import ITEM_WAIT_S

from cobot_fill.cell import Cell
from cobot_fill.config import parse_scenario
from cobot_fill.perception import Perception
from cobot_fill.perception.belt_item import BeltItemDetector
from cobot_fill.sim.faults import episodes
from cobot_fill.sim.gripper import Gripper, GripperMode
from cobot_fill.task import recovery
from cobot_fill.task.box_filling import BoxFillingTask
from cobot_fill.task.look import Looking
from cobot_fill.task.report import build_report

#: Items standing in the box before the run (in B [m]): along two of its walls, where the robot places first.
BOX_ITEMS = ((0.04, 0.04), (0.10, 0.04), (0.16, 0.04), (0.22, 0.04), (0.04, 0.10), (0.10, 0.10), (0.04, 0.16))
# A run waits conftest.ITEM_WAIT_S for the next item; one whose every item was placed ends there
# (``task.max_items``), without that last wait.


def _one_carry(seed: int = 0, box_items=(), **faults) -> Cell:
    config = parse_scenario({"seed": seed, "faults": {"gripper": faults},
                             "task": {"item_wait_s": ITEM_WAIT_S, "max_items": 1},
                             "scene": {"items": {"count": 1}, "box_items_xy_m": [list(xy) for xy in box_items]}})
    cell = Cell(config)
    cell.run(max_sim_s=14.0)
    return cell


@pytest.mark.ledger_may_lose
def test_a_slip_is_seen_when_it_happens_the_item_is_picked_again_and_the_ledger_says_so(monkeypatch):
    picked_again, landed = 0, set()
    for seed in (0, 3):  # every carry slips: into the box among its items (seed 0) or onto the bench beside it (3)
        cell = _one_carry(seed, BOX_ITEMS, slip_probability=1.0)
        slips = [e for e in cell.world.faults.log if e.kind == "slipped (fault)"]
        assert slips and all(e.item == 0 for e in slips)
        report = build_report(cell)
        ledger = report.items
        assert ledger.slips == len(slips) == ledger.slips_seen and ledger.unaccounted == 0
        events = ledger.items[0].events
        seen = [e.time_s for e in events if e.event == "slip seen by the robot"]
        assert len(seen) == len(slips) and all(0.0 <= t - e.time_s < 0.5 for t, e in zip(seen, slips, strict=True))
        # The load on the hand fell first: seen within 50 ms of the grip giving way, by the observer's load.
        assert [why for _, why in cell.task.carry.seen] == [recovery.LOAD_CUE] * len(slips)
        assert all(0.0 < t - e.time_s < 0.05 for (t, _), e in zip(cell.task.carry.seen, slips, strict=True))
        assert report.failures.get("item slipped from the fingers", 0) >= 1  # the carry ended on it
        # Every slip that came to rest on the bench or in the box, early enough to be dealt with, picked up again,
        # the hand running into nothing (beside the box its body passes over the wall and the items in it).
        assert not _reflexes_picking_again(cell)
        early = [_landed(events, e.time_s) for e in slips if e.time_s < report.sim_time_s - 8.0]
        assert ledger.slips_picked_again >= sum(1 for where in early if where in ("bench", "box"))
        landed.update(early)
        picked_again += ledger.slips_picked_again
        assert len(cell.task.recoveries) == ledger.slips_picked_again
    assert picked_again >= 2 and {"bench", "box"} <= landed  # the recovery itself ran, from both


@pytest.mark.slow
@pytest.mark.ledger_may_lose
def test_a_slip_with_its_detection_or_its_recovery_switched_off_is_missed(monkeypatch):
    """The checks of the check of the slip test above (four runs more: ``-m slow``). Not looking in the box, the
    item fallen there (seed 0) is left; without the carry watch the slip goes unseen and the ledger says so.
    Beside the box, the hand's body not looked under: it runs into the box's items on the way down."""
    room = recovery.room_for_fingers
    with monkeypatch.context() as patch:
        patch.setattr(recovery, "room_for_fingers", lambda *args, **kwargs: room(*args, **{**kwargs, "hand": False}))
        assert _reflexes_picking_again(_one_carry(3, BOX_ITEMS, slip_probability=1.0))
    monkeypatch.setattr(recovery, "find_in_box", lambda *args, **kwargs: None)
    unseen = build_report(_one_carry(0, BOX_ITEMS, slip_probability=1.0))
    assert unseen.items.slips_picked_again == 0 and unseen.failures.get("dropped item not seen on the bench or in "
                                                                        "the box") == 1
    monkeypatch.setattr(recovery.CarryWatch, "_load_gone", lambda self: False)  # the width alone: 0.25 s later
    width = _one_carry(0, slip_probability=1.0)
    first = next(e.time_s for e in width.world.faults.log if e.kind == "slipped (fault)")
    assert width.task.carry.seen[0][1] == recovery.WIDTH_CUE and width.task.carry.seen[0][0] - first > 0.2
    monkeypatch.setattr(recovery.CarryWatch, "__call__", lambda self: None)
    blind = build_report(_one_carry(0, slip_probability=1.0)).items
    assert blind.slips >= 1 and blind.slips_seen == 0 and blind.unaccounted == 1
    assert "never saw it" in blind.items[0].unaccounted_why


def _reflexes_picking_again(cell: Cell) -> list[float]:
    """When a collision reflex stopped the arm between a slip seen and what became of the dropped item (picked up
    again, or left where it fell)."""
    notes = cell.task.record.transitions
    ends = [t for t, _, note in notes if "picked a dropped item up again" in note or "left where it fell" in note]
    spans = [(t0, min((t for t in ends if t >= t0), default=math.inf)) for t0, _ in cell.task.carry.seen]
    return [t for t, _, note in notes if note.startswith("collision reflex") and any(a <= t <= b for a, b in spans)]


def _landed(events, slip_s: float) -> str:
    """Where an item that slipped at ``slip_s`` came to rest (its events)."""
    after = [e for e in events if e.time_s >= slip_s]
    region = next(e.region for e in after if e.event == "slipped from the robot's fingers")
    for e in after:
        if e.event == "came to rest":
            return e.region
        if e.event == "picked by the robot":
            break
    return region


def _run(max_sim_s: float, **sections) -> Cell:
    task = {"item_wait_s": ITEM_WAIT_S, "max_items": sections["scene"]["items"]["count"], **sections.get("task", {})}
    cell = Cell(parse_scenario({**sections, "task": task}))
    cell.run(max_sim_s=max_sim_s)
    return cell


def _faults_of(cell: Cell, kind: str) -> list:
    return [e for e in cell.world.faults.log if e.kind == kind]


def _noted(cell: Cell, text: str) -> bool:
    return any(text in note for _, _, note in cell.task.record.transitions)


def test_an_item_arriving_on_its_side_is_measured_lying_and_boxed(monkeypatch):
    sections = {"scene": {"items": {"count": 2}}, "faults": {"belt": {"on_side_probability": 1.0}}}
    cell = _run(40.0, **sections)
    assert [e.item for e in _faults_of(cell, "arrived on its side")] == [1]  # item 0 waits at the station
    report = build_report(cell)
    assert report.items_placed_robot == 2 and report.items.places.get("in the box at its goal") == 2
    # The check of the check: measured as if upright (its top a strip), the fingers miss it.
    monkeypatch.setattr(BeltItemDetector, "__init__", _never_lying(BeltItemDetector.__init__))
    blind = build_report(_run(40.0, **sections))
    assert blind.items_placed_robot < 2 and blind.failures.get("grasp failed", 0) >= 1


def _never_lying(init):
    def wrapped(self, *args, **kwargs):
        init(self, *args, **kwargs)
        self.curved_top_fraction = 0.0
    return wrapped


def test_two_items_arriving_touching_are_picked_one_at_a_time(monkeypatch):
    sections = {"scene": {"items": {"count": 3}}, "faults": {"belt": {"touching_probability": 1.0}}}
    cell = _run(45.0, **sections)
    assert [e.item for e in _faults_of(cell, "arrived touching")][:1] == [2]  # behind item 1
    report = build_report(cell)
    assert report.items_placed_robot == 3 and report.placement_success == 3
    assert _noted(cell, "items touching at the station")
    monkeypatch.setattr(Perception, "measure_front_item", lambda self, frame, marker: None)
    blind = build_report(_run(45.0, **sections))
    assert blind.items_placed_robot < 3 and any("wider than the hand" in k for k in blind.failures)


def test_a_belt_gap_is_waited_out(monkeypatch):
    sections = {"scene": {"items": {"count": 2}}, "faults": {"belt": {"gap_per_min": 60.0, "gap_s": 25.0}},
                "task": {"item_wait_s": 30.0}}
    start, end = episodes(0, 6, 60.0, 25.0)[0]
    cell = _run(60.0, **sections)
    assert _faults_of(cell, "belt gap") and build_report(cell).items_placed_robot == 2
    # It waited more than 10 s for the second item (and not for a third: both placed, the run ended).
    assert build_report(cell).end_reason == "placed the requested number of items"
    assert cell.runner.phase.times()["wait_for_item"] > 10.0
    # Waiting less than the gap lasts, the run ends with an item still in the feeder (and accounted for).
    sections["task"]["item_wait_s"] = 5.0
    short = build_report(_run(60.0, **sections))
    assert short.end_reason == "no more items" and short.items_placed_robot == 1
    assert short.items.places.get("in the feeder") == 1 and short.items.unaccounted == 0
    assert end - start == 25.0


def test_fingers_that_do_not_close_are_seen_and_the_pick_tried_again(monkeypatch):
    # Seed 2 draws the first grasp's fault and not the second's (sim/faults.py's spawn key (50, 9, grasp)).
    sections = {"seed": 2, "scene": {"items": {"count": 1}}, "faults": {"gripper": {"close_fail_probability": 0.5}}}
    cell = _run(30.0, **sections)
    assert len(_faults_of(cell, "fingers did not close")) == 1
    report = build_report(cell)
    assert report.failures.get("grasp failed") == 1 and report.items_placed_robot == 1
    assert report.placement_success == 1
    # The check of the check: a hand that says "grasped" whenever told to grasp (no width check) carries its
    # empty fingers to the box and puts nothing down there.
    monkeypatch.setattr(Gripper, "_grasped", lambda self, width: self._mode is GripperMode.GRASP)
    blind = build_report(_run(30.0, **sections))
    assert "grasp failed" not in blind.failures and blind.items_placed_robot > blind.placement_success


def test_an_item_that_cannot_be_picked_is_passed_on_and_the_run_goes_on(monkeypatch):
    sections = {"scene": {"items": {"count": 1}}, "faults": {"gripper": {"close_fail_probability": 1.0}}}
    report = build_report(_run(55.0, **sections))
    tries = parse_scenario(sections).task.max_retries + 1
    assert report.failures == {"grasp failed": tries, "item not picked, passed on": 1}
    assert report.end_reason == "no more items" and report.items.places == {"in the outfeed": 1}
    # The check of the check: with every failed pick only tried again, the run gives up on the first item.
    monkeypatch.setattr(BoxFillingTask, "_pick_failed", _without_passing_on(BoxFillingTask._pick_failed))
    assert build_report(_run(55.0, **sections)).end_reason == "gave up: grasp failed"


def _without_passing_on(pick_failed):
    def wrapped(self, cause, *, from_belt=False):
        pick_failed(self, cause)
    return wrapped


def test_an_item_knocked_in_the_box_is_planned_around(monkeypatch):
    sections = {"scene": {"items": {"count": 3}, "box_items_xy_m": [[0.12, 0.12]]},
                "faults": {"box": {"knock_per_min": 6.0}}}
    cell = _run(62.0, **sections)
    knocked = _faults_of(cell, "knocked (fault)")
    assert knocked
    report = build_report(cell)
    assert report.items.unaccounted == 0 and report.items_placed_robot == 3
    assert all(p.success for p in report.placements)  # the knocked item seen where it went: no goal on it
    item = report.items.items[knocked[0].item]
    assert any(e.event == "knocked (fault)" for e in item.events)
    # The check of the check: a camera that shows the first knocked item as it stood before the knock, the robot
    # puts an item down on it (seed 0: where it fell lies a later goal).
    _blind_to_the_first_knock(monkeypatch)
    blind = build_report(_run(62.0, **sections))
    assert blind.items_placed_robot < 3 and blind.failures.get("start pose blocked", 0) >= 1


def _blind_to_the_first_knock(monkeypatch) -> None:
    """Every frame after the first knock shows the knocked item's pixels (where it stood, and where it is) as
    the last look at the box before the knock saw them (ground truth: the item's pose and sizes)."""
    seen: dict[str, object] = {}
    frame, fuse = Looking.frame, Looking.fuse

    def knocks(looking):
        return [e for e in looking.runner.world.faults.log if e.kind == "knocked (fault)"]

    def blind_fuse(self, *args):
        look = fuse(self, *args)
        if not knocks(self):
            seen["before"] = look.frames[-1]
        return look

    def blind_frame(self, *, rgb=True):
        shot = frame(self, rgb=rgb)
        world = self.runner.world
        done = knocks(self)
        if not done:
            seen["poses"] = world.item_poses()
            return shot
        if "before" not in seen:
            return shot
        k = done[0].item
        kind = world.config.scene.items.item_kinds[0]
        r, h = kind.length_m / 2, kind.height
        corners = np.array([[x, y, z] for x in (-r, r) for y in (-r, r) for z in (-h / 2, h / 2)])
        (positions, rotations), (now_at, now_turned) = seen["poses"], world.item_poses()
        mask = np.zeros(shot.depth.shape, np.uint8)
        for position, rotation in ((positions[k], rotations[k]), (now_at[k], now_turned[k])):
            pixels = np.round(shot.camera.project(corners @ rotation.T + position)).astype(np.int32)
            cv2.fillConvexPoly(mask, cv2.convexHull(pixels), 1)
        mask = cv2.dilate(mask, np.ones((7, 7), np.uint8)).astype(bool)
        return replace(shot, depth=np.where(mask, seen["before"].depth, shot.depth).astype(np.float32))

    monkeypatch.setattr(Looking, "fuse", blind_fuse)
    monkeypatch.setattr(Looking, "frame", blind_frame)

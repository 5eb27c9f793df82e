"""The report's account of every item (``docs/report.md``, "Every item"): where each item the run created is
at the end, from ground truth, and the events that took it there.

A ground-truth watcher like the placement judge: it reads the simulator and never steers. Every
:data:`HOLD_EVERY` ticks it reads who holds each item: the robot (both fingers touch it), the co-worker (his
hand carries it) or the belt (it carries the item it is bringing, or passing on). Every
:data:`REGION_EVERY` ticks it reads the region each item lies in (:data:`REGIONS`). Its events: the belt
brought it, the robot picked it, let go of it, or the item slipped from the fingers while the gripper still
held (:data:`SLIPPED`), the co-worker took it or set it down, the robot saw a slip (the task's
:class:`~cobot_fill.task.events.SlipEvent`), a fault moved it (the simulator's fault log).

An item comes to rest where a hand or the belt let it go: a change of region within :data:`SETTLE_S` of a
let-go is explained. A change of region nobody made (an item tipped over a wall, pushed off the bench) is not,
and nor is a slip the robot never saw within :data:`SLIP_SEEN_WITHIN_S`: either leaves the item *unaccounted
for*, the run's record contradicted by where the item is.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np
from pydantic import Field

from cobot_fill.sim.conveyor import FEEDER_MAX_X
from cobot_fill.sim.item_contacts import HeldItemContacts
from cobot_fill.sim.items import item_counts
from cobot_fill.sim.names import CONVEYOR_BODY
from cobot_fill.strategy import BoxGeometry
from cobot_fill.task.events import SlipEvent
from cobot_fill.task.placement_judge import body_kinds_of, tilt_deg, true_box_in_robot
from cobot_fill.task.report_models import ReportModel

HOLD_EVERY = 10
"""Ticks between two reads of who holds what (10 ms)."""
REGION_EVERY = 50
"""Ticks between two reads of where every item lies (50 ms)."""
HOLD_SAMPLES = 3
"""Reads in a row that start or end a hold (30 ms: a finger's contact lost for a tick in a slide is not a
let-go)."""
REGION_SAMPLES = 4
"""Reads in a row that confirm a new region (0.2 s)."""
CLOSED_M = 0.005
"""Fingers closer than this [m] hold nothing between them."""
IN_HAND_M = 0.05
"""An item this near the TCP, the gripper grasping, is in the hand even when a finger has lost its contact [m]
(the item's centre is 1-4 cm from the TCP in the grasp; one that slipped falls away)."""
SETTLE_S = 3.0
"""How long after a let-go the item may still be falling, sliding or tipping into its region [s]."""
SLIP_SEEN_WITHIN_S = 1.0
"""How soon after an item slips the robot must have seen it [s]."""
SLIP_SEEN_BEFORE_S = 0.3
"""How much earlier than this watcher the robot may see a slip [s]: the fingers close on nothing at once,
while the watcher waits for the item to fall away from the hand (:data:`IN_HAND_M`)."""
REACH_M = 0.855
"""The Panda's reach from its base's axis [m] (Franka's datasheet): beyond it on the bench is out of reach."""
FLOOR_BELOW_M = -0.05
"""An item whose centre is this far below the bench top has fallen to the floor [m]."""

REGIONS = ("feeder", "belt", "box", "bench", "co-worker's side", "out of reach", "outfeed")
"""Where an item can lie: in the feeder (not brought yet), on the belt, in the box, on the bench within the
arm's reach, on the co-worker's side of the bench (his supply, where he sets items aside), out of the arm's
reach (on the floor, or on the bench beyond :data:`REACH_M`), in the line's outfeed (passed on)."""
HOLDERS = ("robot", "co-worker", "belt")
SLIPPED = "slipped from the robot's fingers"
SLID = "slid down in the robot's fingers"
CAUGHT_AGAIN_S = 0.5
"""An item the fingers hold again this soon after it slipped [s] was caught as they closed: it slid in the
hand (the put-down finds it lower in the fingers), it never left it."""


class LedgerEvent(ReportModel):
    time_s: float
    event: str = Field(description="what happened: 'brought by the belt', 'picked by the robot', 'let go by the "
                                   "robot', 'slipped from the robot's fingers', 'slip seen by the robot', 'taken by "
                                   "the co-worker', 'set down by the co-worker', 'came to rest', 'moved with nobody "
                                   "holding it', 'slid down in the robot's fingers' (slipped and caught again), or a "
                                   "fault's name")
    region: str = Field(description="where the item was then (one of ledger.REGIONS, or the hand holding it)")


class ItemAccount(ReportModel):
    item: str = Field(description="the simulator's body")
    kind: str
    origin: str = Field(description="'conveyor', 'in the box at the start' or \"the co-worker's supply\"")
    place: str = Field(description="where it is at the end, from ground truth: 'in the box at its goal', 'in the "
                                   "box elsewhere', 'on the bench', 'on the belt', 'in the feeder', 'in the outfeed', "
                                   "'taken by the co-worker', \"on the co-worker's side\" (his supply, never "
                                   "used), \"in the robot's hand\", 'out of reach'")
    position_m: tuple[float, float, float] = Field(description="its centre in R at the end [m]")
    tilt_deg: float = Field(description="its axis from the vertical at the end [deg]")
    events: list[LedgerEvent]
    accounted: bool = Field(description="every change of its region has a cause in the record (no unaccounted "
                                        "move, no slip the robot did not see)")
    unaccounted_why: str = Field(default="", description="what contradicts the record (empty: accounted for)")


class ItemLedger(ReportModel):
    """Every item the run created, where it is at the end and how it got there."""

    items: list[ItemAccount]
    places: dict[str, int] = Field(description="items by place at the end")
    unaccounted: int = Field(description="items whose place the record does not explain (ItemAccount.accounted)")
    slips: int = Field(description="slips from the robot's fingers (ground truth)")
    slips_seen: int = Field(description="... of which the robot saw within ledger.SLIP_SEEN_WITHIN_S")
    slips_landed: dict[str, int] = Field(default={}, description="where the slipped items came to rest, by region "
                                                                "(bench: on the bench within the arm's reach)")
    slips_picked_again: int = Field(default=0, description="slipped items the robot picked up again from where "
                                                           "they came to rest (the bench or the box)")


class FaultReport(ReportModel):
    """The faults injected (``[faults]``, ground truth) and what the robot saw of them and did (``docs/faults.md``)."""

    injected: dict[str, int] = Field(description="faults that happened, by kind (the simulator's log)")
    frames_rejected: dict[str, int] = Field(description="frames the task's looks and the presence monitor found unfit, "
                                                        "by verdict (stale, frozen, depth holes)")
    frames_waited_s: float = Field(description="sim time the task's looks spent looking again for a fit frame [s]")
    unfit_frames_used: int = Field(description="frames used unfit: none fit came within perception.look_again_s")
    blind_looks: int = Field(description="presence monitor looks whose frame was unfit (the arm slowed or stopped)")
    marker_waits_s: list[float] = Field(description="each look again from home for the marker: how long [s]")
    dropped_recovery_s: list[float] = Field(description="each dropped item picked up again: how long after its "
                                                        "slip [s]")
    box_misses: list[tuple[float, str]] = Field(default=[], description="each look that found no box (the first 50): "
                                                                       "when [s], and what the camera saw instead")


def fault_report(task) -> FaultReport:
    """The report's ``faults`` of a run (a :class:`~cobot_fill.cell.Cell`)."""
    look, monitor = task.task.look, task.task.monitor
    rejected = Counter(look.check.rejected)
    if monitor is not None:
        rejected.update(monitor.frame_check.rejected)
    return FaultReport(injected=dict(sorted(Counter(e.kind for e in task.world.faults.log).items())),
                       frames_rejected=dict(sorted(rejected.items())), frames_waited_s=look.waited_s,
                       unfit_frames_used=look.unfit_used, blind_looks=0 if monitor is None else monitor.blind_looks,
                       marker_waits_s=list(look.marker_waits_s), dropped_recovery_s=list(task.task.recoveries),
                       box_misses=list(look.box_misses))


@dataclass
class _Track:
    """One item's story so far."""

    region: str
    holder: str | None = None
    candidate: str | None = None  # a holder (or None) being confirmed
    candidate_reads: int = 0
    pending: str | None = None  # a new region being confirmed
    pending_reads: int = 0
    pending_since_s: float = 0.0
    let_go_s: float = -math.inf
    events: list[tuple[float, str, str]] = field(default_factory=list)
    unexplained: list[str] = field(default_factory=list)
    slips: list[float] = field(default_factory=list)


class ItemLedgerWatch:
    """The watcher (a tick hook of the runner, an observer of the task): :meth:`ledger` builds the report's."""

    def __init__(self, world, config) -> None:
        self.world, self.config = world, config
        self.names = world.item_names()
        self._contacts = HeldItemContacts(world.model, world.data, self.names)
        self._index_of_body = {world.model.body(name).id: k for k, name in enumerate(self.names)}
        self._box = BoxGeometry.from_config(config.scene.box)
        conveyor, in_box, _ = item_counts(config.scene, config.human)
        self._origins = ["conveyor"] * conveyor + ["in the box at the start"] * in_box
        self._origins += ["the co-worker's supply"] * (len(self.names) - len(self._origins))
        self._human_y = config.human.supply_xy_m[1] - 0.05 if config.human.enabled else math.inf
        self._ticks = 0
        self.seen_slips: list[float] = []
        """When the robot said it saw a slip (the task's SlipEvent) [s]."""
        regions = self.regions()
        self._tracks = [_Track(region) for region in regions]

    # ----- reading the simulator -----

    def regions(self) -> list[str]:
        """The region of every item now (:data:`REGIONS`)."""
        world, config = self.world, self.config
        positions, _ = world.item_poses()
        box_in_robot = true_box_in_robot(world)
        local = BoxGeometry.to_box(positions, box_in_robot)
        in_box = self._box.contains(local, 0.005) & (local[:, 2] > -0.02) & (local[:, 2] < config.stack_height_m + 0.05)
        conveyor_at, conveyor_rotation = world.body_pose(CONVEYOR_BODY)
        on_conveyor = (positions - conveyor_at) @ conveyor_rotation
        belt = config.scene.conveyor
        on_belt = ((on_conveyor[:, 0] > 0.05 - belt.length_m - 0.02) & (on_conveyor[:, 0] < 0.07)
                   & (np.abs(on_conveyor[:, 1]) < belt.width_m / 2 + 0.02) & (on_conveyor[:, 2] > belt.height_m - 0.01))
        passed = set(world.conveyor.passed)
        out = []
        for k, (x, y, z) in enumerate(positions):
            if z < FLOOR_BELOW_M:
                out.append("out of reach")
            elif in_box[k]:
                out.append("box")
            elif x < FEEDER_MAX_X:
                out.append("outfeed" if k in passed else "feeder")
            elif on_belt[k]:
                out.append("belt")
            elif y >= self._human_y:
                out.append("co-worker's side")
            else:
                out.append("bench" if math.hypot(x, y) <= REACH_M else "out of reach")
        return out

    def holders(self) -> dict[int, str]:
        """Who holds which item now: {item index: one of :data:`HOLDERS`}."""
        world = self.world
        held: dict[int, str] = {}
        body = self._contacts.pinched_item() if world.gripper.width_m > CLOSED_M else -1
        if body >= 0:  # (closed fingers pressed on an item touch it both, holding nothing)
            held[self._index_of_body[body]] = "robot"
        human = world.human
        if human is not None and human.hand.carrying in self.names:
            held[self.names.index(human.hand.carrying)] = "co-worker"
        conveyor = world.conveyor
        if conveyor.current is not None and (conveyor.moving or conveyor.passing):
            held.setdefault(conveyor.current, "belt")
        return held

    # ----- watching -----

    def __call__(self) -> None:
        self._ticks += 1
        if self._ticks % HOLD_EVERY == 0:
            self._read_holders(self.world.time_s)
        if self._ticks % REGION_EVERY == 0:
            self._read_regions(self.world.time_s, confirm_after=REGION_SAMPLES)

    def observe(self, _task, event) -> None:
        if isinstance(event, SlipEvent):
            self.seen_slips.append(event.time_s)

    def _read_holders(self, now: float) -> None:
        held = self.holders()
        for k, track in enumerate(self._tracks):
            holder = held.get(k)
            if holder is None and track.holder == "robot" and self._still_in_hand(k):
                holder = "robot"  # a finger's contact lost in a slide or a seat, the item where the hand holds it
            if holder == track.holder:
                track.candidate, track.candidate_reads = None, 0
                continue
            if holder != track.candidate:
                track.candidate, track.candidate_reads = holder, 0
            track.candidate_reads += 1
            if track.candidate_reads >= HOLD_SAMPLES:
                self._hand_over(k, track, holder, now - (HOLD_SAMPLES - 1) * HOLD_EVERY * self.world.timestep_s)

    def _still_in_hand(self, k: int) -> bool:
        """Whether item ``k``, no longer touched by both fingers, is still held: the gripper still grasping and
        the item within :data:`IN_HAND_M` of the TCP (a slip has it fall away; a release opens the fingers)."""
        if self.world.gripper.state().mode.value != "grasp":
            return False
        position, _ = self.world.body_pose(self.names[k])
        return math.dist(position, self.world.tcp_pose()[0]) < IN_HAND_M

    def _hand_over(self, k: int, track: _Track, holder: str | None, when: float) -> None:
        before, track.holder = track.holder, holder
        track.candidate, track.candidate_reads = None, 0
        if before is not None:
            track.let_go_s = when
            if before == "robot":
                slipped = self.world.gripper.state().mode.value == "grasp"
                track.events.append((when, SLIPPED if slipped else "let go by the robot", track.region))
                if slipped:
                    track.slips.append(when)
            elif before == "co-worker":
                track.events.append((when, "set down by the co-worker", track.region))
        if holder == "robot" and track.slips and when - track.slips[-1] <= CAUGHT_AGAIN_S \
                and track.events and track.events[-1][1] == SLIPPED:
            # Caught again by the closing fingers: it slid down in the hand, it never left it.
            slipped_s, _, region = track.events.pop()
            track.slips.pop()
            track.events.append((slipped_s, SLID, region))
            return
        if holder is not None:
            track.events.append((when, {"robot": "picked by the robot", "co-worker": "taken by the co-worker",
                                        "belt": "brought by the belt"}[holder], track.region))

    def _read_regions(self, now: float, *, confirm_after: int) -> None:
        for k, region in enumerate(self.regions()):
            track = self._tracks[k]
            if region == track.region or track.holder is not None:
                track.pending, track.pending_reads = None, 0
                if track.holder is not None:
                    track.region = region  # carried: where the hand or the belt has it
                continue
            if region != track.pending:
                track.pending, track.pending_reads, track.pending_since_s = region, 0, now
            track.pending_reads += 1
            if track.pending_reads >= confirm_after:
                self._moved(k, track, region, track.pending_since_s)

    def _moved(self, k: int, track: _Track, region: str, since: float) -> None:
        explained = since - track.let_go_s <= SETTLE_S or self._faulted(k, since)
        what = "came to rest" if explained else "moved with nobody holding it"
        track.events.append((since, what, region))
        if not explained:
            track.unexplained.append(f"moved from {track.region} to {region} at {since:.2f} s with nobody holding it")
        track.region, track.pending, track.pending_reads = region, None, 0

    def _faulted(self, k: int, since: float) -> bool:
        """Whether an injected fault moved item ``k`` within :data:`SETTLE_S` before ``since``."""
        return any(e.item == k and 0.0 <= since - e.time_s <= SETTLE_S for e in self.world.faults.log)

    # ----- the account -----

    def ledger(self, placements) -> ItemLedger:
        """The ledger at the end of the run; ``placements``: the placement judge's results (their goals)."""
        now = self.world.time_s
        self._read_regions(now, confirm_after=1)
        positions, rotations = self.world.item_poses()
        box_in_robot = true_box_in_robot(self.world)
        kinds = body_kinds_of(self.world, self.config)
        goals = {p.item: p.goal_xy_m for p in placements if p.item is not None}
        faults = self.world.faults
        accounts = []
        slips = seen = again = 0
        landed: Counter = Counter()
        for k, (name, track) in enumerate(zip(self.names, self._tracks, strict=True)):
            events = list(track.events)
            events += [(e.time_s, e.kind, track.region) for e in faults.log if e.item == k]
            unexplained = list(track.unexplained)
            for slip in track.slips:
                slips += 1
                if any(-SLIP_SEEN_BEFORE_S <= t - slip <= SLIP_SEEN_WITHIN_S for t in self.seen_slips):
                    seen += 1
                    events.append((slip, "slip seen by the robot", track.region))
                else:
                    unexplained.append(f"slipped at {slip:.2f} s and the robot never saw it")
                region, picked = _after_slip(track.events, slip)
                landed[region] += 1
                again += picked
            local = BoxGeometry.to_box(positions[k], box_in_robot)
            place = self._place(track, name, local, goals)
            accounts.append(ItemAccount(
                item=name, kind=kinds[k].label, origin=self._origins[k], place=place,
                position_m=tuple(float(v) for v in positions[k]), tilt_deg=tilt_deg(np.eye(4), rotations[k]),
                events=[LedgerEvent(time_s=t, event=e, region=r) for t, e, r in sorted(events)],
                accounted=not unexplained, unaccounted_why="; ".join(unexplained)))
        return ItemLedger(items=accounts, places=dict(sorted(Counter(a.place for a in accounts).items())),
                          unaccounted=sum(not a.accounted for a in accounts), slips=slips, slips_seen=seen,
                          slips_landed=dict(sorted(landed.items())), slips_picked_again=again)

    def _place(self, track: _Track, name: str, local: np.ndarray, goals) -> str:
        if track.holder == "robot":
            return "in the robot's hand"
        if track.holder == "co-worker":
            return "taken by the co-worker"
        if track.region == "co-worker's side":
            handled = any(e == "taken by the co-worker" for _, e, _ in track.events)
            return "taken by the co-worker" if handled else "on the co-worker's side"
        if track.region == "box":
            goal = goals.get(name)
            if goal is not None and math.dist(local[:2], goal) <= self.config.task.placement_tolerance_m:
                return "in the box at its goal"
            return "in the box elsewhere"
        return {"bench": "on the bench", "belt": "on the belt", "feeder": "in the feeder", "outfeed": "in the outfeed",
                "out of reach": "out of reach"}[track.region]


def _after_slip(events: list[tuple[float, str, str]], slip_s: float) -> tuple[str, bool]:
    """(the region an item that slipped at ``slip_s`` came to rest in, whether the robot picked it up again
    there), from its events."""
    after = [e for e in events if e[0] >= slip_s]
    region = next((r for t, e, r in after if e == SLIPPED), "")
    for _, event, where in after:
        if event == "came to rest":
            region = where
        elif event == "picked by the robot":
            return region, where == region
        elif event != SLIPPED:
            break
    return region, False


def account(watch: ItemLedgerWatch, placements) -> ItemLedger:
    """The ledger of a run's watch (:meth:`ItemLedgerWatch.ledger`): the one call the report makes, and the one
    the test suite wraps to check every report it builds."""
    return watch.ledger(placements)


__all__ = ["REGIONS", "FaultReport", "ItemAccount", "ItemLedger", "ItemLedgerWatch", "LedgerEvent", "account",
           "fault_report"]

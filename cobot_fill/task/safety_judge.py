"""The report's ground-truth view of safety with the human (``docs/human.md``): the contact episodes the
simulator measured on his hand and forearm against ISO/TS 15066's limits, how soon the reflex answered
each, how long each stop of the robot lasted after he had left the monitored volume, and items lost. It
reads the simulator's truth for the report only; nothing here feeds back into the robot.

The *monitored volume* is what the presence monitor watches — the box's inner floor grown by
``safety.monitor_margin_m``, higher than the items by 6 cm — together with everything within
S_p at rest of the arm's surface (speed and separation monitoring's stop band). The human is in it
when a capsule of his reaches into it (from his capsules' axes and radii; the arm from the controller's
kinematics).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from pydantic import Field

from cobot_fill.perception.presence import in_zone, skeleton_distance
from cobot_fill.sim.human import REGIONS
from cobot_fill.sim.human.body import TRANSIENT_FACTOR
from cobot_fill.strategy.box import BoxGeometry, pose_matrix
from cobot_fill.task.report_models import ReportModel, TorqueDemandReport, torque_demand_of
from cobot_fill.task.safety import ABOVE_ITEMS_M, separation_model

#: The acceptance bounds the report checks: a reflex within this of the force crossing its threshold [s];
#: no contact longer than this [s]; a stopped motion going on within this of the human leaving [s].
REFLEX_LATENCY_S = 0.010
LONGEST_CONTACT_S = 5.0
RESUME_AFTER_LEFT_S = 1.5
#: The judge looks every this many ticks.
EVERY_TICKS = 10


class ContactReport(ReportModel):
    """One robot-human contact (a contact episode of ``sim/human/body.py``)."""

    region: str = Field(description="hand or forearm")
    start_s: float
    duration_s: float
    peak_transient_n: float = Field(description="largest force in the first 0.5 s [N]")
    peak_quasi_static_n: float = Field(description="largest force after the first 0.5 s [N] (0: shorter)")
    crossed_s: float | None = Field(
        description="when what the contact did to the robot first passed the reflex's thresholds: its joint "
                    "torques J^T f against safety.reflex_torque_nm, or its force on the Franka Hand against "
                    "safety.reflex_force_n, low-passed as the reflex's observer sees them, and the joints "
                    "felt it (all the arm's contacts together pass the same test; docs/human.md) [s]")
    peak_level: float = Field(description="the most the contact did against those thresholds, as far as the "
                                          "joints felt it (1: at them)")
    reflex_latency_s: float | None = Field(
        description="reflex start - crossed_s [s] (0: the arm was yielding already; None: no crossing, or no "
                    "reflex answered it)")
    answered: bool = Field(description="no crossing, or a reflex within 10 ms of it")
    robot_bodies: list[str]
    robot_activity: str = Field(description="what the arm was doing as the contact began")
    action: str = Field(description="the human's action then")


class StopReport(ReportModel):
    """A motion stopped by the monitor (presence or separation)."""

    start_s: float
    end_s: float
    outcome: str = Field(description="resumed, timed out, ended (the motion ended otherwise), or reflex (a push "
                                     "on the stopped arm tripped the reflex; the motion after it is stopped anew)")
    after_human_left_s: float | None = Field(
        description="end - when the human last left the monitored volume during the stop [s] (the stop's "
                    "length when he was never in it; None: he was still in it)")


class SafetyReport(ReportModel):
    """Safety with the human, from ground truth (``docs/human.md``)."""

    contacts: list[ContactReport]
    peak_transient_n: dict[str, float] = Field(description="per region [N]")
    peak_quasi_static_n: dict[str, float] = Field(description="per region [N]")
    quasi_static_limit_n: dict[str, float] = Field(description="ISO/TS 15066 Table A.2, per region [N]")
    longest_contact_s: float
    max_reflex_latency_s: float | None = Field(description="over contacts that crossed the threshold [s]")
    unanswered_contacts: int = Field(description="contacts that crossed the threshold with no reflex in 10 ms")
    stops: list[StopReport]
    max_stop_after_human_left_s: float | None = Field(description="over stops that resumed [s]")
    stopped_s: float = Field(description="sim time motions spent stopped (monitor) [s]")
    slowed_s: float = Field(description="sim time motions spent slowed by separation monitoring [s]")
    min_separation_m: float | None = Field(description="the smallest separation the monitor measured [m]")
    ssm_least_margin_m: float | None = Field(
        default=None, description="ground truth, at the monitor's looks that let the arm move, while it moved faster "
                                  "than 1 cm/s: the least S - (S_p(v) - Z), S his capsules' distance from the arm's "
                                  "surface when the look's frames were taken, v the speed the look allowed, S_p "
                                  "ISO/TS 15066's protective separation distance, Z its allowance for the monitor's "
                                  "error (None: never near a moving arm) [m]")
    ssm_least_margin_at: tuple[float, float, float] | None = Field(
        default=None, description="(time of the look's frames [s], S [m], v [m/s]) of that least margin")
    pfl_speed_m_per_s: float | None = Field(default=None, description="power and force limiting's cap near him "
                                                                      "(ISO/TS 15066 Annex A) [m/s]")
    reflex_torque_demand: TorqueDemandReport = Field(
        description="the law's torque during reflexes (their release, the yield and the regain of the gains): "
                    "a part of the run's torque_demand, which counts them too")
    human_withdrawals: int
    human_gave_up: int = Field(description="actions the human gave up (blocked by the robot)")
    items_lost: int = Field(description="items neither in the box, nor still to be picked, nor on the human's side")
    within_limits: bool = Field(
        description="every contact under its region's limits (transient: twice the quasi-static), none over 5 s, "
                    "every crossing answered by a reflex in 10 ms, every stop resumed within 1.5 s of the human "
                    "leaving, no item lost")


class SafetyJudge:
    """A tick hook that records when the human was in the monitored volume (see the module docstring)."""

    def __init__(self, world, config, controller, monitor=None) -> None:
        """``monitor``: the task's presence monitor (its looks time the separation check; None: every
        :data:`EVERY_TICKS`)."""
        self.world = world
        self.monitor = monitor
        self._looks = 0
        self.config = config
        self.controller = controller
        safety = config.safety
        self._box = BoxGeometry.from_config(config.scene.box)
        self._min_height = config.stack_height_m + ABOVE_ITEMS_M
        self._radii = np.repeat([region.radius_m for region in REGIONS], 3)
        self.ssm = separation_model(config)
        self._stop_band = self.ssm.protective_separation_m(0.0) + safety.ssm_robot_radius_m if safety.ssm else -math.inf
        self._truth: deque[tuple[float, float]] = deque(maxlen=32)  # (time [s], true S [m]), the last ones
        self.ssm_margin: tuple[float, float, float, float] | None = None
        """(S - (S_p(v) - Z), time [s], S [m], v [m/s]) where, at a look of the monitor, the true separation
        S of his capsules from the arm's skeleton (less ``ssm_robot_radius_m``) when the look's frames were
        taken came nearest to what ISO/TS 15066 requires, while the arm moved (faster than 1 cm/s) and the
        look let it go on (a look that stops it starts the stop S_p at the looks before it allowed for): S_p
        at the speed v that look allowed the motion until the next one (without a monitor: the TCP's
        measured speed, every :data:`EVERY_TICKS`), less the allowance Z = Z_d + Z_r S_p holds for the
        monitor's own error. Speed and separation monitoring kept to when it is >= 0."""
        self._margin = safety.monitor_margin_m
        self._tick = 0
        self.inside: list[list[float]] = []
        """Intervals [start, end] of sim time the human was in the monitored volume."""
        self._in = False

    def __call__(self) -> None:
        self._tick += 1
        monitor = self.monitor
        looked = monitor is not None and monitor.look_count != self._looks
        if looked:
            self._looks = monitor.look_count
        if self._tick % EVERY_TICKS and not looked:
            return
        human = self.world.human
        now = self.world.time_s
        inside = False
        if not human.done:
            points = human.capsule_points()
            origin, rotation = self.world.site_pose("box_frame")
            box_in_robot = pose_matrix(rotation, origin)
            high = points[:, 2] + self._radii > origin[2] + self._min_height
            zone = in_zone(points, box_in_robot, self._box, self._margin + self._radii)
            distances = skeleton_distance(points, self.controller.dynamics.skeleton()) - self._radii
            near = distances < self._stop_band
            inside = bool((high & zone).any() or near.any())
            separation = float(distances.min()) - self.config.safety.ssm_robot_radius_m
            self._truth.append((now, separation))
            if monitor is None:
                self._book_margin(now, separation)
            elif looked:  # the truth when the look's frames were taken: S_p's T_r budgets what came after
                then = next((entry for entry in reversed(self._truth) if entry[0] <= monitor.frame_time_s + 1e-9),
                            self._truth[0])
                self._book_margin(*then)
        if inside and not self._in:
            self.inside.append([now, now])
        if inside:
            self.inside[-1][1] = now
        self._in = inside

    def _book_margin(self, now: float, separation: float) -> None:
        """Keep the least S - (S_p(v) - Z) while the arm moves (v: the speed the monitor's look allowed; the
        TCP's measured speed without a monitor or without separation monitoring)."""
        dynamics = self.controller.dynamics
        speed = float(np.linalg.norm(dynamics.tcp_jacobian[:3] @ self.world.robot.read_state().dq))
        if speed < 0.01:
            return
        if self.monitor is not None and math.isfinite(self.monitor.commanded_m_per_s):
            # The speed the look let the motion run at; a faster arm is slowing from what an earlier look
            # allowed, and that look's S_p allowed for its stop.
            speed = self.monitor.commanded_m_per_s
            if speed == 0.0:
                return
        margin = separation - (self.ssm.protective_separation_m(speed) - self.ssm.uncertainty_m)
        if self.ssm_margin is None or margin < self.ssm_margin[0]:
            self.ssm_margin = (margin, now, separation, speed)

    def after_left(self, start_s: float, end_s: float) -> float | None:
        """``end_s`` - when the human last left the volume within [start_s, end_s] (``end_s - start_s``
        when he was never in it then; None when he was still in it at ``end_s``)."""
        overlapping = [(a, b) for a, b in self.inside if a <= end_s and b >= start_s]
        if not overlapping:
            return end_s - start_s
        if any(a <= end_s <= b for a, b in overlapping):
            return None
        return end_s - overlapping[-1][1]


def _latency(episode, reflexes) -> float | None:
    """How long after the contact crossed the reflex's thresholds a reflex began [s]: 0 when one was in
    progress then (the arm was yielding already); else the first that began at or after the crossing; None
    without a crossing, or when no reflex began after it — a reflex that had ended before the crossing does
    not answer it."""
    if episode.crossed_s is None:
        return None
    crossed = episode.crossed_s
    for reflex in reflexes:
        if reflex.time_s <= crossed <= reflex.time_s + max(reflex.cleared_after_s, 1e-3):
            return 0.0  # yielding already
    after = [r.time_s for r in reflexes if r.time_s >= crossed]
    if not after:
        return None
    return min(after) - crossed


def limit_verdicts(*, peak_quasi_static_n: dict[str, float], peak_transient_n: dict[str, float],
                   quasi_static_limit_n: dict[str, float], longest_contact_s: float, unanswered_contacts: int,
                   stop_outcomes, resumed_after_left_s, items_lost: int) -> dict[str, bool]:
    """Each verdict :attr:`SafetyReport.within_limits` is the conjunction of: every region's quasi-static
    peak within its limit and its transient peak within :data:`TRANSIENT_FACTOR` times it (ISO/TS 15066
    allows a force at the limit, not above it), no contact longer than :data:`LONGEST_CONTACT_S`, every
    crossing answered, no stop timed out, every resumed stop within :data:`RESUME_AFTER_LEFT_S` of the human
    leaving, no item lost."""
    limits = quasi_static_limit_n
    return {
        "quasi_static": all(peak_quasi_static_n.get(n, 0.0) <= limits[n] for n in limits),
        "transient": all(peak_transient_n.get(n, 0.0) <= TRANSIENT_FACTOR * limits[n] for n in limits),
        "longest_contact": longest_contact_s <= LONGEST_CONTACT_S,
        "answered": unanswered_contacts == 0,
        "no_stop_timed_out": all(outcome != "timed out" for outcome in stop_outcomes),
        "resumed_after_left": all(v <= RESUME_AFTER_LEFT_S for v in resumed_after_left_s),
        "no_item_lost": items_lost == 0,
    }


def items_lost(world, config) -> int:
    """Items neither in the box, nor still in the feeder, on the belt or at the station, nor in the robot's
    hand, nor on the human's side of the bench (his supply, where he sets items aside)."""
    origin, rotation = world.site_pose("box_frame")
    box_in_robot = pose_matrix(rotation, origin)
    box, h = BoxGeometry.from_config(config.scene.box), config.stack_height_m
    conveyor = world.conveyor
    human_y = config.human.supply_xy_m[1] - 0.05 if config.human.enabled else math.inf
    held = world.gripper.state().is_grasped
    tcp = world.tcp_pose()[0]
    lost = 0
    for index, name in enumerate(world.item_names()):
        position, _ = world.body_pose(name)
        local = BoxGeometry.to_box(position, box_in_robot)
        if box.contains(local, 0.005) and local[2] < h:  # in the box (within 5 mm of its inner floor)
            continue
        if index < config.scene.items.count and (index >= conveyor.next_index or index == conveyor.current):
            continue  # still in the feeder, on the belt or at the station
        if held and math.dist(position, tcp) < 0.08:
            continue  # in the robot's hand (the run ended while it held an item)
        if position[1] >= human_y and position[2] > -0.01:
            continue
        lost += 1
    return lost


def safety_report(task) -> SafetyReport:
    config, world, runner = task.config, task.world, task.runner
    human = world.human
    judge: SafetyJudge | None = task.safety_judge
    reflexes = runner.reflexes
    contacts = []
    if human is not None:
        for e in human.meter.episodes:
            latency = _latency(e, reflexes)
            contacts.append(ContactReport(
                region=e.region, start_s=e.start_s, duration_s=e.duration_s(world.time_s),
                peak_transient_n=e.peak_transient_n, peak_quasi_static_n=e.peak_quasi_static_n,
                crossed_s=e.crossed_s, peak_level=e.peak_level,
                reflex_latency_s=latency,
                answered=e.crossed_s is None or (latency is not None and latency <= REFLEX_LATENCY_S),
                robot_bodies=sorted(e.robot_bodies), robot_activity=e.robot_activity, action=e.action))
    stops = [StopReport(start_s=a, end_s=b if b is not None else world.time_s, outcome=o or "running",
                        after_human_left_s=None if judge is None or b is None else judge.after_left(a, b))
             for a, b, o in runner.stops]
    resumed = [s.after_human_left_s for s in stops if s.outcome == "resumed" and s.after_human_left_s is not None]
    latencies = [c.reflex_latency_s for c in contacts if c.reflex_latency_s is not None]
    peak_t = {r.name: max((c.peak_transient_n for c in contacts if c.region == r.name), default=0.0) for r in REGIONS}
    peak_q = {r.name: max((c.peak_quasi_static_n for c in contacts if c.region == r.name), default=0.0)
              for r in REGIONS}
    limits = {r.name: r.quasi_static_limit_n for r in REGIONS}
    longest = max((c.duration_s for c in contacts), default=0.0)
    lost = items_lost(world, config)
    unanswered = sum(not c.answered for c in contacts)
    monitor = task.monitor
    min_separation = (monitor.min_separation_m if monitor is not None and math.isfinite(monitor.min_separation_m)
                      else None)
    within = all(limit_verdicts(peak_quasi_static_n=peak_q, peak_transient_n=peak_t, quasi_static_limit_n=limits,
                                longest_contact_s=longest, unanswered_contacts=unanswered,
                                stop_outcomes=[s.outcome for s in stops], resumed_after_left_s=resumed,
                                items_lost=lost).values())
    return SafetyReport(
        contacts=contacts, peak_transient_n=peak_t, peak_quasi_static_n=peak_q, quasi_static_limit_n=limits,
        longest_contact_s=longest, max_reflex_latency_s=max(latencies) if latencies else None,
        unanswered_contacts=unanswered, stops=stops, max_stop_after_human_left_s=max(resumed) if resumed else None,
        stopped_s=runner.paused_s, slowed_s=runner.slowed_s, min_separation_m=min_separation,
        ssm_least_margin_m=None if judge is None or judge.ssm_margin is None else judge.ssm_margin[0],
        ssm_least_margin_at=None if judge is None or judge.ssm_margin is None else judge.ssm_margin[1:],
        pfl_speed_m_per_s=None if monitor is None or not math.isfinite(monitor.pfl_speed_m_per_s)
        else monitor.pfl_speed_m_per_s,
        reflex_torque_demand=torque_demand_of(runner.reflex_demand, config.controller.torque_rate_limit_nm_per_s),
        human_withdrawals=0 if human is None else human.withdrawals,
        human_gave_up=0 if human is None else sum(e.detail.startswith("gave up") for e in human.events),
        items_lost=lost, within_limits=within)


__all__ = ["TRANSIENT_FACTOR", "ContactReport", "SafetyJudge", "SafetyReport", "StopReport", "items_lost",
           "limit_verdicts", "safety_report"]

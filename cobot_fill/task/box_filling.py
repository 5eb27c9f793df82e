"""The box-filling FSM (paper 3.5; ``docs/fsm.md``): it drives perception, the placing strategy, motions
and the gripper in one deterministic loop in sim time (control at 1 kHz, camera frames only on request).

Per iteration: *Pick from conveyor* (the ArUco pick pose, the pick), *Move to start pose* (box pose, fused
occupancy grid, Alg. 1, eq. 10, put the item down at the start), *Place* (slide along u with the adaptive
stiffness, seat, release, retreat). With ``additions.plan_during_pick`` the box is looked at while the
gripper closes on the conveyor, and the arm goes from pick to start and from place to pick directly. Our
additions to the method are switches (``config.additions``, ``docs/additions.md``).

The FSM decides only from perception (:mod:`cobot_fill.task.look`), the robot's own state (its arm, its
gripper, the belt's item sensor) and its clock: it imports nothing from the simulator and no judge.
Whoever runs a scenario (:mod:`cobot_fill.cell`) builds the cell, attaches the ground-truth judges as
observers and feeds the simulated co-worker. Observers get ``observer(task, event)`` with the events of
:mod:`cobot_fill.task.events`.
"""

from __future__ import annotations

import time
from collections import Counter

import numpy as np
from transitions import Machine

from cobot_fill.config.models import ScenarioConfig
from cobot_fill.perception import Perception
from cobot_fill.planning import PointToPointMotion
from cobot_fill.strategy import BoxGeometry, reorganization_grid
from cobot_fill.task import clearances
from cobot_fill.task.causes import Cause, EndReason, gave_up
from cobot_fill.task.events import PlanEvent, ReflexEvent
from cobot_fill.task.fsm import STATES, TRANSITIONS
from cobot_fill.task.held_item import HeldItem, held_item_for
from cobot_fill.task.look import BoxLook, Looking, disturbances_now
from cobot_fill.task.passing import clear_places, passes_on
from cobot_fill.task.place_plan import PlaceContext, PlacePlan, plan_reachable_place
from cobot_fill.task.placing import PlaceHandlers
from cobot_fill.task.poses import DOWN, hand_rotation
from cobot_fill.task.primitives import pick, put_down, tcp_height_above_item_bottom
from cobot_fill.task.record import Iteration, TaskRecord
from cobot_fill.task.recovery import CarryWatch, RecoveryHandlers
from cobot_fill.task.reorganizing import ReorganizeHandlers
from cobot_fill.task.runner import CellRunner
from cobot_fill.task.safety import PresenceMonitor


class BoxFillingTask(PlaceHandlers, ReorganizeHandlers, RecoveryHandlers):
    """The FSM model: its ``state`` is one of :data:`STATES`; :meth:`run` drives it to ``done``.

    ``runner`` joins the controller and the cell; the task uses the cell's camera, gripper, belt sensor
    and the belt's pass-on signal only. Build it with :class:`cobot_fill.cell.Cell`, which checks the
    scenario first."""

    def __init__(self, config: ScenarioConfig, runner: CellRunner, *, seed: int | None = None) -> None:
        self.config = config
        self.runner = runner
        self.gripper = runner.world.gripper
        self.conveyor = runner.world.conveyor
        self.perception = Perception(config, seed=seed)
        self.record = TaskRecord()
        self.reorganizing = config.task.mode == "reorganize"
        initial = "pick_from_box" if self.reorganizing else "pick_from_conveyor"
        self.machine = Machine(model=self, states=list(STATES), initial=initial, auto_transitions=False,
                               transitions=[{"trigger": t, "source": s, "dest": d} for t, s, d in TRANSITIONS],
                               after_state_change="_log_transition")
        self.home_position = runner.target.position.copy()
        self.look = Looking(self.perception, runner, runner.world.camera, rgb_for_items=self.reorganizing,
                            notify=self._notify, max_invalid_fraction=config.perception.max_invalid_fraction,
                            look_again_s=config.perception.look_again_s)
        self.box_geometry = BoxGeometry.from_config(config.scene.box)
        """The box as the cell knows it a priori (its pose is perceived)."""
        self._place_context = PlaceContext.of(config)
        self._retries = Counter()
        self._plan: PlacePlan | None = None
        self._box = None  # the box detection the current placement was planned in
        self._full_since: float | None = None
        self._static_since: float | None = None
        self._changed_s = 0.0  # when a look last found the box not static [s]
        self._placing = False
        self._jam = ""  # peg-in-hole: why the item stood above the floor when it was let go ('' if it did not)
        self.monitor: PresenceMonitor | None = None
        """Pauses motions while someone is in the box area (``safety.monitor``)."""
        if config.safety.monitor:
            self.monitor = PresenceMonitor(config, runner.world, runner.controller, self.perception,
                                           motion_speed=lambda: 0.0 if runner.motion is None else
                                           runner.motion.peak_speed_m_per_s)
            runner.speed_check = self.monitor
        runner.reflex_hooks.append(self._on_reflex)
        self._held: HeldItem | None = None
        """The item picked last, as measured and named (:mod:`cobot_fill.task.held_item`)."""
        self._excluded_goals: list[tuple[tuple[int, int], tuple[int, int]]] = []
        """Goal subgrids (top-left cell, size) given up after their start stayed blocked
        (``additions.give_up_blocked_goals``): planned as occupied."""
        self.observers: list = []
        """Called ``observer(task, event)`` for every event (the judges, the recording, tests)."""
        self.carry = CarryWatch(runner, self._notify, lambda: self._held)  # a slip seen when it happens
        self._carry_look: BoxLook | None = None  # the carry's look at the box (an item fallen in it: what rose)
        self.recoveries: list[float] = []  # each dropped item picked up again: how long after its slip [s]
        self.wall_time_s = 0.0
        self.max_sim_s: float | None = None  # the last run()'s limit (the report's provenance)
        self.strategy_time_s = 0.0  # wall time in the placing strategy [s]

    # ----- bookkeeping -----

    @property
    def now(self) -> float:
        return self.runner.now

    @property
    def perception_time_s(self) -> float:
        """Wall time in perception (frames already rendered) [s]."""
        return self.look.time_s

    def _log_transition(self) -> None:
        self.record.transitions.append((self.now, self.state, ""))

    def _note(self, words: str) -> None:
        self.record.transitions.append((self.now, self.state, words))

    def _on_reflex(self, event: ReflexEvent) -> None:
        if not event.outcome:
            self._fail(Cause.COLLISION_REFLEX)
            self.record.transitions.append((event.time_s, self.state, f"collision reflex in {event.motion}"))
        else:
            self.record.reflexes.append(event)
            self._note(f"reflex {event.outcome}")
        self._notify(event)

    def _notify(self, event) -> None:
        for observer in self.observers:
            observer(self, event)

    def _fail(self, cause: str) -> None:
        self.record.failures[cause] += 1

    def _end(self, reason: str, trigger) -> None:
        self.record.end_reason = reason
        trigger()

    def _retry_or_give_up(self, key: str, cause: str, retry_trigger: str) -> None:
        self._fail(cause)
        self._retries[key] += 1
        if self._retries[key] > self.config.task.max_retries:
            self._end(gave_up(cause), self.give_up)
            return
        self.runner.hold(self.config.task.retry_wait_s)
        getattr(self, retry_trigger)()

    def _holding(self) -> bool:
        return self.gripper.grasped

    def _go_home(self) -> None:
        with self.runner.phase("home"):
            self._go_to(self.home_position)

    def _guard_m(self) -> float | None:
        """The guarded approach's height above an expected surface (None: at the contact speed all the way)."""
        return self.config.planning.approach_guard_m if self.config.additions.guarded_approach else None

    def _disturbances(self):
        return disturbances_now(self.runner, self.monitor)

    def _go_to(self, position: np.ndarray, rotation: np.ndarray | None = None) -> None:
        """A point-to-point to ``position`` (keeping the hand's rotation, or turning it to ``rotation``)."""
        runner = self.runner
        turned = rotation is not None and float(np.linalg.norm(runner.tcp_rotation - rotation)) > 0.02
        if np.linalg.norm(runner.tcp_position - position) < 0.005 and not turned:
            return
        rotation = runner.tcp_rotation.copy() if rotation is None else rotation
        runner.execute(PointToPointMotion(position, rotation, self.config.planning))

    def _go_up(self) -> None:
        position = self.runner.tcp_position + [0.0, 0.0, 0.1]
        self.runner.execute(PointToPointMotion(position, self.runner.tcp_rotation.copy(), self.config.planning))

    def _static(self, update_static: bool) -> bool:
        """Whether the grid update was static; the time it has not been is kept in ``_static_since``."""
        self._static_since = None if update_static else (self._static_since or self.now)
        if not update_static:
            self._changed_s = self.now
        return update_static

    def _static_timed_out(self) -> bool:
        if self._static_since is not None and self.now - self._static_since > self.config.task.static_timeout_s:
            self._end(EndReason.SCENE_NEVER_STATIC, self.give_up)
            return True
        return False

    # ----- the loop -----

    def run(self, *, max_sim_s: float = 3600.0, progress=None) -> TaskRecord:
        """Run the FSM until ``done`` (or ``max_sim_s`` of sim time). Wall time counts even when a step
        raises (the report of a run that failed mid-way is still written)."""
        wall_start = time.perf_counter()
        self.max_sim_s = max_sim_s
        try:
            while self.state != "done":
                if self.now > max_sim_s:
                    self.record.end_reason = EndReason.SIM_TIME_LIMIT
                    break
                state, entered = self.state, self.now
                getattr(self, f"_do_{state}")()
                self.record.state_time_s[state] += self.now - entered
                if progress is not None:
                    progress(self)
        finally:
            self.wall_time_s += time.perf_counter() - wall_start
        return self.record

    # ----- pick from conveyor -----

    def _do_pick_from_conveyor(self) -> None:
        cfg = self.config
        if cfg.task.max_items is not None and self.record.placed >= cfg.task.max_items:
            self.record.end_reason = EndReason.REQUESTED_COUNT
            self._go_home()
            self.no_more_items()
            return
        if self.carry.slip is not None and self._pick_dropped():
            self.picked()
            return
        if not self.conveyor.item_waiting():
            self._go_home()  # wait there, not over the box
        with self.runner.phase("wait_for_item"):
            waited = self.runner.wait_until(self.conveyor.item_waiting, cfg.task.item_wait_s)
        if not waited:
            self._end(EndReason.NO_MORE_ITEMS, self.no_more_items)
            return
        self.record.iterations.append(Iteration(self.now))
        self.perception.begin_iteration()
        measured = self._measured_on_belt()
        if measured is None:
            return
        self._held = held = held_item_for(cfg, measured, self._kind_of(measured))
        if self.perception.last_box is None:  # the presence monitor needs to know where the box is
            self.look.detect_box(self.look.frame(rgb=False))
        rotation = hand_rotation(held.finger_axis(held.yaw_rad)) if held.is_carton else DOWN
        early = cfg.additions.plan_during_pick
        self.look.early = self._carry_look = None
        result = pick(self.runner, held.center_in_robot, rotation, item_width_m=held.width_m,
                      item_height_m=held.height_m, grasp_depth_m=held.grasp_depth_m(cfg), guard_m=self._guard_m(),
                      while_grasping=self._look_while_grasping if early or cfg.additions.pass_unfit_items else None)
        if result.let_go:
            self.record.iterations.pop()
            self._passed_on()
            return
        if not result.ok:
            self._pick_failed(result.cause, from_belt=True)
            return
        self._retries["pick"] = 0
        if not early:
            self._go_home()
        self.picked()

    def _look_while_grasping(self) -> bool:
        """The early look at the box; True: let the item go on the belt (:mod:`cobot_fill.task.passing`)."""
        additions = self.config.additions
        with self.runner.phase("look"):
            self.look.while_grasping(self.box_geometry, self._disturbances)
        look = self.look.early
        if not additions.plan_during_pick:  # looked for the verdict only: the place is planned as the paper's
            self.look.early = None
        if look is None or not additions.pass_unfit_items:
            return False
        one_layer = self._place_context.layering is None
        plans = clear_places(lambda held: self._plan_place(look, held, notify=False), look.box.box_in_robot,
                             one_layer=one_layer)
        return passes_on(plans, self._held, self.config.scene.items.item_kinds)

    def _passed_on(self, why: str = "no place in the box for this item, one for another kind") -> None:
        self.record.passed_on += 1
        self._note(f"{why}: the belt carries it on")
        self.conveyor.pass_on()
        self.passed_on()

    def _pick_failed(self, cause: str, *, from_belt: bool = False) -> None:
        """A failed pick: tried again; from the belt, after ``task.max_retries`` the item is let go by on it
        (``additions.pass_unpickable_items``; ``failures``: ``item not picked, passed on``)."""
        self.record.iterations.pop()
        self.carry.pending = False  # a slip in the lift: the pick failed on it
        self.gripper.open()
        self._go_up()
        self._go_home()
        unpickable = from_belt and self._retries["pick"] >= self.config.task.max_retries
        if unpickable and self.config.additions.pass_unpickable_items and self.conveyor.item_waiting():
            self._retries["pick"] = 0
            self._fail(cause)
            self._fail(Cause.NOT_PICKED_PASSED_ON)
            self._passed_on(f"the item at the station could not be picked ({cause})")
            return
        self._retry_or_give_up("pick", cause, "retry_pick")

    # ----- move to start pose -----

    def _observe_box(self, retry_trigger: str) -> BoxLook | None:
        """A look at the box from out of the camera's view of it, or None after recording a 'box not found'
        (and firing ``retry_trigger`` or giving up)."""
        with self.runner.phase("look"):
            seen = self.look.box_from_observe(lambda position: self._go_to(position, DOWN), self.home_position,
                                              self.box_geometry, lambda: self._retries.update(box=0))
            if seen is None:
                self._retry_or_give_up("box", Cause.BOX_NOT_FOUND, retry_trigger)
                return None
            frame, box = seen
            return self.look.fuse(frame, box, self._disturbances)

    def _do_move_to_start_pose(self) -> None:
        if self._slipped():
            return
        if not self._holding():
            self._item_lost()
            return
        paused = self.monitor is not None and self.monitor.paused
        look = self.look.take_early(self._disturbances(), monitor_paused=paused) or self._observe_box("retry_start")
        self._carry_look = look or self._carry_look
        if look is None or self._slipped():
            return
        if not self._static(look.update.static):
            self.scene_not_static()
            return
        plan, contact_map = self._plan_place(look)
        if plan is None:
            self._full_since = self._full_since or self.now
            self.full()
            return
        self._full_since = None
        if self._slipped():
            return
        result = self._put_down(plan, look.box, contact_map)
        if result is not None:
            self._plan, self._box = plan, look.box
            self.record.iterations[-1].placement = plan.placement
            self.at_start()

    def _plan_place(self, look: BoxLook, held: HeldItem | None = None, *, notify: bool = True):
        """(Alg. 1's plan on the grid for ``held`` (None: the held item), or OG* when reorganizing, None when
        no subgrid is free; the height map of the box's contact surfaces)."""
        cfg, box = self.config, look.box
        held = self._held if held is None else held
        occupancy = self.perception.probabilities
        grid, detected = occupancy, ()
        if self.reorganizing:
            # Alg. 2: the held item is out of the box; plan on OG*.
            detected = tuple(d.center_xy for d in self.look.perceive(self.perception.detect_items, look.frames[-1],
                                                                     box))
            grid, _ = reorganization_grid(occupancy, self.perception.grid.resolution, held.length_m, detected,
                                          self.record.reorganized_xy, match_tolerance=cfg.task.reorganize_match_m,
                                          keep_unreorganized=cfg.additions.reorganize_others_as_obstacles)
        contact_map = self.look.perceive(self.perception.contact_map, look.frames[-1], box)
        fused = self.perception.heights
        start = time.perf_counter()
        grid, plan = plan_reachable_place(grid, self._place_context, held, box_in_robot=box.box_in_robot,
                                          camera_in_robot=look.frame.camera.camera_in_robot,
                                          excluded_goals=self._excluded_goals, contact_map=contact_map,
                                          heights=None if fused is None else fused.heights)
        self.strategy_time_s += time.perf_counter() - start
        if notify:
            self._notify(PlanEvent(self.now, box, grid, occupancy, None if plan is None else plan.placement,
                                   detected, tuple(self.record.reorganized_xy)))
        return plan, contact_map

    def _put_down(self, plan: PlacePlan, box, contact_map):
        """Put the held item down at the plan's start, over the tallest item the box may hold (in layers:
        the tallest stack it shows, and its walls) on the way; the result, or None after the failure was
        handled (item lost, start blocked, a retry)."""
        cfg, held = self.config, self._held
        tcp_above_bottom = tcp_height_above_item_bottom(held.height_m, held.grasp_depth_m(cfg))
        heights = clearances.put_down_heights(cfg, plan.targets.start_position, clearances.tallest_m(cfg, contact_map),
                                              tcp_above_bottom, box.box_in_robot[2, 3], plan.layer_surface_m)
        # The item must stand on the floor (on its layer's surface): contact higher up means something is
        # under the start.
        peg = cfg.strategy.method == "peg_in_hole"
        feel = cfg.additions.feel_for_floor and not peg
        result = put_down(self.runner, heights.above_start, plan.rotation, floor_tcp_z=heights.layer_tcp_z,
                          max_travel_m=heights.max_travel_m, holding=self._holding,
                          box_rotation=box.box_in_robot[:3, :3], step_m=cfg.task.start_search_step_m,
                          tries=cfg.task.start_search_tries if feel else 0, guard_m=self._guard_m(),
                          max_slip_m=held.height_m / 2 if feel else None,
                          surface_m=plan.start_surface_m - plan.layer_surface_m)
        self.record.transitions += [(time_s, self.state, note) for time_s, note in result.notes]
        if result.slip_m > 0.0:
            self._fail(Cause.ITEM_SLID_IN_HAND)  # recovered: it stands on the floor, placed as planned
        if result.cause == Cause.ITEM_LOST or self.carry.pending:  # (a slip in the put-down stopped it)
            self._item_lost()
            return None
        self._jam = ""
        if peg and result.cause == Cause.START_POSE_BLOCKED:
            # Peg-in-hole has no free start to fall back on: it lets go where the item stopped.
            self._fail(Cause.JAM)
            self._jam = "jam: " + (result.notes[-1][1] if result.notes else "the item stopped above the floor")
        elif not result.ok:
            self._go_up()
            if result.cause == Cause.START_POSE_BLOCKED:
                self._start_blocked(plan)
            else:
                self._retry_or_give_up("lower", result.cause, "retry_start")
            return None
        self._retries["lower"] = 0
        return result

    def _start_blocked(self, plan: PlacePlan) -> None:
        """Something is under the start: look again (bounded); with ``additions.give_up_blocked_goals``
        a goal whose start stays blocked is given up, not the run."""
        placement = plan.placement
        if self.config.additions.give_up_blocked_goals and self._retries["lower"] >= self.config.task.max_retries:
            self._fail(Cause.START_POSE_BLOCKED)
            self._fail(Cause.GOAL_GIVEN_UP)
            self._excluded_goals.append((placement.goal_cell, placement.size_rc))
            self._retries["lower"] = 0
            self._note(f"goal {placement.goal_cell} given up")
            self.retry_start()
            return
        self._retry_or_give_up("lower", Cause.START_POSE_BLOCKED, "retry_start")

    def _item_lost(self) -> None:
        self._fail(Cause.ITEM_SLIPPED if self.carry.pending else Cause.ITEM_LOST)  # the slip seen in the carry
        self.carry.pending = False
        self.gripper.open()
        self._placing = False
        if self.record.iterations:
            self.record.iterations.pop()
        self._go_up()
        self._go_home()
        if self.reorganizing:
            self.item_dropped()
        else:
            self.item_lost()

    # ----- waiting -----

    def _do_wait_for_static_scene(self) -> None:
        if not self._static_timed_out():
            self._hold_and(self.config.task.static_wait_s, self.scene_static)

    def _do_box_full(self) -> None:
        if self.now - (self._full_since or self.now) >= self.config.task.box_full_timeout_s:
            self._end(EndReason.BOX_FULL, self.give_up)
            return
        self._hold_and(self.config.task.box_full_wait_s, self.space)

    def _hold_and(self, duration_s: float, trigger) -> None:
        """Hold the item still for ``duration_s``, then fire ``trigger`` — unless the item was lost."""
        self.runner.hold(duration_s)
        if not self._holding():
            self._item_lost()
            return
        trigger()


__all__ = ["BoxFillingTask", "Iteration", "TaskRecord"]

"""The box-filling FSM (paper 3.5; ``docs/fsm.md``): it drives perception, the placing strategy, motions
and the gripper in one deterministic loop in sim time (control at 1 kHz, camera frames only on request).

Per iteration: *Pick from conveyor* (the ArUco pick pose, the pick), *Move to start pose* (box pose, fused
occupancy grid, Alg. 1, eq. 10, put the item down at the start), *Place* (slide along u with the adaptive
stiffness, seat, release, retreat). With ``additions.plan_during_pick`` the box is looked at while the
gripper closes on the conveyor, and the arm goes from pick to start and from place to pick directly. Our
additions to the method are switches (``config.additions``, ``docs/additions.md``). Observers get
``observer(task, event)`` with the events of :mod:`cobot_fill.task.events`; the report's ground-truth judge
is one of them.
"""

from __future__ import annotations

import math
import time
from collections import Counter

import numpy as np
from transitions import Machine

from cobot_fill.config.models import ScenarioConfig
from cobot_fill.perception import Perception
from cobot_fill.planning import PointToPointMotion
from cobot_fill.strategy import plan_reorganization, reorganization_grid
from cobot_fill.task.events import PerceptionEvent, PlacedEvent, PlanEvent, ReflexEvent
from cobot_fill.task.feasibility import check_scenario
from cobot_fill.task.fsm import STATES, TRANSITIONS
from cobot_fill.task.held_item import HeldItem, held_item_for
from cobot_fill.task.place_plan import PlacePlan, pick_in_box, plan_place
from cobot_fill.task.poses import DOWN, box_under_arm, hand_rotation, observe_position
from cobot_fill.task.primitives import CLEAR_PADS_M, pick, put_down, slide_and_release, tcp_height_above_item_bottom
from cobot_fill.task.record import Iteration, TaskRecord
from cobot_fill.task.report import PlacementJudge
from cobot_fill.task.runner import CellRunner
from cobot_fill.task.safety import PresenceMonitor
from cobot_fill.task.safety_judge import SafetyJudge

#: How far the open hand rises after a release on one layer [m].
RETREAT_M = 0.10
#: On a layer above the floor the held item slides this far above the tops it was put down on [m]: slid
#: on them, a cylinder's bottom edge caught on the rim of the next one below across the gap between them.
LAYER_HOVER_M = 0.003
#: In a layered box, the open hand rises slowly until its pads are this far over the wall tops [m].
PADS_OVER_WALL_M = 0.005


class BoxFillingTask:
    """The FSM model: its ``state`` is one of :data:`STATES`; :meth:`run` drives it to ``done``."""

    def __init__(self, config: ScenarioConfig, *, seed: int | None = None, runner: CellRunner | None = None) -> None:
        """Raises :class:`~cobot_fill.config.ConfigError` if the scenario cannot work
        (:func:`~cobot_fill.task.feasibility.check_scenario`), before building anything."""
        self.config = check_scenario(config)
        self.runner = runner if runner is not None else CellRunner(config, seed=seed)
        self.world = self.runner.world
        self.perception = Perception(config, seed=seed)
        self.record = TaskRecord()
        self.reorganizing = config.task.mode == "reorganize"
        initial = "pick_from_box" if self.reorganizing else "pick_from_conveyor"
        self.machine = Machine(model=self, states=list(STATES), initial=initial, auto_transitions=False,
                               transitions=[{"trigger": t, "source": s, "dest": d} for t, s, d in TRANSITIONS],
                               after_state_change="_log_transition")
        self.home_position = self.runner.target.position.copy()
        self._retries = Counter()
        self._plan: PlacePlan | None = None
        self._box = None  # the box detection the current placement was planned in
        self._full_since: float | None = None
        self._static_since: float | None = None
        self._placing = False
        self._jam = ""  # peg-in-hole: why the item stood above the floor when it was let go ('' if it did not)
        self._last_box = None  # the last box seen from the observe position: it chooses where the arm waits
        self._early_look = None  # (what _observe_box returns, the disturbance count then): plan_during_pick
        self.runner.tick_hooks.append(self._watch)
        self.monitor: PresenceMonitor | None = None
        """Pauses motions while someone is in the box area (``safety.monitor``)."""
        if config.safety.monitor:
            self.monitor = PresenceMonitor(config, self.world, self.runner.controller, self.perception)
            self.runner.speed_check = self.monitor
        self.runner.reflex_hooks.append(self._on_reflex)
        self.human = self.world.human
        self._held: HeldItem | None = None
        """The item picked last, as measured and named (:mod:`cobot_fill.task.held_item`)."""
        self._excluded_goals: list[tuple[tuple[int, int], tuple[int, int]]] = []
        """Goal subgrids (top-left cell, size) given up after their start stayed blocked
        (``additions.give_up_blocked_goals``): planned as occupied."""
        self.judge = PlacementJudge(self.world, config)  # ground truth for the report, never for decisions
        self.safety_judge: SafetyJudge | None = None
        """When the human was in the monitored volume (ground truth, for the report)."""
        if self.human is not None:
            self.safety_judge = SafetyJudge(self.world, config, self.runner.controller)
            self.runner.tick_hooks.append(self.safety_judge)
        self.observers: list = [self.judge]
        self.wall_time_s = 0.0
        self.max_sim_s: float | None = None  # the last run()'s limit (the report's provenance)
        self.perception_time_s = 0.0  # wall time in perception (frames already rendered) [s]
        self.strategy_time_s = 0.0  # wall time in the placing strategy [s]

    # ----- bookkeeping -----

    @property
    def now(self) -> float:
        return self.world.time_s

    def _log_transition(self) -> None:
        self.record.transitions.append((self.now, self.state, ""))

    def _on_reflex(self, event: ReflexEvent) -> None:
        if not event.outcome:
            self._fail("collision reflex")
            self.record.transitions.append((event.time_s, self.state, f"collision reflex in {event.motion}"))
        else:
            self.record.reflexes.append(event)
            self.record.transitions.append((self.now, self.state, f"reflex {event.outcome}"))
        self._notify(event)

    def _notify(self, event) -> None:
        for observer in self.observers:
            observer(self, event)

    def _watch(self) -> None:
        if self.human is not None:
            self.human.robot_activity = self.runner.activity
        if self._placing:
            x, y, z = self.runner.controller.external_wrench()[:3].tolist()  # every tick: scalars
            force = math.sqrt(x * x + y * y + z * z)
            self.record.peak_place_force_n = max(self.record.peak_place_force_n, force)

    def _perceive(self, method, *args):
        start = time.perf_counter()
        try:
            return method(*args)
        finally:
            self.perception_time_s += time.perf_counter() - start

    def _fail(self, cause: str) -> None:
        self.record.failures[cause] += 1

    def _retry_or_give_up(self, key: str, cause: str, retry_trigger: str) -> None:
        self._fail(cause)
        self._retries[key] += 1
        if self._retries[key] > self.config.task.max_retries:
            self.record.end_reason = f"gave up: {cause}"
            self.give_up()
            return
        self.runner.hold(self.config.task.retry_wait_s)
        getattr(self, retry_trigger)()

    def _holding(self) -> bool:
        return self.world.gripper.grasped

    def _frame(self, *, rgb: bool = True):
        """The camera's frame now (``rgb`` False: its depth image alone, for the box and the grid)."""
        return self.world.camera.capture(rgb=rgb)

    def _frames(self, count: int):
        """``count`` consecutive frames, holding the robot between them (frames at the camera's rate); the
        grid reads their depth, and only the last has its RGB too, when read (Alg. 2's items' detection)."""
        frames = []
        camera = self.world.camera
        period = camera.period_s
        hold_s = round(period / self.world.timestep_s) * self.world.timestep_s
        rgb = self.reorganizing
        for k in range(count):
            # The frame's depth renders while the robot holds (the render thread).
            camera.prefetch_depth(camera.config.width_px, camera.config.height_px, self.now + hold_s)
            self.runner.hold(period)
            frames.append(self._frame(rgb=rgb and k == count - 1))
        return frames

    def _go_home(self) -> None:
        self._go_to(self.home_position)

    def _guard_m(self) -> float | None:
        """The guarded approach's height above an expected surface (None: at the contact speed all the way)."""
        return self.config.planning.approach_guard_m if self.config.additions.guarded_approach else None

    def _disturbances(self) -> tuple[int, ...]:
        """Counts that grow whenever the human may have changed the box: the runner's stops and reflexes,
        the monitor's pauses, the human's actions."""
        monitor, human = self.monitor, self.human
        return (len(self.runner.stops), len(self.runner.reflexes), 0 if monitor is None else len(monitor.pauses),
                0 if human is None else len(human.events))

    def _look_while_grasping(self) -> None:
        """``additions.plan_during_pick``: look at the box from the pick (unless the arm there is over the box
        as the camera sees it), kept for the next *Move to start pose*."""
        box = self.perception.last_box
        inner = (self.config.scene.box.inner_length_m, self.config.scene.box.inner_width_m)
        tcp_xy = self.runner.controller.dynamics.tcp_position[:2]
        if box is None or box_under_arm(box.box_in_robot, inner, tcp_xy):
            return
        frame = self._frame(rgb=False)
        box = self._perceive(self.perception.detect_box, frame)
        if box is None:
            return  # looked for again from the observe position
        frames = self._frames(self.perception.frames_per_request)
        update = self._perceive(self.perception.update_grid, frames, box)
        self._notify(PerceptionEvent(self.now, frames[-1], box, update.static))
        self._early_look = ((frame, box, frames, update), self._disturbances())

    def _take_early_look(self):
        """The look from the pick if nothing may have changed the box since (else None)."""
        look, self._early_look = self._early_look, None
        if look is None or look[1] != self._disturbances() or (self.monitor is not None and self.monitor.paused):
            return None
        return look[0]

    def _go_to(self, position: np.ndarray, rotation: np.ndarray | None = None) -> None:
        """A point-to-point to ``position`` (keeping the hand's rotation, or turning it to ``rotation``)."""
        dynamics = self.runner.controller.dynamics
        turned = rotation is not None and float(np.linalg.norm(dynamics.tcp_rotation - rotation)) > 0.02
        if np.linalg.norm(dynamics.tcp_position - position) < 0.005 and not turned:
            return
        rotation = dynamics.tcp_rotation.copy() if rotation is None else rotation
        self.runner.execute(PointToPointMotion(position, rotation, self.config.planning))

    def _observe_position(self) -> np.ndarray:
        box = self.config.scene.box
        return observe_position(self.home_position, None if self._last_box is None else self._last_box.box_in_robot,
                                (box.inner_length_m, box.inner_width_m))

    def _static(self, update_static: bool) -> bool:
        """Whether the grid update was static; the time it has not been is kept in ``_static_since``."""
        self._static_since = None if update_static else (self._static_since or self.now)
        return update_static

    def _static_timed_out(self) -> bool:
        if self._static_since is not None and self.now - self._static_since > self.config.task.static_timeout_s:
            self.record.end_reason = "scene never became static"
            self.give_up()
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
                    self.record.end_reason = "sim time limit"
                    break
                state, entered = self.state, self.now
                getattr(self, f"_do_{state}")()
                self.record.state_time_s[state] += self.now - entered
                if progress is not None:
                    progress(self)
        finally:
            self.wall_time_s += time.perf_counter() - wall_start
        return self.record

    def _do_pick_from_conveyor(self) -> None:
        cfg = self.config
        if cfg.task.max_items is not None and self.record.placed >= cfg.task.max_items:
            self.record.end_reason = "placed the requested number of items"
            self._go_home()
            self.no_more_items()
            return
        conveyor = self.world.conveyor
        if not conveyor.item_waiting():
            self._go_home()  # wait there, not over the box
        if not self.runner.wait_until(conveyor.item_waiting, cfg.task.item_wait_s):
            self.record.end_reason = "no more items"
            self.no_more_items()
            return
        self.record.iterations.append(Iteration(self.now))
        self.perception.begin_iteration()
        detection, measured = self._look_at_belt()
        if detection is None and np.linalg.norm(self.runner.controller.dynamics.tcp_position
                                                - self.home_position) > 0.005:
            self._go_home()  # straight from the last place: the arm may hide the marker
            detection, measured = self._look_at_belt()
        if detection is None:
            self.record.iterations.pop()
            self._retry_or_give_up("marker", "marker not found", "retry_pick")
            return
        self._retries["marker"] = 0
        if measured is None:
            self.record.iterations.pop()
            self._retry_or_give_up("item", "item not seen on the belt", "retry_pick")
            return
        self._retries["item"] = 0
        kind = self.perception.match_kind(measured)
        if kind is None:
            self.record.transitions.append((self.now, self.state, f"a {measured.shape} of {measured.length_m:.3f} x "
                                            f"{measured.width_m:.3f} x {measured.height_m:.3f} m matches no kind: "
                                            "its measured sizes are used"))
        self._held = held_item_for(cfg, measured, kind)
        if self.perception.last_box is None:  # the presence monitor needs to know where the box is
            self._perceive(self.perception.detect_box, self._frame(rgb=False))
        held = self._held
        rotation = hand_rotation(held.finger_axis(held.yaw_rad)) if held.is_carton else DOWN
        early = cfg.additions.plan_during_pick
        self._early_look = None
        result = pick(self.runner, held.center_in_robot, rotation, item_width_m=held.width_m,
                      item_height_m=held.height_m, grasp_depth_m=held.grasp_depth_m(cfg), guard_m=self._guard_m(),
                      while_grasping=self._look_while_grasping if early else None)
        if not result.ok:
            self._pick_failed(result.cause)
            return
        self._retries["pick"] = 0
        if not early:
            self._go_home()
        self.picked()

    def _look_at_belt(self):
        """(the pick station from the ArUco marker, the item measured there) in one frame; either None when
        not seen."""
        frame = self._frame()
        detection = self._perceive(self.perception.locate_conveyor, frame)
        if detection is None:
            return None, None
        return detection, self._perceive(self.perception.measure_belt_item, frame, detection)

    def _pick_failed(self, cause: str) -> None:
        self.record.iterations.pop()
        self.world.gripper.open()
        self._go_up()
        self._go_home()
        self._retry_or_give_up("pick", cause, "retry_pick")

    def _do_move_to_start_pose(self) -> None:
        cfg = self.config
        if not self._holding():
            self._item_lost()
            return
        observed = self._take_early_look() or self._observe_box("retry_start")
        if observed is None:
            return
        frame, box, frames, update = observed
        if not self._static(update.static):
            self.scene_not_static()
            return
        held = self._held
        occupancy = self.perception.probabilities
        grid, detected = occupancy, ()
        if self.reorganizing:
            # Alg. 2: the held item is out of the box; plan on OG*.
            detected = tuple(d.center_xy for d in self._perceive(self.perception.detect_items, frames[-1], box))
            grid, _ = reorganization_grid(occupancy, self.perception.grid.resolution, held.length_m, detected,
                                          self.record.reorganized_xy, match_tolerance=cfg.task.reorganize_match_m,
                                          keep_unreorganized=cfg.additions.reorganize_others_as_obstacles)
        contact_map = self._perceive(self.perception.contact_map, frames[-1], box)
        fused = self.perception.heights
        start = time.perf_counter()
        grid, plan = plan_place(grid, cfg, held, box_in_robot=box.box_in_robot,
                                camera_in_robot=frame.camera.camera_in_robot, excluded_goals=self._excluded_goals,
                                contact_map=contact_map, heights=None if fused is None else fused.heights)
        self.strategy_time_s += time.perf_counter() - start
        self._notify(PlanEvent(self.now, box, grid, occupancy, None if plan is None else plan.placement, detected,
                               tuple(self.record.reorganized_xy)))
        if plan is None:
            self._full_since = self._full_since or self.now
            self.full()
            return
        self._full_since = None
        tcp_above_bottom = tcp_height_above_item_bottom(held.height_m, held.grasp_depth_m(cfg))
        # Over the tallest item the box may hold (in layers: the tallest stack it shows, and its walls), on
        # the way to the start.
        tallest = self._tallest_m(contact_map)
        above = plan.targets.start_position + [0.0, 0.0, tallest + cfg.task.clearance_m + tcp_above_bottom]
        # The item must stand on the floor (on its layer's surface): contact higher up means something is
        # under the start.
        peg = cfg.strategy.method == "peg_in_hole"
        feel = cfg.additions.feel_for_floor and not peg
        layer_tcp_z = box.box_in_robot[2, 3] + plan.layer_surface_m + tcp_above_bottom
        result = put_down(self.runner, above, plan.rotation, floor_tcp_z=layer_tcp_z,
                          max_travel_m=tallest - plan.layer_surface_m + cfg.task.clearance_m + 0.05,
                          holding=self._holding, box_rotation=box.box_in_robot[:3, :3],
                          step_m=cfg.task.start_search_step_m,
                          tries=cfg.task.start_search_tries if feel else 0, guard_m=self._guard_m(),
                          max_slip_m=held.height_m / 2 if feel else None,
                          surface_m=plan.start_surface_m - plan.layer_surface_m)
        self.record.transitions += [(time_s, self.state, note) for time_s, note in result.notes]
        if result.slip_m > 0.0:
            self._fail("item slid in the hand")  # recovered: it stands on the floor, placed as planned
        if result.cause == "item lost":
            self._item_lost()
            return
        self._jam = ""
        if peg and result.cause == "start pose blocked":
            # Peg-in-hole has no free start to fall back on: it lets go where the item stopped.
            self._fail("jam")
            self._jam = "jam: " + (result.notes[-1][1] if result.notes else "the item stopped above the floor")
        elif not result.ok:
            self._go_up()
            if result.cause == "start pose blocked":
                self._start_blocked(plan)
            else:
                self._retry_or_give_up("lower", result.cause, "retry_start")
            return
        self._retries["lower"] = 0
        self._plan, self._box = plan, box
        self.record.iterations[-1].placement = plan.placement
        self.at_start()

    def _tallest_m(self, contact_map) -> float:
        """How high above the floor a held item's bottom must pass on its way over the box [m]: the tallest
        item the box may hold; in a layered box the tallest stack its height map shows (at least one item
        above the floor), and the walls."""
        cfg = self.config
        if not cfg.layered:
            return cfg.scene.items.max_height_m
        shown = float(np.max(contact_map[0], initial=0.0)) if contact_map is not None else cfg.stack_height_m
        return max(shown, cfg.scene.items.max_height_m, cfg.scene.box.wall_height_m)

    def _retreat_m(self) -> tuple[float, float]:
        """How far the open hand rises after a release, and how much of that slowly: 10 cm, the first
        ``CLEAR_PADS_M`` slowly; in a layered box until the fingertips are ``task.clearance_m`` over the
        walls and the tallest stack the box may hold, slowly until they are over the walls (a pad lifted
        fast along a wall sticks and slips on it: a torque step over Franka's rate limit)."""
        cfg, plan, held = self.config, self._plan, self._held
        if not cfg.layered:
            return RETREAT_M, CLEAR_PADS_M
        fingertips = plan.layer_surface_m + held.height_m - held.grasp_depth_m(cfg)
        wall = cfg.scene.box.wall_height_m
        retreat = max(RETREAT_M, max(cfg.stack_height_m, wall) + cfg.task.clearance_m - fingertips)
        return retreat, min(retreat, max(CLEAR_PADS_M, wall - fingertips + PADS_OVER_WALL_M))

    def _start_blocked(self, plan: PlacePlan) -> None:
        """Something is under the start: look again (bounded); with ``additions.give_up_blocked_goals``
        a goal whose start stays blocked is given up, not the run."""
        placement = plan.placement
        if self.config.additions.give_up_blocked_goals and self._retries["lower"] >= self.config.task.max_retries:
            self._fail("start pose blocked")
            self._fail("goal given up")
            self._excluded_goals.append((placement.goal_cell, placement.size_rc))
            self._retries["lower"] = 0
            self.record.transitions.append((self.now, self.state, f"goal {placement.goal_cell} given up"))
            self.retry_start()
            return
        self._retry_or_give_up("lower", "start pose blocked", "retry_start")

    def _observe_box(self, retry_trigger: str):
        """(frame, box detection, fused frames, grid update) from out of the camera's view of the box, or
        None after recording a 'box not found' (and firing ``retry_trigger`` or giving up)."""
        seen = self._look_at_box()
        if seen is None:
            self._retry_or_give_up("box", "box not found", retry_trigger)
            return None
        frame, box = seen
        frames = self._frames(self.perception.frames_per_request)
        update = self._perceive(self.perception.update_grid, frames, box)
        self._notify(PerceptionEvent(self.now, frames[-1], box, update.static))
        return frame, box, frames, update

    def _look_at_box(self):
        """(frame, box detection) seen from out of the camera's view of the box, or None. When the
        detection puts the box under the arm where it looked from (or no longer), look again from the
        other observe position."""
        for _ in range(2):
            # The hand at its default yaw: turned (along the box's diagonal for a place, say), the 0.2 m
            # hand reaches into the camera's view of a box that stands close to home.
            self._go_to(self._observe_position(), DOWN)
            frame = self._frame(rgb=False)
            box = self._perceive(self.perception.detect_box, frame)
            if box is None:
                return None
            self._retries["box"] = 0
            self._last_box = box
            if np.linalg.norm(self._observe_position() - self.runner.controller.dynamics.tcp_position) <= 0.005:
                break
        return frame, box

    def _go_up(self) -> None:
        position = self.runner.controller.dynamics.tcp_position + [0.0, 0.0, 0.1]
        self.runner.execute(PointToPointMotion(position, self.runner.controller.dynamics.tcp_rotation.copy(),
                                               self.config.planning))

    def _do_place(self) -> None:
        if not self._holding():
            self._item_lost()
            return
        plan, box, additions = self._plan, self._box, self.config.additions
        self._placing = True
        release: list[np.ndarray] = []

        def remember_release() -> None:
            if not release and not self.world.gripper.grasped:
                release.append(self.runner.controller.dynamics.tcp_position.copy())

        self.runner.tick_hooks.append(remember_release)
        rotation = box.box_in_robot[:3, :3]
        seat = None if plan.seat_b is None else rotation @ np.array([*plan.seat_b, 0.0])
        runner = self.runner
        stops, reflexes = len(runner.stops), len(runner.reflexes)

        def disturbed() -> bool:
            """The monitor stopped the arm or a reflex tripped: the human was in the box (he may have moved
            it, taken an item) or pushed the arm."""
            return len(runner.stops) > stops or len(runner.reflexes) > reflexes

        may_replan = self._retries["replan"] < self.config.task.max_retries
        retreat, slowly = self._retreat_m()
        result = slide_and_release(runner, plan.targets.direction,
                                   axes=rotation if additions.slide_axes_in_box_frame else None, seat=seat,
                                   second_pass=additions.second_slide_pass,
                                   bound=plan.expected_tcp if additions.slide_bound or plan.bounded_at_edge
                                   else None,
                                   disturbed=disturbed if may_replan else None, retreat_height_m=retreat,
                                   clear_pads_m=slowly, stiff_vertical=plan.layer > 0,
                                   hover_m=LAYER_HOVER_M if plan.layer > 0 else 0.0)
        self.runner.tick_hooks.remove(remember_release)
        self._placing = False
        if result.cause == "disturbed":
            self._fail("disturbed")
            self._retries["replan"] += 1
            self.record.transitions.append((self.now, self.state, "disturbed: re-planning with the item held"))
            self.replan()  # from out of the camera's view (_look_at_box)
            return
        self._retries["replan"] = 0
        if not result.ok:
            self._fail(result.cause)
        jammed, self._jam = self._jam, ""
        iteration = self.record.iterations[-1]
        release_tcp = release[0] if release else None
        if release_tcp is not None:
            local = np.linalg.inv(box.box_in_robot) @ np.append(release_tcp, 1.0)
            iteration.release_xy = (float(local[0]), float(local[1]))
        if not self.config.additions.plan_during_pick:
            self._go_home()
        iteration.end_s = self.now
        iteration.ok = result.ok and not jammed
        self.record.placed += 1
        if self.human is not None:
            self.human.robot_placed = self.record.placed
        slides = [e for e in result.events if e.motion in ("slide", "slide_again")]
        self._notify(PlacedEvent(self.now, len(self.record.iterations) - 1, plan.placement, box.box_in_robot,
                                 release_tcp, result.ok and not jammed, jammed or result.cause, bool(jammed),
                                 plan.expected_xy_b, slides[-1].bounded_axes if slides else (), plan.layer,
                                 plan.layer_surface_m))
        if self.reorganizing:
            final = iteration.release_xy if iteration.release_xy is not None else plan.placement.goal_xy
            self.record.reorganized_xy.append((float(final[0]), float(final[1])))
            self.reorganized()
            return
        self.placed()

    def _item_lost(self) -> None:
        self._fail("item lost")
        self.world.gripper.open()
        self._placing = False
        if self.record.iterations:
            self.record.iterations.pop()
        self._go_up()
        self._go_home()
        if self.reorganizing:
            self.item_dropped()
        else:
            self.item_lost()

    # ----- reorganizing (paper Fig. 11, Alg. 2) -----

    def _do_pick_from_box(self) -> None:
        """Look at the box, take the next item Alg. 2 would move, and pick it from the box."""
        cfg = self.config
        self.perception.begin_iteration()
        observed = self._observe_box("retry_pick")
        if observed is None:
            return
        _, box, frames, update = observed
        if not self._static(update.static):
            if not self._static_timed_out():
                self.runner.hold(cfg.task.static_wait_s)
                self.retry_pick()
            return
        detected = self._perceive(self.perception.detect_items, frames[-1], box)
        centers = [d.center_xy for d in detected]
        self._held = held = HeldItem.of_kind(cfg.scene.items.item_kinds[0], 0)  # the box's items: the first kind
        start = time.perf_counter()
        step = plan_reorganization(self.perception.probabilities, self.perception.grid.resolution, held.length_m,
                                   centers, self.record.reorganized_xy, match_tolerance=cfg.task.reorganize_match_m,
                                   others_as_obstacles=cfg.additions.reorganize_others_as_obstacles)
        self.strategy_time_s += time.perf_counter() - start
        occupancy = self.perception.probabilities
        self._notify(PlanEvent(self.now, box, occupancy if step is None else step.grid, occupancy,
                               None if step is None else step.placement, tuple(centers),
                               tuple(self.record.reorganized_xy)))
        if step is None:
            # Every item is reorganized; while the co-worker still has work to do, wait for it (at most
            # task.item_wait_s after what he did last).
            waiting = self.human is not None and not self.human.done
            if waiting and self.now < cfg.task.item_wait_s + self._last_activity():
                self.runner.hold(cfg.task.static_wait_s * 4)
                self.retry_pick()
                return
            self.record.end_reason = "every item reorganized"
            self.no_more_items()
            return
        if math.dist(step.placement.goal_xy, step.item_xy) <= cfg.task.reorganize_match_m:
            # Already where Alg. 2 would put it: it joins the reorganized list as it stands.
            self.record.reorganized_xy.append(tuple(float(v) for v in step.item_xy))
            self.retry_pick()
            return
        self.record.iterations.append(Iteration(self.now))
        item_position, rotation = pick_in_box(step.item_xy, [c for k, c in enumerate(centers) if k != step.item_index],
                                              box_in_robot=box.box_in_robot, config=cfg)
        result = pick(self.runner, item_position, rotation, item_width_m=held.width_m, item_height_m=held.height_m,
                      grasp_depth_m=held.grasp_depth_m(cfg), guard_m=self._guard_m(), in_box=True)
        if not result.ok:
            self._pick_failed(result.cause)
            return
        self._retries["pick"] = 0
        # Home with the hand turned back to its default yaw: turned, the 0.2 m long hand would reach
        # over the box from home and spoil the camera's view of it.
        self.runner.execute(PointToPointMotion(self.home_position, DOWN.copy(), cfg.planning))
        self.picked()

    def _last_activity(self) -> float:
        """When the human last did something [s] (0 without a human)."""
        if self.human is None or not self.human.events:
            return 0.0
        return self.human.events[-1].time_s

    def _do_wait_for_static_scene(self) -> None:
        if not self._static_timed_out():
            self._hold_and(self.config.task.static_wait_s, self.scene_static)

    def _do_box_full(self) -> None:
        if self.now - (self._full_since or self.now) >= self.config.task.box_full_timeout_s:
            self.record.end_reason = "box full"
            self.give_up()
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

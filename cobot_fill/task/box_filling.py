"""The box-filling task end to end: the FSM drives perception, the placing strategy, motions and the
gripper in one deterministic loop in sim time (control at 1 kHz, camera frames only when perception
asks, events as they come; no wall clock).

Per iteration (paper 3.5): *Pick from conveyor* — the conveyor's pose from the ArUco marker, then pick;
*Move to start pose* — the box pose, the occupancy grid from fused frames, Alg. 1, eq. 10 into R, a
point-to-point motion above the start and a contact-detection motion down; *Place* — the slide along u
with the adaptive stiffness, release, retreat. The hand turns so that its finger axis lies along the box
diagonal, clear of walls and neighbours.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin
from transitions import Machine

from cobot_fill.config.models import ScenarioConfig
from cobot_fill.perception import Perception
from cobot_fill.planning import PointToPointMotion
from cobot_fill.strategy import (
    Placement,
    placement_in_robot_frame,
    plan_placement,
    plan_reorganization,
    reorganization_grid,
    subgrid_size,
)
from cobot_fill.task.fsm import STATES, TRANSITIONS
from cobot_fill.task.primitives import lower_to_surface, pick, slide_and_release, tcp_height_above_item_bottom
from cobot_fill.task.runner import CellRunner, ReflexEvent
from cobot_fill.task.safety import PresenceMonitor

#: The TCP pointing down with the Franka Hand's default yaw (finger axis along -y of R).
DOWN = np.diag([1.0, -1.0, -1.0])


def start_clearance_shift(probabilities: np.ndarray, placement: Placement, resolution: float,
                          clearance_m: float, box_size_m: tuple[float, float]) -> np.ndarray:
    """A shift (3-vector in B) of ``clearance_m`` away from what borders the start subgrid: occupied cells
    on its ring, and walls where the grid's edge is the wall (the x = 0 and y = 0 sides always; the far
    sides only when the box is not wider than the grid by more than a millimetre). Zero when the ring is
    free."""
    size = placement.size_cells
    r, c = placement.start_cell
    rows, cols = probabilities.shape
    padded = np.pad(probabilities >= 0.5, 1, constant_values=False)
    padded[0, :] = padded[:, 0] = True  # the walls at y = 0 and x = 0
    padded[-1, :] = box_size_m[1] - rows * resolution < 1e-3
    padded[:, -1] = box_size_m[0] - cols * resolution < 1e-3
    block = padded[r:r + size + 2, c:c + size + 2].copy()
    block[1:-1, 1:-1] = False
    ys, xs = np.nonzero(block)
    if xs.size == 0:
        return np.zeros(3)
    center = (size + 1) / 2
    away = np.array([center - xs.mean(), center - ys.mean()])
    norm = float(np.linalg.norm(away))
    if norm < 1e-9:
        return np.zeros(3)
    shift = clearance_m * away / norm
    return np.array([shift[0], shift[1], 0.0])


def blocked_sides(probabilities: np.ndarray, placement: Placement, *, occupied_fraction: float = 0.3
                  ) -> tuple[bool, bool, bool, bool]:
    """Which sides of the goal subgrid are blocked — (-x, +x, -y, +y) in B: the grid's edge (a wall,
    with whatever slack the box has past the grid) or a ring column/row at least ``occupied_fraction``
    occupied (OP >= 0.5)."""
    size = placement.size_cells
    r, c = placement.goal_cell
    # The ring of the goal subgrid, the grid's edge counting as occupied (a wall).
    ring = np.pad(probabilities >= 0.5, 1, constant_values=True)[r:r + size + 2, c:c + size + 2]
    return tuple(bool(side.mean() >= occupied_fraction)
                 for side in (ring[1:-1, 0], ring[1:-1, -1], ring[0, 1:-1], ring[-1, 1:-1]))


def seat_direction_in_box(probabilities: np.ndarray, placement: Placement) -> np.ndarray | None:
    """Where to seat the item after the slide, in B (unit 2-vector; None: nowhere): on each axis of B
    that u does not move along (both when start = goal), towards the goal's blocked side when only one
    of the two is blocked.

    Done after the slide, not mixed into it: pressed across u while sliding past a row of round
    neighbours, the item would drop into the groove between two of them and stop there."""
    u = np.zeros(2) if placement.direction is None else np.array(placement.direction, dtype=float)
    left, right, low, high = blocked_sides(probabilities, placement)
    seat = np.array([float(right and not left) - float(left and not right),
                     float(high and not low) - float(low and not high)])
    seat[np.abs(u) > 1e-9] = 0.0
    norm = float(np.linalg.norm(seat))
    return None if norm < 1e-9 else seat / norm


#: The arm seen from above at home: a band this wide on either side of the line from the base to the
#: TCP (the hand is about 0.2 m across its fingers), ending this far past the TCP [m].
ARM_HALF_WIDTH_M = 0.11
HAND_PAST_TCP_M = 0.03


def box_under_arm(box_in_robot: np.ndarray, inner_size_m: tuple[float, float], tcp_xy: np.ndarray) -> bool:
    """Whether some of the box's inner floor (at ``box_in_robot`` = T_B^R) lies under the arm when the
    TCP is at ``tcp_xy`` — in the band from the base to just past the TCP, in xy — so that the camera
    would see the arm over the box."""
    length, width = inner_size_m
    u, v = np.meshgrid(np.linspace(0.0, length, 31), np.linspace(0.0, width, 25))
    points = (box_in_robot[:2, :2] @ np.stack([u.ravel(), v.ravel()]) + box_in_robot[:2, 3:4]).T
    reach = float(np.linalg.norm(tcp_xy))
    along_axis = np.asarray(tcp_xy, dtype=float) / reach
    along = points @ along_axis
    across = np.abs(points @ np.array([-along_axis[1], along_axis[0]]))
    return bool(np.any((along > 0.0) & (along < reach + HAND_PAST_TCP_M) & (across < ARM_HALF_WIDTH_M)))


def finger_axis_in_box(probabilities: np.ndarray, resolution: float, placement: Placement) -> np.ndarray:
    """The finger axis (unit 2-vector in B) for placing an item: one of the box diagonals, the one most
    perpendicular to the direction from the goal to its occupied surroundings.

    The finger pads stand out of the held item by their thickness at the height of the other items'
    tops. Along a box diagonal they point into the gaps between the four axis neighbours; of the two
    diagonals, the one across the neighbours' side keeps the pads clear of them while the item slides
    in (in a row-by-row fill the neighbours are to the left and below: the fingers go along (1, -1)).
    """
    size = placement.size_cells
    r, c = placement.goal_cell
    rows, cols = probabilities.shape
    r0, r1, c0, c1 = max(r - size, 0), min(r + 2 * size, rows), max(c - size, 0), min(c + 2 * size, cols)
    window = probabilities[r0:r1, c0:c1] >= 0.5
    pull = np.zeros(2)
    if window.any():
        ys, xs = np.nonzero(window)
        pull = np.array([(xs + c0 + 0.5).mean() * resolution - placement.goal_xy[0],
                         (ys + r0 + 0.5).mean() * resolution - placement.goal_xy[1]])
    # Walls pull too: a goal against a wall has its neighbour there.
    width, height = cols * resolution, rows * resolution
    gx, gy = placement.goal_xy
    pull += np.array([(gx < size * resolution) * -1.0 + (gx > width - size * resolution) * 1.0,
                      (gy < size * resolution) * -1.0 + (gy > height - size * resolution) * 1.0]) * 0.01
    diagonals = (np.array([1.0, -1.0]) / math.sqrt(2), np.array([1.0, 1.0]) / math.sqrt(2))
    if not pull.any():
        return diagonals[0]
    return min(diagonals, key=lambda d: abs(float(d @ pull)))


#: The open Franka Hand seen from above: the outer faces of its finger pads this far from the TCP along
#: the finger axis, the pads this wide across it [m].
PAD_OUTER_M = 0.046
PAD_HALF_WIDTH_M = 0.011


def pick_finger_axis(item_xy: tuple[float, float], others_xy, radius_m: float, inner_size_m: tuple[float, float],
                     *, steps: int = 12) -> np.ndarray:
    """The finger axis (unit 2-vector in B) for picking the item at ``item_xy`` out of the box: of
    ``steps`` directions over 180 deg, the one whose open finger pads keep farthest from the other items
    (``others_xy``, centres) and the walls."""
    length, width = inner_size_m
    best, best_clearance = np.array([1.0, 0.0]), -math.inf
    center = np.asarray(item_xy, dtype=float)
    others = np.asarray(others_xy, dtype=float).reshape(-1, 2)
    for k in range(steps):
        angle = math.pi * k / steps
        axis = np.array([math.cos(angle), math.sin(angle)])
        across = np.array([-axis[1], axis[0]])
        pads = np.array([center + sign * PAD_OUTER_M * axis + side * PAD_HALF_WIDTH_M * across
                         for sign in (-1.0, 1.0) for side in (-1.0, 0.0, 1.0)])
        clearance = float(min(pads[:, 0].min(), (length - pads[:, 0]).min(), pads[:, 1].min(),
                              (width - pads[:, 1]).min()))
        if len(others):
            distances = np.linalg.norm(pads[:, None, :] - others[None, :, :], axis=2) - radius_m
            clearance = min(clearance, float(distances.min()))
        if clearance > best_clearance + 1e-9:
            best, best_clearance = axis, clearance
    return best


def hand_rotation(finger_axis_xy: np.ndarray | None) -> np.ndarray:
    """TCP rotation pointing down with the finger axis (hand y) along ``finger_axis_xy`` (either sign),
    the yaw kept within +-90 deg of the default so joint 7 stays in range."""
    if finger_axis_xy is None:
        return DOWN.copy()
    # hand y = Rz(psi) (0, -1, 0) = (sin psi, -cos psi)
    psi = math.atan2(finger_axis_xy[0], -finger_axis_xy[1])
    psi = (psi + math.pi / 2) % math.pi - math.pi / 2
    return pin.exp3(np.array([0.0, 0.0, psi])) @ DOWN


@dataclass
class Iteration:
    """One pick-and-place cycle."""

    start_s: float
    end_s: float = 0.0
    placement: Placement | None = None
    ok: bool = False
    release_xy: tuple[float, float] | None = None
    """Where the item was released, in B [m] (the TCP at release)."""


@dataclass
class TaskRecord:
    """What the run did, for the report."""

    placed: int = 0
    failures: Counter = field(default_factory=Counter)
    iterations: list[Iteration] = field(default_factory=list)
    state_time_s: Counter = field(default_factory=Counter)
    peak_place_force_n: float = 0.0
    end_reason: str = ""
    transitions: list[tuple[float, str, str]] = field(default_factory=list)
    """(sim time, state entered or the state a reflex happened in, note)."""
    reflexes: list[ReflexEvent] = field(default_factory=list)
    reorganized_xy: list[tuple[float, float]] = field(default_factory=list)
    """Reorganize mode: where each moved item ended, in B [m] (Alg. 2's reorganized list)."""


class BoxFillingTask:
    """The FSM model: its ``state`` is one of :data:`STATES`; :meth:`run` drives it to ``done``."""

    def __init__(self, config: ScenarioConfig, *, seed: int | None = None, runner: CellRunner | None = None) -> None:
        self.config = config
        self.runner = runner if runner is not None else CellRunner(config, seed=seed)
        self.world = self.runner.world
        self.perception = Perception(config)
        self.record = TaskRecord()
        self.reorganizing = config.task.mode == "reorganize"
        initial = "pick_from_box" if self.reorganizing else "pick_from_conveyor"
        self.machine = Machine(model=self, states=list(STATES), initial=initial, auto_transitions=False,
                               transitions=[{"trigger": t, "source": s, "dest": d} for t, s, d in TRANSITIONS],
                               after_state_change="_log_transition")
        self.home_position = self.runner.target.position.copy()
        self._retries = Counter()
        self._pick_rotation = DOWN.copy()
        self._placement: Placement | None = None
        self._targets = None
        self._full_since: float | None = None
        self._static_since: float | None = None
        self._placing = False
        self._seat_b: np.ndarray | None = None
        """Where to seat the item after its slide (unit 2-vector in B), from the grid it was planned on."""
        self._last_box = None
        """The last box detection (it chooses where the arm waits while the camera looks)."""
        self.runner.tick_hooks.append(self._watch)
        self.monitor: PresenceMonitor | None = None
        """Pauses motions while someone is in the box area (``safety.monitor``)."""
        if config.safety.monitor:
            self.monitor = PresenceMonitor(config, self.world, self.runner.controller, self.perception)
            self.runner.pause_check = self.monitor
        self.runner.reflex_hooks.append(self._on_reflex)
        self.human = self.world.human
        self._excluded_goals: list[tuple[int, int]] = []
        """Goal cells given up after their start stayed blocked: planned as occupied (BRIEF section 8:
        every failure needs a fallback)."""
        self.observers: list = []
        """Called with (task, kind, payload) at perception requests and plans (the rerun recorder)."""
        self.wall_time_s = 0.0
        self.perception_time_s = 0.0
        """Wall time in perception (frames already rendered), summed [s]."""
        self.strategy_time_s = 0.0
        """Wall time in the placing strategy, summed [s]."""
        self.blocked_log: list[tuple[float, float, float, tuple[int, int], tuple[int, int]]] = []
        """Each 'start pose blocked': (sim time, TCP z at contact, expected TCP z on the floor, start cell,
        goal cell) — for diagnosing placements."""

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

    def _notify(self, kind: str, **payload) -> None:
        for observer in self.observers:
            observer(self, kind, payload)

    def _count_placed(self) -> None:
        self.record.placed += 1
        if self.human is not None:
            self.human.robot_placed = self.record.placed

    def _watch(self) -> None:
        if self._placing:
            force = float(np.linalg.norm(self.runner.controller.external_wrench()[:3]))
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
        return self.world.gripper.state().is_grasped

    def _frame(self):
        return self.world.camera.capture()

    def _frames(self, count: int):
        """``count`` consecutive frames, holding the robot between them (frames at the camera's rate)."""
        frames = []
        period = self.world.camera.period_s
        for _ in range(count):
            self.runner.hold(period)
            frames.append(self._frame())
        return frames

    def _go_home(self) -> None:
        self._go_to(self.home_position)

    def _go_to(self, position: np.ndarray) -> None:
        dynamics = self.runner.controller.dynamics
        if np.linalg.norm(dynamics.tcp_position - position) < 0.005:
            return
        self.runner.execute(PointToPointMotion(position, dynamics.tcp_rotation.copy(), self.config.planning))

    def _observe_position(self) -> np.ndarray:
        """Where the TCP waits while the camera looks at the box: home, or — when the box, as last
        detected, lies under the arm at home — home turned 90 deg about the base axis, to the side
        farther from the box."""
        home = self.home_position
        box = self._last_box
        size = (self.config.scene.box.inner_length_m, self.config.scene.box.inner_width_m)
        if box is None or not box_under_arm(box.box_in_robot, size, home[:2]):
            return home
        center = box.box_in_robot[:2, :2] @ (0.5 * np.array(size)) + box.box_in_robot[:2, 3]
        sides = [np.array([home[1] * -s, home[0] * s, home[2]]) for s in (1.0, -1.0)]  # +90, -90 deg
        return max(sides, key=lambda p: float(np.linalg.norm(p[:2] - center)))

    # ----- the loop -----

    def run(self, *, max_sim_s: float = 3600.0, progress=None) -> TaskRecord:
        """Run the FSM until ``done`` (or ``max_sim_s`` of sim time)."""
        wall_start = time.perf_counter()
        while self.state != "done":
            if self.now > max_sim_s:
                self.record.end_reason = "sim time limit"
                break
            state, entered = self.state, self.now
            getattr(self, f"_do_{state}")()
            self.record.state_time_s[state] += self.now - entered
            if progress is not None:
                progress(self)
        self.wall_time_s = time.perf_counter() - wall_start
        return self.record

    def _do_pick_from_conveyor(self) -> None:
        cfg = self.config
        if cfg.task.max_items is not None and self.record.placed >= cfg.task.max_items:
            self.record.end_reason = "placed the requested number of items"
            self.no_more_items()
            return
        conveyor = self.world.conveyor
        if not self.runner.wait_until(conveyor.item_waiting, cfg.task.item_wait_s):
            self.record.end_reason = "no more items"
            self.no_more_items()
            return
        self.record.iterations.append(Iteration(self.now))
        detection = self._perceive(self.perception.locate_conveyor, self._frame())
        if detection is None:
            self.record.iterations.pop()
            self._retry_or_give_up("marker", "marker not found", "retry_pick")
            return
        self._retries["marker"] = 0
        if self.perception.last_box is None:  # the presence monitor needs to know where the box is
            self._perceive(self.perception.detect_box, self._frame())
        pick_pose = detection.pick_in_robot
        items = cfg.scene.items
        item_position = pick_pose[:3, 3] + [0.0, 0.0, items.height_m / 2]
        result = pick(self.runner, item_position, DOWN, item_width_m=items.diameter_m, item_height_m=items.height_m)
        if not result.ok:
            self.record.iterations.pop()
            self.world.gripper.open()
            self._go_home()
            self._retry_or_give_up("pick", result.cause, "retry_pick")
            return
        self._retries["pick"] = 0
        self._go_home()
        self.picked()

    def _do_move_to_start_pose(self) -> None:
        cfg = self.config
        if not self._holding():
            self._item_lost()
            return
        observed = self._observe_box("retry_start")
        if observed is None:
            return
        frame, box, frames, update = observed
        if not update.static:
            self._static_since = self._static_since or self.now
            self.scene_not_static()
            return
        self._static_since = None
        items = cfg.scene.items
        strategy = cfg.strategy
        grid = self.perception.probabilities
        if self.reorganizing:
            # Alg. 2: the held item is out of the box; plan on OG*.
            detected = [d.center_xy for d in self._perceive(self.perception.detect_items, frames[-1], box)]
            grid, _ = reorganization_grid(grid, self.perception.grid.resolution, items.diameter_m, detected,
                                          self.record.reorganized_xy, match_tolerance=cfg.task.reorganize_match_m,
                                          keep_unreorganized=cfg.task.reorganize_others_as_obstacles)
        if self._excluded_goals:
            grid = grid.copy()
            size = subgrid_size(items.diameter_m, self.perception.grid.resolution)
            for r, c in self._excluded_goals:
                grid[r:r + size, c:c + size] = 1.0
        start = time.perf_counter()
        placement = plan_placement(grid, self.perception.grid.resolution, items.diameter_m,
                                   goal_policy=strategy.goal_policy, start_offset_m=strategy.start_offset_m,
                                   clear_sweep=strategy.clear_sweep)
        self.strategy_time_s += time.perf_counter() - start
        self._notify("plan", grid=grid, placement=placement, box=box)
        if placement is None:
            self._full_since = self._full_since or self.now
            self.full()
            return
        self._full_since = None
        camera_in_robot = frame.camera.camera_in_robot
        box_in_camera = np.linalg.inv(camera_in_robot) @ box.box_in_robot
        targets = placement_in_robot_frame(placement, box_in_camera=box_in_camera, camera_in_robot=camera_in_robot)
        # Beyond the paper: the start subgrid touches its neighbours exactly; with millimetres of
        # perception and grasp error the item could land on a neighbour's rim. Put it down a few
        # millimetres away from the occupied cells around the start.
        shift_b = start_clearance_shift(grid, placement, self.perception.grid.resolution,
                                        cfg.task.start_clearance_m,
                                        (cfg.scene.box.inner_length_m, cfg.scene.box.inner_width_m))
        targets = replace(targets, start_position=targets.start_position + box.box_in_robot[:3, :3] @ shift_b)
        rotation = hand_rotation(box.box_in_robot[:3, :3][:2, :2] @ finger_axis_in_box(
            grid, self.perception.grid.resolution, placement))
        above = targets.start_position + [0.0, 0.0, items.height_m + cfg.task.clearance_m +
                                          tcp_height_above_item_bottom(items.height_m, cfg.gripper.grasp_depth_m)]
        self.runner.execute(PointToPointMotion(above, rotation, cfg.planning))
        if not self._holding():
            self._item_lost()
            return
        lowered = lower_to_surface(self.runner, max_travel_m=items.height_m + cfg.task.clearance_m + 0.05)
        if not lowered.ok:
            self._go_up()
            self._retry_or_give_up("lower", "contact never found", "retry_start")
            return
        # The item must stand on the floor: contact higher up means something is under the start.
        floor_tcp = box.box_in_robot[2, 3] + tcp_height_above_item_bottom(items.height_m, cfg.gripper.grasp_depth_m)
        if self.runner.controller.dynamics.tcp_position[2] > floor_tcp + 0.012:
            self._feel_for_floor(box.box_in_robot[:3, :3], floor_tcp)
        if self.runner.controller.dynamics.tcp_position[2] > floor_tcp + 0.012:
            self.blocked_log.append((self.now, float(self.runner.controller.dynamics.tcp_position[2]), float(floor_tcp),
                                     placement.start_cell, placement.goal_cell))
            self._go_up()
            if self._retries["lower"] >= cfg.task.max_retries:
                # Beyond the paper: a goal whose start stays blocked (a pocket barely wider than the item)
                # is given up, not the run: it counts as occupied from now on and the next goal is tried.
                self._fail("start pose blocked")
                self._fail("goal given up")
                self._excluded_goals.append(placement.goal_cell)
                self._retries["lower"] = 0
                self.record.transitions.append((self.now, self.state, f"goal {placement.goal_cell} given up"))
                self.retry_start()
                return
            self._retry_or_give_up("lower", "start pose blocked", "retry_start")
            return
        self._retries["lower"] = 0
        self._placement, self._targets, self._box = placement, targets, box
        self._seat_b = seat_direction_in_box(grid, placement) if cfg.task.seat else None
        self.record.iterations[-1].placement = placement
        self.at_start()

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
        self._notify("perception", frame=frames[-1], box=box, static=update.static)
        return frame, box, frames, update

    def _feel_for_floor(self, box_rotation: np.ndarray, floor_tcp: float) -> bool:
        """The held item stopped above the floor — on a neighbour's rim, in a lane barely wider than the
        item: lift it a few millimetres, shift it by ``task.start_search_step_m`` to one side and lower
        again, trying y then x of B, both ways, then twice as far. True once it stands on the floor."""
        cfg = self.config.task
        step = cfg.start_search_step_m
        dynamics = self.runner.controller.dynamics
        origin = dynamics.tcp_position.copy()
        # Rings of 8 directions at one and two steps: the lane's or pocket's free band is a millimetre or two.
        offsets = [(ring * step * math.cos(k * math.pi / 4), ring * step * math.sin(k * math.pi / 4))
                   for ring in (1, 2) for k in (2, 6, 0, 4, 1, 5, 3, 7)][:cfg.start_search_tries]
        for dx, dy in offsets:
            if not self._holding():
                return False
            target = origin + box_rotation @ np.array([dx, dy, 0.0]) + [0.0, 0.0, 0.008]
            self.runner.execute(PointToPointMotion(target, dynamics.tcp_rotation.copy(), self.config.planning,
                                                   max_speed_m_per_s=0.05))
            lowered = lower_to_surface(self.runner, max_travel_m=0.03)
            self.record.transitions.append((self.now, self.state, f"felt for the floor at ({dx:+.4f}, {dy:+.4f})"))
            if lowered.ok and dynamics.tcp_position[2] <= floor_tcp + 0.012:
                return True
        return False

    def _look_at_box(self):
        """(frame, box detection) seen from out of the camera's view of the box, or None. When the
        detection puts the box under the arm where it looked from (or no longer), look again from the
        other observe position."""
        for _ in range(2):
            self._go_to(self._observe_position())
            frame = self._frame()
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
        targets, placement = self._targets, self._placement
        self._placing = True
        self._release_tcp = None

        def remember_release() -> None:
            if self._release_tcp is None and not self.world.gripper.state().is_grasped:
                self._release_tcp = self.runner.controller.dynamics.tcp_position.copy()

        self.runner.tick_hooks.append(remember_release)
        rotation = self._box.box_in_robot[:3, :3]
        seat = None if self._seat_b is None else rotation @ np.array([*self._seat_b, 0.0])
        result = slide_and_release(self.runner, targets.direction, axes=rotation, seat=seat)
        self.runner.tick_hooks.remove(remember_release)
        self._placing = False
        if not result.ok:
            self._fail(result.cause)
        self._check_placement(placement)
        self._go_home()
        iteration = self.record.iterations[-1]
        iteration.end_s = self.now
        iteration.ok = True
        self._count_placed()
        if self.reorganizing:
            final = iteration.release_xy if iteration.release_xy is not None else placement.goal_xy
            self.record.reorganized_xy.append((float(final[0]), float(final[1])))
            self.reorganized()
            return
        self.placed()

    def _check_placement(self, placement: Placement) -> None:
        """The item sits between the fingers: where the TCP was at release, in B, against the goal."""
        if self._release_tcp is None:
            return
        local = np.linalg.inv(self._box.box_in_robot) @ np.append(self._release_tcp, 1.0)
        self.record.iterations[-1].release_xy = (float(local[0]), float(local[1]))
        half = 0.5 * placement.size_cells * self.perception.grid.resolution + self.config.task.placement_tolerance_m
        if abs(local[0] - placement.goal_xy[0]) > half or abs(local[1] - placement.goal_xy[1]) > half:
            self._fail("placement outside the goal subgrid")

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
        observed = self._observe_box("retry_pick")
        if observed is None:
            return
        _, box, frames, update = observed
        if not update.static:
            self._static_since = self._static_since or self.now
            if self.now - self._static_since > cfg.task.static_timeout_s:
                self.record.end_reason = "scene never became static"
                self.give_up()
                return
            self.runner.hold(cfg.task.static_wait_s)
            self.retry_pick()
            return
        self._static_since = None
        detected = self._perceive(self.perception.detect_items, frames[-1], box)
        centers = [d.center_xy for d in detected]
        items = cfg.scene.items
        start = time.perf_counter()
        step = plan_reorganization(self.perception.probabilities, self.perception.grid.resolution, items.diameter_m,
                                   centers, self.record.reorganized_xy, match_tolerance=cfg.task.reorganize_match_m,
                                   others_as_obstacles=cfg.task.reorganize_others_as_obstacles)
        self.strategy_time_s += time.perf_counter() - start
        self._notify("plan", grid=None if step is None else step.grid, placement=None if step is None else
                     step.placement, box=box)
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
        goal = step.placement.goal_xy
        if math.dist(goal, step.item_xy) <= cfg.task.reorganize_match_m:
            # Already where Alg. 2 would put it: it joins the reorganized list as it stands.
            self.record.reorganized_xy.append(tuple(float(v) for v in step.item_xy))
            self.retry_pick()
            return
        self.record.iterations.append(Iteration(self.now))
        others = [c for k, c in enumerate(centers) if k != step.item_index]
        inner = (cfg.scene.box.inner_length_m, cfg.scene.box.inner_width_m)
        axis_b = pick_finger_axis(step.item_xy, others, items.diameter_m / 2, inner)
        rotation_b = box.box_in_robot[:3, :3]
        item_position = rotation_b @ np.array([*step.item_xy, items.height_m / 2]) + box.box_in_robot[:3, 3]
        result = pick(self.runner, item_position, hand_rotation(rotation_b[:2, :2] @ axis_b),
                      item_width_m=items.diameter_m, item_height_m=items.height_m)
        if not result.ok:
            self.record.iterations.pop()
            self.world.gripper.open()
            self._go_up()
            self._go_home()
            self._retry_or_give_up("pick", result.cause, "retry_pick")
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
        if self._static_since is not None and self.now - self._static_since > self.config.task.static_timeout_s:
            self.record.end_reason = "scene never became static"
            self.give_up()
            return
        self.runner.hold(self.config.task.static_wait_s)
        if not self._holding():
            self._item_lost()
            return
        self.scene_static()

    def _do_box_full(self) -> None:
        if self.now - (self._full_since or self.now) >= self.config.task.box_full_timeout_s:
            self.record.end_reason = "box full"
            self.give_up()
            return
        self.runner.hold(self.config.task.box_full_wait_s)
        if not self._holding():
            self._item_lost()
            return
        self.space()


def capacity(config: ScenarioConfig) -> int:
    """Items the box floor holds in a D-grid."""
    box, items = config.scene.box, config.scene.items
    res = config.perception.grid_resolution_m
    size = subgrid_size(items.diameter_m, res)
    return int(math.floor(box.inner_length_m / res + 1e-9) // size) * int(math.floor(box.inner_width_m / res + 1e-9)
                                                                       // size)


def items_in_box(world, config: ScenarioConfig, *, tilt_deg: float = 10.0) -> tuple[int, int]:
    """Ground truth: (items inside the box's inner rectangle, of which upright)."""
    origin, rotation = world.site_pose("box_frame")
    box, h = config.scene.box, config.scene.items.height_m
    inside = upright = 0
    for name in world.item_names():
        position, item_rotation = world.body_pose(name)
        local = rotation.T @ (position - origin)
        if 0 <= local[0] <= box.inner_length_m and 0 <= local[1] <= box.inner_width_m and local[2] < h:
            inside += 1
            tilt = math.degrees(math.acos(min(1.0, abs(float((rotation.T @ item_rotation)[2, 2])))))
            upright += int(tilt < tilt_deg and abs(local[2] - h / 2) < 0.01)
    return int(inside), int(upright)


def wall_time_split(task: BoxFillingTask) -> dict[str, float]:
    """Where the run's wall time went [s]: physics (mj_step), control (state -> torque), rendering
    (frames and their noise), perception, strategy, and the rest (motions, FSM, gripper, bookkeeping)."""
    world = task.world
    split = {"physics": world.physics_time_s, "control": task.runner.controller_time_s,
             "render": world.camera.render_time_s + world.camera.depth_render_time_s,
             "perception": task.perception_time_s, "strategy": task.strategy_time_s}
    split["other"] = max(task.wall_time_s - sum(split.values()), 0.0)
    return split


def report(task: BoxFillingTask) -> dict:
    """The run's metrics (BRIEF section 9), the seed and the full resolved config."""
    config, record, world = task.config, task.record, task.world
    inside, upright = items_in_box(world, config)
    cap = capacity(config)
    box = config.scene.box
    cycle_times = [it.end_s - it.start_s for it in record.iterations if it.ok]
    robot = world.robot
    return {
        "scenario": config.name,
        "seed": config.seed,
        "end_reason": record.end_reason,
        "mode": config.task.mode,
        "items_placed_robot": record.placed,
        "items_placed_human": task.human.items_added if task.human is not None else 0,
        "items_removed_human": task.human.items_removed if task.human is not None else 0,
        "items_in_box": inside,
        "items_upright": upright,
        "capacity": cap,
        "fill_ratio": inside / cap if cap else 0.0,
        "compactness": inside * math.pi * config.scene.items.diameter_m ** 2 / 4 / (box.inner_length_m *
                                                                                   box.inner_width_m),
        "placement_success": record.placed,
        "failures": dict(sorted(record.failures.items())),
        "cycle_time_s": {"mean": float(np.mean(cycle_times)) if cycle_times else None,
                         "max": float(np.max(cycle_times)) if cycle_times else None, "per_item": cycle_times},
        "sim_time_s": world.time_s,
        "wall_time_s": task.wall_time_s,
        "real_time_factor": world.time_s / task.wall_time_s if task.wall_time_s > 0 else None,
        "wall_time_split_s": wall_time_split(task),
        "peak_place_force_n": record.peak_place_force_n,
        "peak_human_contact_force_n": task.human.peak_contact_force_n if task.human is not None else None,
        "human_contact_ticks": task.human.contact_ticks if task.human is not None else 0,
        "human_contact_within_limit": (task.human is None or task.human.peak_contact_force_n
                                       < config.safety.human_contact_limit_n),
        "human_events": [] if task.human is None else [
            {"time_s": e.time_s, "action": e.action, "detail": e.detail} for e in task.human.events],
        "pauses": {"count": 0 if task.monitor is None else len(task.monitor.pauses),
                   "paused_motion_s": task.runner.paused_s,
                   "monitor_frames": 0 if task.monitor is None else task.monitor.frames},
        "reflexes": [{"time_s": r.time_s, "motion": r.motion, "level": r.level, "outcome": r.outcome,
                      "cleared_after_s": r.cleared_after_s} for r in record.reflexes],
        "reorganized_xy_m": [list(xy) for xy in record.reorganized_xy],
        "fsm_time_s": dict(sorted(record.state_time_s.items())),
        "torque_limited_ticks": robot.saturated_ticks,
        "camera_renders": world.camera.renders,
        "config": config.model_dump(mode="json"),
    }


__all__ = ["BoxFillingTask", "blocked_sides", "box_under_arm", "capacity", "hand_rotation", "items_in_box",
           "pick_finger_axis", "report",
           "seat_direction_in_box", "wall_time_split"]

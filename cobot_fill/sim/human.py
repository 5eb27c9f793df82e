"""The scripted human co-worker: a hand and a forearm (mocap capsules) that the camera sees and the robot
can touch, moved along smooth minimum-jerk paths at human speeds, working through the scenario's
``[[human.actions]]`` in order.

Each action starts once its trigger holds (the robot has placed ``after_robot_placed`` items, the sim time
is at least ``at_s``) and ``delay_s`` has passed. The human carries items and the box with a weld
constraint from the hand (his grip, not the robot's grasp) and knows the scene as a person does: from
ground truth, which stays in ``sim``. His capsules collide with the robot only, and every contact between
the two is measured (:attr:`HumanAgent.peak_contact_force_n`).

Reaches go through a transit height above the bench and come down vertically, so the hand enters the
camera's view well before it is over the box.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from cobot_fill.config.models import HumanActionConfig, ScenarioConfig
from cobot_fill.sim import scene as scene_mod
from cobot_fill.sim.exceptions import SimError
from cobot_fill.strategy.footprint import item_cells

#: Height of the hand's grip point above the bench while travelling between places [m]: low enough to
#: be in the camera's view at the box's far edge (the view narrows with height).
TRANSIT_Z_M = 0.20
#: Before reaching into the box, the hand stops this far outside its outer edge, on the human's side [m],
#: for EDGE_PAUSE_S [s] — a person pre-shapes the hand before placing; it is in the camera's view there.
EDGE_OFFSET_M = 0.12
EDGE_PAUSE_S = 0.6
#: Peak yaw rate of the hand [rad/s].
YAW_RATE_MAX = 1.5
#: Shortest move [s].
MIN_MOVE_S = 0.25
#: A person touched by the robot stops the hand after this reaction time [s] (simple visual/tactile
#: reaction times are 0.15-0.25 s) and holds it until the contact has been gone this long [s].
REACTION_S = 0.15
CONTACT_GONE_S = 0.5
#: Contact force the human notices [N].
NOTICE_FORCE_N = 5.0
#: The human reaches to a place only once the robot's hand is this far from it, in xy [m].
ROBOT_CLEARANCE_M = 0.25


def min_jerk(s: float) -> float:
    """The minimum-jerk time law on [0, 1] (peak speed 1.875 x the mean)."""
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


@dataclass(frozen=True)
class HumanEvent:
    """One thing the human did: sim time [s], the action, and what it was about."""

    time_s: float
    action: str
    detail: str


def _yaw_quat(yaw: float) -> NDArray[np.float64]:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


class HumanAgent:
    """Runs every physics tick (:meth:`step`, called by the World before ``mj_step``)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, config: ScenarioConfig,
                 rng: np.random.Generator) -> None:
        self.model = model
        self.data = data
        self.config = config
        self.human = config.human
        self.rng = rng
        self._hand = int(model.body(scene_mod.HUMAN_HAND).mocapid[0])
        self._forearm = int(model.body(scene_mod.HUMAN_FOREARM).mocapid[0])
        self._geoms = (model.geom("human_hand_geom").id, model.geom("human_forearm_geom").id)
        self._box_site = model.site(scene_mod.BOX_FRAME_SITE).id
        self._tcp_site = model.site("tcp").id
        counts = scene_mod.item_counts(config.scene, config.human)
        self.item_names = [f"{scene_mod.ITEM_PREFIX}{k}" for k in range(sum(counts))]
        self._item_body = {name: model.body(name).id for name in self.item_names}
        self._supply_names = self.item_names[counts[0] + counts[1]:]
        self._weld = {name: model.equality(f"{scene_mod.CARRY_WELD_PREFIX}{name}").id
                      for name in [*self.item_names, scene_mod.BOX_BODY]}
        self._force = np.zeros(6)
        self.reset()

    def reset(self) -> None:
        self.robot_placed = 0
        """Items the robot has placed so far (the task keeps it up to date; it triggers actions)."""
        self.events: list[HumanEvent] = []
        self.items_added = 0
        self.items_removed = 0
        self.peak_contact_force_n = 0.0
        """Largest robot-human contact force seen so far [N] (normal and friction)."""
        self.contact_ticks = 0
        """Ticks with a robot-human contact."""
        self.first_contact_s: float | None = None
        self.contact_force_n = 0.0
        """The robot-human contact force of the last step [N]."""
        self._touched_s: float | None = None
        self._untouched_s = 0.0
        self._queue = list(self.human.actions)
        self._script: Iterator[None] | None = None
        self._carrying: str | None = None
        self._supply = list(self._supply_names)
        self._set_aside = 0
        self._position = np.array(self.human.rest_xyz_m, dtype=float)
        self._yaw = self._facing_yaw(self._position)
        self._at_rest = True
        self.data.eq_active[list(self._weld.values())] = 0
        self._apply()

    # ----- what the human is doing (ground truth) -----

    @property
    def busy(self) -> bool:
        return self._script is not None

    @property
    def done(self) -> bool:
        """Every action is finished."""
        return self._script is None and not self._queue

    @property
    def hand_position(self) -> NDArray[np.float64]:
        return self._position.copy()

    def hand_over_box(self, margin_m: float = 0.0) -> bool:
        """Whether any part of the hand capsule is over the box's inner floor (grown by ``margin_m``)."""
        origin = self.data.site_xpos[self._box_site]
        rotation = self.data.site_xmat[self._box_site].reshape(3, 3)
        local = rotation.T @ (self._position - origin)
        box = self.config.scene.box
        reach = scene_mod.HAND_RADIUS_M + scene_mod.HAND_HALF_LENGTH_M + margin_m
        return bool(-reach <= local[0] <= box.inner_length_m + reach and -reach <= local[1] <= box.inner_width_m + reach
                    and local[2] < 0.6)

    # ----- the tick -----

    def step(self, time_s: float, dt: float) -> None:
        if self._script is None:
            if not self._queue:
                return
            action = self._queue[0]
            if self.robot_placed < action.after_robot_placed or time_s < action.at_s:
                return
            self._queue.pop(0)
            self._script = self._run(action, time_s)
        try:
            next(self._script)
        except StopIteration:
            self._script = None
        self._apply()

    def measure_contacts(self) -> None:
        """Robot-human contact forces of the last step (called by the World after ``mj_step``)."""
        if self._at_rest:
            return
        total = 0.0
        if self.data.ncon:
            geoms = self.data.contact.geom
            hand, forearm = self._geoms
            for i in np.flatnonzero(((geoms == hand) | (geoms == forearm)).any(axis=1)):
                mujoco.mj_contactForce(self.model, self.data, int(i), self._force)
                total += float(np.linalg.norm(self._force[:3]))
        self.contact_force_n = total
        now = float(self.data.time)
        if total >= NOTICE_FORCE_N:
            if self._touched_s is None:
                self._touched_s = now
            self._untouched_s = now
        elif self._touched_s is not None and now - self._untouched_s >= CONTACT_GONE_S:
            self._touched_s = None
        if total > 0.0:
            self.contact_ticks += 1
            if self.first_contact_s is None:
                self.first_contact_s = now
            self.peak_contact_force_n = max(self.peak_contact_force_n, total)

    def _stopped_by_contact(self) -> bool:
        """The human has noticed a contact with the robot and reacted to it (and it is not gone yet)."""
        return self._touched_s is not None and float(self.data.time) - self._touched_s >= REACTION_S

    def _apply(self) -> None:
        data = self.data
        data.mocap_pos[self._hand] = self._position
        data.mocap_quat[self._hand] = _yaw_quat(self._yaw)
        # The forearm runs from the wrist (behind the hand) towards the shoulder.
        wrist = self._position + [0.0, 0.0, scene_mod.HAND_GRIP_GAP_M + scene_mod.HAND_RADIUS_M]
        forward = np.array([-math.sin(self._yaw), math.cos(self._yaw), 0.0])  # the hand's y axis
        wrist = wrist - forward * scene_mod.HAND_HALF_LENGTH_M
        to_shoulder = np.asarray(self.human.shoulder_xyz_m) - wrist
        norm = float(np.linalg.norm(to_shoulder))
        axis = to_shoulder / norm if norm > 1e-6 else np.array([0.0, 0.0, 1.0])
        data.mocap_pos[self._forearm] = wrist + axis * scene_mod.FOREARM_HALF_LENGTH_M
        quat = np.zeros(4)
        mujoco.mju_quatZ2Vec(quat, axis)
        data.mocap_quat[self._forearm] = quat

    def _facing_yaw(self, position: NDArray[np.float64]) -> float:
        """Yaw of a hand at ``position`` reaching away from the shoulder (its y axis forwards)."""
        shoulder = np.asarray(self.human.shoulder_xyz_m)
        forward = position[:2] - shoulder[:2]
        return math.atan2(-forward[0], forward[1]) if np.linalg.norm(forward) > 1e-6 else 0.0

    # ----- motions -----

    def _move(self, target, *, yaw: float | None = None, speed: float | None = None,
              stop_on_contact: bool = False) -> Iterator[None]:
        """A minimum-jerk move of the grip point to ``target`` (and the hand to ``yaw``) at peak ``speed``.

        Touched by the robot, the human reacts (:data:`REACTION_S`): the hand stops where it is and waits
        until the contact is gone, then goes on — or, with ``stop_on_contact``, the move ends there."""
        p0, yaw0 = self._position.copy(), self._yaw
        target = np.asarray(target, dtype=float)
        yaw1 = self._facing_yaw(target) if yaw is None else yaw
        dyaw = (yaw1 - yaw0 + math.pi) % (2 * math.pi) - math.pi
        speed = self.human.speed_m_per_s if speed is None else speed
        duration = max(1.875 * float(np.linalg.norm(target - p0)) / speed, 1.875 * abs(dyaw) / YAW_RATE_MAX,
                       MIN_MOVE_S)
        dt = self.model.opt.timestep
        steps = max(int(math.ceil(duration / dt)), 1)
        self._at_rest = False
        k = 0
        while k < steps:
            if self._stopped_by_contact():
                if stop_on_contact:
                    return
                yield
                continue
            k += 1
            s = min_jerk(k / steps)
            self._position = p0 + s * (target - p0)
            self._yaw = yaw0 + s * dyaw
            yield

    def _wait(self, duration_s: float) -> Iterator[None]:
        for _ in range(int(round(duration_s / self.model.opt.timestep))):
            yield

    def _wait_for_robot_clear(self, xy) -> Iterator[None]:
        """While the robot's hand works over the box, hold still until it is at least
        :data:`ROBOT_CLEARANCE_M` (in xy) from where the human is about to reach, as a person waits for a
        co-worker's arm to move off."""
        while self._robot_working_near(xy):
            yield

    def _robot_working_near(self, xy) -> bool:
        """The robot's hand is over the box and within :data:`ROBOT_CLEARANCE_M` of ``xy`` (in R)."""
        tcp = self.data.site_xpos[self._tcp_site][:2]
        return (self._over_box_area(tcp, margin_m=0.0)
                and float(np.linalg.norm(tcp - np.asarray(xy)[:2])) < ROBOT_CLEARANCE_M)

    def _transit_to(self, xy, *, speed: float | None = None, yaw: float | None = None) -> Iterator[None]:
        """Up to the transit height, across, and stop above ``xy`` (once the robot's hand is clear of it)."""
        yield from self._wait_for_robot_clear(xy)
        if self._position[2] < TRANSIT_Z_M - 1e-6:
            yield from self._move([*self._position[:2], TRANSIT_Z_M], yaw=self._yaw, speed=speed)
        if self._over_box_area(xy) and not self._over_box_area(self._position[:2]):
            yield from self._move([*self._box_edge_point(), TRANSIT_Z_M], yaw=yaw, speed=speed)
            yield from self._wait(EDGE_PAUSE_S)
        yield from self._move([xy[0], xy[1], TRANSIT_Z_M], yaw=yaw, speed=speed)

    def _over_box_area(self, xy, margin_m: float = 0.1) -> bool:
        box = self.config.scene.box
        local = self._to_box([xy[0], xy[1], self._box_frame()[0][2]])
        return bool(-margin_m <= local[0] <= box.inner_length_m + margin_m
                    and -margin_m <= local[1] <= box.inner_width_m + margin_m)

    def _box_edge_point(self) -> NDArray[np.float64]:
        """Where the hand stops before reaching in: :data:`EDGE_OFFSET_M` outside the box's outer edge on
        the line from its centre towards the shoulder (xy in R)."""
        box = self.config.scene.box
        origin, rotation = self._box_frame()
        center = origin + rotation @ np.array([box.inner_length_m / 2, box.inner_width_m / 2, 0.0])
        direction = np.asarray(self.human.shoulder_xyz_m[:2]) - center[:2]
        direction /= max(float(np.linalg.norm(direction)), 1e-9)
        local = rotation[:2, :2].T @ direction
        half = np.array([box.inner_length_m / 2 + box.wall_thickness_m, box.inner_width_m / 2 + box.wall_thickness_m])
        with np.errstate(divide="ignore"):
            to_edge = float(np.min(np.where(np.abs(local) > 1e-9, half / np.abs(local), np.inf)))
        return center[:2] + direction * (to_edge + EDGE_OFFSET_M)

    def _go_rest(self) -> Iterator[None]:
        if self._position[2] < TRANSIT_Z_M - 1e-6:
            yield from self._move([*self._position[:2], TRANSIT_Z_M], yaw=self._yaw)
        yield from self._move([*self.human.rest_xyz_m[:2], TRANSIT_Z_M])
        yield from self._move(self.human.rest_xyz_m)
        self._at_rest = True

    def _grab(self, name: str) -> None:
        """Take hold of a body: weld it to the hand where it is now."""
        eq = self._weld[name]
        body = self.model.body(name).id
        hand_quat = _yaw_quat(self._yaw)
        neg = np.zeros(4)
        mujoco.mju_negQuat(neg, hand_quat)
        relative = np.zeros(3)
        mujoco.mju_rotVecQuat(relative, self.data.xpos[body] - self._position, neg)
        relative_quat = np.zeros(4)
        mujoco.mju_mulQuat(relative_quat, neg, self.data.xquat[body])
        self.model.eq_data[eq][:3] = 0.0
        self.model.eq_data[eq][3:6] = relative
        self.model.eq_data[eq][6:10] = relative_quat
        self.data.eq_active[eq] = 1
        self._carrying = name

    def _let_go(self) -> None:
        if self._carrying is not None:
            self.data.eq_active[self._weld[self._carrying]] = 0
            self._carrying = None

    # ----- the scene as the human sees it (ground truth) -----

    def _box_frame(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return (self.data.site_xpos[self._box_site].copy(), self.data.site_xmat[self._box_site].reshape(3, 3).copy())

    def _to_box(self, point: NDArray[np.float64]) -> NDArray[np.float64]:
        origin, rotation = self._box_frame()
        return rotation.T @ (np.asarray(point) - origin)

    def _from_box(self, xy, z: float = 0.0) -> NDArray[np.float64]:
        origin, rotation = self._box_frame()
        return origin + rotation @ np.array([xy[0], xy[1], z])

    def _items_in_box(self) -> dict[str, NDArray[np.float64]]:
        """Items standing in the box: their centres in B."""
        box = self.config.scene.box
        inside = {}
        for name in self.item_names:
            if name == self._carrying:
                continue
            local = self._to_box(self.data.xpos[self._item_body[name]])
            if -0.01 <= local[0] <= box.inner_length_m + 0.01 and -0.01 <= local[1] <= box.inner_width_m + 0.01 \
                    and local[2] < self.config.scene.items.height_m:
                inside[name] = local
        return inside

    def _cells(self) -> tuple[int, int]:
        """(rows, cols) of item-sized cells in the box (the robot's D-grid count)."""
        box = self.config.scene.box
        return item_cells(box.inner_length_m, box.inner_width_m, self.config.scene.items.diameter_m,
                          self.config.perception.grid_resolution_m)

    def _cell_center(self, cell: tuple[int, int]) -> NDArray[np.float64]:
        """The centre of item-sized cell (row, col) in B: the box's slack spread evenly between the cells
        (as a person spaces items by eye), not all left at the far walls."""
        rows, cols = self._cells()
        row, col = cell
        if not (0 <= row < rows and 0 <= col < cols):
            raise SimError(f"human: cell {cell} is not inside the box ({rows} x {cols} cells)")
        box = self.config.scene.box
        return np.array([(col + 0.5) * box.inner_length_m / cols, (row + 0.5) * box.inner_width_m / rows])

    def _clear_spot(self, spot: NDArray[np.float64], others: list[NDArray[np.float64]]) -> NDArray[np.float64] | None:
        """``spot`` nudged off the items around it (half a millimetre of clearance) and kept in the box;
        None if that fails."""
        d = self.config.scene.items.diameter_m
        need = d + 0.0002
        box = self.config.scene.box
        lo, hi = np.full(2, d / 2 + 0.0005), np.array([box.inner_length_m, box.inner_width_m]) - d / 2 - 0.0005
        spot = np.clip(np.asarray(spot, dtype=float), lo, hi)
        for _ in range(20):
            moved = False
            for other in others:
                delta = spot - other[:2]
                distance = float(np.linalg.norm(delta))
                if distance < need:
                    direction = delta / distance if distance > 1e-9 else np.array([1.0, 0.0])
                    spot = np.clip(spot + direction * (need - distance + 1e-4), lo, hi)
                    moved = True
            if not moved:
                return spot
        return None

    def _free_spot(self) -> NDArray[np.float64] | None:
        """The first free item-sized spot from the box's far corner, column by column (the far column
        first, from the far wall), packed against the far walls and the items there with half a
        millimetre between neighbours — the box's slack stays on the robot's side, where it slides."""
        rows, cols = self._cells()
        box = self.config.scene.box
        d = self.config.scene.items.diameter_m
        pitch = d + 0.0005
        others = list(self._items_in_box().values())
        for col in reversed(range(cols)):
            for row in reversed(range(rows)):
                center = np.array([box.inner_length_m - 0.0005 - d / 2 - (cols - 1 - col) * pitch,
                                   box.inner_width_m - 0.0005 - d / 2 - (rows - 1 - row) * pitch])
                if all(np.linalg.norm(center - o[:2]) > 0.75 * pitch for o in others):
                    spot = self._clear_spot(center, others)
                    if spot is not None:
                        return spot
        return None

    # ----- actions -----

    def _run(self, action: HumanActionConfig, start_s: float) -> Iterator[None]:
        yield from self._wait(action.delay_s)
        self.events.append(HumanEvent(float(self.data.time), action.action, "start"))
        speed = action.speed_m_per_s
        handler = getattr(self, f"_do_{action.action}")
        detail = yield from handler(action, speed)
        self._let_go()
        yield from self._go_rest()
        self.events.append(HumanEvent(float(self.data.time), action.action, detail or "done"))

    def _carry(self, name: str, speed: float | None) -> Iterator[None]:
        """Take the item ``name`` from where it stands (grip point on its top)."""
        h = self.config.scene.items.height_m
        position = self.data.xpos[self._item_body[name]].copy()
        yield from self._transit_to(position[:2], speed=speed)
        yield from self._move(position + [0.0, 0.0, h / 2], yaw=self._yaw, speed=speed)
        self._grab(name)
        yield from self._wait(0.2)
        yield from self._move([*self._position[:2], TRANSIT_Z_M], yaw=self._yaw, speed=speed)

    def _put_down(self, xy_b: NDArray[np.float64], speed: float | None) -> Iterator[None]:
        """Put the carried item down at ``xy_b`` in B (2 mm above the floor, then let go)."""
        h = self.config.scene.items.height_m
        target = self._from_box(xy_b, h + 0.002)
        yield from self._transit_to(target[:2], speed=speed)
        yield from self._move(target, yaw=self._yaw, speed=0.3 if speed is None else min(speed, 0.3))
        self._let_go()
        yield from self._wait(0.3)
        yield from self._move([*self._position[:2], TRANSIT_Z_M], yaw=self._yaw, speed=speed)

    def _do_add_item(self, action: HumanActionConfig, speed):
        if not self._supply:
            return "no item left in the supply"
        def choose():
            if action.cell is not None:
                return self._clear_spot(self._cell_center(action.cell), list(self._items_in_box().values()))
            return self._free_spot()

        if choose() is None:
            return "no free spot"
        name = self._supply.pop(0)
        yield from self._carry(name, speed)
        # Wait with the item until the robot's hand is clear of the spot, then look again: the robot
        # may have filled it meanwhile.
        spot = choose()
        while spot is not None and self._robot_working_near(self._from_box(spot)):
            yield
            spot = choose()
        if spot is None:
            yield from self._put_down_outside(speed)
            return "no free spot"
        noisy = self._clear_spot(spot + self.rng.normal(0.0, self.human.placement_noise_m, 2),
                                 list(self._items_in_box().values()))
        spot = spot if noisy is None else noisy
        yield from self._put_down(spot, speed)
        self.items_added += 1
        return f"{name} at ({spot[0]:.3f}, {spot[1]:.3f}) in B"

    def _nearest_item(self, xy_b) -> str | None:
        items = self._items_in_box()
        if not items:
            return None
        return min(items, key=lambda n: float(np.linalg.norm(items[n][:2] - np.asarray(xy_b))))

    def _do_remove_item(self, action: HumanActionConfig, speed):
        box = self.config.scene.box
        where = self._cell_center(action.cell) if action.cell is not None else (box.inner_length_m, box.inner_width_m)
        name = self._nearest_item(where)
        if name is None:
            return "no item in the box"
        yield from self._carry(name, speed)
        yield from self._put_down_outside(speed)
        self.items_removed += 1
        return f"{name} out of the box"

    def _put_down_outside(self, speed) -> Iterator[None]:
        """Put the carried item on the bench beside the supply, out of the camera's view."""
        x0, y0 = self.human.supply_xy_m
        self._set_aside += 1
        spot = np.array([x0 + 0.07 * (self._set_aside - 1), y0 + 0.09, self.config.scene.items.height_m + 0.002])
        yield from self._transit_to(spot[:2], speed=speed)
        yield from self._move(spot, yaw=self._yaw, speed=speed)
        self._let_go()
        yield from self._wait(0.2)

    def _do_move_item(self, action: HumanActionConfig, speed):
        name = self._nearest_item(action.from_xy_m)
        if name is None:
            return "no item in the box"
        was = self._to_box(self.data.xpos[self._item_body[name]])[:2]
        yield from self._carry(name, speed)
        spot = self._clear_spot(np.asarray(action.to_xy_m), list(self._items_in_box().values()))
        if spot is None:  # nowhere to put it: back where it was
            yield from self._put_down(was, speed)
            return "no free spot"
        yield from self._put_down(spot, speed)
        return f"{name} to ({spot[0]:.3f}, {spot[1]:.3f}) in B"

    def _do_move_box(self, action: HumanActionConfig, speed):
        box = self.config.scene.box
        origin, rotation = self._box_frame()
        box_body = self.model.body(scene_mod.BOX_BODY).id
        center = self.data.xpos[box_body].copy()
        yaw_now = math.atan2(rotation[1, 0], rotation[0, 0])
        yaw_new = yaw_now if action.to_yaw_rad is None else action.to_yaw_rad
        # Grip the middle of the wall on the human's side (+y of B) at its top.
        grip_b = np.array([box.inner_length_m / 2, box.inner_width_m + box.wall_thickness_m / 2, box.wall_height_m])
        grip = origin + rotation @ grip_b
        hand_yaw = yaw_now  # fingers along -y of B... the hand's y along B's y, reaching over the wall
        yield from self._transit_to(grip[:2], speed=speed, yaw=hand_yaw)
        yield from self._move(grip, yaw=hand_yaw, speed=speed)
        self._grab(scene_mod.BOX_BODY)
        yield from self._wait(0.3)
        lift = np.array([0.0, 0.0, 0.005])
        yield from self._move(self._position + lift, yaw=hand_yaw, speed=0.05)
        # Where the grip goes when the box stands at its new pose.
        dyaw = yaw_new - yaw_now
        c, s = math.cos(dyaw), math.sin(dyaw)
        offset = grip - center
        new_center = np.array([action.to_xy_m[0], action.to_xy_m[1], center[2]])
        new_grip = new_center + np.array([c * offset[0] - s * offset[1], s * offset[0] + c * offset[1], offset[2]])
        yield from self._move(new_grip + lift, yaw=hand_yaw + dyaw, speed=self.human.carry_box_speed_m_per_s)
        yield from self._move(new_grip + lift * 0.2, yaw=hand_yaw + dyaw, speed=0.05)
        self._let_go()
        yield from self._wait(0.5)
        return f"box to ({action.to_xy_m[0]:.3f}, {action.to_xy_m[1]:.3f}), yaw {yaw_new:.3f} rad"

    def _do_reach_into_box(self, action: HumanActionConfig, speed):
        box = self.config.scene.box
        xy = self._cell_center(action.cell) if action.cell is not None else np.array(
            [box.inner_length_m / 2, box.inner_width_m / 2])
        target = self._from_box(xy, self.config.scene.items.height_m + 0.04)
        yield from self._transit_to(target[:2], speed=speed)
        yield from self._move(target, yaw=self._yaw, speed=speed)
        yield from self._wait(action.stay_s)
        yield from self._move([*self._position[:2], TRANSIT_Z_M], yaw=self._yaw, speed=speed)
        return f"stayed {action.stay_s:.1f} s"

    def _do_reach_to_robot(self, action: HumanActionConfig, speed):
        """Come level with the link from the human's side, 0.35 m short of it, then push: the palm goes for
        where the link is now, every tick (the arm may be moving), at the push speed (0.25 m/s unless the
        action says), until ``push_m`` past first touch (or the human reacts to the contact), at most 5 s."""
        body = self.model.body(action.robot_body).id
        shoulder = np.asarray(self.human.shoulder_xyz_m)
        drop = np.array([0.0, 0.0, scene_mod.HAND_GRIP_GAP_M + scene_mod.HAND_RADIUS_M])
        reach = scene_mod.HAND_RADIUS_M + scene_mod.HAND_HALF_LENGTH_M

        def aim() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
            point = self.data.xpos[body].copy()
            approach = point - shoulder
            approach[2] = 0.0
            approach /= max(float(np.linalg.norm(approach)), 1e-9)
            return point - drop, approach

        point, approach = aim()
        yield from self._move(point - approach * 0.35, speed=speed, stop_on_contact=True)
        push_speed = 0.25 if action.speed_m_per_s is None else action.speed_m_per_s
        dt = self.model.opt.timestep
        pushed = 0.0
        for _ in range(int(5.0 / dt)):
            if self._stopped_by_contact() or pushed >= action.push_m:
                break
            point, approach = aim()
            goal = point - approach * (reach - action.push_m)
            delta = goal - self._position
            distance = float(np.linalg.norm(delta))
            if distance < 1e-6:
                break
            step = min(push_speed * dt, distance)
            self._position = self._position + delta / distance * step
            self._yaw = self._facing_yaw(self._position)
            if self.first_contact_s is not None:
                pushed += step
            yield
        yield from self._wait(0.5)
        self._touched_s = None
        yield from self._move(self._position - approach * 0.2, yaw=self._yaw, speed=speed)
        return f"pushed {action.robot_body}"


__all__ = ["HumanAgent", "HumanEvent", "min_jerk"]

"""The scripted human co-worker: works through the scenario's ``[[human.actions]]`` in order, moving his
hand (and with it the forearm, :mod:`.body`) along smooth paths at human speeds.

Each action starts once its trigger holds (the robot has placed ``after_robot_placed`` items, the sim time
is at least ``at_s``) and ``delay_s`` has passed. The human carries items and the box with a weld
constraint from the hand (his grip, not the robot's grasp) and knows the scene as a person does: from
ground truth, which stays in ``sim``.

Paths are the quintic (minimum-jerk) time law of the robot's own point-to-point motions. Reaches go
through a transit height above the bench and come down vertically, so the hand enters the camera's view
well before it is over the box. Touched by the robot, the human stops pushing after a reaction time and
waits for the contact to go; blocked longer than ``human.withdraw_after_s`` he withdraws the hand and
tries again, and after ``human.max_withdrawals`` he gives the action up. Every wait of his is bounded.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from cobot_fill.config.models import HumanActionConfig, ScenarioConfig
from cobot_fill.jit import njit
from cobot_fill.planning.point_to_point import QUINTIC_PEAK_VELOCITY, quintic_time_scaling
from cobot_fill.sim import items as items_mod
from cobot_fill.sim import scene as scene_mod
from cobot_fill.sim.exceptions import SimError
from cobot_fill.sim.human import queries
from cobot_fill.sim.human.body import FOREARM, HAND, HAND_GRIP_GAP_M, ContactMeter, HumanBody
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
#: A person touched by the robot (a force of NOTICE_FORCE_N [N] or more) stops pushing after this reaction
#: time [s] (simple visual/tactile reaction times are 0.15-0.25 s); the contact is gone once it has stayed
#: below NOTICE_FORCE_N for CONTACT_GONE_S [s].
REACTION_S = 0.15
CONTACT_GONE_S = 0.5
NOTICE_FORCE_N = 2.0
#: The human reaches to a place only once the robot's hand is this far from it, in xy [m].
ROBOT_CLEARANCE_M = 0.25
#: Blocks of a move that got the hand less than this far [m] count as one (he keeps bumping the robot).
BLOCK_PROGRESS_M = 0.02
#: Withdrawing: this far away from the robot and back towards the shoulder [m], then a pause [s].
WITHDRAW_M = 0.15
WITHDRAW_PAUSE_S = 1.0


@dataclass(frozen=True)
class HumanEvent:
    """One thing the human did: sim time [s], the action, and what it was about."""

    time_s: float
    action: str
    detail: str


class _GiveUp(Exception):
    """The action is given up (the robot kept blocking the hand)."""


def _yaw_quat(yaw: float) -> NDArray[np.float64]:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


#: mjMINVAL: below it MuJoCo's mju_normalize3 and mju_quatZ2Vec treat a vector as zero.
_MINVAL = 1e-15
# The capsules' sizes as plain floats, for the compiled pose.
_HAND_HALF_LENGTH_M, _WRIST_ABOVE_GRIP_M = HAND.half_length_m, HAND_GRIP_GAP_M + HAND.radius_m
_FOREARM_HALF_LENGTH_M = FOREARM.half_length_m


@njit
def _forearm_pose(hand, yaw, shoulder, position, quat):
    """The forearm capsule's centre (``position``) and orientation (``quat``, its z axis from the wrist to
    the shoulder) for the hand's grip point at ``hand`` with the hand at ``yaw``: the wrist is above the
    grip point and half a hand behind it. Compiled (every tick); the quaternion is MuJoCo's mju_quatZ2Vec
    (``tests/test_human.py`` holds it to MuJoCo's)."""
    wx, wy = hand[0] - (-math.sin(yaw)) * _HAND_HALF_LENGTH_M, hand[1] - math.cos(yaw) * _HAND_HALF_LENGTH_M
    wz = hand[2] + _WRIST_ABOVE_GRIP_M
    dx, dy, dz = shoulder[0] - wx, shoulder[1] - wy, shoulder[2] - wz
    norm = math.sqrt(dx * dx + dy * dy + dz * dz)
    if norm > 1e-6:
        dx, dy, dz = dx / norm, dy / norm, dz / norm
    else:
        dx, dy, dz = 0.0, 0.0, 1.0
    position[0] = wx + dx * _FOREARM_HALF_LENGTH_M
    position[1] = wy + dy * _FOREARM_HALF_LENGTH_M
    position[2] = wz + dz * _FOREARM_HALF_LENGTH_M
    _quat_z_to(dx, dy, dz, quat)


@njit
def _quat_z_to(vx, vy, vz, quat):
    """mju_quatZ2Vec: the quaternion turning the z axis onto (vx, vy, vz) (none for a zero vector)."""
    quat[0], quat[1], quat[2], quat[3] = 1.0, 0.0, 0.0, 0.0
    norm = math.sqrt(vx * vx + vy * vy + vz * vz)
    if norm < _MINVAL:
        return
    inverse = 1.0 / norm  # as mju_normalize3 does
    vx, vy, vz = vx * inverse, vy * inverse, vz * inverse
    ax, ay = -vy, vx  # z x v
    a = math.sqrt(ax * ax + ay * ay)
    if a < _MINVAL:
        if vz < 0.0:  # opposite: half a turn about x
            quat[0], quat[1] = 0.0, 1.0
        return
    inverse = 1.0 / a
    ax, ay = ax * inverse, ay * inverse
    angle = math.atan2(a, vz)
    s = math.sin(0.5 * angle)
    quat[0], quat[1], quat[2], quat[3] = math.cos(0.5 * angle), ax * s, ay * s, 0.0


class HumanAgent:
    """Runs every physics tick (:meth:`step` before ``mj_step``, :meth:`measure_contacts` after)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, config: ScenarioConfig,
                 rng: np.random.Generator) -> None:
        self.model = model
        self.data = data
        self.config = config
        self.human = config.human
        self.rng = rng
        self.body = HumanBody(model, data, config.human)
        arm = [model.jnt_dofadr[model.joint(f"joint{k}").id] for k in range(1, 8)]
        self.meter = ContactMeter(model, data, force_threshold_n=config.safety.reflex_force_n,
                                  torque_thresholds_nm=config.safety.reflex_torque_nm, arm_dofs=arm,
                                  filter_per_s=config.safety.reflex_observer_gain_per_s,
                                  pinv_damping=config.controller.pinv_damping)
        self._box_site = model.site(scene_mod.BOX_FRAME_SITE).id
        self._capsules = [model.geom(f"human_{region.name}_geom").id for region in (HAND, FOREARM)]
        self._tcp_site = model.site("tcp").id
        counts = items_mod.item_counts(config.scene, config.human)
        self.item_names = [f"{items_mod.ITEM_PREFIX}{k}" for k in range(sum(counts))]
        self._kind = config.scene.items.item_kinds[0]
        """The kind of the human's items (and those in the box at the start): the first."""
        self._item_body = {name: model.body(name).id for name in self.item_names}
        self._supply_names = self.item_names[counts[0] + counts[1]:]
        self._weld = {name: model.equality(f"{scene_mod.CARRY_WELD_PREFIX}{name}").id
                      for name in [*self.item_names, scene_mod.BOX_BODY]}
        self.reset()

    def reset(self) -> None:
        self.robot_placed = 0
        """Items the robot has placed so far (the task keeps it up to date; it triggers actions)."""
        self.robot_activity = "hold"
        """What the robot's arm is doing (the task keeps it up to date: ``CellRunner.activity``)."""
        self.events: list[HumanEvent] = []
        self.items_added = 0
        self.items_removed = 0
        self.withdrawals = 0
        self.meter.reset()
        self._touched_s: float | None = None
        self._untouched_s = 0.0
        self._queue = list(self.human.actions)
        self._script: Iterator[None] | None = None
        self._action = ""
        self._current: HumanActionConfig | None = None
        self._action_withdrawals = 0
        self._may_give_up = True
        self._carrying: str | None = None
        self._supply = list(self._supply_names)
        self._set_aside = 0
        self._position = np.array(self.human.rest_xyz_m, dtype=float)
        self._yaw = self._facing_yaw(self._position)
        self._quat_yaw, self._quat = self._yaw, _yaw_quat(self._yaw)  # the hand's reference quaternion, kept
        self._shoulder = np.array(self.human.shoulder_xyz_m, dtype=float)
        self._at_rest = True
        self.data.eq_active[list(self._weld.values())] = 0
        self.body.carry(None)
        self.body.hand.place(self._position, _yaw_quat(self._yaw))
        self.body.forearm.place(*self._forearm_pose(self._position))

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
        """Where the hand's grip point is (the hand body, not where he means it to be)."""
        return self.body.hand.position

    @property
    def peak_contact_force_n(self) -> float:
        """Largest robot-human contact force of a tick so far [N] (normal and friction, both regions)."""
        return self.meter.peak_n

    @property
    def contact_ticks(self) -> int:
        return self.meter.contact_ticks

    @property
    def contact_force_n(self) -> float:
        """The robot-human contact force of the last step [N]."""
        return self.meter.total_n

    @property
    def first_contact_s(self) -> float | None:
        return self.meter.episodes[0].start_s if self.meter.episodes else None

    def hand_over_box(self, margin_m: float = 0.0) -> bool:
        """Whether any part of the hand capsule is over the box's inner floor (grown by ``margin_m``)."""
        local = self._to_box(self.hand_position)
        box = self.config.scene.box
        reach = HAND.radius_m + HAND.half_length_m + margin_m
        return bool(-reach <= local[0] <= box.inner_length_m + reach and -reach <= local[1] <= box.inner_width_m + reach
                    and local[2] < 0.6)

    def capsule_points(self) -> NDArray[np.float64]:
        """Points along the axes of the hand's and the forearm's capsules (ground truth, in R): their ends
        and middles (each capsule is within its radius of them)."""
        points = []
        for region, geom in zip((HAND, FOREARM), self._capsules, strict=True):
            centre = self.data.geom_xpos[geom]
            axis = self.data.geom_xmat[geom].reshape(3, 3)[:, 2] * region.half_length_m
            points += [centre - axis, centre, centre + axis]
        return np.array(points)

    # ----- the tick -----

    def step(self, time_s: float, dt: float) -> None:
        if self._script is None and self._queue:
            action = self._queue[0]
            if self.robot_placed >= action.after_robot_placed and time_s >= action.at_s:
                self._queue.pop(0)
                self._script = self._run(action)
        if self._script is not None:
            try:
                next(self._script)
            except StopIteration:
                self._script = None
        self._apply()
        self.body.apply(dt)

    def measure_contacts(self) -> None:
        """Robot-human contact forces of the last step (called by the World after ``mj_step``)."""
        known = len(self.meter.episodes)
        self.meter.measure()
        for episode in self.meter.episodes[known:]:
            episode.robot_activity = self.robot_activity
            episode.action = self._action
        total = self.meter.total_n
        now = float(self.data.time)
        if total >= NOTICE_FORCE_N:
            if self._touched_s is None:
                self._touched_s = now
            self._untouched_s = now
        elif self._touched_s is not None and now - self._untouched_s >= CONTACT_GONE_S:
            self._touched_s = None

    def _stopped_by_contact(self) -> bool:
        """The human has noticed a contact with the robot and reacted to it (and it is not gone yet)."""
        return self._touched_s is not None and float(self.data.time) - self._touched_s >= REACTION_S

    def _apply(self) -> None:
        hand, forearm = self.body.hand, self.body.forearm
        hand.reference = self._position
        if self._yaw != self._quat_yaw:
            self._quat_yaw, self._quat = self._yaw, _yaw_quat(self._yaw)
        hand.reference_quat = self._quat
        forearm.reference, forearm.reference_quat = self._forearm_pose(hand.position)

    def _forearm_pose(self, hand: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The forearm's pose for the hand's grip point at ``hand``: from the wrist (behind the hand) towards
        the shoulder (:func:`_forearm_pose`)."""
        position, quat = np.empty(3), np.empty(4)
        _forearm_pose(hand, self._yaw, self._shoulder, position, quat)
        return position, quat

    def _facing_yaw(self, position: NDArray[np.float64]) -> float:
        """Yaw of a hand at ``position`` reaching away from the shoulder (its y axis forwards)."""
        shoulder = np.asarray(self.human.shoulder_xyz_m)
        forward = position[:2] - shoulder[:2]
        return math.atan2(-forward[0], forward[1]) if np.linalg.norm(forward) > 1e-6 else 0.0

    def _note(self, detail: str) -> None:
        self.events.append(HumanEvent(float(self.data.time), self._action, detail))

    # ----- motions -----

    def _move(self, target, *, yaw: float | None = None, speed: float | None = None,
              stop_on_contact: bool = False) -> Iterator[None]:
        """A minimum-jerk move of the grip point to ``target`` (and the hand to ``yaw``) at peak ``speed``.

        Touched by the robot, the human reacts (:data:`REACTION_S`): he stops pushing and waits until the
        contact is gone (:meth:`_blocked`), then goes on from where the hand is — or, with
        ``stop_on_contact``, the move ends there."""
        target = np.asarray(target, dtype=float)
        yaw1 = self._facing_yaw(target) if yaw is None else yaw
        speed = self.human.speed_m_per_s if speed is None else speed
        dt = self.model.opt.timestep
        self._at_rest = False
        streak: tuple[float, NDArray[np.float64]] | None = None  # (since, where) of blocks that got nowhere
        while True:
            p0, yaw0 = self._position.copy(), self._yaw
            dyaw = (yaw1 - yaw0 + math.pi) % (2 * math.pi) - math.pi
            duration = max(QUINTIC_PEAK_VELOCITY * float(np.linalg.norm(target - p0)) / speed,
                           QUINTIC_PEAK_VELOCITY * abs(dyaw) / YAW_RATE_MAX, MIN_MOVE_S)
            steps = max(int(math.ceil(duration / dt)), 1)
            for k in range(1, steps + 1):
                if self._stopped_by_contact():
                    break
                s = quintic_time_scaling(k / steps)[0]
                self._position = p0 + s * (target - p0)
                self._yaw = yaw0 + s * dyaw
                yield
            else:
                return
            if stop_on_contact:
                self._freeze()
                return
            here = self.body.hand.position
            if streak is None or float(np.linalg.norm(here - streak[1])) > BLOCK_PROGRESS_M:
                streak = (float(self.data.time), here)
            withdrew = yield from self._blocked(streak[0])
            if withdrew:
                streak = None

    def _freeze(self) -> None:
        """Stop pushing: mean the hand to be where it is."""
        self._position = self.body.hand.position

    def _blocked(self, since_s: float | None = None) -> Iterator[None]:
        """Touched: hold the hand where it is until the contact has gone; blocked for ``withdraw_after_s``
        since ``since_s`` (default now: the first of blocks that got the hand nowhere), withdraw
        (:meth:`_withdraw`) — as he does when a contact has gone on that long, the robot pressing on a
        hand that holds still; after ``max_withdrawals`` in this action, give it up (raises
        :class:`_GiveUp`). Returns whether he withdrew."""
        self._freeze()
        since = float(self.data.time) if since_s is None else since_s
        while self._touched_s is not None or float(self.data.time) - since >= self.human.withdraw_after_s:
            if self._touched_s is not None:
                since = min(since, self._touched_s)
            if float(self.data.time) - since >= self.human.withdraw_after_s:
                if self._may_give_up and self._action_withdrawals >= self.human.max_withdrawals:
                    raise _GiveUp(f"gave up: blocked by the robot {self._action_withdrawals + 1} times")
                yield from self._withdraw()
                return True
            yield
        return False

    def _withdraw(self) -> Iterator[None]:
        """Take the hand :data:`WITHDRAW_M` away from the robot — the way the robot presses his skin in,
        and back towards the shoulder — and pause."""
        self._action_withdrawals += 1
        self.withdrawals += 1
        self._note(f"withdrew: blocked by the robot for {self.human.withdraw_after_s:.1f} s")
        back = np.asarray(self.human.shoulder_xyz_m) - self._position
        back[2] = 0.0
        back /= max(float(np.linalg.norm(back)), 1e-9)
        pressed = self.body.pressed_direction()
        away = back if pressed is None else 2.0 * pressed + back
        away = away / max(float(np.linalg.norm(away)), 1e-9) * WITHDRAW_M
        start = self._position.copy()
        goal = start + away
        dt = self.model.opt.timestep
        steps = int(math.ceil(max(QUINTIC_PEAK_VELOCITY * WITHDRAW_M / 0.5, MIN_MOVE_S) / dt))
        for k in range(1, steps + 1):
            self._position = start + quintic_time_scaling(k / steps)[0] * (goal - start)
            yield
        self._touched_s = None
        for _ in range(int(round(WITHDRAW_PAUSE_S / dt))):
            yield

    def _wait(self, duration_s: float) -> Iterator[None]:
        """Hold still for ``duration_s``; touched meanwhile, react as in a move (:meth:`_blocked`)."""
        for _ in range(int(round(duration_s / self.model.opt.timestep))):
            if self._stopped_by_contact():
                yield from self._blocked()
            yield

    def _wait_for_robot_clear(self, xy) -> Iterator[None]:
        """While the robot's hand works over the box, hold still until it is at least
        :data:`ROBOT_CLEARANCE_M` (in xy) from where the human is about to reach, as a person waits for a
        co-worker's arm to move off — at most ``human.wait_for_robot_s``, then go anyway."""
        waited = 0.0
        dt = self.model.opt.timestep
        while self._current is not None and self._current.wait_for_robot and self._robot_working_near(xy):
            if waited >= self.human.wait_for_robot_s:
                self._note(f"went ahead after waiting {waited:.0f} s for the robot")
                return
            waited += dt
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
        half = np.array([box.inner_length_m / 2 + box.wall_thickness_m, box.inner_width_m / 2 + box.wall_thickness_m])
        return queries.edge_point(center[:2], rotation[:2, :2], half, np.asarray(self.human.shoulder_xyz_m),
                                  EDGE_OFFSET_M)

    def _go_rest(self) -> Iterator[None]:
        if self._position[2] < TRANSIT_Z_M - 1e-6:
            yield from self._move([*self._position[:2], TRANSIT_Z_M], yaw=self._yaw)
        yield from self._move([*self.human.rest_xyz_m[:2], TRANSIT_Z_M])
        yield from self._move(self.human.rest_xyz_m)
        self._at_rest = True

    def _grab(self, name: str) -> None:
        """Take hold of a body: weld it to the hand where both are now."""
        eq = self._weld[name]
        body = self.model.body(name).id
        hand = self.body.hand
        hand_quat = hand.quat
        neg = np.zeros(4)
        mujoco.mju_negQuat(neg, hand_quat)
        relative = np.zeros(3)
        mujoco.mju_rotVecQuat(relative, self.data.xpos[body] - hand.position, neg)
        relative_quat = np.zeros(4)
        mujoco.mju_mulQuat(relative_quat, neg, self.data.xquat[body])
        self.model.eq_data[eq][:3] = 0.0
        self.model.eq_data[eq][3:6] = relative
        self.model.eq_data[eq][6:10] = relative_quat
        self.data.eq_active[eq] = 1
        self._carrying = name
        self.body.carry(body)

    def _let_go(self) -> None:
        if self._carrying is not None:
            self.data.eq_active[self._weld[self._carrying]] = 0
            self._carrying = None
            self.body.carry(None)

    # ----- the scene as the human sees it (ground truth) -----

    def _box_frame(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return (self.data.site_xpos[self._box_site].copy(), self.data.site_xmat[self._box_site].reshape(3, 3).copy())

    def _to_box(self, point) -> NDArray[np.float64]:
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
                    and local[2] < self.config.scene.items.max_height_m:
                inside[name] = local
        return inside

    @property
    def _inner(self) -> tuple[float, float]:
        return self.config.scene.box.inner_length_m, self.config.scene.box.inner_width_m

    def _cells(self) -> tuple[int, int]:
        return item_cells(*self._inner, self._kind.diameter_m, self.config.perception.grid_resolution_m)

    def _cell_center(self, cell: tuple[int, int]) -> NDArray[np.float64]:
        try:
            return queries.cell_center(cell, self._inner, self._cells())
        except ValueError as error:
            raise SimError(f"human: {error}") from None

    def _clear_spot(self, spot) -> NDArray[np.float64] | None:
        return queries.clear_spot(spot, list(self._items_in_box().values()),
                                  diameter_m=self._kind.diameter_m, inner_size_m=self._inner)

    def _free_spot(self) -> NDArray[np.float64] | None:
        return queries.free_spot(list(self._items_in_box().values()), diameter_m=self._kind.diameter_m,
                                 inner_size_m=self._inner, shape=self._cells())

    # ----- actions -----

    def _run(self, action: HumanActionConfig) -> Iterator[None]:
        self._action = action.action
        self._current = action
        self._action_withdrawals = 0
        self._may_give_up = True
        yield from self._wait(action.delay_s)
        if action.during != "any":
            since = float(self.data.time)
            while self.robot_activity != action.during:
                if float(self.data.time) - since >= action.during_timeout_s:
                    self._note(f"the robot was never {action.during!r} within {action.during_timeout_s:.0f} s: "
                               "started anyway")
                    break
                yield
        self._note("start")
        handler = getattr(self, f"_do_{action.action}")
        try:
            detail = yield from handler(action, action.speed_m_per_s)
        except _GiveUp as gave_up:
            detail = str(gave_up)
            if self._carrying is not None and self._carrying != scene_mod.BOX_BODY:
                self._may_give_up = False  # he puts it down, however long that takes
                yield from self._put_down_outside(action.speed_m_per_s)
        self._let_go()
        self._may_give_up = False  # going back to rest is never given up
        yield from self._go_rest()
        self._note(detail or "done")

    def _carry(self, name: str, speed: float | None) -> Iterator[None]:
        """Take the item ``name`` from where it stands (grip point on its top)."""
        h = self._kind.height
        position = self.data.xpos[self._item_body[name]].copy()
        yield from self._transit_to(position[:2], speed=speed)
        yield from self._move(position + [0.0, 0.0, h / 2], yaw=self._yaw, speed=speed)
        self._grab(name)
        yield from self._wait(0.2)
        yield from self._move([*self._position[:2], TRANSIT_Z_M], yaw=self._yaw, speed=speed)

    def _put_down(self, xy_b: NDArray[np.float64], speed: float | None) -> Iterator[None]:
        """Put the carried item down at ``xy_b`` in B (2 mm above the floor, then let go)."""
        h = self._kind.height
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
                return self._clear_spot(self._cell_center(action.cell))
            return self._free_spot()

        if choose() is None:
            return "no free spot"
        name = self._supply.pop(0)
        yield from self._carry(name, speed)
        # Wait with the item until the robot's hand is clear of the spot, then look again: the robot
        # may have filled it meanwhile.
        spot = choose()
        waited = 0.0
        while spot is not None and action.wait_for_robot and self._robot_working_near(self._from_box(spot)) \
                and waited < self.human.wait_for_robot_s:
            waited += self.model.opt.timestep
            yield
            spot = choose()
        if spot is None:
            yield from self._put_down_outside(speed)
            return "no free spot"
        noisy = self._clear_spot(spot + self.rng.normal(0.0, self.human.placement_noise_m, 2))
        spot = spot if noisy is None else noisy
        yield from self._put_down(spot, speed)
        self.items_added += 1
        return f"{name} at ({spot[0]:.3f}, {spot[1]:.3f}) in B"

    def _do_remove_item(self, action: HumanActionConfig, speed):
        box = self.config.scene.box
        items = self._items_in_box()
        if action.near_robot:
            # The one the robot slides towards: nearest its hand, but not the one in its hand.
            where = self._to_box(self.data.site_xpos[self._tcp_site])[:2]
            items = {n: c for n, c in items.items() if float(np.linalg.norm(c[:2] - where)) > 0.03}
        elif action.cell is not None:
            where = self._cell_center(action.cell)
        else:
            where = (box.inner_length_m, box.inner_width_m)
        name = queries.nearest_item(items, where)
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
        spot = np.array([x0 + 0.07 * (self._set_aside - 1), y0 + 0.09, self._kind.height + 0.002])
        yield from self._transit_to(spot[:2], speed=speed)
        yield from self._move(spot, yaw=self._yaw, speed=speed)
        self._let_go()
        yield from self._wait(0.2)

    def _do_move_item(self, action: HumanActionConfig, speed):
        name = queries.nearest_item(self._items_in_box(), action.from_xy_m)
        if name is None:
            return "no item in the box"
        was = self._to_box(self.data.xpos[self._item_body[name]])[:2]
        yield from self._carry(name, speed)
        spot = self._clear_spot(np.asarray(action.to_xy_m))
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
        # Grip the middle of the wall on the human's side (+y of B) at its top, the hand's y along B's y.
        grip_b = np.array([box.inner_length_m / 2, box.inner_width_m + box.wall_thickness_m / 2, box.wall_height_m])
        grip = origin + rotation @ grip_b
        hand_yaw = yaw_now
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
        target = self._from_box(xy, self._kind.height + 0.04)
        yield from self._transit_to(target[:2], speed=speed)
        yield from self._move(target, yaw=self._yaw, speed=speed)
        yield from self._wait(action.stay_s)
        yield from self._move([*self._position[:2], TRANSIT_Z_M], yaw=self._yaw, speed=speed)
        return f"stayed {action.stay_s:.1f} s"

    def _do_reach_to_robot(self, action: HumanActionConfig, speed):
        """Come level with the link from the human's side, 0.35 m short of it, then push: the hand is meant
        for where the link is now, every tick (the arm may be moving), at the push speed (0.25 m/s unless
        the action says), until ``push_m`` past first touch (or the human reacts to the contact), at most
        5 s. The push is the hand's servo pulling towards that point: bounded by ``human.push_force_n``."""
        body = self.model.body(action.robot_body).id
        shoulder = np.asarray(self.human.shoulder_xyz_m)
        drop = np.array([0.0, 0.0, HAND_GRIP_GAP_M + HAND.radius_m])
        reach = HAND.radius_m + HAND.half_length_m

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
        touched = False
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
            touched = touched or self.meter.total_n > 0.0
            if touched:
                pushed += step
            yield
        self._freeze()
        for _ in range(int(0.5 / dt)):
            yield
        self._touched_s = None
        self._may_give_up = False  # pulling the hand back is never given up
        yield from self._move(self._position - approach * 0.2, yaw=self._yaw, speed=speed)
        return f"pushed {action.robot_body}"


__all__ = ["HumanAgent", "HumanEvent"]

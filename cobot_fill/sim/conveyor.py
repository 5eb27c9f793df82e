"""The conveyor: brings items one at a time to the pick station and stops them there.

Items wait in a feeder (a staging area behind the robot, out of the camera's view). When the pick
station is free — the item brought last has been taken more than ``clearance`` away — the next item is
put on the belt's upstream end and carried along the belt at ``speed_m_per_s`` (the belt drives it
kinematically: its velocity is the belt's) until it reaches the pick station, where it stops and waits.
Each item lies on the belt as :func:`~cobot_fill.sim.items.belt_rest` says: across the belt by up to
``lateral_jitter_m``, turned by up to ``yaw_jitter_deg``, a carton's length along the belt.

:meth:`Conveyor.pass_on` (the cell's signal to the belt: ``additions.pass_unfit_items``) lets the item at
the station go on: the belt carries it on past the station, off the belt's downstream end, where the line's
outfeed takes it out of the cell (not modelled: the item is parked in the feeder's slot it came from, which
it left for good, out of the camera's view), and the next item is brought.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from cobot_fill.config.models import SceneConfig
from cobot_fill.sim.items import ITEM_PREFIX, belt_rest, body_kinds, feeder_slot
from cobot_fill.sim.scene import PICK_SITE

#: The feeder's staging area lies behind the robot, at x below this [m] (see items.item_rest_positions).
FEEDER_MAX_X = -0.3


def _multiply(a, b) -> list[float]:
    """The quaternion product a b (w, x, y, z)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return [aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw]


class Conveyor:
    """The feeding logic, run every physics tick by the World (:meth:`step`)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, scene: SceneConfig,
                 *, seed: int = 0, clearance_m: float = 0.08) -> None:
        """``seed``: the scenario's, which draws the stream's kinds and the items' poses on the belt."""
        self.model = model
        self.data = data
        self.config = scene.conveyor
        self.items = scene.items
        self.clearance = clearance_m
        catalogue = scene.items.item_kinds
        kinds = body_kinds(scene, None, seed)[:scene.items.count]
        self._half_heights = [catalogue[k].height / 2 for k in kinds]
        # Each item's rest point across the belt from the station (the station may move with the conveyor
        # body), and its yaw.
        rests = [belt_rest(scene, seed, index, catalogue[k]) for index, k in enumerate(kinds)]
        self._across = [offset for offset, _ in rests]
        self._quats = [[math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)] for _, yaw in rests]
        names = [f"{ITEM_PREFIX}{k}" for k in range(scene.items.count)]
        self._joints = [model.body(n).jntadr[0] for n in names]
        self._qpos = [int(model.jnt_qposadr[j]) for j in self._joints]
        self._dof = [int(model.jnt_dofadr[j]) for j in self._joints]
        self._lengths = [catalogue[k].length_m for k in kinds]
        # Lying on its side: a carton on a long side (half its width up), a cylinder on its round side.
        self._side_half_heights = [(kind.width_m if kind.shape == "carton" else kind.length_m) / 2
                                   for kind in (catalogue[k] for k in kinds)]
        self.faults = None
        """The belt's injected faults (:class:`~cobot_fill.sim.faults.BeltFaults`; None: none), set by the World."""
        # Where each item waited in the feeder (item k in slot k - 1; the first, at the station from the
        # start, is given the slot after the last).
        count = scene.items.count
        self._slots = [(*feeder_slot(scene, (k - 1) % count), self._half_heights[k] + 1e-4) for k in range(count)]
        self.site_id = model.site(PICK_SITE).id
        self._cos_yaw, self._sin_yaw = math.cos(self.config.yaw_rad), math.sin(self.config.yaw_rad)
        # MjData's arrays keep their memory for the data's life: views made once serve every tick.
        self._data_qpos, self._data_qvel, self._data_site_xpos = data.qpos, data.qvel, data.site_xpos
        self.reset()

    def reset(self) -> None:
        self.enabled = True
        """Feeding on; set False for scenes arranged by hand (experiments, evaluations)."""
        self.next_index = 1 if self.items.count > 0 else 0
        self.current: int | None = 0 if self.items.count > 0 else None
        """The item brought last (at or on its way to the pick station)."""
        self.moving = False
        self.delivered = 1 if self.items.count > 0 else 0
        self.passing = False
        """The item brought last is being carried on past the station (:meth:`pass_on`)."""
        self.passed: list[int] = []
        """The items carried on past the station, in order (indices into the stream)."""
        self._queued: int | None = None  # a fault's item already on the belt, touching the one at the station
        # When the belt stopped the item at the station (sim time [s]); the first stands there from the start.
        self._at_rest_s: float | None = 0.0 if self.items.count > 0 else None

    @property
    def remaining(self) -> int:
        """Items still in the feeder."""
        return self.items.count - self.next_index

    def item_waiting(self) -> bool:
        """The pick station's presence sensor (a light barrier): an item stands there, at rest."""
        if self.current is None or self.moving or self.passing:
            return False
        q = self._qpos[self.current]
        station = self.data.site_xpos[self.site_id]
        rest = (station[0] - self._sin_yaw * self._across[self.current],
                station[1] + self._cos_yaw * self._across[self.current])
        return math.dist(self.data.qpos[q:q + 2], rest) < 0.02

    def item_at_rest_since(self) -> float | None:
        """When the belt stopped the item waiting at the station [s] (the belt's controller stops it on the light
        barrier and knows when); None when none waits or it was never carried there."""
        return self._at_rest_s if self.item_waiting() else None

    def pass_on(self) -> None:
        """Carry the item waiting at the station on, off the belt (the module docstring)."""
        if self.current is None or self.moving:
            raise RuntimeError("no item stands at the pick station to be passed on")
        self.passing = True

    def _carry_on(self, index: int, dx: float, dy: float) -> None:
        """One tick of carrying item ``index`` (``dx``, ``dy``: from it to the station) past the station: at
        the belt's speed along it until it stands ``clearance`` and its own length past, then out of the
        cell (to the feeder slot it came from)."""
        qpos, qvel = self._data_qpos, self._data_qvel
        c, s = self._cos_yaw, self._sin_yaw
        dof = self._dof[index]
        if -(dx * c + dy * s) < self.clearance + self._lengths[index]:
            qvel[dof] = self.config.speed_m_per_s * c
            qvel[dof + 1] = self.config.speed_m_per_s * s
            qvel[dof + 2:dof + 6] = 0.0
            return
        q = self._qpos[index]
        qpos[q:q + 7] = [*self._slots[index], 1.0, 0.0, 0.0, 0.0]
        qvel[dof:dof + 6] = 0.0
        self.passed.append(index)
        self.passing = False
        self.current = None

    def _direction(self) -> np.ndarray:
        return np.array([self._cos_yaw, self._sin_yaw, 0.0])

    def station(self) -> np.ndarray:
        return self.data.site_xpos[self.site_id].copy()

    def _in_feeder(self, index: int) -> bool:
        q = self._qpos[index]
        return float(self.data.qpos[q]) < FEEDER_MAX_X

    def step(self, dt: float) -> None:
        """One physics tick of the feeding logic (scalar reads and writes: it runs every tick)."""
        if not self.enabled:
            return
        qpos, qvel = self._data_qpos, self._data_qvel
        station = self._data_site_xpos[self.site_id]
        if self.current is not None:
            q = self._qpos[self.current]
            dx, dy = float(station[0]) - float(qpos[q]), float(station[1]) - float(qpos[q + 1])
            if self.moving:
                c, s = self._cos_yaw, self._sin_yaw
                remaining = dx * c + dy * s  # along the belt (its direction is level)
                dof = self._dof[self.current]
                if remaining <= 0.0005:
                    self.moving = False
                    self._at_rest_s = float(self.data.time)
                    qvel[dof:dof + 6] = 0.0
                    if self.faults is not None and self.faults.touching(self.current):
                        self._bring_touching(self.current)
                else:
                    speed = min(self.config.speed_m_per_s, remaining / dt)
                    qvel[dof] = speed * c
                    qvel[dof + 1] = speed * s
                    qvel[dof + 2:dof + 6] = 0.0
                return
            if self.passing:
                self._carry_on(self.current, dx, dy)
                return
            if math.hypot(dx, dy) < self.clearance:
                return  # still waiting at the station
            self.current = None
        if self._queued is not None:  # already on the belt (it arrived touching the last): carried to the station
            self.current, self._queued, self.moving, self._at_rest_s = self._queued, None, True, None
            return
        if self.faults is not None and self.faults.gap(float(self.data.time)):
            return
        index = self._take_from_feeder()
        if index is None:
            return
        # Put it on the belt's upstream end.
        start = station - (self.config.length_m - 0.1) * self._direction()
        start[0] -= self._sin_yaw * self._across[index]
        start[1] += self._cos_yaw * self._across[index]
        self._put_on_belt(index, start)
        self.current = index
        self.moving, self._at_rest_s = True, None

    def _take_from_feeder(self) -> int | None:
        """The next item still in the feeder, taken out of it (an item moved elsewhere by hand is skipped);
        None when the feeder is empty."""
        while self.next_index < self.items.count and not self._in_feeder(self.next_index):
            self.next_index += 1
        if self.next_index >= self.items.count:
            return None
        self.next_index += 1
        self.delivered += 1
        return self.next_index - 1

    def _put_on_belt(self, index: int, at: np.ndarray) -> None:
        """Item ``index`` at rest on the belt at ``at`` (x, y; its height set here), as it lies on it: upright,
        or on its side (a fault)."""
        station = self._data_site_xpos[self.site_id]
        quat = self._quats[index]
        half = self._half_heights[index]
        if self.faults is not None and self.faults.on_side(index, float(self.data.time)):
            half = self._side_half_heights[index]  # turned a quarter about its length, along the belt
            quat = _multiply(quat, [math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0])
        q, dof = self._qpos[index], self._dof[index]
        self._data_qpos[q:q + 7] = [at[0], at[1], float(station[2]) + half + 1e-4, *quat]
        self._data_qvel[dof:dof + 6] = 0.0

    def _bring_touching(self, index: int) -> None:
        """A fault: the next item of the feeder put on the belt right behind item ``index`` at the station,
        touching it; it is brought to the station once that is free."""
        following = self._take_from_feeder()
        if following is None:
            return
        q = self._qpos[index]
        behind = np.array(self._data_qpos[q:q + 3]) - (self._lengths[index] + self._lengths[following]) / 2 \
            * self._direction() - 0.001 * self._direction()
        self._put_on_belt(following, behind)
        self._queued = following
        self.faults.note(float(self.data.time), "arrived touching", following)

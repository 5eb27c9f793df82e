"""Faults on purpose (``[faults]``, ``docs/faults.md``): the simulator's side of what breaks in a real cell.

Every draw comes from the scenario's seed and the occasion's own index (a frame's slot, a carry's number),
through ``SeedSequence`` spawn keys that no other draw of the run uses: switching one fault on changes no
other draw, and a run with faults is as reproducible as one without. Each fault that happens is written to
:attr:`Faults.log` (ground truth: the report's item ledger and the fault experiments read it; the robot never).

- **Camera** (:class:`CameraFaults`, applied by :class:`~cobot_fill.sim.camera.SimCamera` to every frame it
  delivers, at any resolution): a dropped frame is never delivered (the last delivered one is handed out
  again, its stamp unchanged); a frozen stream repeats the last frame before the freeze with new stamps; depth
  holes are square NaN patches; an occluded marker is a grey patch over the ArUco marker in the RGB.
- **Belt** (:class:`BeltFaults`, asked by the :class:`~cobot_fill.sim.conveyor.Conveyor` as it brings
  items): an item on its side, the next item touching the one at the station, a gap with no item.
- **Gripper** (:class:`GripperFaults`, stepped by the World before the hand's servo): at a random moment of
  a carry the grip gives way for :data:`SLIP_GIVE_WAY_S` (the fingers stop squeezing); the item slides out and
  falls where it is, and the fingers, still grasping, close on nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cobot_fill.config.faults import BeltFaultsConfig, CameraFaultsConfig, FaultsConfig, GripperFaultsConfig
from cobot_fill.perception.camera import RGBDFrame

#: The first element of every fault draw's spawn key (the cameras' noise uses 1, 2 and 100 + stream).
FAULT_KEY = 50
#: How long a run's fault episodes are drawn for ahead [s of sim time].
HORIZON_S = 4 * 3600.0
#: How long a slip's grip gives way [s]: the fingers stop squeezing and the item (in them by the grasp
#: depth, 1.5-4 cm) slides out under its weight (4 cm in 0.09 s of free fall); then they close on nothing.
SLIP_GIVE_WAY_S = 0.25
#: A knock's push lasts this long [s], and waits for the arm to be this far from the box's centre [m] (and
#: the box's half diagonal, about 0.2 m).
KNOCK_S = 0.15
KNOCK_AWAY_M = 0.15
#: A carry's slip happens this long after the grasp closed, drawn uniformly [s]: on the way to the box (the
#: lift at the pick takes about 1 s; a slip drawn after the item's release does not happen).
SLIP_AFTER_S = (1.0, 3.0)


@dataclass(frozen=True)
class FaultEvent:
    """A fault that happened: when [s], its kind, and the item it befell (an index of ``World.item_names()``;
    None: no item)."""

    time_s: float
    kind: str
    item: int | None = None
    detail: str = ""


def _rng(seed: int, *key: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(FAULT_KEY, *key)))


def episodes(seed: int, key: int, per_min: float, duration_s: float) -> list[tuple[float, float]]:
    """(start, end) [s] of episodes that start at random (a Poisson process of ``per_min`` a minute) and last
    ``duration_s`` each, up to :data:`HORIZON_S`."""
    if per_min <= 0 or duration_s <= 0:
        return []
    rng, out, t = _rng(seed, key), [], 0.0
    while True:
        t += float(rng.exponential(60.0 / per_min))
        if t >= HORIZON_S:
            return out
        out.append((t, t + duration_s))
        t += duration_s


def _during(spans: list[tuple[float, float]], t: float) -> tuple[float, float] | None:
    """The episode of ``spans`` that ``t`` lies in, or None."""
    return next((span for span in spans if span[0] <= t < span[1]), None)


class CameraFaults:
    """The faults of one camera's frames (:class:`~cobot_fill.config.faults.CameraFaultsConfig`)."""

    def __init__(self, config: CameraFaultsConfig, seed: int, period_s: float, log: list[FaultEvent],
                 full_width_px: int, marker_box_px=None) -> None:
        """``full_width_px``: the camera's own width (``hole_size_px`` is in its pixels; a lower-resolution
        frame's holes are as large in the scene); ``marker_box_px(frame)``: (u0, v0, u1, v1) of the ArUco
        marker in a frame's image (the simulator's pose of the marker, projected), for the occlusion."""
        self.config, self.seed, self.period_s, self.log = config, seed, period_s, log
        self.full_width_px = full_width_px
        self.frozen = episodes(seed, 1, config.frozen_per_min, config.frozen_s)
        self.occluded = episodes(seed, 2, config.marker_occluded_per_min, config.marker_occluded_s)
        self._marker_box_px = marker_box_px
        self._last: dict[tuple[int, int], RGBDFrame] = {}  # the last frame delivered at each size
        self._frozen_on: dict[tuple[int, int], tuple[float, RGBDFrame]] = {}  # the episode's start and frame
        self._logged: set[tuple[str, int]] = set()
        self.dropped = self.holed = 0
        """Frames dropped, frames with holes, delivered so far."""

    def _note(self, kind: str, slot: int, time_s: float, detail: str = "") -> None:
        if (kind, slot) not in self._logged:
            self._logged.add((kind, slot))
            self.log.append(FaultEvent(time_s, kind, None, detail))

    def deliver(self, slot: int, frame: RGBDFrame) -> RGBDFrame:
        """The frame the consumer gets for the camera's frame ``frame`` of ``slot``."""
        size = frame.depth.shape
        config = self.config
        frozen = _during(self.frozen, frame.time_s)
        if frozen is not None:
            start, held = self._frozen_on.get(size, (None, None))
            if start != frozen[0]:
                held = self._last.get(size, frame)
                self._frozen_on[size] = (frozen[0], held)
                self._note("camera frozen", int(round(frozen[0] / self.period_s)), frozen[0],
                           f"for {config.frozen_s:.1f} s")
            return RGBDFrame(held.rgb, held.depth, frame.time_s, held.camera)
        draws = _rng(self.seed, 3, max(slot, 0), *size).random(2)
        if draws[0] < config.dropped_frame_rate and size in self._last:
            if ("dropped", slot) not in self._logged:
                self.dropped += 1
            self._note("frame dropped", slot, frame.time_s)
            return self._last[size]
        if draws[1] < config.hole_rate:
            frame = self._holes(slot, frame)
        if _during(self.occluded, frame.time_s) is not None and frame.rgb.any():
            frame = self._occlude(frame)
        self._last[size] = frame
        return frame

    def _holes(self, slot: int, frame: RGBDFrame) -> RGBDFrame:
        config = self.config
        height, width = frame.depth.shape
        side = max(1, round(config.hole_size_px * width / self.full_width_px))
        rng = _rng(self.seed, 4, max(slot, 0), height, width)
        depth = frame.depth.copy()
        for _ in range(config.holes_per_frame):
            u, v = int(rng.integers(0, max(width - side, 1))), int(rng.integers(0, max(height - side, 1)))
            depth[v:v + side, u:u + side] = np.nan
        if ("holes", slot) not in self._logged:
            self.holed += 1
        self._note("depth holes", slot, frame.time_s, f"{config.holes_per_frame} of {side} px")
        return RGBDFrame(frame.rgb, depth, frame.time_s, frame.camera)

    def _occlude(self, frame: RGBDFrame) -> RGBDFrame:
        if self._marker_box_px is None:
            return frame
        u0, v0, u1, v1 = self._marker_box_px(frame)
        rgb = frame.rgb.copy()
        rgb[max(v0, 0):max(v1, 0), max(u0, 0):max(u1, 0)] = 128
        span = _during(self.occluded, frame.time_s)
        self._note("marker occluded", int(round(span[0] / self.period_s)), span[0],
                   f"for {self.config.marker_occluded_s:.1f} s")
        return RGBDFrame(rgb, frame.depth, frame.time_s, frame.camera)


class GripperFaults:
    """A slip at a random moment of a carry, fingers that do not close on a grasp
    (:class:`~cobot_fill.config.faults.GripperFaultsConfig`)."""

    def __init__(self, config: GripperFaultsConfig, seed: int, log: list[FaultEvent], gripper, held_item) -> None:
        """``held_item()``: the index of the item both fingers hold (None: none), ground truth."""
        self.config, self.seed, self.log = config, seed, log
        self.gripper, self.held_item = gripper, held_item
        self.carries = 0
        """Grasps that closed on something so far."""
        self._was_grasped = False
        self._slip_at: float | None = None
        self._commands = gripper.commands
        self.grasps = 0
        """Grasp commands so far."""

    def step(self, time_s: float) -> None:
        gripper = self.gripper
        if gripper.commands != self._commands:
            self._commands = gripper.commands
            if gripper._mode.value == "grasp":
                if float(_rng(self.seed, 9, self.grasps).random()) < self.config.close_fail_probability:
                    gripper.stay()
                    self.log.append(FaultEvent(time_s, "fingers did not close", None))
                self.grasps += 1
        grasped = gripper.grasped
        if grasped and not self._was_grasped:
            draws = _rng(self.seed, 5, self.carries).random(2)
            self.carries += 1
            low, high = SLIP_AFTER_S
            self._slip_at = time_s + low + (high - low) * float(draws[1]) \
                if draws[0] < self.config.slip_probability else None
        elif not grasped:
            self._slip_at = None
        self._was_grasped = grasped
        if self._slip_at is not None and time_s >= self._slip_at:
            self._slip_at = None
            item = self.held_item()
            if item is not None:  # something in the fingers to slip
                gripper.give_way(SLIP_GIVE_WAY_S)
                self.log.append(FaultEvent(time_s, "slipped (fault)", item))


class BeltFaults:
    """The conveyor's faults (:class:`~cobot_fill.config.faults.BeltFaultsConfig`), asked by the conveyor."""

    def __init__(self, config: BeltFaultsConfig, seed: int, log: list[FaultEvent]) -> None:
        self.config, self.seed, self.log = config, seed, log
        self.gaps = episodes(seed, 6, config.gap_per_min, config.gap_s)
        self._noted_gaps: set[float] = set()

    def gap(self, time_s: float) -> bool:
        """Whether the belt brings nothing now (a gap episode)."""
        span = _during(self.gaps, time_s)
        if span is None:
            return False
        if span[0] not in self._noted_gaps:
            self._noted_gaps.add(span[0])
            self.log.append(FaultEvent(span[0], "belt gap", None, f"nothing for {self.config.gap_s:.0f} s"))
        return True

    def on_side(self, index: int, time_s: float) -> bool:
        """Whether item ``index`` arrives lying on its side (logged when it does)."""
        side = float(_rng(self.seed, 7, index).random()) < self.config.on_side_probability
        if side:
            self.log.append(FaultEvent(time_s, "arrived on its side", index))
        return side

    def note(self, time_s: float, kind: str, item: int | None) -> None:
        self.log.append(FaultEvent(time_s, kind, item))

    def touching(self, index: int) -> bool:
        """Whether the item after item ``index`` arrives touching it."""
        return float(_rng(self.seed, 8, index).random()) < self.config.touching_probability


class BoxFaults:
    """An item in the box knocked (:class:`~cobot_fill.config.faults.BoxFaultsConfig`): at each episode's start,
    once the arm is away from the box (its TCP more than :data:`KNOCK_AWAY_M` from the box's centre), a torque
    about a level axis on an item in the box, drawn at random, for :data:`KNOCK_S`."""

    def __init__(self, config, seed: int, log: list[FaultEvent], world) -> None:
        self.config, self.seed, self.log, self.world = config, seed, log, world
        self.knocks = [start for start, _ in episodes(seed, 10, config.knock_per_min, KNOCK_S)]
        self._next = 0
        self._push: tuple[int, float, np.ndarray] | None = None  # (body, until, wrench)

    def step(self, time_s: float) -> None:
        world = self.world
        if self._push is not None:
            body, until, wrench = self._push
            world.data.xfrc_applied[body] = wrench if time_s < until else 0.0
            if time_s >= until:
                self._push = None
            return
        if self._next >= len(self.knocks) or time_s < self.knocks[self._next]:
            return
        box_at = world.site_pose("box_frame")[0]
        if np.hypot(*(world.tcp_pose()[0][:2] - box_at[:2])) < KNOCK_AWAY_M + 0.2:
            return  # the arm is at the box: the knock waits
        positions, _ = world.item_poses()
        inside = [k for k in self.world_items_in_box(positions)]
        self._next += 1
        if not inside:
            return
        rng = _rng(self.seed, 11, self._next)
        k = inside[int(rng.integers(len(inside)))]
        angle = float(rng.uniform(0.0, 2.0 * np.pi))
        torque = self.config.knock_torque_nm * np.array([np.cos(angle), np.sin(angle), 0.0])
        body = world.model.body(world.item_names()[k]).id
        self._push = (body, time_s + KNOCK_S, np.concatenate([np.zeros(3), torque]))
        self.log.append(FaultEvent(time_s, "knocked (fault)", k, f"{self.config.knock_torque_nm:.2f} N m"))

    def world_items_in_box(self, positions: np.ndarray) -> list[int]:
        """The items whose centre is over the box's inner floor, below its rim and a layer (ground truth)."""
        origin, rotation = self.world.site_pose("box_frame")
        local = (positions - origin) @ rotation
        box = self.world.config.scene.box
        return [k for k, (x, y, z) in enumerate(local) if 0.0 < x < box.inner_length_m and 0.0 < y < box.inner_width_m
                and -0.01 < z < self.world.config.stack_height_m + 0.02]


class Faults:
    """The run's faults: :attr:`log` of those that happened, the camera's and the gripper's injectors."""

    def __init__(self, config: FaultsConfig, seed: int) -> None:
        self.config, self.seed = config, seed
        self.log: list[FaultEvent] = []
        self.gripper: GripperFaults | None = None
        self.box: BoxFaults | None = None

    def camera(self, period_s: float, full_width_px: int, marker_box_px) -> CameraFaults | None:
        return CameraFaults(self.config.camera, self.seed, period_s, self.log, full_width_px, marker_box_px) \
            if self.config.camera.enabled else None

    def belt(self) -> BeltFaults | None:
        return BeltFaults(self.config.belt, self.seed, self.log) if self.config.belt.enabled else None

    def attach(self, world, held_item) -> None:
        """The gripper's and the box's injectors of ``world`` (``held_item()``: the held item's index)."""
        if self.config.gripper.enabled:
            self.gripper = GripperFaults(self.config.gripper, self.seed, self.log, world.gripper, held_item)
        if self.config.box.enabled:
            self.box = BoxFaults(self.config.box, self.seed, self.log, world)

    @property
    def stepping(self) -> bool:
        """Whether an injector runs every tick (:meth:`step`)."""
        return self.gripper is not None or self.box is not None

    def step(self, time_s: float) -> None:
        if self.gripper is not None:
            self.gripper.step(time_s)
        if self.box is not None:
            self.box.step(time_s)


def marker_box_px(model, data, geom_id: int, frame: RGBDFrame, pad_px: int = 4) -> tuple[int, int, int, int]:
    """(u0, v0, u1, v1): the image rectangle of a flat geom (the marker) in ``frame``'s camera, padded."""
    half = model.geom_size[geom_id]
    rotation, center = data.geom_xmat[geom_id].reshape(3, 3), data.geom_xpos[geom_id]
    corners = np.array([center + rotation @ [sx * half[0], sy * half[1], 0.0] for sx in (-1, 1) for sy in (-1, 1)])
    pixels = frame.camera.project(corners)
    u0, v0 = np.floor(np.nanmin(pixels, axis=0)).astype(int) - pad_px
    u1, v1 = np.ceil(np.nanmax(pixels, axis=0)).astype(int) + pad_px
    return int(u0), int(v0), int(u1), int(v1)


__all__ = ["FAULT_KEY", "BeltFaults", "BoxFaults", "CameraFaults", "FaultEvent", "Faults", "GripperFaults", "episodes",
           "marker_box_px"]

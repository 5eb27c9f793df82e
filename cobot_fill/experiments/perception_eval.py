"""Perception accuracy against simulator ground truth, over seeded random scenes.

Shared by ``tools/eval_perception.py`` (the report) and ``tests/test_perception.py`` (the thresholds).
Ground truth is read here only to score; the detectors see frames and configuration, nothing else.
In these scenes the robot is parked with its arm turned away (joint 1 at 2.5 rad) so that it does not
hide the bench; occlusion by the arm is the task's business.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin
from scipy import ndimage

from cobot_fill.config import ScenarioConfig, parse_scenario
from cobot_fill.perception import Perception
from cobot_fill.sim import World
from cobot_fill.sim.scene import yaw_quat
from cobot_fill.strategy.grid_geometry import STANDS_ABOVE_M

PARKED_Q = (2.5, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)


def perception_config(*, noise: bool = True, items: int = 0, **scene) -> ScenarioConfig:
    data = {"robot": {"initial_q_rad": list(PARKED_Q)},
            "scene": {"items": {"count": items}, "camera": {"noise": {"enabled": noise}}, **scene}}
    return parse_scenario(data)


def fresh_frame(world: World):
    """A frame of the scene as it is now (the camera's history is dropped first)."""
    world.camera.reset()
    return world.camera.capture()


def frames_over_time(world: World, count: int):
    """``count`` consecutive frames at the camera's rate; the physics runs in between."""
    frames = []
    ticks = int(round(world.camera.period_s / world.timestep_s))
    for _ in range(count):
        world.step(ticks)
        frames.append(world.camera.capture())
    return frames


def rotation_angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return math.degrees(float(np.linalg.norm(pin.log3(a.T @ b))))


# ----- conveyor (ArUco) -----

@dataclass(frozen=True)
class PoseErrors:
    position_m: list[float]
    angle_deg: list[float]
    missed: int

    @property
    def max_position_m(self) -> float:
        return max(self.position_m) if self.position_m else math.inf

    @property
    def max_angle_deg(self) -> float:
        return max(self.angle_deg) if self.angle_deg else math.inf


def move_conveyor(world: World, x: float, y: float, yaw: float) -> None:
    world.move_static_body("conveyor", (x, y, 0.0), yaw_quat(yaw))


def eval_aruco(trials: int, seed: int, *, noise: bool = True) -> PoseErrors:
    config = perception_config(noise=noise)
    world, perception = World(config), Perception(config)
    world.conveyor.enabled = False
    rng = np.random.default_rng(seed)
    positions, angles, missed = [], [], 0
    for _ in range(trials):
        move_conveyor(world, rng.uniform(0.15, 0.6), rng.uniform(-0.5, -0.3), rng.uniform(-0.5, 0.5))
        detection = perception.locate_conveyor(fresh_frame(world))
        if detection is None:
            missed += 1
            continue
        truth_p, truth_r = world.site_pose("pick_station")
        positions.append(float(np.linalg.norm(detection.pick_in_robot[:3, 3] - truth_p)))
        angles.append(rotation_angle_deg(detection.pick_in_robot[:3, :3], truth_r))
    return PoseErrors(positions, angles, missed)


def aruco_not_found_cases() -> dict[str, bool]:
    """Whether the marker is (wrongly) found when an item covers it, and when it is out of view."""
    config = perception_config(items=1)
    world, perception = World(config), Perception(config)
    world.conveyor.enabled = False
    marker = world.data.geom_xpos[world.model.geom("aruco_marker").id]
    world.set_free_body_pose("item_0", [marker[0], marker[1], marker[2] + config.scene.items.height_m / 2 + 1e-3])
    covered = perception.locate_conveyor(fresh_frame(world)) is not None
    move_conveyor(world, 0.35, -0.78, 0.0)  # the bench edge, outside the camera's view
    world.set_free_body_pose("item_0", [-0.5, 0.5, 0.05])
    out_of_view = perception.locate_conveyor(fresh_frame(world)) is not None
    return {"covered_found": covered, "out_of_view_found": out_of_view}


# ----- the item at the pick station -----

#: The kinds the belt item's measurement is scored on: the shipped mixes' cylinders and cartons, and a
#: nearly square carton (its yaw the hardest to tell).
BELT_KINDS = ({"shape": "cylinder", "diameter_m": 0.05, "height_m": 0.06},
              {"shape": "cylinder", "diameter_m": 0.07, "height_m": 0.06},
              {"shape": "carton", "size_m": [0.10, 0.06, 0.05]},
              {"shape": "carton", "size_m": [0.12, 0.07, 0.06]},
              {"shape": "carton", "size_m": [0.07, 0.065, 0.05]})


@dataclass(frozen=True)
class BeltItemErrors:
    """Per kind: trials, misses, wrong shapes or kinds, and the largest errors of the measurement."""

    label: str
    trials: int
    missed: int
    wrong_kind: int
    max_size_m: float
    max_height_m: float
    max_center_m: float
    max_yaw_deg: float


def eval_belt_items(trials: int, seed: int, *, noise: bool = True) -> list[BeltItemErrors]:
    """Each kind of :data:`BELT_KINDS` in turn at the pick station of a conveyor at a random pose (as
    :func:`eval_aruco`), across the belt by up to 1 cm and at a random yaw; ``trials`` per kind."""
    config = parse_scenario({"robot": {"initial_q_rad": list(PARKED_Q)}, "scene": {
        "items": {"count": len(BELT_KINDS), "order": "cycle", "kinds": list(BELT_KINDS)},
        "box": {"wall_height_m": 0.03}, "camera": {"noise": {"enabled": noise}}}})
    world, perception = World(config), Perception(config)
    world.conveyor.enabled = False
    kinds = config.scene.items.item_kinds
    rng = np.random.default_rng(seed)
    rows: dict[int, list[tuple[float, float, float, float]]] = {k: [] for k in range(len(kinds))}
    missed, wrong = [0] * len(kinds), [0] * len(kinds)
    for trial in range(trials * len(kinds)):
        k = trial % len(kinds)
        kind = kinds[k]
        for j in range(len(kinds)):  # all parked on the bench behind the robot
            world.set_free_body_pose(f"item_{j}", [-0.5, 0.3 + 0.1 * j, kinds[j].height / 2])
        move_conveyor(world, rng.uniform(0.2, 0.55), rng.uniform(-0.45, -0.3), rng.uniform(-0.5, 0.5))
        station, station_r = world.site_pose("pick_station")
        across, yaw = rng.uniform(-0.01, 0.01), rng.uniform(-math.pi / 2, math.pi / 2)
        position = station + station_r[:, 1] * across + [0.0, 0.0, kind.height / 2 + 1e-4]
        world.set_free_body_pose(f"item_{k}", position, yaw_quat(yaw))
        frame = fresh_frame(world)
        marker = perception.locate_conveyor(frame)
        item = None if marker is None else perception.measure_belt_item(frame, marker)
        if item is None:
            missed[k] += 1
            continue
        if perception.match_kind(item) != k:
            wrong[k] += 1
        center, rotation = world.body_pose(f"item_{k}")
        top = center + rotation[:, 2] * kind.height / 2
        size = max(abs(item.length_m - kind.length_m), abs(item.width_m - kind.width_m))
        yaw_error = 0.0
        if kind.shape == "carton":
            true_yaw = math.atan2(rotation[1, 0], rotation[0, 0])
            yaw_error = math.degrees(abs(math.remainder(item.yaw_rad - true_yaw, math.pi)))
        rows[k].append((size, abs(float(item.top_center_in_robot[2] - top[2])),
                        float(np.linalg.norm(item.top_center_in_robot[:2] - top[:2])), yaw_error))
    result = []
    for k, kind in enumerate(kinds):
        errors = np.array(rows[k]).reshape(-1, 4)
        worst = errors.max(axis=0) if len(errors) else np.full(4, math.inf)
        result.append(BeltItemErrors(kind.label, trials, missed[k], wrong[k], *map(float, worst)))
    return result


# ----- box -----

def canonical_truth(world: World, config: ScenarioConfig, detected_yaw: float) -> tuple[np.ndarray, float]:
    """Ground-truth B origin and yaw, taking of the box's symmetric frames the one nearest the detection."""
    box = config.scene.box
    center, rotation = world.body_pose("box")
    yaw = math.atan2(rotation[1, 0], rotation[0, 0])
    period = math.pi / 2 if abs(box.inner_length_m - box.inner_width_m) < 1e-9 else math.pi
    yaw += period * round((detected_yaw - yaw) / period)
    c, s = math.cos(yaw), math.sin(yaw)
    origin = center[:2] + np.array([[c, -s], [s, c]]) @ [-box.inner_length_m / 2, -box.inner_width_m / 2]
    return origin, yaw


def canonical_box(world: World, config: ScenarioConfig, detected_yaw: float) -> np.ndarray:
    """The ground-truth T_B^R in the symmetric frame the detector chose."""
    origin, yaw = canonical_truth(world, config, detected_yaw)
    transform = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    transform[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    transform[:3, 3] = (origin[0], origin[1], world.site_pose("box_frame")[0][2])
    return transform


def eval_box(trials: int, seed: int, *, noise: bool = True) -> PoseErrors:
    config = perception_config(noise=noise)
    world, perception = World(config), Perception(config)
    rng = np.random.default_rng(seed)
    positions, angles, missed = [], [], 0
    for _ in range(trials):
        yaw = rng.uniform(-math.pi, math.pi)
        world.set_free_body_pose("box", [rng.uniform(0.3, 0.7), rng.uniform(-0.1, 0.2), 0.0], yaw_quat(yaw))
        detection = perception.box_detector.detect(fresh_frame(world))
        if detection is None:
            missed += 1
            continue
        origin, truth_yaw = canonical_truth(world, config, detection.yaw_rad)
        positions.append(float(np.linalg.norm(detection.box_in_robot[:2, 3] - origin)))
        angles.append(abs(math.degrees(detection.yaw_rad - truth_yaw)))
    return PoseErrors(positions, angles, missed)


def box_half_out_of_view_found() -> bool:
    config = perception_config()
    world, perception = World(config), Perception(config)
    world.set_free_body_pose("box", [0.55, 0.47, 0.0])  # the camera sees up to y ~ 0.47 at the bench
    return perception.box_detector.detect(fresh_frame(world)) is not None


# ----- items in the box: arrangements -----

def arrangement(config: ScenarioConfig, rng: np.random.Generator, count: int) -> list[tuple[float, float]]:
    """Item centres in B: alternately a packed subset of the D-lattice (items touching each other and
    the walls) and non-overlapping random places."""
    box, d = config.scene.box, config.scene.items.diameter_m
    cols, rows = int(box.inner_length_m // d), int(box.inner_width_m // d)
    if rng.random() < 0.5:
        slots = [(d / 2 + i * d, d / 2 + j * d) for j in range(rows) for i in range(cols)]
        chosen = rng.choice(len(slots), size=min(count, len(slots)), replace=False)
        return [slots[k] for k in chosen]
    placed: list[tuple[float, float]] = []
    for _ in range(2000):
        if len(placed) == count:
            break
        p = (rng.uniform(d / 2, box.inner_length_m - d / 2), rng.uniform(d / 2, box.inner_width_m - d / 2))
        if all(math.dist(p, q) >= d + 1e-3 for q in placed):
            placed.append(p)
    return placed


def place_items(world: World, config: ScenarioConfig, centres_b, rng: np.random.Generator) -> None:
    origin, rotation = world.site_pose("box_frame")
    h = config.scene.items.height_m
    for k, name in enumerate(world.item_names()):
        if k < len(centres_b):
            x, y = centres_b[k]
            position = origin + rotation @ [x, y, h / 2 + 5e-4]
        else:
            position = [-0.6, -0.5 + 0.08 * k, h / 2 + 5e-4]  # parked on the bench, out of the box
        world.set_free_body_pose(name, position, yaw_quat(rng.uniform(-math.pi, math.pi)))


def truth_in_box(world: World, box_in_robot: np.ndarray) -> list[np.ndarray]:
    """Item centres in a box frame (the detected one: of the box's symmetric frames, the detector
    chose one, and the grid lives in it)."""
    origin, rotation = box_in_robot[:3, 3], box_in_robot[:3, :3]
    return [rotation.T @ (world.body_pose(name)[0] - origin) for name in world.item_names()]


def truth_grid(world: World, config: ScenarioConfig, box_in_robot: np.ndarray, shape: tuple[int, int],
               resolution: float, *, inset_m: float = 0.0) -> np.ndarray:
    """Cells at least half covered by an item inside the box (by an outline ``inset_m`` inside the item's),
    the grid's own definition of occupied; the cover is sampled on a 10 x 10 lattice per cell."""
    samples = 10
    offsets = (np.arange(samples) + 0.5) / samples
    rows, cols = np.mgrid[0:shape[0] * samples, 0:shape[1] * samples]
    x = (cols // samples + offsets[cols % samples]) * resolution
    y = (rows // samples + offsets[rows % samples]) * resolution
    radius = config.scene.items.diameter_m / 2 - inset_m
    box = config.scene.box
    covered = np.zeros(x.shape, dtype=bool)
    for p in truth_in_box(world, box_in_robot):
        if 0 < p[0] < box.inner_length_m and 0 < p[1] < box.inner_width_m:
            covered |= (x - p[0]) ** 2 + (y - p[1]) ** 2 < radius**2
    fraction = covered.reshape(shape[0], samples, shape[1], samples).mean(axis=(1, 3))
    return fraction >= 0.5


def random_box_world(seed: int, *, items: int = 12, customize: Callable | None = None):
    rng = np.random.default_rng(seed)
    config = perception_config(items=items, box={"yaw_rad": float(rng.uniform(-math.pi, math.pi)),
                                                 "center_x_m": float(rng.uniform(0.4, 0.6)),
                                                 "center_y_m": float(rng.uniform(0.0, 0.15))})
    world = World(config, customize=customize)
    world.conveyor.enabled = False  # the scene is arranged by hand
    return config, world, Perception(config), rng


def arranged_box_world(seed: int, *, items: int = 12, count: int | None = None, customize: Callable | None = None):
    """:func:`random_box_world` with ``count`` items (default: 4-12 from the seed) arranged in the box and
    settled; returns (config, world, perception, rng, centres in B)."""
    config, world, perception, rng = random_box_world(seed, items=items, customize=customize)
    centres = arrangement(config, rng, int(rng.integers(4, 13)) if count is None else count)
    place_items(world, config, centres, rng)
    world.step(500)  # let teleported items settle
    return config, world, perception, rng, centres


@dataclass(frozen=True)
class GridScore:
    correct_fraction: float
    unknown_fraction: float
    static: bool


def eval_grid(seeds) -> list[GridScore]:
    scores = []
    for seed in seeds:
        config, world, perception, _, _ = arranged_box_world(seed)
        frames = frames_over_time(world, perception.frames_per_request)
        box = perception.detect_box(frames[-1])
        if box is None:
            scores.append(GridScore(0.0, 1.0, False))
            continue
        update = perception.update_grid(frames, box)
        p = perception.probabilities
        truth = truth_grid(world, config, canonical_box(world, config, box.yaw_rad), p.shape,
                           perception.grid.resolution)
        scores.append(GridScore(float(((p > 0.5) == truth).mean()), float((p == 0.5).mean()), update.static))
    return scores


def grid_after_removal(seed: int) -> dict[str, float]:
    """Fuse one request with the items in, take one item out of the box, fuse one more request: the
    removed item's cells' probabilities before and after."""
    config, world, perception, _, _ = arranged_box_world(seed, items=6, count=6)
    frames = frames_over_time(world, perception.frames_per_request)
    box = perception.detect_box(frames[-1])
    perception.update_grid(frames, box)
    frame_b = canonical_box(world, config, box.yaw_rad)
    # The removed item's cells: those well inside its outline (the outline's cells are ambiguous).
    inset = perception.grid.resolution
    truth_before = truth_grid(world, config, frame_b, perception.grid.shape, perception.grid.resolution, inset_m=inset)
    world.set_free_body_pose("item_0", [-0.6, 0.4, config.scene.items.height_m / 2])
    truth_after = truth_grid(world, config, frame_b, perception.grid.shape, perception.grid.resolution, inset_m=0.0)
    removed = truth_before & ~truth_after
    before = perception.probabilities[removed].copy()
    frames = frames_over_time(world, perception.frames_per_request + config.scene.camera.noise.latency_frames)
    perception.update_grid(frames[-perception.frames_per_request:], perception.detect_box(frames[-1]))
    after = perception.probabilities[removed]
    return {"cells": int(removed.sum()), "min_before": float(before.min()), "max_after": float(after.max())}


def add_test_arm(spec: mujoco.MjSpec) -> None:
    """A capsule 'forearm' on a mocap body, parked far away until a test moves it."""
    arm = spec.worldbody.add_body(name="test_arm", mocap=True, pos=[-2.0, -2.0, 1.0])
    arm.add_geom(name="test_arm_geom", type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[-0.15, 0, 0, 0.15, 0, 0],
                 size=[0.04, 0, 0], rgba=[0.85, 0.65, 0.55, 1], contype=0, conaffinity=0)


def grid_with_arm(seed: int) -> dict[str, float | bool]:
    """A capsule arm held 12 cm above the box floor: the request is not static and the cells under
    the arm do not become occupied."""
    config, world, perception, rng, _ = arranged_box_world(seed, items=4, count=4, customize=add_test_arm)
    box = perception.detect_box(frames_over_time(world, 1)[-1])
    origin, rotation = world.site_pose("box_frame")
    box_cfg = config.scene.box
    arm = world.model.body("test_arm").mocapid[0]
    world.data.mocap_pos[arm] = origin + rotation @ [box_cfg.inner_length_m / 2, box_cfg.inner_width_m / 2, 0.12]
    world.data.mocap_quat[arm] = yaw_quat(float(rng.uniform(-math.pi, math.pi)))
    mujoco.mj_forward(world.model, world.data)
    frames = frames_over_time(world, perception.frames_per_request + 1)[1:]
    update = perception.update_grid(frames, box)
    truth = truth_grid(world, config, canonical_box(world, config, box.yaw_rad), perception.grid.shape,
                       perception.grid.resolution)
    free_under_arm = update.transient & ~truth
    return {"static": update.static, "transient_cells": int(update.transient.sum()),
            "max_p_free_cells_under_arm": float(perception.probabilities[free_under_arm].max())
            if free_under_arm.any() else 0.0}


@dataclass(frozen=True)
class ItemScore:
    found: int
    expected: int
    false_positives: int
    max_error_m: float


def eval_items(seeds) -> list[ItemScore]:
    scores = []
    for seed in seeds:
        config, world, perception, _, centres = arranged_box_world(seed)
        frame = frames_over_time(world, 1)[-1]
        box = perception.detect_box(frame)
        if box is None:
            scores.append(ItemScore(0, len(centres), 0, math.inf))
            continue
        truth = [p[:2] for p in truth_in_box(world, canonical_box(world, config, box.yaw_rad))][:len(centres)]
        detections = perception.detect_items(frame, box)
        errors, matched, false_positives = [], set(), 0
        for item in detections:
            distances = [math.dist(item.center_xy, t) for t in truth]
            k = int(np.argmin(distances))
            if distances[k] < config.scene.items.diameter_m / 2 and k not in matched:
                matched.add(k)
                errors.append(distances[k])
            else:
                false_positives += 1
        scores.append(ItemScore(len(matched), len(truth), false_positives, max(errors) if errors else math.inf))
    return scores


# ----- items of a mixed catalogue in the box -----

#: The mixed stream of ``scenes/mixed.toml``: cylinders of 5 and 7 cm, cartons of two sizes.
BOX_KINDS = ({"shape": "cylinder", "diameter_m": 0.05, "height_m": 0.06},
             {"shape": "cylinder", "diameter_m": 0.07, "height_m": 0.06},
             {"shape": "carton", "size_m": [0.100, 0.055, 0.055]},
             {"shape": "carton", "size_m": [0.120, 0.065, 0.060]})
BOX_KIND_BODIES = 4
"""Bodies per kind in :func:`mixed_box_world`."""


def footprint_extent(kind, yaw: float) -> tuple[float, float]:
    """(x, y) extent [m] of a kind's outline turned by ``yaw``."""
    if kind.shape == "cylinder":
        return kind.diameter_m, kind.diameter_m
    c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
    return c * kind.length_m + s * kind.width_m, s * kind.length_m + c * kind.width_m


def packed_layout(config: ScenarioConfig, rng: np.random.Generator) -> list[tuple[int, float, float, float]]:
    """(body, x, y, yaw) in B: the bodies in a random order laid in rows along x, each item up to 1.5 mm
    from its neighbour (touching, as slid items stand), a carton along x or y and turned by up to 2 deg;
    what does not fit stays out."""
    box, kinds = config.scene.box, config.scene.items.item_kinds
    bodies = list(rng.permutation(len(kinds) * BOX_KIND_BODIES))
    layout, x, y, row_depth = [], 0.0, 0.0, 0.0
    for body in bodies:
        kind = kinds[body % len(kinds)]
        yaw = 0.0
        if kind.shape == "carton":
            yaw = float(rng.choice([0.0, math.pi / 2]) + math.radians(rng.uniform(-2.0, 2.0)))
        dx, dy = footprint_extent(kind, yaw)
        gap = float(rng.uniform(0.0, 0.0015))
        if x + gap + dx > box.inner_length_m:  # a new row
            x, y, row_depth = 0.0, y + row_depth + float(rng.uniform(0.0, 0.0015)), 0.0
        if y + dy > box.inner_width_m:
            continue
        layout.append((int(body), x + gap + dx / 2, y + dy / 2, yaw))
        x += gap + dx
        row_depth = max(row_depth, dy)
    return layout


def scattered_layout(config: ScenarioConfig, rng: np.random.Generator) -> list[tuple[int, float, float, float]]:
    """(body, x, y, yaw) in B: bodies at random places and yaws, apart from each other and the walls."""
    box, kinds = config.scene.box, config.scene.items.item_kinds
    layout: list[tuple[int, float, float, float]] = []
    reach = [0.5 * (k.diameter_m if k.shape == "cylinder" else math.hypot(k.length_m, k.width_m)) for k in kinds]
    for body in rng.permutation(len(kinds) * BOX_KIND_BODIES):
        k = int(body) % len(kinds)
        for _ in range(50):
            p = (rng.uniform(reach[k], box.inner_length_m - reach[k]),
                 rng.uniform(reach[k], box.inner_width_m - reach[k]))
            if all(math.dist(p, (q[1], q[2])) >= reach[k] + reach[q[0] % len(kinds)] + 0.003 for q in layout):
                layout.append((int(body), float(p[0]), float(p[1]), float(rng.uniform(-math.pi / 2, math.pi / 2))))
                break
    return layout


def mixed_box_world(seed: int, *, packed: bool):
    """A random box pose (as :func:`random_box_world`) with :data:`BOX_KINDS` (``BOX_KIND_BODIES`` bodies
    of each) in a :func:`packed_layout` or :func:`scattered_layout`, settled; returns (config, world,
    perception, layout)."""
    rng = np.random.default_rng(seed)
    config = parse_scenario({"robot": {"initial_q_rad": list(PARKED_Q)}, "scene": {
        "items": {"count": len(BOX_KINDS) * BOX_KIND_BODIES, "order": "cycle", "kinds": list(BOX_KINDS)},
        "box": {"yaw_rad": float(rng.uniform(-math.pi, math.pi)), "center_x_m": float(rng.uniform(0.4, 0.6)),
                "center_y_m": float(rng.uniform(0.0, 0.15))}}})
    world = World(config)
    world.conveyor.enabled = False
    kinds = config.scene.items.item_kinds
    layout = packed_layout(config, rng) if packed else scattered_layout(config, rng)
    origin, rotation = world.site_pose("box_frame")
    box_yaw = math.atan2(rotation[1, 0], rotation[0, 0])
    placed = {body: (x, y, yaw) for body, x, y, yaw in layout}
    for body, name in enumerate(world.item_names()):
        h = kinds[body % len(kinds)].height
        if body in placed:
            x, y, yaw = placed[body]
            world.set_free_body_pose(name, origin + rotation @ [x, y, h / 2 + 5e-4], yaw_quat(box_yaw + yaw))
        else:  # parked on the bench, out of the box
            world.set_free_body_pose(name, [-0.7 + 0.15 * (body % 4), -0.6 + 0.15 * (body // 4), h / 2 + 5e-4])
    world.step(500)
    return config, world, Perception(config), layout


@dataclass(frozen=True)
class BoxItemScore:
    """One scene: items in the box, found (a detection within half a width, of the right kind or not),
    detections of the wrong kind, false detections, and the largest centre and (cartons) yaw errors."""

    packed: bool
    expected: int
    found: int
    wrong_kind: int
    false_positives: int
    max_center_m: float
    max_yaw_deg: float


def layout_truth(world: World, config: ScenarioConfig, layout, detected_yaw: float
                 ) -> list[tuple[int, np.ndarray, float]]:
    """(kind, centre (x, y), yaw) in the ground-truth B (the symmetric frame nearest ``detected_yaw``) of
    each body of a :func:`mixed_box_world` layout, as it settled."""
    kinds = config.scene.items.item_kinds
    truth_box = canonical_box(world, config, detected_yaw)
    box_yaw = math.atan2(truth_box[1, 0], truth_box[0, 0])
    truth = []
    for body, _, _, _ in layout:
        center, rotation = world.body_pose(f"item_{body}")
        local = truth_box[:3, :3].T @ (center - truth_box[:3, 3])
        truth.append((body % len(kinds), local[:2], math.atan2(rotation[1, 0], rotation[0, 0]) - box_yaw))
    return truth


def eval_box_items(seeds, *, packed: bool) -> list[BoxItemScore]:
    scores = []
    for seed in seeds:
        config, world, perception, layout = mixed_box_world(seed, packed=packed)
        kinds = config.scene.items.item_kinds
        frame = frames_over_time(world, 1)[-1]
        box = perception.detect_box(frame)
        if box is None:
            scores.append(BoxItemScore(packed, len(layout), 0, 0, 0, math.inf, math.inf))
            continue
        truth = layout_truth(world, config, layout, box.yaw_rad)
        matched, wrong, false_positives, centers, yaws = set(), 0, 0, [], []
        for item in perception.detect_items(frame, box):
            distances = [float(np.linalg.norm(np.array(item.center_xy) - t[1])) for t in truth]
            k = int(np.argmin(distances))
            if distances[k] >= kinds[truth[k][0]].width_m / 2 or k in matched:
                false_positives += 1
                continue
            matched.add(k)
            centers.append(distances[k])
            if item.kind != truth[k][0]:
                wrong += 1
            elif kinds[truth[k][0]].shape == "carton":
                yaws.append(math.degrees(abs(math.remainder(item.yaw_rad - truth[k][2], math.pi))))
        scores.append(BoxItemScore(packed, len(truth), len(matched), wrong, false_positives,
                                   max(centers, default=math.inf), max(yaws, default=0.0)))
    return scores


def eval_contact_map(seeds, *, packed: bool = False) -> tuple[float, float]:
    """(the largest distance [m] of a cell the contact map reads taken from the nearest item, of a cell
    under an item it reads free from the item's outline), over :func:`mixed_box_world` scenes; a cell is
    judged at its centre."""
    over, under = 0.0, 0.0
    for seed in seeds:
        config, world, perception, layout = mixed_box_world(seed, packed=packed)
        kinds = config.scene.items.item_kinds
        frame = frames_over_time(world, 1)[-1]
        box = perception.detect_box(frame)
        heights, res = perception.contact_map(frame, box)
        taken = heights > STANDS_ABOVE_M
        x, y = np.meshgrid((np.arange(taken.shape[1]) + 0.5) * res, (np.arange(taken.shape[0]) + 0.5) * res)
        truth = np.zeros(taken.shape, dtype=bool)
        for k, center, yaw in layout_truth(world, config, layout, box.yaw_rad):
            kind = kinds[k]
            dx, dy = x - center[0], y - center[1]
            if kind.shape == "cylinder":
                truth |= np.hypot(dx, dy) <= kind.diameter_m / 2
            else:
                c, s = math.cos(yaw), math.sin(yaw)
                truth |= (np.abs(c * dx + s * dy) <= kind.length_m / 2) & (np.abs(-s * dx + c * dy) <= kind.width_m / 2)
        outside = ndimage.distance_transform_edt(~truth) * res
        inside = ndimage.distance_transform_edt(truth) * res
        over = max(over, float(outside[taken & ~truth].max(initial=0.0)))
        under = max(under, float(inside[truth & ~taken].max(initial=0.0)))
    return over, under


# ----- the fused height map of a layered box -----

#: The cartons of scenes/two_layers.toml, in the height map's scenes.
LAYER_KINDS = ({"shape": "carton", "size_m": [0.090, 0.050, 0.050]},
               {"shape": "carton", "size_m": [0.090, 0.060, 0.050]})
LAYER_KIND_BODIES = 8


def stacked_box_world(seed: int):
    """A random box pose with cartons of :data:`LAYER_KINDS` in two layers (the camera of
    scenes/two_layers.toml, over the box), settled: a
    :func:`packed_layout` on the floor, and on the first of them (as many as the seed says: a part-filled
    second layer) a carton of the same kind each; returns (config, world, perception, bodies placed)."""
    rng = np.random.default_rng(seed)
    config = parse_scenario({"robot": {"initial_q_rad": list(PARKED_Q)}, "task": {"max_layers": 2},
                             "safety": {"monitor": False}, "scene": {
        "items": {"count": len(LAYER_KINDS) * LAYER_KIND_BODIES, "order": "cycle", "kinds": list(LAYER_KINDS)},
        "box": {"yaw_rad": float(rng.uniform(-math.pi, math.pi)), "center_x_m": float(rng.uniform(0.4, 0.6)),
                "center_y_m": float(rng.uniform(0.0, 0.15)), "wall_height_m": 0.08, "fill_height_m": 0.10},
        "camera": {"x_m": 0.50, "y_m": 0.05}}})  # over the box, as in scenes/two_layers.toml
    world = World(config)
    world.conveyor.enabled = False
    kinds = config.scene.items.item_kinds
    origin, rotation = world.site_pose("box_frame")
    box_yaw = math.atan2(rotation[1, 0], rotation[0, 0])
    floor = packed_layout(config, rng)
    on_floor = {body for body, *_ in floor}
    spare = {k: [b for b in range(len(world.item_names())) if b not in on_floor and b % len(kinds) == k]
             for k in range(len(kinds))}
    # The second layer: a spare body of the same kind right on top of some of the floor's cartons.
    second = []
    for body, x, y, yaw in floor[:int(rng.integers(1, len(floor) + 1))]:
        if spare[body % len(kinds)]:
            second.append((spare[body % len(kinds)].pop(), x, y, yaw))
    placed = {body: (x, y, yaw, 0.0) for body, x, y, yaw in floor}
    placed |= {body: (x, y, yaw, kinds[0].height) for body, x, y, yaw in second}
    for body, name in enumerate(world.item_names()):
        h = kinds[body % len(kinds)].height
        if body in placed:
            x, y, yaw, z = placed[body]
            world.set_free_body_pose(name, origin + rotation @ [x, y, z + h / 2 + 5e-4], yaw_quat(box_yaw + yaw))
        else:
            world.set_free_body_pose(name, [-0.7 + 0.15 * (body % 4), -0.6 + 0.15 * (body // 4), h / 2 + 5e-4])
    world.step(500)
    return config, world, Perception(config), sorted(placed)


def truth_heights(world: World, config: ScenarioConfig, box_in_robot: np.ndarray, shape: tuple[int, int],
                  resolution: float, bodies) -> np.ndarray:
    """The highest item top over each cell (0: the floor), sampled on a 5 x 5 lattice per cell: the
    surface the cell's highest point lies on."""
    samples = 5
    offsets = (np.arange(samples) + 0.5) / samples
    rows, cols = np.mgrid[0:shape[0] * samples, 0:shape[1] * samples]
    x = (cols // samples + offsets[cols % samples]) * resolution
    y = (rows // samples + offsets[rows % samples]) * resolution
    kinds = config.scene.items.item_kinds
    top = np.zeros(x.shape)
    origin, rotation = box_in_robot[:3, 3], box_in_robot[:3, :3]
    for body in bodies:
        kind = kinds[body % len(kinds)]
        center, item_rotation = world.body_pose(f"item_{body}")
        local = rotation.T @ (center - origin)
        axis = rotation.T @ item_rotation[:, 0]
        c, s = axis[0], axis[1]
        dx, dy = x - local[0], y - local[1]
        inside = (np.abs(c * dx + s * dy) <= kind.length_m / 2) & (np.abs(-s * dx + c * dy) <= kind.width_m / 2)
        top = np.where(inside, np.maximum(top, local[2] + kind.height / 2), top)
    return top.reshape(shape[0], samples, shape[1], samples).max(axis=(1, 3))


@dataclass(frozen=True)
class HeightScore:
    """One scene: the share of cells whose fused height is within 5 mm of the truth (an unseen cell is
    not), the share unseen, the largest error over the seen cells [m], and whether it was static."""

    within_5mm: float
    unseen: float
    max_error_m: float
    static: bool


def eval_heightmap(seeds, *, frames: int = 5) -> list[HeightScore]:
    """The fused height map (``perception.heights``, one request of ``frames`` frames) of
    :func:`stacked_box_world` scenes against :func:`truth_heights`."""
    scores = []
    for seed in seeds:
        config, world, perception, bodies = stacked_box_world(seed)
        shot = frames_over_time(world, frames)
        box = perception.detect_box(shot[-1])
        if box is None:
            scores.append(HeightScore(0.0, 1.0, math.inf, False))
            continue
        update = perception.update_grid(shot, box)
        fused = perception.heights
        truth_box = canonical_box(world, config, box.yaw_rad)
        truth = truth_heights(world, config, truth_box, fused.shape, fused.resolution, bodies)
        seen = np.isfinite(fused.heights)
        error = np.abs(np.where(seen, fused.heights, np.inf) - truth)
        scores.append(HeightScore(float(np.mean(error <= 0.005)), float(np.mean(~seen)),
                                  float(error[seen].max(initial=0.0)), update.static))
    return scores

"""The box's evaluations with one kind of item (cylinders): the box's pose, the occupancy grid (fused over
a request, after an item is taken out, with an arm over the box) and the items detected in the box,
against ground truth."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from cobot_fill.config import ScenarioConfig
from cobot_fill.experiments.perception_eval.scenes import (
    PoseErrors,
    canonical_box,
    canonical_truth,
    frames_over_time,
    fresh_frame,
    perception_config,
)
from cobot_fill.perception import Perception
from cobot_fill.sim import World
from cobot_fill.sim.scene import yaw_quat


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


def grid_with_arm(seed: int, *, hold_s: float = 0.0) -> dict[str, float | bool]:
    """A capsule arm held 12 cm above the box floor: the request is not static and the cells under
    the arm do not become occupied; ``hold_s``: held still that long, a request every half second (an arm
    held still is no item standing above the others: it is wider than one)."""
    config, world, perception, rng, _ = arranged_box_world(seed, items=4, count=4, customize=add_test_arm)
    box = perception.detect_box(frames_over_time(world, 1)[-1])
    origin, rotation = world.site_pose("box_frame")
    box_cfg = config.scene.box
    arm = world.model.body("test_arm").mocapid[0]
    world.data.mocap_pos[arm] = origin + rotation @ [box_cfg.inner_length_m / 2, box_cfg.inner_width_m / 2, 0.12]
    world.data.mocap_quat[arm] = yaw_quat(float(rng.uniform(-math.pi, math.pi)))
    mujoco.mj_forward(world.model, world.data)
    updates = _requests(world, perception, box, hold_s)
    update = updates[-1][1]
    truth = truth_grid(world, config, canonical_box(world, config, box.yaw_rad), perception.grid.shape,
                       perception.grid.resolution)
    free_under_arm = update.transient & ~truth
    return {"static": any(u.static for _, u in updates), "transient_cells": int(update.transient.sum()),
            "max_p_free_cells_under_arm": float(perception.probabilities[free_under_arm].max())
            if free_under_arm.any() else 0.0}


def _requests(world: World, perception: Perception, box, hold_s: float, period_s: float = 0.5) -> list:
    """Grid requests over ``hold_s`` of sim time, one every ``period_s`` (and one first): (their last frame's
    time [s], the update)."""
    out = []
    start = world.time_s
    while True:
        frames = frames_over_time(world, perception.frames_per_request + 1)[1:]
        out.append((frames[-1].time_s, perception.update_grid(frames, box)))
        if world.time_s - start >= hold_s:
            return out
        world.step(int(round(period_s / world.timestep_s)))


def grid_with_an_item_on_others(seed: int, *, still: bool = True, hold_s: float = 5.0) -> dict:
    """An item lying across the tops of two others, its top above the transient height (an item that slipped
    from the hand): a request every half second for ``hold_s``. Returns the times after the first request
    at which each was static [s], the cells standing still in the last, the least occupancy probability over
    the cells the lying item covers, and its top [m]. ``still=False``: the grid told nothing high is ever
    still (the check of the check)."""
    config, world, perception, _, _ = arranged_box_world(seed, items=3, count=0)
    if not still:
        perception.grid.still_height = None
    d, h = config.scene.items.diameter_m, config.scene.items.height_m
    origin, rotation = world.site_pose("box_frame")
    names = world.item_names()
    row = d / 2 + d
    for name, x in zip(names[:2], (1.5 * d, 2.5 * d), strict=True):
        world.set_free_body_pose(name, origin + rotation @ [x, row, h / 2 + 5e-4])
    yaw = math.atan2(rotation[1, 0], rotation[0, 0])
    quat = np.empty(4)
    mujoco.mju_mulQuat(quat, yaw_quat(yaw), np.array([math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0]))
    world.set_free_body_pose(names[2], origin + rotation @ [2 * d, row, h + d / 2 + 1e-3], quat)
    world.step(1000)  # settled on the two
    box = perception.detect_box(frames_over_time(world, 1)[-1])
    updates = _requests(world, perception, box, hold_s)
    box_in_robot = canonical_box(world, config, box.yaw_rad)
    centre = truth_in_box(world, box_in_robot)[2]
    grid = perception.grid
    cells = np.zeros(grid.shape, dtype=bool)  # well inside its footprint from above: d along x, h along y
    rows, cols = np.mgrid[0:grid.rows, 0:grid.cols]
    cx, cy = (cols + 0.5) * grid.resolution, (rows + 0.5) * grid.resolution
    cells = (np.abs(cx - centre[0]) < h / 2 - 0.01) & (np.abs(cy - centre[1]) < d / 2 - 0.01)
    first = updates[0][0]
    return {"static_at_s": [t - first for t, u in updates if u.static],
            "requests": len(updates), "still_cells": int(updates[-1][1].still.sum()) if updates[-1][1].still is not None
            else 0, "min_p_under_item": float(perception.probabilities[cells].min()),
            "top_m": float(centre[2] + d / 2), "cells": int(cells.sum())}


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

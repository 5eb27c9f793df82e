"""The fused height map of a box with cartons in two layers, against the ground truth's highest item top
over each cell."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cobot_fill.config import ScenarioConfig, parse_scenario
from cobot_fill.experiments.perception_eval.catalogue import packed_layout
from cobot_fill.experiments.perception_eval.scenes import PARKED_Q, canonical_box, frames_over_time
from cobot_fill.perception import Perception
from cobot_fill.sim import World
from cobot_fill.sim.scene import yaw_quat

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


#: The cartons of scenes/cartons.toml as a run in two layers left them when the box detector, which then
#: gated the rim's cluster on its PCA axes, no longer found the box (0.305 x 0.245 m, 8 cm walls, seed 0
#: of ``tools/exp_fill.py``'s scored rule): (length, width, height, x, y in B, yaw in B [deg], bottom [m]).
TWO_LAYER_RUN_END = (
    (0.120, 0.065, 0.060, 0.2153, 0.2020, 0.16, 0.0), (0.100, 0.055, 0.055, 0.0507, 0.0314, 0.07, 0.0),
    (0.100, 0.055, 0.055, 0.0317, 0.1094, 90.04, 0.0), (0.120, 0.065, 0.060, 0.0612, 0.2073, 0.01, 0.0),
    (0.100, 0.055, 0.055, 0.2528, 0.0338, 0.06, 0.0), (0.100, 0.055, 0.055, 0.2719, 0.1143, 90.04, 0.0),
    (0.120, 0.065, 0.060, 0.1196, 0.1344, 0.17, 0.0), (0.100, 0.055, 0.055, 0.0275, 0.0501, 90.04, 0.0549),
    (0.100, 0.055, 0.055, 0.0501, 0.2174, 0.13, 0.0599), (0.120, 0.065, 0.060, 0.0604, 0.1403, 0.13, 0.0599),
    (0.100, 0.055, 0.055, 0.2773, 0.0502, 90.01, 0.0549))


def two_layer_run_world():
    """The box of :data:`TWO_LAYER_RUN_END` (the camera over it, as in scenes/two_layers.toml), settled:
    cartons of the second layer stand 3-4 cm above the rim along three of its sides; returns (config,
    world, perception)."""
    kinds = sorted({item[:3] for item in TWO_LAYER_RUN_END})
    config = parse_scenario({"robot": {"initial_q_rad": list(PARKED_Q)}, "task": {"max_layers": 2},
                             "safety": {"monitor": False}, "scene": {
        "items": {"count": 2 * len(TWO_LAYER_RUN_END), "order": "cycle",
                  "kinds": [{"shape": "carton", "size_m": list(kind)} for kind in kinds]},
        "box": {"wall_height_m": 0.08, "fill_height_m": 0.13}, "camera": {"x_m": 0.50, "y_m": 0.05}}})
    world = World(config)
    world.conveyor.enabled = False
    origin, rotation = world.site_pose("box_frame")
    box_yaw = math.atan2(rotation[1, 0], rotation[0, 0])
    names = {k: [n for b, n in enumerate(world.item_names()) if b % len(kinds) == k] for k in range(len(kinds))}
    for length, width, height, x, y, yaw_deg, bottom in TWO_LAYER_RUN_END:
        name = names[kinds.index((length, width, height))].pop()
        world.set_free_body_pose(name, origin + rotation @ [x, y, bottom + height / 2 + 5e-4],
                                 yaw_quat(box_yaw + math.radians(yaw_deg)))
    for k, rest in names.items():  # the bodies left over, out of the way behind the robot
        for j, name in enumerate(rest):
            world.set_free_body_pose(name, [-0.7 + 0.15 * j, -0.6 + 0.15 * k, 0.04])
    world.step(500)
    return config, world, Perception(config)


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

"""The conveyor's evaluations: the ArUco marker's pose (the pick station) and the item measured at the
pick station, against ground truth."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cobot_fill.config import parse_scenario
from cobot_fill.experiments.perception_eval.scenes import (
    PARKED_Q,
    PoseErrors,
    fresh_frame,
    move_conveyor,
    perception_config,
    rotation_angle_deg,
)
from cobot_fill.perception import Perception
from cobot_fill.sim import World
from cobot_fill.sim.scene import yaw_quat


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

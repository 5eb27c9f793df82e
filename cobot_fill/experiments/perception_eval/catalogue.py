"""The box's evaluations with a mixed catalogue (cylinders and cartons of two sizes each): the items
detected in the box, packed or scattered, with their kinds and yaws, and the contact map, against ground
truth."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from cobot_fill.config import ScenarioConfig, parse_scenario
from cobot_fill.experiments.perception_eval.scenes import PARKED_Q, canonical_box, frames_over_time
from cobot_fill.perception import Perception
from cobot_fill.sim import World
from cobot_fill.sim.scene import yaw_quat
from cobot_fill.strategy.grid_geometry import STANDS_ABOVE_M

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

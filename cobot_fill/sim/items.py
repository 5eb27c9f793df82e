"""The items: their kinds in the order of the bodies, where they wait, and their geoms.

Bodies ``item_0..`` are, in this order, the conveyor's stream (``scene.items.stream(seed)``: the kind of
each), the items standing in the box at the start, and the human's supply (both of the first kind).

- Cylinders collide as a prism of :data:`ITEM_SIDES` sides (a convex mesh, one per cylinder kind).
  MuJoCo's cylinder-cylinder contacts are unreliable for two items standing side by side at (or within
  0.2 mm of) contact, the normal state of a packed box: they push the pair apart at metres per second.
- Cartons are box geoms, their length along the body's x, with their kind's mass and friction.

Both have the same soft contact (condim 4: torsional friction, so that a held item does not spin).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from cobot_fill.config.models import HumanConfig, ItemKind, SceneConfig

ITEM_PREFIX = "item_"
ITEM_SPACING_M = 0.02
"""Gap between items waiting in the feeder, on the belt and in the human's supply [m]."""
ITEM_MESH_PREFIX = "item_prism_"
ITEM_SIDES = 48
CYLINDER_RGBA = (0.42, 0.45, 0.5, 1.0)
CARTON_RGBA = (0.58, 0.44, 0.28, 1.0)  # kraft, darker than the box so that the two read apart


def item_prism_vertices(radius_m: float, half_height_m: float, sides: int = ITEM_SIDES) -> list[float]:
    """Vertices (flat x, y, z list) of the prism inscribed in a cylinder: its corners are on the
    cylinder, its flat sides 0.2 % inside (0.06 mm for a 6 cm item with 48 sides)."""
    vertices = []
    for z in (-half_height_m, half_height_m):
        for k in range(sides):
            angle = 2 * math.pi * (k + 0.5) / sides
            vertices += [radius_m * math.cos(angle), radius_m * math.sin(angle), z]
    return vertices


def item_counts(scene: SceneConfig, human: HumanConfig | None = None) -> tuple[int, int, int]:
    """(conveyor items, items in the box at the start, the human's supply): items 0.. in that order."""
    supply = human.supply_items if human is not None and human.enabled else 0
    return scene.items.count, len(scene.box_items_xy_m), supply


def body_kinds(scene: SceneConfig, human: HumanConfig | None, seed: int) -> list[int]:
    """The kind (an index into ``scene.items.item_kinds``) of every item body, ``item_0`` first."""
    conveyor, in_box, supply = item_counts(scene, human)
    return [*scene.items.stream(seed), *([0] * (in_box + supply))]


def footprint_pitch_m(scene: SceneConfig) -> float:
    """Spacing of the items waiting side by side: the largest kind's diameter or diagonal, and a gap [m]."""
    return max(kind.length_m if kind.shape == "cylinder" else math.hypot(kind.length_m, kind.width_m)
               for kind in scene.items.item_kinds) + ITEM_SPACING_M


def human_supply_positions(scene: SceneConfig, human: HumanConfig) -> list[tuple[float, float, float]]:
    """Where the human's supply items stand on the bench, in R [m]: rows along +x from ``supply_xy_m``."""
    kind = scene.items.item_kinds[0]
    pitch = kind.length_m + ITEM_SPACING_M
    x0, y0 = human.supply_xy_m
    return [(x0 + (k % 8) * pitch, y0 + (k // 8) * pitch, kind.height / 2 + 1e-4)
            for k in range(human.supply_items if human.enabled else 0)]


def box_floor_point(scene: SceneConfig, x_b: float, y_b: float, z_b: float = 0.0) -> tuple[float, float, float]:
    """A point given in B (at the configured box pose) in R [m]."""
    box = scene.box
    c, s = math.cos(box.yaw_rad), math.sin(box.yaw_rad)
    u, v = x_b - box.inner_length_m / 2, y_b - box.inner_width_m / 2
    return (box.center_x_m + c * u - s * v, box.center_y_m + s * u + c * v, box.floor_thickness_m + z_b)


def feeder_slot(scene: SceneConfig, slot: int) -> tuple[float, float]:
    """(x, y) in R [m] of the feeder's staging ``slot`` (0, 1, ...: rows of 6 behind the robot)."""
    pitch = footprint_pitch_m(scene)
    row, col = divmod(slot, 6)
    return -0.40 - row * pitch, -0.25 + col * pitch


def item_rest_poses(scene: SceneConfig, human: HumanConfig | None, seed: int, kinds: list[int]
                    ) -> list[tuple[tuple[float, float, float], float]]:
    """Initial item (centre in R [m], yaw about z [rad]). Conveyor items: the first waits at the pick
    station (as :func:`belt_rest` puts it there); the others wait in the feeder, a staging grid on the
    bench behind the robot (out of the camera's view), from where the conveyor
    (:class:`cobot_fill.sim.conveyor.Conveyor`) brings them one at a time. Then the items standing in the
    box (``box_items_xy_m``), then the human's supply. ``kinds``: :func:`body_kinds`."""
    conv, catalogue = scene.conveyor, scene.items.item_kinds
    poses = []
    for k in range(scene.items.count):
        half = catalogue[kinds[k]].height / 2 + 1e-4
        if k == 0:
            (x, y), yaw = belt_point(scene, seed, 0, catalogue[kinds[0]])
            poses.append(((x, y, conv.height_m + half), yaw))
        else:
            poses.append(((*feeder_slot(scene, k - 1), half), 0.0))
    half = catalogue[0].height / 2 + 1e-4
    poses += [(box_floor_point(scene, x, y, half), 0.0) for x, y in scene.box_items_xy_m]
    if human is not None:
        poses += [(position, 0.0) for position in human_supply_positions(scene, human)]
    return poses


def belt_rest(scene: SceneConfig, seed: int, index: int, kind: ItemKind) -> tuple[float, float]:
    """(offset across the belt from the pick station [m], yaw about z [rad]) at which item ``index`` of
    ``kind`` comes to rest: uniform within ``scene.conveyor``'s ``lateral_jitter_m`` and
    ``yaw_jitter_deg``, from ``SeedSequence(seed, spawn_key=(5, index))``; a carton's yaw is taken from
    the belt's travel direction (its length runs along the belt), a cylinder's from R's x."""
    conv = scene.conveyor
    base = conv.yaw_rad if kind.shape == "carton" else 0.0
    if conv.lateral_jitter_m == 0.0 and conv.yaw_jitter_deg == 0.0:
        return (0.0, base)
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(5, index)))
    offset, yaw = rng.uniform(-1.0, 1.0, size=2)
    return (float(offset) * conv.lateral_jitter_m, base + math.radians(float(yaw) * conv.yaw_jitter_deg))


def belt_point(scene: SceneConfig, seed: int, index: int, kind: ItemKind) -> tuple[tuple[float, float], float]:
    """((x, y) in R [m], yaw [rad]) where item ``index`` of ``kind`` comes to rest at the configured pick
    station (:func:`belt_rest`)."""
    conv = scene.conveyor
    offset, yaw = belt_rest(scene, seed, index, kind)
    return ((conv.pick_x_m - math.sin(conv.yaw_rad) * offset, conv.pick_y_m + math.cos(conv.yaw_rad) * offset), yaw)


def _add_geom(spec: mujoco.MjSpec, body: mujoco.MjsBody, name: str, kind: ItemKind, mesh: str | None,
              contype: int, conaffinity: int) -> None:
    common = dict(name=name, mass=kind.mass_kg, contype=contype, conaffinity=conaffinity, condim=4,
                  solref=[0.005, 1.0], solimp=[0.95, 0.99, 0.001, 0.5, 2.0])
    if kind.shape == "cylinder":
        geom = body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh, rgba=list(CYLINDER_RGBA), **common)
    else:
        length, width, height = kind.size_m
        geom = body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[length / 2, width / 2, height / 2],
                             rgba=list(CARTON_RGBA), **common)
    geom.friction = [kind.friction, 0.01, 0.0001]


def add_items(spec: mujoco.MjSpec, scene: SceneConfig, human: HumanConfig | None, seed: int, *,
              contype: int, conaffinity: int) -> list[str]:
    """Add every item body (free joint, one geom) to ``spec`` at its rest position; their names."""
    catalogue = scene.items.item_kinds
    kinds = body_kinds(scene, human, seed)
    meshes: dict[int, str] = {}
    for k, kind in enumerate(catalogue):
        if kind.shape == "cylinder" and k in set(kinds):
            meshes[k] = f"{ITEM_MESH_PREFIX}{k}"
            spec.add_mesh(name=meshes[k], uservert=item_prism_vertices(kind.diameter_m / 2, kind.height / 2))
    names = []
    for index, ((position, yaw), kind_index) in enumerate(zip(item_rest_poses(scene, human, seed, kinds), kinds,
                                                              strict=True)):
        name = f"{ITEM_PREFIX}{index}"
        body = spec.worldbody.add_body(name=name, pos=list(position))
        if yaw != 0.0:
            body.quat = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        body.add_freejoint(name=f"{name}_joint")
        _add_geom(spec, body, f"{name}_geom", catalogue[kind_index], meshes.get(kind_index), contype, conaffinity)
        names.append(name)
    return names


__all__ = ["ITEM_PREFIX", "ITEM_SIDES", "ITEM_SPACING_M", "add_items", "belt_rest", "body_kinds", "box_floor_point",
           "belt_point", "feeder_slot", "human_supply_positions", "item_counts", "item_prism_vertices",
           "item_rest_poses"]

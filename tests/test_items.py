"""Mixed items in the simulation: the seeded stream's kinds on the bodies, cartons as box geoms with their
own mass and friction, cylinders as prisms of their own size, and the conveyor bringing each to rest at the
pick station as it lies on the belt."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from cobot_fill.config import parse_scenario
from cobot_fill.sim import World
from cobot_fill.sim.items import belt_point, body_kinds

KINDS = [{"shape": "cylinder", "diameter_m": 0.05, "height_m": 0.06, "mass_kg": 0.2, "friction": 0.4},
         {"shape": "cylinder", "diameter_m": 0.07, "height_m": 0.06, "mass_kg": 0.3, "friction": 0.4},
         {"shape": "carton", "size_m": [0.10, 0.06, 0.05], "mass_kg": 0.18, "friction": 0.5}]


@pytest.fixture
def mixed():
    return parse_scenario({"seed": 3, "scene": {
        "items": {"count": 6, "order": "cycle", "kinds": KINDS}, "box": {"wall_height_m": 0.03},
        "conveyor": {"lateral_jitter_m": 0.01, "yaw_jitter_deg": 10.0}}})


def test_each_body_is_its_kind(mixed):
    world = World(mixed)
    kinds = body_kinds(mixed.scene, mixed.human, mixed.seed)
    assert kinds == [0, 1, 2, 0, 1, 2]
    catalogue = mixed.scene.items.item_kinds
    for name, k in zip(world.item_names(), kinds, strict=True):
        geom = world.model.geom(f"{name}_geom")
        kind = catalogue[k]
        assert world.model.body(name).mass == pytest.approx(kind.mass_kg)
        assert geom.friction[0] == pytest.approx(kind.friction)
        if kind.shape == "carton":
            assert geom.type == mujoco.mjtGeom.mjGEOM_BOX
            np.testing.assert_allclose(geom.size, np.array(kind.size_m) / 2)
        else:
            assert geom.type == mujoco.mjtGeom.mjGEOM_MESH
            mesh = world.model.mesh(geom.dataid[0])
            vertices = world.model.mesh_vert[mesh.vertadr[0]:mesh.vertadr[0] + mesh.vertnum[0]]
            # MuJoCo keeps a mesh in its inertial frame (for a 7 x 6 cm prism, nearly isotropic, turned
            # off the body's axes) and puts the geom there: back into the body's frame.
            rotation = np.zeros(9)
            mujoco.mju_quat2Mat(rotation, geom.quat)
            in_body = vertices @ rotation.reshape(3, 3).T + geom.pos
            np.testing.assert_allclose(np.hypot(in_body[:, 0], in_body[:, 1]), kind.diameter_m / 2, atol=1e-6)
            np.testing.assert_allclose(np.abs(in_body[:, 2]), kind.height / 2, atol=1e-6)


def test_the_conveyor_brings_a_carton_to_rest_as_it_lies_on_the_belt(mixed):
    """Items 0 and 1 are taken away by hand; item 2, a carton, comes to rest at its point, turned."""
    world = World(mixed)
    for name in ("item_0", "item_1"):
        world.set_free_body_pose(name, [0.3, 0.4, 0.03])
        world.step(1)
        world.step(int(6.5 / world.timestep_s))  # the belt's 0.8 m at 0.15 m/s, and a margin
    (x, y), yaw = belt_point(mixed.scene, mixed.seed, 2, mixed.scene.items.item_kinds[2])
    assert abs(yaw) > 1e-3  # the jitter turned it
    position, rotation = world.body_pose("item_2")
    assert world.conveyor.item_waiting()
    np.testing.assert_allclose(position[:2], (x, y), atol=1.5e-3)
    assert position[2] == pytest.approx(mixed.scene.conveyor.height_m + 0.025, abs=2e-3)
    assert math.atan2(rotation[1, 0], rotation[0, 0]) == pytest.approx(yaw, abs=math.radians(0.5))


def test_a_seed_draws_another_mixed_stream():
    config = {"scene": {"items": {"count": 20, "kinds": KINDS}, "box": {"wall_height_m": 0.03}}}
    one = body_kinds(parse_scenario({**config, "seed": 1}).scene, None, 1)
    assert one == body_kinds(parse_scenario({**config, "seed": 1}).scene, None, 1)
    assert one != body_kinds(parse_scenario({**config, "seed": 2}).scene, None, 2)
    assert set(one) == {0, 1, 2}

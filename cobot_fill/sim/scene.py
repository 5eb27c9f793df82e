"""Build the work cell with ``mujoco.MjSpec``: the Panda from ``models/panda/panda.xml`` plus bench,
conveyor with its ArUco marker, box, items and the top-down RGB-D camera, all from a SceneConfig.

Frames: the robot base R is the world frame, z up, and the bench top is the plane z = 0. The box body
sits at its outer-bottom centre; the site ``box_frame`` is B (inner floor corner, x along the long inner
side). The conveyor body (static; ``World.move_static_body`` relocates it) sits at the pick station on the
bench, x along the belt's travel direction;
the site ``pick_station`` is on the belt surface there. The camera ``top_camera`` looks straight down
(MuJoCo cameras look along their -z with +y up in the image).
"""

from __future__ import annotations

import math

import mujoco

from cobot_fill.config.models import HumanConfig, SceneConfig
from cobot_fill.paths import panda_model_path
from cobot_fill.sim.aruco import marker_texture, quiet_zone_scale
from cobot_fill.sim.items import add_items

#: Collision bits: world and items collide with everything; robot geoms (contype 2, conaffinity 1, set
#: in panda.xml) collide with the world but not with themselves.
WORLD_CONTYPE = 1
WORLD_CONAFFINITY = 3

CAMERA_NAME = "top_camera"
BOX_BODY = "box"
BOX_FRAME_SITE = "box_frame"
CONVEYOR_BODY = "conveyor"
PICK_SITE = "pick_station"
MARKER_GEOM = "aruco_marker"
#: The scripted human: a hand and a forearm that give way (``sim/human/body.py``). Their capsules collide
#: with the robot only (contype 4 meets the robot's conaffinity 2; items, box and bench do not) and are
#: seen by the camera.
HUMAN_HAND = "human_hand"
HUMAN_FOREARM = "human_forearm"
HUMAN_CONTYPE = 4
HUMAN_CONAFFINITY = 2  # the robot's contype: human and robot collide; items, box and bench do not
CARRY_WELD_PREFIX = "human_carry_"
"""Weld constraints hand -> item k (``human_carry_item_k``) and hand -> box (``human_carry_box``),
inactive until the human takes hold."""

def yaw_quat(yaw: float) -> list[float]:
    """MuJoCo quaternion (w, x, y, z) of a rotation by ``yaw`` [rad] about z."""
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


def _static_box(parent: mujoco.MjsBody, name: str, pos, half, rgba, material: str | None = None,
                friction: float = 0.6) -> mujoco.MjsGeom:
    geom = parent.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=list(pos), size=list(half),
                           rgba=list(rgba), contype=WORLD_CONTYPE, conaffinity=WORLD_CONAFFINITY)
    geom.friction = [friction, 0.005, 0.0001]
    if material is not None:
        geom.material = material
    return geom


def _add_human(spec: mujoco.MjSpec, human: HumanConfig, item_names: list[str]) -> None:
    """The hand and forearm (bodies that give way, :mod:`cobot_fill.sim.human.body`) at the rest pose, and
    the inactive carry welds."""
    from cobot_fill.sim.human import body as human_body

    human_body.add_to_spec(spec, human, contype=HUMAN_CONTYPE, conaffinity=HUMAN_CONAFFINITY)
    for name in [*item_names, BOX_BODY]:
        weld = spec.add_equality(name=f"{CARRY_WELD_PREFIX}{name}", type=mujoco.mjtEq.mjEQ_WELD,
                                 objtype=mujoco.mjtObj.mjOBJ_BODY, name1=HUMAN_HAND, name2=name)
        weld.active = False
        weld.solref = [0.01, 1.0]


def build_scene_spec(scene: SceneConfig, human: HumanConfig | None = None, seed: int = 0) -> mujoco.MjSpec:
    """The whole cell as an MjSpec (compile it with ``spec.compile()``); with the human co-worker and his
    supply of items when ``human.enabled``; ``seed`` draws the kinds of a mixed stream of items."""
    spec = mujoco.MjSpec.from_file(str(panda_model_path()))
    spec.modelname = "cobot_fill_cell"
    # Islands at rest (items in the box or on the belt, the box) sleep and cost nothing until something
    # touches them; the robot never sleeps.
    spec.option.enableflags |= mujoco.mjtEnableBit.mjENBL_SLEEP
    spec.body("link1").sleep = mujoco.mjtSleepPolicy.mjSLEEP_NEVER
    cam = scene.camera
    spec.visual.global_.offwidth = max(cam.width_px, 640)
    spec.visual.global_.offheight = max(cam.height_px, 480)
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]
    world = spec.worldbody

    # Floor and bench.
    bench = scene.bench
    floor_tex = spec.add_texture(name="floor_tex", type=mujoco.mjtTexture.mjTEXTURE_2D,
                                 builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=256, height=256,
                                 rgb1=[0.3, 0.32, 0.35], rgb2=[0.25, 0.27, 0.3])
    floor_mat = spec.add_material(name="floor_mat", texrepeat=[8, 8])
    floor_mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = floor_tex.name
    world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, pos=[0, 0, -bench.height_m], size=[4, 4, 0.1],
                   material="floor_mat", contype=WORLD_CONTYPE, conaffinity=WORLD_CONAFFINITY)
    _static_box(world, "bench", (bench.center_x_m, bench.center_y_m, -bench.thickness_m / 2),
                (bench.size_x_m / 2, bench.size_y_m / 2, bench.thickness_m / 2), (0.62, 0.55, 0.45, 1), friction=0.6)

    # Conveyor with the ArUco marker at the pick station.
    conv = scene.conveyor
    texture_rgb = marker_texture(conv.marker_dictionary, conv.marker_id)
    tex = spec.add_texture(name="aruco_tex", type=mujoco.mjtTexture.mjTEXTURE_2D, width=texture_rgb.shape[1],
                           height=texture_rgb.shape[0], nchannel=3)
    tex.data = texture_rgb.tobytes()
    marker_mat = spec.add_material(name="aruco_mat")
    marker_mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "aruco_tex"
    conveyor = world.add_body(name=CONVEYOR_BODY, pos=[conv.pick_x_m, conv.pick_y_m, 0.0], quat=yaw_quat(conv.yaw_rad))
    downstream_end = 0.05
    _static_box(conveyor, "belt", (downstream_end - conv.length_m / 2, 0.0, conv.height_m / 2),
                (conv.length_m / 2, conv.width_m / 2, conv.height_m / 2), (0.12, 0.12, 0.13, 1), friction=0.8)
    plate_half = 0.5 * conv.marker_size_m * quiet_zone_scale(conv.marker_dictionary) + 0.005
    _static_box(conveyor, "marker_stand", (conv.marker_offset_m, 0.0, conv.height_m / 2),
                (plate_half, plate_half, conv.height_m / 2), (0.5, 0.5, 0.52, 1))
    textured_half = 0.5 * conv.marker_size_m * quiet_zone_scale(conv.marker_dictionary)
    _static_box(conveyor, MARKER_GEOM, (conv.marker_offset_m, 0.0, conv.height_m + 0.0005),
                (textured_half, textured_half, 0.0005), (1, 1, 1, 1), material="aruco_mat")
    conveyor.add_site(name=PICK_SITE, pos=[0.0, 0.0, conv.height_m], size=[0.005, 0.005, 0.005],
                      rgba=[0, 0, 1, 0.5])

    # The box, free to be pushed and moved.
    box = scene.box
    length, width, t_wall, t_floor, h_wall = (box.inner_length_m, box.inner_width_m, box.wall_thickness_m,
                                              box.floor_thickness_m, box.wall_height_m)
    box_body = world.add_body(name=BOX_BODY, pos=[box.center_x_m, box.center_y_m, 0.0], quat=yaw_quat(box.yaw_rad))
    box_body.add_freejoint(name="box_joint")
    wall_z = t_floor + h_wall / 2
    x_wall_half = (t_wall / 2, width / 2 + t_wall, h_wall / 2)
    y_wall_half = (length / 2, t_wall / 2, h_wall / 2)
    parts = [
        ("box_floor", (0, 0, t_floor / 2), (length / 2 + t_wall, width / 2 + t_wall, t_floor / 2)),
        ("box_wall_xn", (-(length + t_wall) / 2, 0, wall_z), x_wall_half),
        ("box_wall_xp", ((length + t_wall) / 2, 0, wall_z), x_wall_half),
        ("box_wall_yn", (0, -(width + t_wall) / 2, wall_z), y_wall_half),
        ("box_wall_yp", (0, (width + t_wall) / 2, wall_z), y_wall_half),
    ]
    volumes = [8 * h[0] * h[1] * h[2] for _, _, h in parts]
    for (name, pos, half), volume in zip(parts, volumes, strict=True):
        geom = _static_box(box_body, name, pos, half, (0.72, 0.58, 0.38, 1), friction=box.friction)
        geom.mass = box.mass_kg * volume / sum(volumes)
    box_body.add_site(name=BOX_FRAME_SITE, pos=[-length / 2, -width / 2, t_floor], size=[0.005, 0.005, 0.005],
                      rgba=[1, 0, 1, 0.5])

    # Items (sim/items.py): the conveyor's stream, those standing in the box, the human's supply.
    names = add_items(spec, scene, human, seed, contype=WORLD_CONTYPE, conaffinity=WORLD_CONAFFINITY)

    if human is not None and human.enabled:
        _add_human(spec, human, names)

    # Top-down camera and lights.
    world.add_camera(name=CAMERA_NAME, pos=[cam.x_m, cam.y_m, cam.height_m], quat=[1, 0, 0, 0], fovy=cam.fovy_deg)
    world.add_light(name="key_light", pos=[0.3, 0.0, 2.5], dir=[0, 0, -1], diffuse=[0.6, 0.6, 0.6],
                    castshadow=False)
    return spec

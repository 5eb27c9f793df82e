"""Build the work cell with ``mujoco.MjSpec``: the Panda from ``models/panda/panda.xml`` plus bench,
conveyor with its ArUco marker, box, items and the top-down RGB-D camera, all from a SceneConfig.

Frames: the robot base R is the world frame, z up, and the bench top is the plane z = 0. The box body
sits at its outer-bottom centre; the site ``box_frame`` is B (inner floor corner, x along the long inner
side). The conveyor body (static; ``World.move_static_body`` relocates it) sits at the pick station on the
bench, x along the belt's travel direction;
the site ``pick_station`` is on the belt surface there. The camera ``top_camera`` looks straight down
(MuJoCo cameras look along their -z with +y up in the image). The names are :mod:`cobot_fill.sim.names`.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from cobot_fill.config.human import HumanConfig
from cobot_fill.config.scene import SceneConfig
from cobot_fill.paths import panda_model_path
from cobot_fill.sim import names
from cobot_fill.sim.aruco import marker_texture, quiet_zone_scale
from cobot_fill.sim.human.body import (
    HAND,
    HAND_GRIP_GAP_M,
    REGIONS,
    SKIN_DAMPING_RATIO,
    SKIN_SHARE,
    SKIN_TRAVEL_M,
    BodyRegion,
    capsule_inertia,
)
from cobot_fill.sim.items import add_items
from cobot_fill.sim.names import (  # re-exported: the scene's names, as the simulator imported them from here
    BOX_BODY,
    BOX_FRAME_SITE,
    CAMERA_NAME,
    CARRY_WELD_PREFIX,
    CONVEYOR_BODY,
    HUMAN_FOREARM,
    HUMAN_HAND,
    MARKER_GEOM,
    PICK_SITE,
    SAFETY_CAMERA_NAME,
)

#: Collision bits: world and items collide with everything; robot geoms (contype 2, conaffinity 1, set
#: in panda.xml) collide with the world but not with themselves.
WORLD_CONTYPE = 1
WORLD_CONAFFINITY = 3

#: The scripted human: a hand and a forearm that give way (``sim/human/body.py``). Their capsules collide
#: with the robot only (contype 4 meets the robot's conaffinity 2; items, box and bench do not) and are
#: seen by the camera.
HUMAN_CONTYPE = 4
HUMAN_CONAFFINITY = 2  # the robot's contype: human and robot collide; items, box and bench do not
#: The colours of the human's capsules (RGBA): skin, and a blue sleeve.
HUMAN_RGBA = {"hand": [0.85, 0.66, 0.52, 1.0], "forearm": [0.3, 0.4, 0.7, 1.0]}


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
    for region in REGIONS:
        _add_human_region(spec.worldbody, region, human)
    for name in [*item_names, BOX_BODY]:
        weld = spec.add_equality(name=names.carry_weld(name), type=mujoco.mjtEq.mjEQ_WELD,
                                 objtype=mujoco.mjtObj.mjOBJ_BODY, name1=HUMAN_HAND, name2=name)
        weld.active = False
        weld.solref = [0.01, 1.0]


def _add_human_region(world: mujoco.MjsBody, region: BodyRegion, human: HumanConfig) -> None:
    """One region of the human: a free body (gravity compensated) at the rest pose, carrying its skin on
    three slide joints (the tissue spring) with the capsule the robot touches and the camera sees."""
    body_name = names.human_body(region.name)
    body = world.add_body(name=body_name, pos=list(human.rest_xyz_m))
    body.add_freejoint(name=f"{body_name}_joint")
    body.gravcomp = 1.0
    body.sleep = mujoco.mjtSleepPolicy.mjSLEEP_NEVER
    if region is HAND:  # the capsule along the hand's y axis, its underside just above the grip point
        centre, quat = [0.0, 0.0, HAND.radius_m + HAND_GRIP_GAP_M], [math.sqrt(0.5), -math.sqrt(0.5), 0.0, 0.0]
    else:
        centre, quat = [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]
    # The body's mass and the skin's sit at the capsule's centre, so the person's pull (applied at the
    # body's centre of mass) does not turn the region.
    body.explicitinertial = True
    body.mass = region.mass_kg * (1.0 - SKIN_SHARE)
    body.ipos = centre
    body.iquat = quat
    body.inertia = list(capsule_inertia(region, body.mass))
    skin = body.add_body(name=names.human_skin(region.name), pos=centre, quat=quat)
    skin.gravcomp = 1.0
    skin_mass = region.mass_kg * SKIN_SHARE
    damping = 2.0 * SKIN_DAMPING_RATIO * math.sqrt(region.spring_n_per_m * skin_mass)
    for axis, label in zip(np.eye(3), "xyz", strict=True):
        skin.add_joint(name=f"{body_name}_skin_{label}", type=mujoco.mjtJoint.mjJNT_SLIDE,
                       axis=list(axis), stiffness=region.spring_n_per_m, damping=damping, limited=True,
                       range=[-SKIN_TRAVEL_M, SKIN_TRAVEL_M])
    skin.add_geom(name=names.human_geom(region.name), type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                  size=[region.radius_m, region.half_length_m, 0.0], mass=skin_mass,
                  rgba=HUMAN_RGBA[region.name], contype=HUMAN_CONTYPE, conaffinity=HUMAN_CONAFFINITY,
                  # Stiff beside the tissue spring.
                  solref=[0.005, 1.0], solimp=[0.95, 0.99, 0.001, 0.5, 2.0])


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
    _add_bench(spec, scene)
    _add_conveyor(spec, scene)
    _add_box(spec, scene)
    # Items (sim/items.py): the conveyor's stream, those standing in the box, the human's supply.
    item_names = add_items(spec, scene, human, seed, contype=WORLD_CONTYPE, conaffinity=WORLD_CONAFFINITY)
    if human is not None and human.enabled:
        _add_human(spec, human, item_names)
    # Top-down camera and lights.
    world = spec.worldbody
    world.add_camera(name=CAMERA_NAME, pos=[cam.x_m, cam.y_m, cam.height_m], quat=[1, 0, 0, 0], fovy=cam.fovy_deg)
    safety = scene.safety_camera
    if safety.enabled:  # high above the cell, looking down like the top camera
        spec.visual.global_.offwidth = max(spec.visual.global_.offwidth, safety.width_px)
        spec.visual.global_.offheight = max(spec.visual.global_.offheight, safety.height_px)
        world.add_camera(name=SAFETY_CAMERA_NAME, pos=[safety.x_m, safety.y_m, safety.height_m], quat=[1, 0, 0, 0],
                         fovy=safety.fovy_deg)
    world.add_light(name="key_light", pos=[0.3, 0.0, 2.5], dir=[0, 0, -1], diffuse=[0.6, 0.6, 0.6],
                    castshadow=False)
    return spec


def _add_bench(spec: mujoco.MjSpec, scene: SceneConfig) -> None:
    """The floor (checkered) and the bench, its top the plane z = 0."""
    bench = scene.bench
    floor_tex = spec.add_texture(name="floor_tex", type=mujoco.mjtTexture.mjTEXTURE_2D,
                                 builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=256, height=256,
                                 rgb1=[0.3, 0.32, 0.35], rgb2=[0.25, 0.27, 0.3])
    floor_mat = spec.add_material(name="floor_mat", texrepeat=[8, 8])
    floor_mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = floor_tex.name
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, pos=[0, 0, -bench.height_m],
                            size=[4, 4, 0.1], material="floor_mat", contype=WORLD_CONTYPE,
                            conaffinity=WORLD_CONAFFINITY)
    _static_box(spec.worldbody, "bench", (bench.center_x_m, bench.center_y_m, -bench.thickness_m / 2),
                (bench.size_x_m / 2, bench.size_y_m / 2, bench.thickness_m / 2), (0.62, 0.55, 0.45, 1), friction=0.6)


def _add_conveyor(spec: mujoco.MjSpec, scene: SceneConfig) -> None:
    """The conveyor (static) with the ArUco marker at the pick station."""
    conv = scene.conveyor
    texture_rgb = marker_texture(conv.marker_dictionary, conv.marker_id)
    tex = spec.add_texture(name="aruco_tex", type=mujoco.mjtTexture.mjTEXTURE_2D, width=texture_rgb.shape[1],
                           height=texture_rgb.shape[0], nchannel=3)
    tex.data = texture_rgb.tobytes()
    marker_mat = spec.add_material(name="aruco_mat")
    marker_mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "aruco_tex"
    conveyor = spec.worldbody.add_body(name=CONVEYOR_BODY, pos=[conv.pick_x_m, conv.pick_y_m, 0.0],
                                       quat=yaw_quat(conv.yaw_rad))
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


def _add_box(spec: mujoco.MjSpec, scene: SceneConfig) -> None:
    """The box, free to be pushed and moved: a floor and four walls, its mass spread by volume, and B."""
    box = scene.box
    length, width, t_wall, t_floor, h_wall = (box.inner_length_m, box.inner_width_m, box.wall_thickness_m,
                                              box.floor_thickness_m, box.wall_height_m)
    box_body = spec.worldbody.add_body(name=BOX_BODY, pos=[box.center_x_m, box.center_y_m, 0.0],
                                       quat=yaw_quat(box.yaw_rad))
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


__all__ = ["BOX_BODY", "BOX_FRAME_SITE", "CAMERA_NAME", "CARRY_WELD_PREFIX", "CONVEYOR_BODY", "HUMAN_CONAFFINITY",
           "HUMAN_CONTYPE", "HUMAN_FOREARM", "HUMAN_HAND", "MARKER_GEOM", "PICK_SITE", "WORLD_CONAFFINITY",
           "WORLD_CONTYPE", "build_scene_spec", "yaw_quat"]

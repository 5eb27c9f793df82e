"""What a valid scenario file can still ask that cannot work, refused before anything is simulated.

The pydantic models check each value on its own; these checks look at the cell as a whole, with the
robot's and the camera's geometry:

- reach: every TCP position the task will command over the box and the pick station, with the hand
  pointing down (the flange :data:`~cobot_fill.franka.HAND_TCP_OFFSET` above the TCP), within the Panda's
  :data:`PANDA_REACH_M` of joint 2 (0.333 m above the base);
- view: the box's rim and the ArUco marker inside the top camera's image (the box detector needs all four
  corners, the marker all of its own);
- resolution: grid cells at most a third of the item (``perception.grid_resolution_m``), the presence
  monitor's frames no larger than the camera's;
- the human's script: cells inside the box's item grid, points inside the box, the box moved to a pose
  that is on the bench, in reach and in view, robot bodies that exist in ``models/panda/panda.xml``.

:func:`check_scenario` raises :class:`~cobot_fill.config.ConfigError` naming each key and the reason.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ElementTree
from functools import cache

import numpy as np

from cobot_fill import franka
from cobot_fill.config import ConfigError
from cobot_fill.config.models import ItemKind, ScenarioConfig, grasp_depth_m
from cobot_fill.paths import panda_model_path
from cobot_fill.perception.camera import CameraModel
from cobot_fill.sim.aruco import quiet_zone_scale
from cobot_fill.strategy import BoxGeometry, item_cells
from cobot_fill.task.primitives import tcp_height_above_item_bottom

#: The Panda's maximum reach, measured from joint 2 (Franka's datasheet: 855 mm) [m].
PANDA_REACH_M = 0.855
#: Joint 2's height above the robot base [m] (the DH table's d1).
JOINT2_Z_M = franka.DH_TABLE[0][1]
#: The highest the TCP goes above an item's grasp point (approach and lift over the box) [m].
APPROACH_M = 0.10
#: Pixels of margin the image must keep around what has to be seen.
IMAGE_MARGIN_PX = 2.0


@cache
def robot_body_names() -> frozenset[str]:
    """Every body of the robot model (``models/panda/panda.xml``)."""
    return frozenset(b.get("name") for b in ElementTree.parse(panda_model_path()).iter("body") if b.get("name"))


def top_camera(config: ScenarioConfig) -> CameraModel:
    """The top camera as perception models it: straight down from (x, y, height), OpenCV axes
    (x along R's x, y along R's -y, z down)."""
    cam = config.scene.camera
    pose = np.eye(4)
    pose[:3, :3] = np.diag([1.0, -1.0, -1.0])
    pose[:3, 3] = (cam.x_m, cam.y_m, cam.height_m)
    return CameraModel.from_fovy(cam.fovy_deg, cam.width_px, cam.height_px, pose)


def _farthest(points: np.ndarray) -> tuple[float, np.ndarray]:
    """(distance from joint 2 of the farthest flange, its TCP point) for TCP points (N x 3), hand down."""
    flanges = points + [0.0, 0.0, franka.HAND_TCP_OFFSET]
    distances = np.linalg.norm(flanges - [0.0, 0.0, JOINT2_Z_M], axis=1)
    k = int(np.argmax(distances))
    return float(distances[k]), points[k]


def _depth(config: ScenarioConfig, kind: ItemKind) -> float:
    return grasp_depth_m(kind.height, config.gripper.grasp_depth_m, config.fingertips_clear_m)


def _box_problems(config: ScenarioConfig, key: str, center_xy, yaw: float, camera: CameraModel) -> list[str]:
    box, items = config.scene.box, config.scene.items
    geometry = BoxGeometry.from_config(box)
    box_in_robot = geometry.pose_in_robot(center_xy, yaw)
    problems = []
    # Where item centres can be: the inner floor inset by the narrowest item's half width.
    r = min(kind.width_m for kind in items.item_kinds) / 2
    corners = BoxGeometry.to_robot(geometry.corners_xy(-r), box_in_robot)
    heights = []
    for kind in items.item_kinds:
        grasp_z = box.floor_thickness_m + tcp_height_above_item_bottom(kind.height, _depth(config, kind))
        over = max(config.stack_height_m, box.wall_height_m)  # the held item passes over this
        heights += [grasp_z, grasp_z + over + config.task.clearance_m + APPROACH_M]
    tcp = np.vstack([np.column_stack([corners, np.full(4, z)]) for z in heights])
    distance, point = _farthest(tcp)
    if distance > PANDA_REACH_M:
        problems.append(f"{key}: the box's corner at ({point[0]:.3f}, {point[1]:.3f}) m is out of the arm's reach "
                        f"(the flange would be {distance:.3f} m from joint 2; the Panda reaches {PANDA_REACH_M} m)")
    # The rim's outer corners at the wall top must be in the image.
    rim_xy = BoxGeometry.to_robot(geometry.corners_xy(box.wall_thickness_m), box_in_robot)
    rim = np.column_stack([rim_xy, np.full(4, box.floor_thickness_m + box.wall_height_m)])
    outside = _outside_image(camera, rim)
    if outside is not None:
        problems.append(f"{key}: the box's rim corner at ({outside[0]:.3f}, {outside[1]:.3f}) m is outside the "
                        f"camera's view (scene.camera)")
    return problems


def _outside_image(camera: CameraModel, points: np.ndarray) -> np.ndarray | None:
    """The first point (in R) that projects outside the image (or behind the camera), or None."""
    pixels = camera.project(points)
    for point, (u, v) in zip(points, pixels, strict=True):
        if not (np.isfinite(u) and np.isfinite(v) and IMAGE_MARGIN_PX <= u <= camera.width_px - 1 - IMAGE_MARGIN_PX
                and IMAGE_MARGIN_PX <= v <= camera.height_px - 1 - IMAGE_MARGIN_PX):
            return point
    return None


def _conveyor_problems(config: ScenarioConfig, camera: CameraModel) -> list[str]:
    conv, items = config.scene.conveyor, config.scene.items
    problems = []
    grasps = [(conv.height_m + tcp_height_above_item_bottom(kind.height, _depth(config, kind)), kind.height)
              for kind in items.item_kinds]
    pick = np.array([[conv.pick_x_m, conv.pick_y_m, z] for grasp_z, height in grasps
                     for z in (grasp_z, grasp_z + height + APPROACH_M)])
    distance, _ = _farthest(pick)
    if distance > PANDA_REACH_M:
        problems.append(f"scene.conveyor: the pick station at ({conv.pick_x_m:.3f}, {conv.pick_y_m:.3f}) m is out of "
                        f"the arm's reach (the flange would be {distance:.3f} m from joint 2; the Panda reaches "
                        f"{PANDA_REACH_M} m)")
    c, s = math.cos(conv.yaw_rad), math.sin(conv.yaw_rad)
    center = np.array([conv.pick_x_m + c * conv.marker_offset_m, conv.pick_y_m + s * conv.marker_offset_m])
    half = 0.5 * conv.marker_size_m * quiet_zone_scale(conv.marker_dictionary)
    square = np.array([[-half, -half], [half, -half], [half, half], [-half, half]]) @ np.array([[c, s], [-s, c]])
    marker = np.column_stack([square + center, np.full(4, conv.height_m)])
    outside = _outside_image(camera, marker)
    if outside is not None:
        problems.append(f"scene.conveyor: the ArUco marker's corner at ({outside[0]:.3f}, {outside[1]:.3f}) m is "
                        f"outside the camera's view (scene.camera)")
    return problems


def _human_problems(config: ScenarioConfig, camera: CameraModel) -> list[str]:
    human, box = config.human, config.scene.box
    if not human.enabled:
        return []
    geometry = BoxGeometry.from_config(box)
    rows, cols = item_cells(*geometry.size_xy, config.scene.items.item_kinds[0].length_m,
                            config.perception.grid_resolution_m)
    problems = []
    bodies = robot_body_names()
    for k, action in enumerate(human.actions):
        key = f"human.actions[{k}]"
        if action.cell is not None and not (0 <= action.cell[0] < rows and 0 <= action.cell[1] < cols):
            problems.append(f"{key}.cell: {action.action} at cell {tuple(action.cell)} is outside the box's "
                            f"{rows} x {cols} item cells (row < {rows}, col < {cols})")
        for name in ("from_xy_m", "to_xy_m"):
            xy = getattr(action, name)
            if action.action == "move_item" and xy is not None and not geometry.contains(xy):
                problems.append(f"{key}.{name}: ({xy[0]}, {xy[1]}) m is outside the box's inner floor "
                                f"({box.inner_length_m} x {box.inner_width_m} m, in B)")
        if action.action == "move_box" and action.to_xy_m is not None:
            yaw = box.yaw_rad if action.to_yaw_rad is None else action.to_yaw_rad
            if not config.scene.bench.holds_box(box, action.to_xy_m):
                problems.append(f"{key}.to_xy_m: the moved box would not fit on the bench")
            problems += _box_problems(config, f"{key}.to_xy_m", action.to_xy_m, yaw, camera)
        if action.action == "reach_to_robot" and action.robot_body not in bodies:
            problems.append(f"{key}.robot_body: {action.robot_body!r} is not a body of the robot "
                            f"(one of {', '.join(sorted(bodies))})")
    return problems


def scenario_problems(config: ScenarioConfig) -> list[str]:
    """Every reason the scenario cannot work, one line each naming the key (empty: none found)."""
    scene = config.scene
    camera = top_camera(config)
    problems = _box_problems(config, "scene.box", (scene.box.center_x_m, scene.box.center_y_m), scene.box.yaw_rad,
                             camera)
    problems += _conveyor_problems(config, camera)
    smallest = min(kind.width_m for kind in scene.items.item_kinds)
    if config.perception.grid_resolution_m > smallest / 3 + 1e-12:
        problems.append(f"perception.grid_resolution_m: {config.perception.grid_resolution_m} m is coarser than a "
                        f"third of the narrowest item's {smallest} m footprint: Alg. 1 cannot place it")
    width, height = config.safety.monitor_resolution_px
    if config.safety.monitor and (width > scene.camera.width_px or height > scene.camera.height_px):
        problems.append(f"safety.monitor_resolution_px: {width} x {height} is larger than the camera's "
                        f"{scene.camera.width_px} x {scene.camera.height_px} (the monitor downscales its stream)")
    return problems + _human_problems(config, camera)


def check_scenario(config: ScenarioConfig) -> ScenarioConfig:
    """``config`` if it can work; else :class:`ConfigError` with every problem (see the module docstring)."""
    problems = scenario_problems(config)
    if problems:
        raise ConfigError("cannot work: " + "; ".join(problems))
    return config


__all__ = ["PANDA_REACH_M", "check_scenario", "robot_body_names", "scenario_problems", "top_camera"]

"""What every perception evaluation shares: the scene's config with the robot parked out of the camera's
view, fresh frames, frames over time, and the ground truth of the conveyor's and the box's poses.

In these scenes the robot is parked with its arm turned away (joint 1 at 2.5 rad) so that it does not
hide the bench; occlusion by the arm is the task's business.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from cobot_fill.config import ScenarioConfig, parse_scenario
from cobot_fill.sim import World
from cobot_fill.sim.scene import yaw_quat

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

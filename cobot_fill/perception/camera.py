"""The pinhole RGB-D camera as perception sees it: intrinsics, extrinsics T_C^R, frames, deprojection.

Frames: the camera frame C follows OpenCV (x right, y down, z forward); ``camera_in_robot`` is T_C^R.
Pixel (u, v) has its centre at integer coordinates (OpenCV's convention), so a W x H image's principal
point is ((W - 1) / 2, (H - 1) / 2) for a centred optical axis. Depth is metric distance along the
optical axis (z_C) [m]; 0 marks a missing pixel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from cobot_fill.strategy.box import BoxGeometry


@dataclass(frozen=True)
class CameraModel:
    """Intrinsics (3x3 K), resolution, and the camera's pose in R (4x4 T_C^R)."""

    intrinsics: NDArray[np.float64]
    width_px: int
    height_px: int
    camera_in_robot: NDArray[np.float64]
    _rays: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    _height_scale: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        k = self.intrinsics
        u, v = np.meshgrid(np.arange(self.width_px, dtype=float), np.arange(self.height_px, dtype=float))
        rays = np.stack([(u - k[0, 2]) / k[0, 0], (v - k[1, 2]) / k[1, 1], np.ones_like(u)], axis=-1)
        object.__setattr__(self, "_rays", rays)
        object.__setattr__(self, "_height_scale", rays @ self.camera_in_robot[2, :3])

    @classmethod
    def from_fovy(cls, fovy_deg: float, width_px: int, height_px: int,
                  camera_in_robot: NDArray[np.float64]) -> CameraModel:
        """Square pixels and a centred principal point from a vertical field of view (MuJoCo's ``fovy``)."""
        focal = 0.5 * height_px / math.tan(math.radians(fovy_deg) / 2)
        k = np.array([[focal, 0.0, (width_px - 1) / 2], [0.0, focal, (height_px - 1) / 2], [0.0, 0.0, 1.0]])
        return cls(k, width_px, height_px, np.array(camera_in_robot, dtype=float))

    @property
    def rays(self) -> NDArray[np.float64]:
        """(H, W, 3): for each pixel, the point at depth 1 in C."""
        return self._rays

    def deproject(self, depth: NDArray[np.float32], mask: NDArray[np.bool_] | None = None) -> NDArray[np.float64]:
        """Points in R (N x 3) [m] of the valid depth pixels (depth > 0), optionally only where ``mask``."""
        valid = depth > 0.0
        if mask is not None:
            valid &= mask
        points_c = self._rays[valid] * depth[valid][:, None]
        rotation, translation = self.camera_in_robot[:3, :3], self.camera_in_robot[:3, 3]
        return points_c @ rotation.T + translation

    def height_image(self, depth: NDArray[np.float32]) -> NDArray[np.float64]:
        """(H, W) z coordinate in R of every pixel (NaN where depth is missing): the cheap first pass of a
        pass-through filter on height."""
        z = self._height_scale * depth + self.camera_in_robot[2, 3]
        return np.where(depth > 0.0, z, np.nan)

    def project(self, points_robot: NDArray[np.float64]) -> NDArray[np.float64]:
        """Pixel coordinates (N x 2) of points in R (N x 3); points behind the camera give NaN."""
        points = np.atleast_2d(points_robot)
        rotation, translation = self.camera_in_robot[:3, :3], self.camera_in_robot[:3, 3]
        points_c = (points - translation) @ rotation
        z = np.where(points_c[:, 2] > 0, points_c[:, 2], np.nan)
        k = self.intrinsics
        return np.column_stack([k[0, 0] * points_c[:, 0] / z + k[0, 2], k[1, 1] * points_c[:, 1] / z + k[1, 2]])


def box_image_region(camera: CameraModel, box_in_robot: NDArray[np.float64], box: BoxGeometry,
                     height_m: float) -> tuple[slice, slice] | None:
    """(rows, cols) of the image rectangle that holds the inner floor of ``box`` at ``box_in_robot`` (T_B^R)
    up to ``height_m`` above it: the bounding rectangle of the projected corners; None when a corner is
    behind the camera."""
    length, width = box.size_xy
    corners = np.array([[x, y, z] for x in (0.0, length) for y in (0.0, width) for z in (0.0, height_m)])
    pixels = camera.project(BoxGeometry.to_robot(corners, box_in_robot))
    if not np.all(np.isfinite(pixels)):
        return None
    u0, v0 = np.maximum(np.floor(pixels.min(axis=0)).astype(int), 0)
    u1 = min(int(np.ceil(pixels[:, 0].max())) + 1, camera.width_px)
    v1 = min(int(np.ceil(pixels[:, 1].max())) + 1, camera.height_px)
    return slice(int(v0), int(v1)), slice(int(u0), int(u1))


@dataclass(frozen=True)
class RGBDFrame:
    """One frame: RGB (H, W, 3) uint8, depth (H, W) float32 [m] (0 = missing), the sim time the scene was
    captured at [s], and the camera."""

    rgb: NDArray[np.uint8]
    depth: NDArray[np.float32]
    time_s: float
    camera: CameraModel

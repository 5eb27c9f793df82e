"""The item waiting at the pick station, measured from one depth frame: its shape (circle or rectangle),
size, height, centre and, for a rectangle, its yaw.

The pick pose P (from the ArUco marker: origin on the belt surface at the station, z up, x along the
belt's travel) gives the belt's plane. The depth pixels within ``search_radius_m`` of the station and
between ``min_height_m`` and ``max_height_m`` above the belt are the item; the ones within
``top_band_m`` of its top (the 95th percentile of their heights) are its top face. On those points, in
P's plane:

- **Shape.** The ratio of the points' convex hull to their minimum-area rectangle: about 1 for a
  rectangle, pi / 4 for a circle; above ``rectangle_fill`` (0.9) it is a rectangle.
- **Yaw.** A rectangle's long axis: the principal axis of the points' second moments when the sides'
  ratio exceeds 1.5 (moments 2.25 apart); else the fourth-order moment: for a rectangle of half sides
  a, b turned by theta, mean((x + iy)^4) = ((a^4 + b^4) / 5 - (2/3) a^2 b^2) e^(4i theta), negative up to
  a ratio of sqrt(3), which gives its sides modulo a quarter turn where the second moments cannot (a
  square's are equal in every direction, and the few side pixels the camera sees along two adjacent
  sides turn a near-square's principal axes by degrees). Both are taken on the top face eroded by one
  pixel in the image, which takes off that sliver of side pixels (up to 2 degrees on a 10 x 6 cm carton
  seen from the side) evenly all round. Given in (-pi/2, pi/2] about R's z (a carton is symmetric
  under a half turn).
- **Size.** From the second moments, which the pixels sample without bias: a uniform rectangle of side
  L has variance L^2 / 12 along it, a disc of radius r has r^2 / 4 along any axis.
- **Centre** the points' mean, **height** the median of the top face's heights.
- **Lying.** An item lying on a curved side (a cylinder fallen over) shows a top face that is only a strip
  along its axis: fewer than ``curved_top_fraction`` (0.7) of the pixels above the plane are within the top
  band (a flat top seen from above is 0.85 and more, the rest the sides' sliver). Its axis is then the
  strip's long axis, its sizes and centre those of every pixel above the plane, and the fingers close along
  the axis, on its flat ends (``BeltItem.lying``).

:func:`match_kind` then names the catalogue kind (config) the measurement is, within a tolerance.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np
from numpy.typing import NDArray

from cobot_fill.perception.camera import RGBDFrame

#: Second moments further apart than this (sides 1.5 apart) give a rectangle's axis; closer, the fourth do.
ELONGATED_MOMENT_RATIO = 2.25


@dataclass(frozen=True)
class BeltItem:
    """An item measured at the pick station: shape, length >= width and height [m], the centre of its top
    face in R [m] (3,), the yaw of its length about R's z [rad] (0 for a circle), and how many depth
    pixels its top face had."""

    shape: Literal["circle", "rectangle"]
    length_m: float
    width_m: float
    height_m: float
    top_center_in_robot: NDArray[np.float64]
    yaw_rad: float
    pixels: int
    lying: bool = False
    """It lies on a curved side (a cylinder on its side: its top face is a strip along its axis, the module's
    "Lying"): ``width_m`` is then its extent along that axis, where the fingers close on its flat ends, and
    may exceed ``length_m``, its extent across (a diameter); ``yaw_rad`` is that of the across direction."""


class BeltItemDetector:
    """Measures the item at the pick station from a depth frame and the pick pose (see the module)."""

    def __init__(self, *, search_radius_m: float = 0.10, min_height_m: float = 0.015, max_height_m: float = 0.20,
                 top_band_m: float = 0.005, rectangle_fill: float = 0.9, min_pixels: int = 60,
                 curved_top_fraction: float = 0.7) -> None:
        if not (0.0 < min_height_m < max_height_m):
            raise ValueError(f"need 0 < min_height_m < max_height_m, got {min_height_m}, {max_height_m}")
        if not (math.pi / 4 < rectangle_fill < 1.0):
            raise ValueError(f"rectangle_fill must lie between pi/4 and 1, got {rectangle_fill}")
        self.search_radius = search_radius_m
        self.min_height = min_height_m
        self.max_height = max_height_m
        self.top_band = top_band_m
        self.rectangle_fill = rectangle_fill
        self.min_pixels = min_pixels
        self.curved_top_fraction = curved_top_fraction

    def _roi(self, frame: RGBDFrame, pick_in_robot: NDArray[np.float64]) -> tuple[slice, slice]:
        """The image rectangle that holds the search square around the station, up to ``max_height``."""
        r = self.search_radius
        corners = np.array([[x, y, z, 1.0] for x in (-r, r) for y in (-r, r) for z in (0.0, self.max_height)])
        pixels = frame.camera.project((corners @ pick_in_robot.T)[:, :3])
        height, width = frame.depth.shape
        u0, v0 = np.floor(np.nanmin(pixels, axis=0)).astype(int)
        u1, v1 = np.ceil(np.nanmax(pixels, axis=0)).astype(int)
        return slice(max(v0, 0), min(v1 + 1, height)), slice(max(u0, 0), min(u1 + 1, width))

    def detect(self, frame: RGBDFrame, pick_in_robot: NDArray[np.float64], *,
               upstream_m: float | None = None) -> BeltItem | None:
        """The item at the station, or None when fewer than ``min_pixels`` of its top face are seen.
        ``upstream_m``: only the pixels less than that upstream of the station (P's x above -``upstream_m``),
        to leave out an item touching the station's from behind."""
        rows, cols = self._roi(frame, pick_in_robot)
        depth = frame.depth[rows, cols]
        valid = depth > 0.0
        camera = frame.camera.camera_in_robot
        # Every pixel of the region in P (an image of points: the top face's outline is eroded in it).
        to_p = pick_in_robot[:3, :3].T @ camera[:3, :3]
        local = (frame.camera.rays[rows, cols] * depth[..., None]) @ to_p.T + pick_in_robot[:3, :3].T @ (
            camera[:3, 3] - pick_in_robot[:3, 3])
        near = valid & (np.hypot(local[..., 0], local[..., 1]) <= self.search_radius) & (
            local[..., 2] > self.min_height) & (local[..., 2] < self.max_height)
        if upstream_m is not None:
            near &= local[..., 0] > -upstream_m
        if int(near.sum()) < self.min_pixels:
            return None
        top_z = float(np.percentile(local[..., 2][near], 95))
        top_mask = near & (local[..., 2] > top_z - self.top_band)
        top = local[top_mask]
        if len(top) < self.min_pixels:
            return None
        if len(top) < self.curved_top_fraction * int(near.sum()):
            return self._lying(local[near], top, pick_in_robot)
        # The camera sees a sliver of the item's sides along the two sides that face it, at the top
        # face's height within the band: one pixel of erosion takes it off, evenly all round.
        # (The noise drops pixels out of the band here and there: those holes are closed first.)
        kernel = np.ones((3, 3), np.uint8)
        closed = cv2.morphologyEx(top_mask.astype(np.uint8), cv2.MORPH_CLOSE, kernel)
        inner = cv2.erode(closed, kernel).astype(bool) & top_mask
        inner_xy = local[inner][:, :2] if int(inner.sum()) >= self.min_pixels else top[:, :2]
        xy = top[:, :2]
        center = xy.mean(axis=0)
        centred = xy - center
        covariance = centred.T @ centred / len(centred)
        eigenvalues = np.linalg.eigvalsh(covariance)  # ascending
        hull_area = float(cv2.contourArea(cv2.convexHull(xy.astype(np.float32))))
        (_, _), (side_a, side_b), _ = cv2.minAreaRect(xy.astype(np.float32))
        fill = hull_area / max(side_a * side_b, 1e-12)
        height = float(np.median(top[:, 2]))
        if fill < self.rectangle_fill:
            diameter = 2.0 * math.sqrt(2.0 * float(eigenvalues.sum()))
            shape, length, width, yaw_p = "circle", diameter, diameter, 0.0
        else:
            inner_centred = inner_xy - inner_xy.mean(axis=0)
            if eigenvalues[1] > ELONGATED_MOMENT_RATIO * eigenvalues[0]:
                axis = np.linalg.eigh(inner_centred.T @ inner_centred)[1][:, 1]
                yaw_p = math.atan2(axis[1], axis[0])
            else:  # nearly square: the second moments do not say which way it lies; the fourth do
                z = inner_centred[:, 0] + 1j * inner_centred[:, 1]
                yaw_p = float(np.angle(-np.mean(z ** 4))) / 4
            c, s = math.cos(yaw_p), math.sin(yaw_p)
            along = centred @ np.array([c, s])
            across = centred @ np.array([-s, c])
            length, width = math.sqrt(12.0 * float(along.var())), math.sqrt(12.0 * float(across.var()))
            if width > length:
                length, width, yaw_p = width, length, yaw_p + math.pi / 2
            shape = "rectangle"
        center_r = pick_in_robot[:3, :3] @ np.array([center[0], center[1], height]) + pick_in_robot[:3, 3]
        yaw = 0.0
        if shape == "rectangle":
            x_axis = pick_in_robot[:3, :3] @ np.array([math.cos(yaw_p), math.sin(yaw_p), 0.0])
            yaw = wrap_half_turn(math.atan2(x_axis[1], x_axis[0]))
        return BeltItem(shape, length, width, height, center_r, yaw, len(top))


    @staticmethod
    def _lying(outline: NDArray[np.float64], top: NDArray[np.float64], pick_in_robot: NDArray[np.float64]) -> BeltItem:
        """An item on a curved side (the module's "Lying"): ``outline`` every point above the plane, ``top``
        those of the top band, both in P."""
        strip = top[:, :2] - top[:, :2].mean(axis=0)
        axis = np.linalg.eigh(strip.T @ strip)[1][:, 1]  # the strip's long axis: the item's axis
        xy = outline[:, :2]
        center = xy.mean(axis=0)
        centred = xy - center
        across_axis = np.array([-axis[1], axis[0]])
        along = math.sqrt(12.0 * float((centred @ axis).var()))
        across = math.sqrt(12.0 * float((centred @ across_axis).var()))
        height = float(np.median(top[:, 2]))
        center_r = pick_in_robot[:3, :3] @ np.array([center[0], center[1], height]) + pick_in_robot[:3, 3]
        across_r = pick_in_robot[:3, :3] @ np.array([across_axis[0], across_axis[1], 0.0])
        yaw = wrap_half_turn(math.atan2(across_r[1], across_r[0]))
        return BeltItem("rectangle", across, along, height, center_r, yaw, len(top), lying=True)


def wrap_half_turn(angle: float) -> float:
    """``angle`` [rad] in (-pi/2, pi/2] (a rectangle's yaw is defined modulo a half turn)."""
    wrapped = math.remainder(angle, math.pi)
    return math.pi / 2 if math.isclose(wrapped, -math.pi / 2, abs_tol=1e-12) else wrapped


@dataclass(frozen=True)
class KindSize:
    """A catalogue kind as the matcher sees it: outline, length >= width and height [m]."""

    shape: Literal["circle", "rectangle"]
    length_m: float
    width_m: float
    height_m: float


def match_kind(item: BeltItem, kinds: Sequence[KindSize], *, tolerance_m: float = 0.006) -> int | None:
    """The index of the kind of ``kinds`` with the item's shape whose length, width and height all lie
    within ``tolerance_m`` of the measurement, the nearest (largest deviation smallest) if several; None
    when none does."""
    best, best_error = None, math.inf
    for index, kind in enumerate(kinds):
        if kind.shape != item.shape:
            continue
        error = max(abs(item.length_m - kind.length_m), abs(item.width_m - kind.width_m),
                    abs(item.height_m - kind.height_m))
        if error <= tolerance_m and error < best_error:
            best, best_error = index, error
    return best


__all__ = ["BeltItem", "BeltItemDetector", "KindSize", "match_kind", "wrap_half_turn"]

"""Item detection (paper 3.1): circles in the box's RGB image, mapped to 3D with depth and into B.

Behind :class:`ItemDetector` (a small protocol) so another shape can be added. :class:`CircleDetector`:
grey image of the box region (a mask from the box pose), Gaussian blur, Canny edges, and OpenCV's Hough
gradient method (which runs its own Canny with ``canny_high`` as the upper threshold) with the radius
range the known item size and the camera distance give. Hough centres are good to a few millimetres;
each is then refined on the depth image: the pixels of items' flat tops (at the item height above the
floor) form discs; the pixels deeper than r/2 inside them (distance transform) form a smaller concentric
disc per item that touching neighbours do not share, and its centroid, deprojected into B, is the
item's centre. Circles with no item-sized core under them (a pattern on the floor, a gap between items)
are rejected; an item-sized core that no circle claimed (Hough misses some circles against a wall's
shadow) is reported too, so the depth completes what the RGB pipeline misses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import cv2
import numpy as np
from numpy.typing import NDArray

from cobot_fill.perception.camera import RGBDFrame


@dataclass(frozen=True)
class DetectedItem:
    """An item: centre (x, y) in B [m], its radius [m], and its top centre in R [m]."""

    center_xy: tuple[float, float]
    radius_m: float
    top_in_robot: tuple[float, float, float]
    pixel: tuple[float, float]


class ItemDetector(Protocol):
    def detect(self, frame: RGBDFrame, box_in_robot: NDArray[np.float64]) -> list[DetectedItem]: ...


class CircleDetector:
    """Circular items of known diameter and height in a box of known inner size."""

    def __init__(self, *, diameter_m: float, height_m: float, inner_length_m: float, inner_width_m: float,
                 canny_low: int = 30, canny_high: int = 90, accumulator: int = 10, height_tolerance_m: float = 0.015,
                 top_tolerance_m: float = 0.0035,
                 radius_tolerance: float = 0.2) -> None:
        self.radius = diameter_m / 2
        self.height = height_m
        self.length = inner_length_m
        self.width = inner_width_m
        self.canny_low = canny_low
        self.canny_high = canny_high
        self.accumulator = accumulator
        self.height_tolerance = height_tolerance_m
        self.top_tolerance = top_tolerance_m
        self.radius_tolerance = radius_tolerance
        self.last_edges: NDArray[np.uint8] | None = None
        """The Canny edge image of the last call (for display)."""

    def region_mask(self, frame: RGBDFrame, box_in_robot: NDArray[np.float64]) -> NDArray[np.uint8]:
        """The inner floor rectangle projected at the items' top height, as an image mask."""
        corners_b = np.array([[0, 0, self.height, 1], [self.length, 0, self.height, 1],
                              [self.length, self.width, self.height, 1], [0, self.width, self.height, 1]]).T
        corners_r = (box_in_robot @ corners_b)[:3].T
        pixels = frame.camera.project(corners_r)
        mask = np.zeros(frame.depth.shape, dtype=np.uint8)
        if np.all(np.isfinite(pixels)):
            cv2.fillConvexPoly(mask, np.round(pixels).astype(np.int32), 255)
        return mask

    def detect(self, frame: RGBDFrame, box_in_robot: NDArray[np.float64]) -> list[DetectedItem]:
        camera = frame.camera
        mask = self.region_mask(frame, box_in_robot)
        ys, xs = np.nonzero(mask)
        if xs.size == 0:
            return []
        x0, x1, y0, y1 = xs.min(), xs.max() + 1, ys.min(), ys.max() + 1
        gray = cv2.cvtColor(frame.rgb[y0:y1, x0:x1], cv2.COLOR_RGB2GRAY)
        gray = cv2.GaussianBlur(gray, (5, 5), 1.0)
        self.last_edges = cv2.Canny(gray, self.canny_low, self.canny_high)
        top_z_b = self.height
        top_center_r = box_in_robot @ np.array([self.length / 2, self.width / 2, top_z_b, 1.0])
        distance = float((np.linalg.inv(camera.camera_in_robot) @ top_center_r)[2])
        radius_px = camera.intrinsics[0, 0] * self.radius / distance
        circles = cv2.HoughCircles(gray, cv2.HOUGH_GRADIENT, dp=1, minDist=1.6 * radius_px, param1=self.canny_high,
                                   param2=self.accumulator,
                                   minRadius=int(math.floor(radius_px * (1 - self.radius_tolerance))),
                                   maxRadius=int(math.ceil(radius_px * (1 + self.radius_tolerance))))
        # Which pixels of the region are item tops (at the item height above the floor, in B).
        box_from_camera = np.linalg.inv(box_in_robot) @ camera.camera_in_robot
        depth = frame.depth[y0:y1, x0:x1]
        local = (camera.rays[y0:y1, x0:x1] * depth[..., None]) @ box_from_camera[:3, :3].T + box_from_camera[:3, 3]
        top = (depth > 0) & (mask[y0:y1, x0:x1] > 0) & (np.abs(local[..., 2] - self.height) < self.top_tolerance)
        top = cv2.morphologyEx(top.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))
        # Distance to the nearest non-top pixel: the core (distance >= r/2) of each top disc is a smaller
        # concentric disc that touching neighbours do not share.
        distance = cv2.distanceTransform(top, cv2.DIST_L2, 5)
        core = distance >= 0.5 * radius_px
        count, labels, stats, _ = cv2.connectedComponentsWithStats(core.astype(np.uint8), connectivity=8)
        expected_area = math.pi * (0.5 * radius_px) ** 2
        plausible = {label for label in range(1, count)
                     if 0.4 * expected_area <= stats[label, cv2.CC_STAT_AREA] <= 1.6 * expected_area}
        claimed: dict[int, tuple[float, float, float]] = {}  # core label -> (u, v, r) of its Hough circle
        r_search = int(math.ceil(0.5 * radius_px))
        for u_local, v_local, r_px in circles[0] if circles is not None else []:
            iu, iv = int(round(u_local)), int(round(v_local))
            window = labels[max(iv - r_search, 0):iv + r_search + 1, max(iu - r_search, 0):iu + r_search + 1]
            found = [label for label in np.unique(window[window > 0]) if label in plausible]
            if len(found) == 1 and found[0] not in claimed:
                claimed[int(found[0])] = (float(u_local), float(v_local), float(r_px))
        # Completion: an item-sized core that no circle claimed (a circle Hough missed, e.g. against a
        # wall's shadow) is an item too; its circle is the core's own.
        for label in sorted(plausible - set(claimed)):
            v_mean, u_mean = np.argwhere(labels == label).mean(axis=0)
            claimed[label] = (float(u_mean), float(v_mean), float(radius_px))
        items = []
        for label, (u_local, v_local, r_px) in sorted(claimed.items()):
            pixels = (labels == label) & (depth > 0)  # the closing filled holes: skip missing depth
            if pixels.sum() < 5:
                continue
            center = local[pixels][:, :2].mean(axis=0)
            if not (0.0 <= center[0] <= self.length and 0.0 <= center[1] <= self.width):
                continue
            top_r = box_in_robot @ np.array([center[0], center[1], self.height, 1.0])
            items.append(DetectedItem((float(center[0]), float(center[1])), float(r_px * self.radius / radius_px),
                                      (float(top_r[0]), float(top_r[1]), float(top_r[2])),
                                      (float(u_local + x0), float(v_local + y0))))
        return items

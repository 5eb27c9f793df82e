"""Box detection (paper 3.1): the box's pose from the depth cloud, by its geometry (no markers).

1. Pass-through filter on the height above the bench: keep the points of the walls' rim, a band of
   +-5 mm (3 sigma of the depth noise at the rim) around the known wall-top height (the floor, the tops
   of the contents and anything tall — the arm, a hand — fall out; the few pixels of item sides in the
   band are outliers of the fit).
2. Segmentation: connected components of those pixels in the image (after a small closing).
3. Per cluster: the centre and axes of its xy points' smallest enclosing rectangle, refined by a robust (Huber)
   least-squares fit of the rim's rectangle (known size) to the points, so a partly occluded rim does
   not bias the centre.
   When more than 30 % of a cluster's points lie further inside than the band a wall thick (and 4 mm)
   inside its enclosing rectangle, or most lie off the fitted rim, items whose tops stand as high as the
   rim have joined it in the height band: the rim is fitted on that band alone.
4. Four candidate outer corners from the known box size; a positive detection only when rim points lie
   near every corner and every corner is inside the image (a box half out of view is no detection). One
   corner may lack them when something stands on it (the depth there reads above the rim's band: an item
   set down on the rim's corner); an empty corner may not.
5. B: at the inner floor corner, x along the long inner side. The rectangle's 180 degree symmetry is
   resolved consistently: yaw in (-pi/2, pi/2] (x pointing away from the robot), or, given the previous
   detection, the choice closest to it, so the corner does not jump between frames.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from cobot_fill.perception.camera import RGBDFrame
from cobot_fill.strategy.box import BoxGeometry


@dataclass(frozen=True)
class BoxDetection:
    """T_B^R (4x4), the box's centre (x, y) and yaw in R, the outer corners (4 x 2) [m], the number of rim
    points and the RMS distance of the rim's inlier points to the fitted rectangle [m]."""

    box_in_robot: NDArray[np.float64]
    center_xy: tuple[float, float]
    yaw_rad: float
    corners_xy: NDArray[np.float64]
    rim_points: int
    fit_rms_m: float


#: How far inside the wall's inner edge the outline's band reaches [m] (the depth noise at the rim, and the
#: corners' rounding in the image).
RIM_BAND_M = 0.004
#: A cluster with more than this fraction of its points further in than the outline's band is a rim filled
#: with items as high as it (an empty rim, or one with items standing above it, has only their sides' few
#: pixels there).
FILLED_FRACTION = 0.3


def _outline_band(xy: NDArray[np.float64], center: NDArray[np.float64], angle_rad: float,
                  half_sides: tuple[float, float], depth_m: float) -> NDArray[np.float64]:
    """The points of ``xy`` within ``depth_m`` inside the edges of the rectangle (``center``, turned by
    ``angle_rad``, ``half_sides``) that encloses them."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    d = xy - center
    qx, qy = np.abs(c * d[:, 0] + s * d[:, 1]), np.abs(-s * d[:, 0] + c * d[:, 1])
    inset = np.minimum(half_sides[0] - qx, half_sides[1] - qy)
    return xy[inset <= depth_m]


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


class BoxDetector:
    """Finds a box of known size standing on the bench (z = 0 of R)."""

    def __init__(self, *, box: BoxGeometry, bench_height_m: float = 0.0, band_below_m: float = 0.005,
                 band_above_m: float = 0.005, corner_radius_m: float = 0.015, min_corner_points: int = 3,
                 max_points: int = 800) -> None:
        """``box``: its inner floor, wall height and thickness and floor thickness (all needed)."""
        missing = [name for name in ("wall_height_m", "wall_thickness_m", "floor_thickness_m")
                   if getattr(box, name) is None]
        if missing:
            raise ValueError(f"the box detector needs the box's {', '.join(missing)}")
        self.box = box
        self.length, self.width = box.size_xy
        self.wall = box.wall_thickness_m
        self.floor = box.floor_thickness_m
        self.top_z = bench_height_m + box.floor_thickness_m + box.wall_height_m
        self.bench_z = bench_height_m
        self.band = (self.top_z - band_below_m, self.top_z + band_above_m)
        self.corner_radius = corner_radius_m
        self.min_corner_points = min_corner_points
        self.max_points = max_points
        self._symmetry = math.pi / 2 if box.is_square else math.pi
        self._rng = np.random.default_rng(0)  # subsampling only; fixed for determinism
        self._fit_missed = False
        self.miss = ""
        """Why the last :meth:`detect` found no box (empty: it found one): what the camera saw instead, the three
        largest clusters in the rim's height band and why each is not the box."""
        self._why = ""

    def detect(self, frame: RGBDFrame, previous: BoxDetection | None = None) -> BoxDetection | None:
        """The box in ``frame``, or None when no cluster has the box's shape."""
        camera = frame.camera
        z = camera.height_image(frame.depth)
        with np.errstate(invalid="ignore"):
            band = (z > self.band[0]) & (z < self.band[1])
        mask = cv2.morphologyEx(band.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))
        count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        band_xy = camera.deproject(frame.depth, band)[:, :2]
        band_labels = labels[band & (frame.depth > 0)]
        best: BoxDetection | None = None
        misses: list[tuple[int, str]] = []
        for label in range(1, count):
            if stats[label, cv2.CC_STAT_AREA] < 50:
                continue
            xy = band_xy[band_labels == label]
            self._why = ""
            detection = self._fit_cluster(xy, frame, previous)
            if detection is not None and (best is None or detection.rim_points > best.rim_points):
                best = detection
            if detection is None:
                misses.append((xy.shape[0], self._why))
        misses.sort(reverse=True)
        self.miss = "" if best is not None else "; ".join(
            f"a cluster of {n} points: {why}" for n, why in misses[:3]) or \
            f"no cluster of 50 pixels in the rim's height band ({int(band.sum())} pixels in it)"
        return best

    def _reject(self, why: str) -> None:
        """A cluster is not the box, because ``why`` (kept for :attr:`miss`)."""
        self._why = why

    def _fit_cluster(self, xy: NDArray[np.float64], frame: RGBDFrame,
                     previous: BoxDetection | None) -> BoxDetection | None:
        outer_a, outer_b = self.length / 2 + self.wall, self.width / 2 + self.wall
        if xy.shape[0] < 100:
            return self._reject("fewer than 100 points")
        # The cluster's smallest enclosing rectangle: the rim's outline, whatever lies inside it. (Its PCA
        # axes are not: the edges of items standing above the rim add points inside it that turn the axes
        # of a nearly square cluster towards its diagonals.)
        (center_x, center_y), (side_0, side_1), angle_deg = cv2.minAreaRect(xy.astype(np.float32))
        center = np.array([center_x, center_y])
        yaw0 = math.radians(angle_deg) + (0.0 if side_0 >= side_1 else math.pi / 2)  # along the longer side
        # Cheap shape gate before the fit: the cluster's extents must be the box's.
        extents = np.sort([side_0, side_1])
        expected = np.sort([2 * outer_a, 2 * outer_b])
        if np.any(extents > 1.3 * expected + 0.03) or np.any(extents < 0.6 * expected):
            return self._reject(f"{extents[1] * 1e3:.0f} x {extents[0] * 1e3:.0f} mm, not the box's "
                                f"{expected[1] * 1e3:.0f} x {expected[0] * 1e3:.0f} mm")
        # The tops of items as high as the rim join it in the height band, inside it: the rim is then the
        # outline's band a wall thick, fitted alone (when much lies further in, or the whole misses the rim).
        band = _outline_band(xy, center, math.radians(angle_deg), (side_0 / 2, side_1 / 2), self.wall + RIM_BAND_M)
        filled = band.shape[0] < (1.0 - FILLED_FRACTION) * xy.shape[0]
        detection = None if filled else self._fit_rim(xy, center, yaw0, extents, frame, previous)
        if detection is not None or not (filled or self._fit_missed):
            return detection
        if band.shape[0] < 100:
            return self._reject(f"{self._why}; fewer than 100 points in its outline's band ({band.shape[0]})")
        return self._fit_rim(band, center, yaw0, extents, frame, previous)

    def _fit_rim(self, xy: NDArray[np.float64], center: NDArray[np.float64], yaw0: float, extents: NDArray[np.float64],
                 frame: RGBDFrame, previous: BoxDetection | None) -> BoxDetection | None:
        """The rim's rectangle fitted to ``xy`` from the enclosing rectangle's ``center`` and ``yaw0``, and its
        acceptance (:attr:`_fit_missed`: too few points on the fitted rim, or the fit too loose)."""
        a, b = self.length / 2 + self.wall / 2, self.width / 2 + self.wall / 2  # rim centre line
        outer_a, outer_b = self.length / 2 + self.wall, self.width / 2 + self.wall
        self._fit_missed = False
        sample = xy if xy.shape[0] <= self.max_points else xy[self._rng.choice(xy.shape[0], self.max_points,
                                                                               replace=False)]

        def residuals(params: NDArray[np.float64]) -> NDArray[np.float64]:
            cx, cy, yaw = params
            c, s = math.cos(yaw), math.sin(yaw)
            dx, dy = sample[:, 0] - cx, sample[:, 1] - cy
            qx, qy = np.abs(c * dx + s * dy), np.abs(-s * dx + c * dy)
            outside = np.hypot(np.maximum(qx - a, 0.0), np.maximum(qy - b, 0.0))
            inside = np.minimum(a - qx, b - qy)
            return np.where((qx > a) | (qy > b), outside, inside)

        best_fit = None
        # The rectangle's longer side is the box's length; a nearly square rim also tries the other axis.
        starts = (yaw0,) if extents[1] > 1.15 * extents[0] else (yaw0, yaw0 + math.pi / 2)
        for yaw_start in starts:
            fit = least_squares(residuals, np.array([center[0], center[1], yaw_start]), loss="huber", f_scale=0.004,
                                x_scale=np.array([0.01, 0.01, 0.05]), max_nfev=60)
            if best_fit is None or fit.cost < best_fit.cost:
                best_fit = fit
        cx, cy, yaw = best_fit.x
        yaw = self._canonical_yaw(yaw, previous)
        rotation = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
        corners = np.array([[outer_a, outer_b], [-outer_a, outer_b], [-outer_a, -outer_b], [outer_a, -outer_b]])
        corners = corners @ rotation.T + [cx, cy]
        # Positive detection: rim points near every candidate corner (one may be covered by something on it),
        # and every corner in the image.
        covered = 0
        for corner in corners:
            if np.count_nonzero(np.hypot(*(xy - corner).T) < self.corner_radius) < self.min_corner_points:
                if covered == 0 and self._covered(frame, corner):
                    covered += 1
                    continue
                return self._reject(f"a corner without rim points, at ({corner[0]:.3f}, {corner[1]:.3f}) m")
        pixels = frame.camera.project(np.column_stack([corners, np.full(4, self.top_z)]))
        camera = frame.camera
        if not np.all(np.isfinite(pixels)) or np.any(pixels < 2) or np.any(pixels[:, 0] > camera.width_px - 3) or \
                np.any(pixels[:, 1] > camera.height_px - 3):
            return self._reject("a corner out of the image")
        # Robust acceptance: most points lie on the fitted rim (item sides that fall in the height band
        # are outliers), and those that do fit it tightly.
        residual = np.abs(residuals(best_fit.x))
        inliers = residual < 0.006
        if inliers.mean() < 0.5:
            self._fit_missed = True
            return self._reject(f"{inliers.mean():.0%} of its points on the fitted rim (at least 50 %)")
        rms = float(np.sqrt(np.mean(residual[inliers] ** 2)))
        if rms > 0.004:
            self._fit_missed = True
            return self._reject(f"the rim's fit {rms * 1e3:.1f} mm RMS (at most 4 mm)")
        box_in_robot = self.box.pose_in_robot((cx, cy), yaw, self.bench_z + self.floor)
        return BoxDetection(box_in_robot, (float(cx), float(cy)), float(yaw), corners, int(xy.shape[0]), rms)

    def _covered(self, frame: RGBDFrame, corner: NDArray[np.float64]) -> bool:
        """Whether something stands on the rim at ``corner`` (x, y in R): the depth around it reads higher than
        the rim's band (an item set down on the corner); an empty corner, or one out of the image, is not."""
        pixel = frame.camera.project(np.array([[corner[0], corner[1], self.top_z]]))[0]
        if not np.all(np.isfinite(pixel)):
            return False
        u, v = np.round(pixel).astype(int)
        radius = 3
        height, width = frame.depth.shape
        if not (radius <= u < width - radius and radius <= v < height - radius):
            return False
        heights = frame.camera.height_image(frame.depth)[v - radius:v + radius + 1, u - radius:u + radius + 1]
        with np.errstate(invalid="ignore"):
            return bool(np.count_nonzero(heights > self.band[1]) > heights.size // 2)

    def _canonical_yaw(self, yaw: float, previous: BoxDetection | None) -> float:
        period = self._symmetry
        if previous is not None:
            k = round((previous.yaw_rad - yaw) / period)
            return _wrap(yaw + k * period)
        # yaw in (-period/2, period/2]
        yaw = yaw - period * math.floor((yaw + period / 2) / period)
        if yaw <= -period / 2 + 1e-12:
            yaw += period
        return yaw

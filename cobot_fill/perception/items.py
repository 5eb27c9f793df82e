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
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, Protocol

import cv2
import numpy as np
from numpy.typing import NDArray

from cobot_fill.perception.belt_item import wrap_half_turn
from cobot_fill.perception.camera import RGBDFrame
from cobot_fill.perception.heightmap import Heightmap, box_heightmap
from cobot_fill.strategy.box import BoxGeometry


@dataclass(frozen=True)
class DetectedItem:
    """An item: centre (x, y) in B [m], its radius [m] (a rectangle's: half its width), its top centre in
    R [m] and the image pixel of it; with a catalogue (:class:`CatalogueItemDetector`) also its kind (the
    index into the catalogue), outline, (length, width) [m] and a rectangle's yaw of its length about z,
    in B and in R [rad], each in (-pi/2, pi/2]."""

    center_xy: tuple[float, float]
    radius_m: float
    top_in_robot: tuple[float, float, float]
    pixel: tuple[float, float]
    kind: int | None = None
    shape: Literal["circle", "rectangle"] = "circle"
    size_m: tuple[float, float] | None = None
    yaw_rad: float = 0.0
    yaw_in_robot_rad: float = 0.0


class ItemDetector(Protocol):
    def detect(self, frame: RGBDFrame, box_in_robot: NDArray[np.float64]) -> list[DetectedItem]: ...


class CircleDetector:
    """Circular items of known diameter and height in a box of known inner size (``box``)."""

    def __init__(self, *, diameter_m: float, height_m: float, box: BoxGeometry, canny_low: int = 30,
                 canny_high: int = 90, accumulator: int = 10, height_tolerance_m: float = 0.015,
                 top_tolerance_m: float = 0.0035, radius_tolerance: float = 0.2) -> None:
        self.radius = diameter_m / 2
        self.height = height_m
        self.box = box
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
        corners_b = np.column_stack([self.box.corners_xy(), np.full(4, self.height)])
        pixels = frame.camera.project(BoxGeometry.to_robot(corners_b, box_in_robot))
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
        top_center_r = BoxGeometry.to_robot([*self.box.center_xy, top_z_b], box_in_robot)
        distance = float((np.linalg.inv(camera.camera_in_robot) @ np.append(top_center_r, 1.0))[2])
        radius_px = camera.intrinsics[0, 0] * self.radius / distance
        circles = cv2.HoughCircles(gray, cv2.HOUGH_GRADIENT, dp=1, minDist=1.6 * radius_px, param1=self.canny_high,
                                   param2=self.accumulator,
                                   minRadius=int(math.floor(radius_px * (1 - self.radius_tolerance))),
                                   maxRadius=int(math.ceil(radius_px * (1 + self.radius_tolerance))))
        # Which pixels of the region are item tops (at the item height above the floor, in B).
        depth = frame.depth[y0:y1, x0:x1]
        local = BoxGeometry.from_frame(camera.rays[y0:y1, x0:x1] * depth[..., None], camera.camera_in_robot,
                                       box_in_robot)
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
            if not self.box.contains(center):
                continue
            top_r = BoxGeometry.to_robot([center[0], center[1], self.height], box_in_robot)
            items.append(DetectedItem((float(center[0]), float(center[1])), float(r_px * self.radius / radius_px),
                                      (float(top_r[0]), float(top_r[1]), float(top_r[2])),
                                      (float(u_local + x0), float(v_local + y0))))
        return items


# ----- any catalogue: cylinders and cartons on the height map -----

@dataclass(frozen=True)
class CatalogueKind:
    """A kind of the item catalogue as the box's item detector sees it: outline, length >= width (a
    circle's diameter twice) and height [m]."""

    shape: Literal["circle", "rectangle"]
    length_m: float
    width_m: float
    height_m: float


@dataclass(frozen=True)
class _Template:
    kind: int
    yaw_rad: float
    footprint: NDArray[np.float32]  # the fraction of each cell the top face covers
    ring: NDArray[np.float32]       # the fraction of each cell within ring_m outside it
    area: float
    ring_area: float


@dataclass
class _Maps:
    inside: NDArray[np.float64]  # the fraction of the outline on the level
    edge: NDArray[np.float64]    # the fraction of its ring off the level


class CatalogueItemDetector:
    """Items of a catalogue (cylinders and cartons standing up) in the box, on its height map.

    The map is smoothed (a 3 x 3 median); each kind's *level* is the set of its cells within the kind's
    tolerance of its height (``height_tolerance_m``, or less: half the gap to the nearest other height).
    Items touching at the same height make one patch of a level (the camera sees no seam between two
    cartons pushed together), so the patches are explained by the kinds' outlines, one item at a time,
    greedily:

    - Every kind is a template at a set of yaws (a circle at one; a rectangle, modulo a half turn, at
      whole degrees within ``yaw_search_deg`` of the box's axes and of each patch's minimum-area
      rectangle, both ways round), drawn with the fraction of each cell it covers, and its *ring*, the
      band ``ring_m`` wide just outside it.
    - Correlating the kind's level with them gives, at every cell, the fraction of the outline on the
      level (*inside*) and the fraction of the ring off it (*edge*: where the outline's edges are the
      patch's edges, a wall's or a step down or up to another height).
    - Admissible: inside >= ``min_inside``. The admissible placement with the largest inside x edge is
      an item (ties: the larger outline). A small outline inside a large top leaves its ring on the
      level; in a row of touching cartons the first fits flush with the row's end, three of its four
      edges on the patch's, where one straddling two has only two.
    - Its centre is refined to a fraction of a cell by a parabola through the score's neighbours, a
      rectangle's yaw likewise through the neighbouring degrees; its cells are taken off every level
      (its edges then count as edges for its neighbours), and the next item is sought on what is left,
      until no placement is admissible.
    """

    def __init__(self, kinds: Sequence[CatalogueKind], *, box: BoxGeometry, resolution_m: float = 0.002,
                 height_tolerance_m: float = 0.004, min_inside: float = 0.9, ring_m: float = 0.004,
                 yaw_search_deg: int = 3) -> None:
        if not kinds:
            raise ValueError("the catalogue needs at least one kind")
        self.kinds = list(kinds)
        self.box = box
        self.resolution = resolution_m
        self.max_height = max(k.height_m for k in self.kinds) + 0.03
        heights = sorted({round(k.height_m, 4) for k in self.kinds})
        self.level_heights = heights
        """The distinct heights of the kinds [m] (to 0.1 mm); a kind's level is the index into them."""
        self.level_of = [heights.index(round(k.height_m, 4)) for k in self.kinds]
        gaps = [min([abs(h - o) for o in heights if o != h], default=math.inf) for h in heights]
        self.tolerances = [min(height_tolerance_m, 0.5 * gap) for gap in gaps]
        self.min_inside = min_inside
        self.ring_m = ring_m
        self.yaw_search_deg = yaw_search_deg
        self._templates: dict[tuple[int, int], _Template] = {}

    # -- templates --
    def template(self, kind: int, yaw_deg: int) -> _Template:
        """Kind ``kind`` at ``yaw_deg`` (whole degrees; ignored for a circle), cached."""
        spec = self.kinds[kind]
        key = (kind, 0 if spec.shape == "circle" else yaw_deg % 180)
        if key not in self._templates:
            self._templates[key] = self._draw(kind, math.radians(key[1]))
        return self._templates[key]

    def _draw(self, kind: int, yaw: float, supersample: int = 4) -> _Template:
        spec = self.kinds[kind]
        res = self.resolution
        reach = 0.5 * math.hypot(spec.length_m, spec.width_m) + self.ring_m + res
        half = int(math.ceil(reach / res))
        n = (2 * half + 1) * supersample
        offsets = ((np.arange(n) + 0.5) / supersample - (half + 0.5)) * res
        x, y = np.meshgrid(offsets, offsets)
        if spec.shape == "circle":
            distance = np.hypot(x, y) - spec.length_m / 2
        else:  # the signed distance to a rectangle turned by yaw
            c, s = math.cos(yaw), math.sin(yaw)
            along, across = np.abs(c * x + s * y) - spec.length_m / 2, np.abs(-s * x + c * y) - spec.width_m / 2
            outside = np.hypot(np.maximum(along, 0.0), np.maximum(across, 0.0))
            distance = outside + np.minimum(np.maximum(along, across), 0.0)
        shape = (2 * half + 1, supersample, 2 * half + 1, supersample)
        footprint = (distance <= 0).reshape(shape).mean(axis=(1, 3)).astype(np.float32)
        ring = ((distance > 0) & (distance <= self.ring_m)).reshape(shape).mean(axis=(1, 3)).astype(np.float32)
        return _Template(kind, yaw, footprint, ring, float(footprint.sum()), float(ring.sum()))

    # -- detection --
    def heightmap(self, frame: RGBDFrame, box_in_robot: NDArray[np.float64]) -> Heightmap:
        return box_heightmap(frame, box_in_robot, self.box, max_height_m=self.max_height,
                             resolution_m=self.resolution)

    def detect(self, frame: RGBDFrame, box_in_robot: NDArray[np.float64]) -> list[DetectedItem]:
        heightmap = self.heightmap(frame, box_in_robot)
        box_yaw = math.atan2(box_in_robot[1, 0], box_in_robot[0, 0])
        items = []
        for kind, x, y, yaw in self.explain(heightmap):
            spec = self.kinds[kind]
            top_r = BoxGeometry.to_robot([x, y, spec.height_m], box_in_robot)
            pixel = frame.camera.project(top_r[:3])[0]
            circle = spec.shape == "circle"
            items.append(DetectedItem((x, y), spec.width_m / 2, (float(top_r[0]), float(top_r[1]), float(top_r[2])),
                                      (float(pixel[0]), float(pixel[1])), kind=kind, shape=spec.shape,
                                      size_m=(spec.length_m, spec.width_m), yaw_rad=0.0 if circle else yaw,
                                      yaw_in_robot_rad=0.0 if circle else wrap_half_turn(box_yaw + yaw)))
        return items

    def levels(self, heightmap: Heightmap) -> list[NDArray[np.float32]]:
        """Per distinct height, its cells (1) in the smoothed map, small holes closed."""
        smooth = cv2.medianBlur(np.nan_to_num(heightmap.heights, nan=-1.0).astype(np.float32), 3)
        kernel = np.ones((3, 3), np.uint8)
        return [cv2.morphologyEx((np.abs(smooth - h) <= tol).astype(np.uint8), cv2.MORPH_CLOSE, kernel)
                .astype(np.float32) for h, tol in zip(self.level_heights, self.tolerances, strict=True)]

    def candidate_yaws(self, levels: list[NDArray[np.float32]]) -> list[int]:
        """Whole degrees in [0, 180): near the box's axes and each patch's minimum-area rectangle."""
        centres = [0.0, 90.0]
        smallest = min(self.template(k, 0).area for k in range(len(self.kinds)))
        for level in levels:
            count, labels, stats, _ = cv2.connectedComponentsWithStats(level.astype(np.uint8), connectivity=8)
            for label in range(1, count):
                if stats[label, cv2.CC_STAT_AREA] >= 0.5 * smallest:
                    rows, cols = np.nonzero(labels == label)
                    (_, _), (_, _), angle = cv2.minAreaRect(np.column_stack([cols, rows]).astype(np.float32))
                    centres += [angle, angle + 90.0]
        k = self.yaw_search_deg
        return sorted({int(round(c + d)) % 180 for c in centres for d in range(-k, k + 1)})

    def explain(self, heightmap: Heightmap) -> list[tuple[int, float, float, float]]:
        """(kind, x, y, yaw) in B [m, rad] of each item the levels are explained by (see the class)."""
        res = self.resolution
        levels = self.levels(heightmap)
        yaws = self.candidate_yaws(levels) if any(k.shape == "rectangle" for k in self.kinds) else []
        templates = []
        for k, spec in enumerate(self.kinds):
            templates += [self.template(k, 0)] if spec.shape == "circle" else [self.template(k, y) for y in yaws]
        largest = max(t.area for t in templates)
        maps = [self._maps(levels[self.level_of[t.kind]], t) for t in templates]
        found = []
        while True:
            best, best_score = None, 0.0
            for index, (template, m) in enumerate(zip(templates, maps, strict=True)):
                score = self._score(template, m, largest)
                cell = np.unravel_index(int(np.argmax(score)), score.shape)
                if score[cell] > best_score:
                    best, best_score = (index, cell), float(score[cell])
            if best is None:
                return found
            index, (row, col) = best
            template = templates[index]
            level = levels[self.level_of[template.kind]]
            dy, dx = _parabola_peak(self._score(template, maps[index], largest), row, col)
            yaw = template.yaw_rad
            if self.kinds[template.kind].shape == "rectangle":
                yaw = self._refine_yaw(level, template, row, col, largest)
            found.append((template.kind, float((col + 0.5 + dx) * res), float((row + 0.5 + dy) * res),
                          float(wrap_half_turn(yaw))))
            # Take its cells off every level and score again where that changed anything.
            half = template.footprint.shape[0] // 2
            r0, c0 = max(row - half, 0), max(col - half, 0)
            r1, c1 = min(row + half + 1, level.shape[0]), min(col + half + 1, level.shape[1])
            keep = template.footprint[r0 - row + half:r1 - row + half, c0 - col + half:c1 - col + half] < 0.5
            for each in levels:
                each[r0:r1, c0:c1] *= keep
            for t, m in zip(templates, maps, strict=True):
                self._update(levels[self.level_of[t.kind]], t, m, (r0, r1, c0, c1))

    def _score(self, template: _Template, maps: _Maps, largest: float) -> NDArray[np.float64]:
        return np.where(maps.inside >= self.min_inside,
                        maps.inside * maps.edge * (1.0 + 1e-3 * template.area / largest), 0.0)

    def _refine_yaw(self, level, template: _Template, row: int, col: int, largest: float) -> float:
        """The yaw through a parabola of the score at the template's degree and its two neighbours."""
        degree = int(round(math.degrees(template.yaw_rad)))
        scores = []
        for d in (-1, 0, 1):
            t = self.template(template.kind, degree + d)
            maps = self._maps(level, t, window=(row, row + 1, col, col + 1))
            scores.append(float(self._score(t, maps, largest)[0, 0]))
        return math.radians(degree + _vertex(*scores))

    def _maps(self, level: NDArray[np.float32], template: _Template, window=None) -> _Maps:
        """The maps at every cell (or at the cells of ``window`` = (r0, r1, c0, c1))."""
        rows, cols = level.shape
        r0, r1, c0, c1 = window or (0, rows, 0, cols)
        half = template.footprint.shape[0] // 2
        # The padded window: the level from the map, nothing beyond the box (the walls are edges).
        padded = np.zeros((r1 - r0 + 2 * half, c1 - c0 + 2 * half), np.float32)
        sr0, sr1, sc0, sc1 = max(r0 - half, 0), min(r1 + half, rows), max(c0 - half, 0), min(c1 + half, cols)
        padded[sr0 - r0 + half:sr1 - r0 + half, sc0 - c0 + half:sc1 - c0 + half] = level[sr0:sr1, sc0:sc1]
        covered = cv2.matchTemplate(padded, template.footprint, cv2.TM_CCORR).astype(np.float64)
        ring_on = cv2.matchTemplate(padded, template.ring, cv2.TM_CCORR).astype(np.float64)
        return _Maps(np.clip(covered / template.area, 0.0, 1.0), np.clip(1.0 - ring_on / template.ring_area, 0.0, 1.0))

    def _update(self, level, template: _Template, maps: _Maps, changed: tuple[int, int, int, int]) -> None:
        half = template.footprint.shape[0] // 2
        r0, r1, c0, c1 = changed
        rows, cols = level.shape
        window = (max(r0 - half, 0), min(r1 + half, rows), max(c0 - half, 0), min(c1 + half, cols))
        fresh = self._maps(level, template, window=window)
        w0, w1, v0, v1 = window
        maps.inside[w0:w1, v0:v1] = fresh.inside
        maps.edge[w0:w1, v0:v1] = fresh.edge


def _vertex(left: float, middle: float, right: float) -> float:
    """The offset in (-0.5, 0.5) of the vertex of the parabola through (-1, left), (0, middle), (1, right),
    0 when the middle is not a strict maximum."""
    curvature = left - 2.0 * middle + right
    if curvature >= 0 or middle < max(left, right):
        return 0.0
    return float(np.clip(0.5 * (left - right) / curvature, -0.5, 0.5))


def _parabola_peak(score: NDArray[np.float64], row: int, col: int) -> tuple[float, float]:
    rows, cols = score.shape
    dy = _vertex(score[row - 1, col], score[row, col], score[row + 1, col]) if 0 < row < rows - 1 else 0.0
    dx = _vertex(score[row, col - 1], score[row, col], score[row, col + 1]) if 0 < col < cols - 1 else 0.0
    return dy, dx

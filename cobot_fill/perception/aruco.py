"""Conveyor localization (paper 3.1): the pick station's ArUco marker, its pose, and the pick pose.

``cv2.aruco.ArucoDetector`` finds the marker (sub-pixel corner refinement); ``solvePnP`` with
``SOLVEPNP_IPPE_SQUARE`` and the known marker side gives T_M^C. At 640 x 480 a marker spans ~35 px, so
a tenth of a pixel on its side is millimetres along the viewing ray: with ``refine_with_depth`` the
RGB-D camera's depth over the marker (median, then a plane fit) fixes the distance and the marker's
normal, and the corners' bearings keep the lateral position and the in-plane rotation.

Marker frame M (OpenCV's): origin at the marker centre, x to the right and y up in the marker image,
z out of the marker. On our conveyor it coincides with the conveyor frame (x along the travel
direction, z up). The pick pose is T_P^R = T_C^R T_M^C T_P^M with the fixed marker->pick transform
T_P^M (calibration). No marker in view is a result (None), not an exception.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from cobot_fill.perception.camera import RGBDFrame


@dataclass(frozen=True)
class MarkerDetection:
    """A found marker: its corners [px], T_M^C, T_M^R, the pick pose T_P^R (4x4 each), and the
    reprojection error of the corners [px]."""

    marker_id: int
    corners_px: NDArray[np.float64]
    marker_in_camera: NDArray[np.float64]
    marker_in_robot: NDArray[np.float64]
    pick_in_robot: NDArray[np.float64]
    reprojection_error_px: float


def _rotation_from_normal_and_x(normal: NDArray[np.float64], x_hint: NDArray[np.float64]) -> NDArray[np.float64]:
    z = normal / np.linalg.norm(normal)
    x = x_hint - (x_hint @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


class ArucoLocalizer:
    """Finds one marker id of one dictionary and returns the pick pose."""

    def __init__(self, *, dictionary: str, marker_id: int, marker_size_m: float,
                 pick_in_marker: NDArray[np.float64], refine_with_depth: bool = True) -> None:
        if not hasattr(cv2.aruco, dictionary):
            raise ValueError(f"dictionary {dictionary!r} is not an OpenCV ArUco dictionary")
        if not marker_size_m > 0:
            raise ValueError(f"marker_size_m must be > 0, got {marker_size_m}")
        parameters = cv2.aruco.DetectorParameters()
        parameters.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        parameters.cornerRefinementWinSize = 3
        self._detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary)),
                                                 parameters)
        self.marker_id = marker_id
        self.marker_size_m = marker_size_m
        half = marker_size_m / 2
        # SOLVEPNP_IPPE_SQUARE's corner order: top-left, top-right, bottom-right, bottom-left.
        self._object_points = np.array([[-half, half, 0.0], [half, half, 0.0], [half, -half, 0.0],
                                        [-half, -half, 0.0]])
        self.pick_in_marker = np.asarray(pick_in_marker, dtype=float)
        self.refine_with_depth = refine_with_depth

    def detect(self, frame: RGBDFrame) -> MarkerDetection | None:
        """The marker's and the pick station's poses in R, or None when the marker is not in view."""
        gray = cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2GRAY)
        corners, ids, _ = self._detector.detectMarkers(gray)
        if ids is None:
            return None
        matches = np.flatnonzero(ids.ravel() == self.marker_id)
        if matches.size != 1:
            return None  # absent, or ambiguous
        image_points = corners[matches[0]].reshape(4, 2).astype(float)
        k = frame.camera.intrinsics
        ok, rvec, tvec = cv2.solvePnP(self._object_points, image_points, k, None, flags=cv2.SOLVEPNP_IPPE_SQUARE)
        if not ok:
            return None
        rotation = cv2.Rodrigues(rvec)[0]
        translation = tvec.ravel()
        if self.refine_with_depth:
            refined = self._refine_with_depth(frame, image_points, rotation, translation)
            if refined is not None:
                rotation, translation = refined
        marker_in_camera = np.eye(4)
        marker_in_camera[:3, :3], marker_in_camera[:3, 3] = rotation, translation
        projected, _ = cv2.projectPoints(self._object_points, cv2.Rodrigues(rotation)[0], translation, k, None)
        error = float(np.sqrt(np.mean(np.sum((projected.reshape(4, 2) - image_points) ** 2, axis=1))))
        marker_in_robot = frame.camera.camera_in_robot @ marker_in_camera
        return MarkerDetection(self.marker_id, image_points, marker_in_camera, marker_in_robot,
                               marker_in_robot @ self.pick_in_marker, error)

    def _refine_with_depth(self, frame: RGBDFrame, image_points, rotation, translation):
        """Plane fit to the depth inside the marker quad: distance and normal from depth, lateral position
        from the corners' bearings, in-plane rotation from the PnP solution."""
        mask = np.zeros(frame.depth.shape, dtype=np.uint8)
        cv2.fillConvexPoly(mask, np.round(image_points).astype(np.int32), 1)
        mask = cv2.erode(mask, np.ones((3, 3), np.uint8)).astype(bool) & (frame.depth > 0)
        if mask.sum() < 30:
            return None
        camera = frame.camera
        rays = camera.rays[mask]
        points = rays * frame.depth[mask][:, None]  # in C
        centroid = np.median(points, axis=0)
        _, _, vt = np.linalg.svd(points - centroid, full_matrices=False)
        normal = vt[2]
        if normal @ rotation[:, 2] < 0:
            normal = -normal
        # The marker centre: where the ray through the image of the marker centre meets the fitted plane.
        center_px = _quad_center(image_points)
        ray = np.array([(center_px[0] - camera.intrinsics[0, 2]) / camera.intrinsics[0, 0],
                        (center_px[1] - camera.intrinsics[1, 2]) / camera.intrinsics[1, 1], 1.0])
        scale = (normal @ centroid) / (normal @ ray)
        if not np.isfinite(scale) or scale <= 0:
            return None
        return _rotation_from_normal_and_x(normal, rotation[:, 0]), scale * ray


def _quad_center(corners: NDArray[np.float64]) -> NDArray[np.float64]:
    """Intersection of the quad's diagonals (the perspective image of the square's centre)."""
    p0, p1, p2, p3 = corners
    d1, d2 = p2 - p0, p3 - p1
    matrix = np.array([d1, -d2]).T
    s, _ = np.linalg.solve(matrix, p1 - p0)
    return p0 + s * d1


def pick_in_marker_from_offset(marker_offset_m: float, marker_height_m: float = 0.001) -> NDArray[np.float64]:
    """T_P^M of our conveyor: the pick station lies ``marker_offset_m`` behind the marker centre along the
    travel direction (marker x) and ``marker_height_m`` below the marker's surface."""
    transform = np.eye(4)
    transform[:3, 3] = (-marker_offset_m, 0.0, -marker_height_m)
    return transform

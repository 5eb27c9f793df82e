"""Perception from the top-down RGB-D camera (paper 3.1): images and camera parameters in, never
simulator ground truth. Conveyor localization (ArUco), box detection, the occupancy grid, items."""

from cobot_fill.perception.aruco import ArucoLocalizer, MarkerDetection, pick_in_marker_from_offset
from cobot_fill.perception.box_detection import BoxDetection, BoxDetector
from cobot_fill.perception.camera import CameraModel, RGBDFrame
from cobot_fill.perception.items import CircleDetector, DetectedItem, ItemDetector
from cobot_fill.perception.occupancy import GridUpdate, OccupancyGrid, belief
from cobot_fill.perception.pipeline import Perception

__all__ = [
    "ArucoLocalizer",
    "BoxDetection",
    "BoxDetector",
    "CameraModel",
    "CircleDetector",
    "DetectedItem",
    "GridUpdate",
    "ItemDetector",
    "MarkerDetection",
    "OccupancyGrid",
    "Perception",
    "RGBDFrame",
    "belief",
    "pick_in_marker_from_offset",
]

"""The perception module as the task uses it: every detector built from the scenario config.

It knows what a real cell would know a priori — the marker's dictionary, id and size and the
marker->pick calibration, the box's and the items' sizes, the bench height — and sees only frames.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cobot_fill.config.models import ScenarioConfig
from cobot_fill.perception.aruco import ArucoLocalizer, MarkerDetection, pick_in_marker_from_offset
from cobot_fill.perception.box_detection import BoxDetection, BoxDetector
from cobot_fill.perception.camera import RGBDFrame
from cobot_fill.perception.items import CircleDetector, DetectedItem
from cobot_fill.perception.occupancy import GridUpdate, OccupancyGrid


class Perception:
    """Conveyor localization, box detection, the occupancy grid and item detection, from config."""

    def __init__(self, config: ScenarioConfig) -> None:
        scene, p = config.scene, config.perception
        conveyor, box, items = scene.conveyor, scene.box, scene.items
        self.aruco = ArucoLocalizer(dictionary=conveyor.marker_dictionary, marker_id=conveyor.marker_id,
                                    marker_size_m=conveyor.marker_size_m,
                                    pick_in_marker=pick_in_marker_from_offset(conveyor.marker_offset_m),
                                    refine_with_depth=p.marker_refine_with_depth)
        self.box_detector = BoxDetector(inner_length_m=box.inner_length_m, inner_width_m=box.inner_width_m,
                                        wall_thickness_m=box.wall_thickness_m, wall_height_m=box.wall_height_m,
                                        floor_thickness_m=box.floor_thickness_m)
        self.grid = OccupancyGrid(inner_length_m=box.inner_length_m, inner_width_m=box.inner_width_m,
                                  item_height_m=items.height_m, resolution_m=p.grid_resolution_m, p_hit=p.p_hit,
                                  p_miss=p.p_miss, log_odds_max=p.log_odds_max)
        self.item_detector = CircleDetector(diameter_m=items.diameter_m, height_m=items.height_m,
                                            inner_length_m=box.inner_length_m, inner_width_m=box.inner_width_m)
        self.frames_per_request = p.grid_frames
        self.last_box: BoxDetection | None = None

    def locate_conveyor(self, frame: RGBDFrame) -> MarkerDetection | None:
        return self.aruco.detect(frame)

    def detect_box(self, frame: RGBDFrame) -> BoxDetection | None:
        """The box, its corner kept stable across calls (the previous detection breaks the symmetry)."""
        detection = self.box_detector.detect(frame, previous=self.last_box)
        if detection is not None:
            self.last_box = detection
        return detection

    def update_grid(self, frames: Sequence[RGBDFrame], box: BoxDetection) -> GridUpdate:
        return self.grid.update(frames, box.box_in_robot)

    def detect_items(self, frame: RGBDFrame, box: BoxDetection) -> list[DetectedItem]:
        return self.item_detector.detect(frame, box.box_in_robot)

    @property
    def probabilities(self) -> np.ndarray:
        return self.grid.probabilities

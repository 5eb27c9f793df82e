"""The perception module as the task uses it: every detector built from the scenario config.

It knows what a real cell would know a priori — the marker's dictionary, id and size and the
marker->pick calibration, the box's and the items' sizes, the bench height — and sees only frames.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from cobot_fill.config.models import ScenarioConfig
from cobot_fill.perception.aruco import ArucoLocalizer, MarkerDetection, pick_in_marker_from_offset
from cobot_fill.perception.belt_item import BeltItem, BeltItemDetector, KindSize, match_kind
from cobot_fill.perception.box_detection import BoxDetection, BoxDetector
from cobot_fill.perception.camera import RGBDFrame
from cobot_fill.perception.error_injection import InjectedError, PerceptionErrors
from cobot_fill.perception.heightmap import FusedHeightmap, Heightmap, box_heightmap, contact_heights
from cobot_fill.perception.items import CatalogueItemDetector, CatalogueKind, CircleDetector, DetectedItem, ItemDetector
from cobot_fill.perception.occupancy import GridUpdate, OccupancyGrid
from cobot_fill.strategy.box import BoxGeometry


class Perception:
    """Conveyor localization, box detection, the occupancy grid and item detection, from config."""

    def __init__(self, config: ScenarioConfig, *, seed: int | None = None) -> None:
        """``seed`` (default: the scenario's) seeds the injected errors (``perception.error``)."""
        scene, p = config.scene, config.perception
        conveyor, items = scene.conveyor, scene.items
        self.box_geometry = BoxGeometry.from_config(scene.box)
        """The box as known a priori (its sizes; ``scene.box``)."""
        box = self.box_geometry
        self.aruco = ArucoLocalizer(dictionary=conveyor.marker_dictionary, marker_id=conveyor.marker_id,
                                    marker_size_m=conveyor.marker_size_m,
                                    pick_in_marker=pick_in_marker_from_offset(conveyor.marker_offset_m),
                                    refine_with_depth=p.marker_refine_with_depth)
        self.box_detector = BoxDetector(box=box)
        # A fallen item, leaning or lying anyhow: its longest extent (a cylinder's diameter and height, a
        # carton's three sides) and its width across it (a cylinder's diameter, a carton's two shorter sides).
        # It stands at most that high on the tallest stack (and a centimetre), and covers no more than that.
        extents = [(math.hypot(k.diameter_m, k.height), k.diameter_m) if k.size_m is None else
                   (math.hypot(*k.size_m), math.hypot(*sorted(k.size_m)[:2])) for k in items.item_kinds]
        longest, widest = max(e[0] for e in extents), max(e[1] for e in extents)
        self.grid = OccupancyGrid(box=box, item_height_m=items.min_height_m, max_item_height_m=config.stack_height_m,
                                  resolution_m=p.grid_resolution_m, p_hit=p.p_hit, p_miss=p.p_miss,
                                  log_odds_max=p.log_odds_max, still_height_m=config.stack_height_m + longest + 0.01,
                                  still_size_m=(longest, widest))
        self.heights: FusedHeightmap | None = None
        """The box's fused height map on the grid's cells, in a box filled in layers (``task.max_layers``)."""
        if config.layered:
            self.heights = FusedHeightmap(box=box, max_height_m=self.grid.transient_height,
                                          resolution_m=p.grid_resolution_m)
        first = items.item_kinds[0]
        self.item_detector: ItemDetector
        if len(items.item_kinds) == 1:  # one cylinder: the paper's circles (Hough, refined on depth)
            self.item_detector = CircleDetector(diameter_m=first.width_m, height_m=first.height, box=box)
        else:  # a catalogue: every kind's outline on the box's height map
            self.item_detector = CatalogueItemDetector(
                [CatalogueKind("circle" if k.shape == "cylinder" else "rectangle", k.length_m, k.width_m, k.height)
                 for k in items.item_kinds], box=box)
        self.belt_item_detector = BeltItemDetector()
        self.kinds = [KindSize("circle" if kind.shape == "cylinder" else "rectangle", kind.length_m, kind.width_m,
                               kind.height) for kind in items.item_kinds]
        """The catalogue of item kinds, as the belt item's measurement is matched against it."""
        self.frames_per_request = p.grid_frames
        self.last_box: BoxDetection | None = None
        """The last box detection as measured (without injected errors): it breaks the next one's symmetry."""
        self.errors = (PerceptionErrors(p.error, config.seed if seed is None else seed, self.grid.shape)
                       if p.error.enabled else None)
        self._measured: dict[int, tuple[BoxDetection, BoxDetection]] = {}  # id(acting) -> (acting, measured)

    def begin_iteration(self) -> InjectedError | None:
        """A new pick-and-place cycle: draw its injected errors (None when none are configured)."""
        if self.errors is None:
            return None
        self._measured.clear()
        return self.errors.begin_iteration()

    def locate_conveyor(self, frame: RGBDFrame) -> MarkerDetection | None:
        detection = self.aruco.detect(frame)
        return detection if detection is None or self.errors is None else self.errors.marker(detection)

    def measure_belt_item(self, frame: RGBDFrame, marker: MarkerDetection) -> BeltItem | None:
        """The item waiting at the pick station the marker gives, measured from the frame's depth."""
        return self.belt_item_detector.detect(frame, marker.pick_in_robot)

    def measure_front_item(self, frame: RGBDFrame, marker: MarkerDetection) -> tuple[BeltItem, int] | None:
        """When what stands at the station matches no kind: the item at the station measured alone, as each
        kind in turn would stand there (pixels upstream of its own half length, and 3 mm, left out: another
        item touching it from behind), and the first kind it then matches; None when none does."""
        for index, kind in enumerate(self.kinds):
            item = self.belt_item_detector.detect(frame, marker.pick_in_robot, upstream_m=kind.length_m / 2 + 0.003)
            if item is not None and match_kind(item, [kind]) == 0:
                return item, index
        return None

    def match_kind(self, item: BeltItem) -> int | None:
        """The catalogue kind (``scene.items.item_kinds``) the measured item is, or None."""
        return match_kind(item, self.kinds)

    def detect_box(self, frame: RGBDFrame) -> BoxDetection | None:
        """The box, its corner kept stable across calls (the previous detection breaks the symmetry)."""
        detection = self.box_detector.detect(frame, previous=self.last_box)
        if detection is None:
            return None
        self.last_box = detection
        if self.errors is None:
            return detection
        acting = self.errors.box(detection)
        self._measured[id(acting)] = (acting, detection)  # the pair keeps the id valid
        return acting

    def _as_measured(self, box: BoxDetection) -> BoxDetection:
        """The measured detection behind ``box`` (itself when no error was injected into it): the grid and
        the items in the box are seen in the box as measured, so only where the robot acts is off."""
        acting, measured = self._measured.get(id(box), (None, None))
        return measured if acting is box else box

    def update_grid(self, frames: Sequence[RGBDFrame], box: BoxDetection) -> GridUpdate:
        """Fuse ``frames`` into the occupancy grid (and the height map, in a layered box): the scene is
        static when neither saw a transient cell."""
        box_in_robot = self._as_measured(box).box_in_robot
        update = self.grid.update(frames, box_in_robot)
        if self.heights is None:
            return update
        heights = self.heights.update(frames, box_in_robot, update.transient, still=update.still)
        return replace(update, static=update.static and heights.static, transient=update.transient | heights.transient)

    def box_heightmap(self, frame: RGBDFrame, box: BoxDetection, *, fill_holes: bool = True) -> Heightmap:
        """The height map of the box's inner floor (:mod:`cobot_fill.perception.heightmap`, 2 mm cells)."""
        return box_heightmap(frame, self._as_measured(box).box_in_robot, self.box_geometry,
                             max_height_m=self.grid.transient_height, fill_holes=fill_holes)

    def contact_map(self, frame: RGBDFrame, box: BoxDetection) -> tuple[NDArray[np.float64], float]:
        """(heights [m], the cells' size [m]) over the box's inner floor, from its height map
        (:func:`~cobot_fill.perception.heightmap.contact_heights`): where a slid item and its finger plates
        meet the neighbours, to a cell of 2 mm."""
        heightmap = self.box_heightmap(frame, box, fill_holes=False)
        return contact_heights(heightmap), heightmap.resolution_m

    def detect_items(self, frame: RGBDFrame, box: BoxDetection) -> list[DetectedItem]:
        return self.item_detector.detect(frame, self._as_measured(box).box_in_robot)

    @property
    def probabilities(self) -> np.ndarray:
        """The grid's belief as the strategy sees it (flipped cells included, ``perception.error``)."""
        p = self.grid.probabilities
        return p if self.errors is None else self.errors.grid(p)

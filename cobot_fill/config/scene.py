"""The work cell (``[scene]``): the bench, the box to fill, the items (:mod:`cobot_fill.config.items`),
the conveyor with its ArUco marker, the top-down RGB-D camera, the safety camera over the cell, and the
items standing in the box at the start; the scene's validators check that these fit together."""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import Field, model_validator

from cobot_fill.config.base import Finite, NonNegative, Positive, StrictModel
from cobot_fill.config.items import ItemsConfig


class BenchConfig(StrictModel):
    """The workbench; its top surface is the plane z = 0 of R (the robot stands on it)."""

    size_x_m: Positive = 1.8
    size_y_m: Positive = 1.6
    center_x_m: Finite = 0.2
    center_y_m: Finite = 0.0
    thickness_m: Positive = 0.05
    height_m: Positive = 0.75
    """Height of the bench top above the floor [m]."""

    def holds_box(self, box: BoxConfig, center_xy: tuple[float, float]) -> bool:
        """Whether ``box`` centred at ``center_xy`` (in R [m]) stands on the bench at any yaw."""
        half_diag = 0.5 * math.hypot(box.inner_length_m, box.inner_width_m) + box.wall_thickness_m
        return (abs(center_xy[0] - self.center_x_m) + half_diag <= self.size_x_m / 2
                and abs(center_xy[1] - self.center_y_m) + half_diag <= self.size_y_m / 2)


class BoxConfig(StrictModel):
    """The open box to fill; B is at its inner floor corner, x along the long inner side."""

    inner_length_m: Positive = 0.305
    inner_width_m: Positive = 0.245
    wall_height_m: Annotated[float, Field(gt=0, le=0.2, allow_inf_nan=False)] = 0.04
    """Height of the walls above the inner floor [m]. On one layer lower than the items, so that the
    fingers, which hold an item by its top, pass over the walls when the item slides against them. In a
    box filled in layers (``task.max_layers`` > 1) the fingers may go below the wall tops (their plates
    meet the walls), but the hand's body, 0.18 m long along the finger axis, must pass over them with
    the lowest item on the floor: walls up to that item's height less its grasp depth plus 5.0 cm."""
    fill_height_m: Annotated[float, Field(gt=0, le=0.4, allow_inf_nan=False)] | None = None
    """How high above the inner floor the items may stand [m] (None: the wall tops). A box filled in layers
    may be filled above its walls: a layer is not begun when its items would pass this."""
    wall_thickness_m: Positive = 0.01
    floor_thickness_m: Positive = 0.01
    mass_kg: Positive = 4.0
    """Mass of the empty box [kg]: with the bench's friction (0.6) it takes about 24 N to push it, more
    than the 10 N slide threshold."""
    center_x_m: Finite = 0.50
    """Centre of the box on the bench, x in R [m]."""
    center_y_m: Finite = 0.10
    yaw_rad: Finite = 0.0
    """Rotation of the box about z of R [rad]."""
    friction: Positive = 0.5

    @model_validator(mode="after")
    def _long_side_is_x(self) -> BoxConfig:
        if self.inner_width_m > self.inner_length_m:
            raise ValueError("inner_width_m must not exceed inner_length_m (x runs along the long side)")
        return self


class ConveyorConfig(StrictModel):
    """The conveyor, with the ArUco marker at its pick station."""

    pick_x_m: Finite = 0.35
    """Pick station (where items stop), x in R [m]."""
    pick_y_m: Finite = -0.40
    yaw_rad: Finite = 0.0
    """Direction of travel of the belt, about z of R [rad]."""
    length_m: Positive = 0.9
    width_m: Positive = 0.12
    height_m: Positive = 0.05
    """Height of the belt surface above the bench [m]."""
    marker_dictionary: str = "DICT_4X4_50"
    marker_id: Annotated[int, Field(ge=0)] = 7
    marker_size_m: Positive = 0.08
    """Side of the black marker square [m]."""
    marker_offset_m: Finite = 0.12
    """Marker centre ahead of the pick station along the belt's travel direction [m]."""
    speed_m_per_s: Positive = 0.15
    """Belt speed carrying an item from the belt's upstream end to the pick station [m/s]."""
    lateral_jitter_m: Annotated[float, Field(ge=0, le=0.02, allow_inf_nan=False)] = 0.0
    """Items come to rest up to this far across the belt from the pick station, uniformly at random
    (seeded per item) [m]; 0: exactly at the station."""
    yaw_jitter_deg: Annotated[float, Field(ge=0, le=45, allow_inf_nan=False)] = 0.0
    """Items lie up to this far turned from the belt's travel direction, uniformly at random (seeded per
    item) [deg]; a carton's length runs along the belt."""

    @model_validator(mode="after")
    def _known_dictionary(self) -> ConveyorConfig:
        import cv2  # imported here: only this check needs OpenCV

        if not hasattr(cv2.aruco, self.marker_dictionary):
            raise ValueError(f"marker_dictionary {self.marker_dictionary!r} is not an OpenCV ArUco dictionary")
        return self


class CameraNoiseConfig(StrictModel):
    """Noise of the simulated RGB-D camera (structured-light sensors like the paper's ASUS Xtion)."""

    enabled: bool = True
    depth_std_at_1m_m: NonNegative = 0.0015
    """Standard deviation of the depth noise at 1 m [m]; it grows with z^2."""
    missing_fraction: Annotated[float, Field(ge=0, lt=1, allow_inf_nan=False)] = 0.01
    """Fraction of depth pixels reported missing (0), at random."""
    rgb_std: NonNegative = 2.0
    """Standard deviation of the RGB noise [0-255 levels]."""
    latency_frames: Annotated[int, Field(ge=0, le=10)] = 1
    """A frame shows the scene this many frame periods before it is delivered."""


class CameraConfig(StrictModel):
    """The top-down RGB-D camera (OpenCV frame: x right, y down, z forward)."""

    x_m: Finite = 0.45
    y_m: Finite = -0.10
    height_m: Positive = 1.10
    """Height above the bench [m]."""
    fovy_deg: Annotated[float, Field(gt=1, lt=179, allow_inf_nan=False)] = 55.0
    width_px: Annotated[int, Field(ge=16, le=4096)] = 640
    height_px: Annotated[int, Field(ge=16, le=4096)] = 480
    rate_hz: Positive = 30.0
    """Frame rate in sim time [Hz]."""
    noise: CameraNoiseConfig = CameraNoiseConfig()


class SafetyCameraConfig(CameraConfig):
    """The cell's safety camera: a depth camera high above the whole cell, the co-worker's way in included,
    for speed and separation monitoring (``safety.ssm``; ``docs/human.md``). The top-down camera sees the
    box and little around it: a person standing at the bench, his hand 0.6-0.8 m from the arm, is outside
    its view. Only its depth is used, rendered at ``width_px`` x ``height_px`` while the robot moves. Off by
    default: with it, S_p at rest keeps the arm off a co-worker within 0.58 m of it anywhere in the cell
    (``docs/human.md`` has what it costs the collaborative scenario and the settings that go with it)."""

    enabled: bool = False
    x_m: Finite = 0.40
    y_m: Finite = 0.30
    height_m: Positive = 2.20
    fovy_deg: Annotated[float, Field(gt=1, lt=179, allow_inf_nan=False)] = 60.0
    """Its view at the bench: 2.5 m x 1.9 m (about 1.6 cm a pixel at 160 x 120) [deg]."""
    width_px: Annotated[int, Field(ge=16, le=4096)] = 160
    height_px: Annotated[int, Field(ge=16, le=4096)] = 120


class SceneConfig(StrictModel):
    """The work cell."""

    bench: BenchConfig = BenchConfig()
    box: BoxConfig = BoxConfig()
    items: ItemsConfig = ItemsConfig()
    """The items the conveyor brings (``count``) and the size of every item."""
    conveyor: ConveyorConfig = ConveyorConfig()
    camera: CameraConfig = CameraConfig()
    safety_camera: SafetyCameraConfig = SafetyCameraConfig()
    """The safety camera over the whole cell (speed and separation monitoring's sensor)."""
    box_items_xy_m: tuple[tuple[Finite, Finite], ...] = ()
    """Items standing in the box at the start: their centres in B [m] (the reorganize scenario)."""

    @model_validator(mode="after")
    def _box_items_fit(self) -> SceneConfig:
        first = self.items.item_kinds[0]
        if self.box_items_xy_m and first.shape != "cylinder":
            raise ValueError("box_items_xy_m: the items standing in the box are of the first kind of "
                             "items.kinds, which must be a cylinder")
        r = first.length_m / 2
        box = self.box
        for k, (x, y) in enumerate(self.box_items_xy_m):
            if not (r <= x <= box.inner_length_m - r and r <= y <= box.inner_width_m - r):
                raise ValueError(f"box_items_xy_m[{k}] = ({x}, {y}) is not inside the box's inner floor")
            for j in range(k):
                if math.dist((x, y), self.box_items_xy_m[j]) < 2 * r:
                    raise ValueError(f"box_items_xy_m[{k}] overlaps box_items_xy_m[{j}]")
        return self

    @model_validator(mode="after")
    def _items_fit_the_box(self) -> SceneConfig:
        box = self.box
        for k, kind in enumerate(self.items.item_kinds):
            key = f"items.kinds[{k}]" if self.items.kinds else "items"
            if kind.length_m > box.inner_length_m or kind.width_m > box.inner_width_m:
                raise ValueError(f"{key}: the {kind.label} does not fit the box's inner floor "
                                 f"({box.inner_length_m} x {box.inner_width_m} m)")
        return self

    @model_validator(mode="after")
    def _box_on_bench(self) -> SceneConfig:
        if not self.bench.holds_box(self.box, (self.box.center_x_m, self.box.center_y_m)):
            raise ValueError("box: the box does not fit on the bench at this pose")
        return self


__all__ = ["BenchConfig", "BoxConfig", "CameraConfig", "CameraNoiseConfig", "ConveyorConfig", "SafetyCameraConfig",
           "SceneConfig"]

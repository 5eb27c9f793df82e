"""Perception accuracy against simulator ground truth, over seeded random scenes.

Shared by ``tools/eval_perception.py`` (the report), ``tools/bench_perception.py`` and the perception
tests (the thresholds). Ground truth is read here only to score; the detectors see frames and
configuration, nothing else. By what they evaluate:

- :mod:`~cobot_fill.experiments.perception_eval.scenes`: the parked robot's scenes, frames, and the
  ground truth of the conveyor's and the box's poses, for all the others;
- :mod:`~cobot_fill.experiments.perception_eval.conveyor`: the ArUco marker and the item at the pick station;
- :mod:`~cobot_fill.experiments.perception_eval.box_grid`: the box's pose, the occupancy grid and the items
  of one kind in the box;
- :mod:`~cobot_fill.experiments.perception_eval.catalogue`: a mixed catalogue's items in the box and the
  contact map;
- :mod:`~cobot_fill.experiments.perception_eval.heightmap`: the fused height map of a box in two layers,
  and the box a run left in two layers.

Every name is importable from here (``from cobot_fill.experiments import perception_eval as ev``).
"""

from cobot_fill.experiments.perception_eval.box_grid import (
    GridScore,
    ItemScore,
    add_test_arm,
    arranged_box_world,
    arrangement,
    box_half_out_of_view_found,
    eval_box,
    eval_grid,
    eval_items,
    grid_after_removal,
    grid_with_an_item_on_others,
    grid_with_arm,
    place_items,
    random_box_world,
    truth_grid,
    truth_in_box,
)
from cobot_fill.experiments.perception_eval.catalogue import (
    BOX_KIND_BODIES,
    BOX_KINDS,
    BoxItemScore,
    eval_box_items,
    eval_contact_map,
    footprint_extent,
    layout_truth,
    mixed_box_world,
    packed_layout,
    scattered_layout,
)
from cobot_fill.experiments.perception_eval.conveyor import (
    BELT_KINDS,
    BeltItemErrors,
    aruco_not_found_cases,
    eval_aruco,
    eval_belt_items,
)
from cobot_fill.experiments.perception_eval.heightmap import (
    LAYER_KIND_BODIES,
    LAYER_KINDS,
    TWO_LAYER_RUN_END,
    HeightScore,
    eval_heightmap,
    stacked_box_world,
    truth_heights,
    two_layer_run_world,
)
from cobot_fill.experiments.perception_eval.scenes import (
    PARKED_Q,
    PoseErrors,
    canonical_box,
    canonical_truth,
    frames_over_time,
    fresh_frame,
    move_conveyor,
    perception_config,
    rotation_angle_deg,
)
from cobot_fill.perception import Perception
from cobot_fill.sim import World
from cobot_fill.sim.scene import yaw_quat

__all__ = [
    "BELT_KINDS",
    "BOX_KINDS",
    "BOX_KIND_BODIES",
    "BeltItemErrors",
    "BoxItemScore",
    "GridScore",
    "HeightScore",
    "ItemScore",
    "LAYER_KINDS",
    "TWO_LAYER_RUN_END",
    "LAYER_KIND_BODIES",
    "PARKED_Q",
    "Perception",
    "PoseErrors",
    "World",
    "add_test_arm",
    "arranged_box_world",
    "arrangement",
    "aruco_not_found_cases",
    "box_half_out_of_view_found",
    "canonical_box",
    "canonical_truth",
    "eval_aruco",
    "eval_belt_items",
    "eval_box",
    "eval_box_items",
    "eval_contact_map",
    "eval_grid",
    "eval_heightmap",
    "eval_items",
    "footprint_extent",
    "fresh_frame",
    "frames_over_time",
    "grid_after_removal",
    "grid_with_an_item_on_others",
    "grid_with_arm",
    "layout_truth",
    "mixed_box_world",
    "move_conveyor",
    "packed_layout",
    "perception_config",
    "place_items",
    "random_box_world",
    "rotation_angle_deg",
    "scattered_layout",
    "stacked_box_world",
    "two_layer_run_world",
    "truth_grid",
    "truth_heights",
    "truth_in_box",
    "yaw_quat",
]

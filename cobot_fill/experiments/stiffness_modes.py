"""The paper's Fig. 10 as an experiment: slide an item into a slot with a lateral misalignment, in each
stiffness mode (adaptive ellipsoid, stiff, compliant), and count the insertions that succeed.

The slot: in a box 5 mm longer than five items, four items stand in a row against the y = 0 wall, jammed
against the x = L wall, leaving a slot 65 mm wide between them and the x = 0 wall. The robot picks the
fifth item from the bench, puts it down one item diameter (60 mm) from the end wall, shifted sideways
from the slot's centre line towards the row by a misalignment drawn from the seed (0-15 mm), and slides
it along -y with the slide primitive (10 N threshold), then releases it. Success: the item's centre
ends within 5 mm of the slot's centre line and touching the end wall (centre within 2 mm of y = d/2).
Simulator ground truth only judges the outcome; the robot acts on its controller's state.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from cobot_fill.cell import new_runner
from cobot_fill.config import apply_overrides, parse_scenario
from cobot_fill.task.primitives import lower_to_surface, move_to, pick, tcp_height_above_item_bottom
from cobot_fill.task.slide import slide_and_release

SLOT_CLEARANCE_M = 0.005
MAX_MISALIGNMENT_M = 0.015
PICK_XY = (0.45, -0.18)


@dataclass(frozen=True)
class TrialResult:
    mode: str
    seed: int
    misalignment_m: float
    success: bool
    final_x_offset_m: float
    """Final lateral offset of the item's centre from the slot's centre line [m]."""
    final_gap_to_end_wall_m: float
    """Final distance between the item and the end wall [m]."""
    slide_outcome: str
    contact_axes: tuple[str, ...]
    slide_travel_m: float
    cause: str = ""


def run_trial(mode: str, seed: int, *, misalignment_m: float | None = None,
              overrides: Sequence[str] = ()) -> TrialResult:
    """One insertion in stiffness ``mode``; the misalignment comes from ``seed`` unless given;
    ``overrides`` (``key=value``) change the controller's other keys (e.g. its k_low)."""
    rng = np.random.default_rng(seed)
    misalignment = float(rng.uniform(0.0, MAX_MISALIGNMENT_M)) if misalignment_m is None else misalignment_m
    d = 0.06
    config = parse_scenario(apply_overrides({
        "seed": seed,
        "controller": {"stiffness_mode": mode},
        "scene": {"items": {"count": 5, "diameter_m": d},
                  "box": {"inner_length_m": 5 * d + SLOT_CLEARANCE_M, "inner_width_m": 0.24}},
    }, overrides))
    if config.controller.stiffness_mode != mode or config.seed != seed:
        raise ValueError("overrides: give the mode and the seed as arguments, not as overrides")
    runner = new_runner(config, seed=seed)
    world = runner.world
    world.conveyor.enabled = False  # the scene is arranged by hand
    box_origin, box_rotation = world.site_pose("box_frame")
    length = config.scene.box.inner_length_m
    h = config.scene.items.height_m

    for k in range(4):  # the row, jammed against the x = L wall
        world.set_free_body_pose(f"item_{k + 1}", box_origin + box_rotation @ [length - d / 2 - k * d, d / 2, h / 2])
    world.set_free_body_pose("item_0", [*PICK_XY, h / 2])
    runner.hold(0.3)

    slot_center_x = (SLOT_CLEARANCE_M + d) / 2
    picked = pick(runner, np.array([*PICK_XY, h / 2]), runner.target.rotation, item_width_m=d, item_height_m=h)
    if not picked.ok:
        return _result(mode, seed, misalignment, world, slot_center_x, d, "not run", (), 0.0, picked.cause)
    # Above the start, the item's bottom 3 cm over the other items' tops.
    tcp_z = h + 0.03 + tcp_height_above_item_bottom(h, config.gripper.grasp_depth_m)
    start_b = np.array([slot_center_x + misalignment, d / 2 + d, tcp_z])
    move_to(runner, box_origin + box_rotation @ start_b)
    lowered = lower_to_surface(runner)
    if not lowered.ok:
        return _result(mode, seed, misalignment, world, slot_center_x, d, "not run", (), 0.0, lowered.cause)
    placed = slide_and_release(runner, box_rotation @ [0.0, -1.0, 0.0])
    runner.hold(0.3)
    slide = placed.events[0]
    return _result(mode, seed, misalignment, world, slot_center_x, d, slide.outcome.value, slide.contact_axes,
                   slide.travel_m, placed.cause)


def _result(mode, seed, misalignment, world, slot_center_x, d, outcome, axes, travel, cause) -> TrialResult:
    box_origin, box_rotation = world.site_pose("box_frame")
    item_b = box_rotation.T @ (world.body_pose("item_0")[0] - box_origin)
    x_offset = float(item_b[0] - slot_center_x)
    gap = float(item_b[1] - d / 2)
    success = abs(x_offset) <= 0.005 and abs(gap) <= 0.002 and not cause
    return TrialResult(mode, seed, misalignment, success, x_offset, gap, outcome, tuple(axes), float(travel), cause)


def trial_summary(overrides: Sequence[str]) -> dict:
    """A sweep's run (:mod:`cobot_fill.experiments.sweep`): the trial of the mode and seed in
    ``overrides`` (``controller.stiffness_mode=...``, ``seed=...``; the rest passed on), as a dict."""
    rest, mode, seed = [], "adaptive", 0
    for override in overrides:
        key, _, value = override.partition("=")
        if key == "controller.stiffness_mode":
            mode = value
        elif key == "seed":
            seed = int(value)
        else:
            rest.append(override)
    return asdict(run_trial(mode, seed, overrides=rest))


def run_experiment(seeds, modes=("adaptive", "stiff", "compliant")) -> dict:
    """All trials and the success rate per mode."""
    trials = [run_trial(mode, seed) for mode in modes for seed in seeds]
    rates = {mode: float(np.mean([t.success for t in trials if t.mode == mode])) for mode in modes}
    return {"success_rate": rates, "trials": [asdict(t) for t in trials]}

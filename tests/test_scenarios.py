"""The box-filling task's acceptance: the autonomous scenario fills the default box, and a small box at
random poses, to >= 95 % of capacity with every item inside and upright, every placement settled within
tolerance of its goal (ground truth), the impedance law never asking for more torque or torque rate than
the Panda allows, and no failure left unrecovered — with the default perception noise (depth noise
growing with z^2, missing pixels, RGB noise, a frame of latency) on in every run.

More seeds on the default box: ``python tools/bench_scenario.py --seeds 10``.
"""

from __future__ import annotations

import pytest
from conftest import ITEM_WAIT_S

from cobot_fill.config import load_scenario, parse_scenario
from cobot_fill.experiments.scenario_runs import run_scenario, with_random_box_pose
from cobot_fill.paths import scenes_dir

AUTONOMOUS = scenes_dir() / "autonomous.toml"


def noise_is_on(config) -> bool:
    noise = config.scene.camera.noise
    return (noise.enabled and noise.depth_std_at_1m_m > 0 and noise.missing_fraction > 0 and noise.rgb_std > 0
            and noise.latency_frames > 0)


@pytest.fixture(scope="module")
def autonomous():
    # With the safety camera over the whole cell: it must see nobody (the run is the same without it).
    config = load_scenario(AUTONOMOUS, ["scene.safety_camera.enabled=true", f"task.item_wait_s={ITEM_WAIT_S}"])
    assert noise_is_on(config)
    return run_scenario(config)


@pytest.mark.slow
def test_autonomous_scenario_fills_the_default_box(autonomous):
    result = autonomous.report
    print(result.summary())
    assert result.capacity == 20
    assert result.fill_ratio >= 0.95
    assert autonomous.all_placed_inside_and_upright
    assert autonomous.all_placements_succeeded, [p.cause for p in result.placements if not p.success]
    assert max(p.position_error_m for p in result.placements) < result.config.task.placement_tolerance_m
    assert autonomous.within_limits, result.torque_demand
    assert autonomous.recovered
    assert autonomous.acceptable()
    assert "item slipped from the fingers" not in result.failures  # no slip injected: the carry watch saw none
    # Nobody in the cell: neither of the monitor's cameras ever saw a person (no belt, bench, box or item
    # taken for one), so nothing slowed the arm.
    assert result.safety.min_separation_m is None and result.safety.slowed_s == 0.0


#: A box one item row narrower and two columns shorter than the default: 3 x 2 = 6 items, 5 mm of
#: clearance both ways like the default box.
SMALL_BOX = {"scene": {"items": {"count": 6}, "box": {"inner_length_m": 0.185, "inner_width_m": 0.125}},
             "task": {"item_wait_s": 5.0}}


@pytest.mark.parametrize("seed", range(1))  # 5 seeds in tools/bench_scenario.py's figures; 1 keeps the suite short
def test_small_box_at_a_random_pose_is_filled(seed):
    config = with_random_box_pose(parse_scenario(SMALL_BOX), seed)
    assert noise_is_on(config)
    outcome = run_scenario(config, max_sim_s=400.0)
    result = outcome.report
    print(seed, config.scene.box.center_x_m, config.scene.box.center_y_m, config.scene.box.yaw_rad,
          result.summary(), outcome.verdicts())
    assert result.capacity == 6
    assert outcome.acceptable()


def test_random_box_pose_is_validated_and_seeded():
    config = parse_scenario(SMALL_BOX)
    a, b = with_random_box_pose(config, 3), with_random_box_pose(config, 3)
    assert a == b and a.seed == 3
    assert a.scene.box.center_x_m != config.scene.box.center_x_m
    assert with_random_box_pose(config, 4).scene.box.yaw_rad != a.scene.box.yaw_rad

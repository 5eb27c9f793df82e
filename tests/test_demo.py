"""The main job of the foundation: the waypoint demo tracks well, respects limits, and the CLI runs."""

from __future__ import annotations

import json

import numpy as np

from cobot_fill.cli import main
from cobot_fill.demo import run_demo


def test_demo_reaches_every_waypoint(config):
    result = run_demo(config)
    assert result.waypoints == 4
    assert max(result.waypoint_errors_m) < 1e-3
    assert result.path_error_max_m < 0.01
    assert result.orientation_error_max_rad < np.radians(0.5)
    assert result.min_joint_limit_margin_rad > 0.1
    assert result.sim_time_s > 5.0


def test_cli_demo_prints_json(capsys):
    assert main(["demo", "--json", "--set", "scene.items.count=0"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"path_error_rms_m", "waypoint_errors_m", "real_time_factor", "controller_tick_mean_us"}
    assert max(out["waypoint_errors_m"]) < 1e-3

"""The FSM's parts without a simulator (``docs/architecture.md``): the early look's staleness from the robot's
own signals, the clearances, the causes; and the reference-report comparison seeing a changed gain."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from cobot_fill.config import load_scenario, parse_scenario
from cobot_fill.task import clearances
from cobot_fill.task.causes import Cause, EndReason, cause_of, ended_normally, gave_up
from cobot_fill.task.look import BoxLook, Disturbances, disturbances_now, last_disturbance_s
from cobot_fill.task.safety import Pause

ROOT = Path(__file__).resolve().parents[1]


def test_an_early_look_goes_stale_on_anything_the_robot_saw_since():
    taken = Disturbances(stops=1, reflexes=0, pauses=2)
    look = BoxLook(frame=None, box=None, frames=(), update=None, taken=taken)
    assert look.still_valid(Disturbances(1, 0, 2), monitor_paused=False)
    assert not look.still_valid(Disturbances(1, 0, 2), monitor_paused=True)
    for grown in (Disturbances(2, 0, 2), Disturbances(1, 1, 2), Disturbances(1, 0, 3)):
        assert not look.still_valid(grown, monitor_paused=False), grown


def test_the_robot_knows_when_it_last_saw_someone_from_its_own_record():
    runner = SimpleNamespace(stops=[(3.0, 4.5, "resumed")], now=9.0,
                             reflexes=[SimpleNamespace(time_s=6.0, cleared_after_s=0.5)])
    monitor = SimpleNamespace(pauses=[Pause(1.0, 2.0), Pause(7.0, None)], paused=False)
    assert disturbances_now(runner, monitor) == Disturbances(1, 1, 2)
    assert last_disturbance_s(runner, monitor) == 7.0
    monitor.paused = True
    assert last_disturbance_s(runner, monitor) == 9.0
    assert last_disturbance_s(SimpleNamespace(stops=[], reflexes=[], now=5.0), None) == 0.0


def test_the_retreat_and_the_put_down_clear_the_stacks_and_the_walls():
    one = parse_scenario({})
    assert clearances.retreat_m(one, 0.0, 0.06, 0.02, 0.02) == (clearances.RETREAT_M, 0.02)
    assert clearances.tallest_m(one, None) == one.scene.items.max_height_m
    layered = load_scenario(ROOT / "scenes" / "two_layers.toml")
    wall = layered.scene.box.wall_height_m
    retreat, slowly = clearances.retreat_m(layered, 0.06, 0.06, 0.02, 0.02)
    fingertips = 0.06 + 0.06 - 0.02
    assert retreat >= clearances.RETREAT_M
    assert fingertips + retreat >= max(layered.stack_height_m, wall) + layered.task.clearance_m - 1e-12
    assert fingertips + slowly >= min(fingertips + retreat, wall + clearances.PADS_OVER_WALL_M) - 1e-12
    assert slowly <= retreat
    heights = clearances.put_down_heights(one, np.zeros(3), 0.06, 0.1, 0.02, 0.0)
    assert heights.above_start[2] == pytest.approx(0.06 + one.task.clearance_m + 0.1)
    assert heights.layer_tcp_z == pytest.approx(0.12)
    assert clearances.hover_m(0) == 0.0 and clearances.hover_m(1) == clearances.LAYER_HOVER_M


def test_causes_are_their_report_strings():
    assert Cause.ITEM_LOST == "item lost" and f"{Cause.START_POSE_BLOCKED}" == "start pose blocked"
    assert Cause.CONTACT_NEVER_FOUND.detail("travel limit") == "contact never found: travel limit"
    assert cause_of("contact never found: travel limit") is Cause.CONTACT_NEVER_FOUND
    assert cause_of("something else") is None
    assert gave_up(Cause.BOX_NOT_FOUND) == "gave up: box not found"
    assert ended_normally(EndReason.NO_MORE_ITEMS) and ended_normally("box full")
    assert not ended_normally(gave_up(Cause.ITEM_LOST)) and not ended_normally(EndReason.SIM_TIME_LIMIT)


def test_every_cause_a_primitive_or_the_fsm_returns_is_a_cause():
    """No cause is a bare string literal in the primitives or the FSM's handlers any more."""
    import ast

    for name in ("primitives", "box_filling", "placing", "reorganizing"):
        tree = ast.parse((ROOT / "cobot_fill" / "task" / f"{name}.py").read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) in (
                    "fail", "_fail", "_retry_or_give_up"):
                literal = [a for a in node.args if isinstance(a, ast.Constant) and isinstance(a.value, str)
                           and cause_of(a.value) is not None]
                assert not literal, f"task/{name}.py:{node.lineno} spells a cause as a string"


def _reference_tool():
    spec = importlib.util.spec_from_file_location("reference_reports", ROOT / "tools" / "reference_reports.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_reference_comparison_sees_a_changed_gain():
    """Two short runs of the autonomous cell, the second with another stiffness: the tool's comparison finds
    the difference (and none between a run and itself), and a config key only the new report has is only
    allowed when asked."""
    from cobot_fill.cell import Cell
    from cobot_fill.task.report import build_report

    tool = _reference_tool()

    def report(**controller) -> dict:
        cell = Cell(parse_scenario({"scene": {"items": {"count": 1}}, "controller": controller}))
        try:
            cell.run(max_sim_s=1.5)
            return build_report(cell).model_dump(mode="json")
        finally:
            cell.close()

    base, again, stiffer = report(), report(), report(k_high_n_per_m=1300.0)
    assert tool.compare_reports(base, again, allow_added_config=False)[0] is True
    assert tool.compare_reports(base, stiffer, allow_added_config=False)[0] is False
    # not only the config's own key: the run itself moved (the torque, the arm's path)
    without_config = [{k: v for k, v in r.items() if k not in ("config", "provenance")} for r in (base, stiffer)]
    verdict, text, _ = tool.compare_reports(*without_config, allow_added_config=False)
    assert verdict is False, text
    added = {**again, "config": {**again["config"], "extra": {"x_s": 1.0}}}
    assert tool.compare_reports(base, added, allow_added_config=False)[0] is False
    verdict, _, allowed = tool.compare_reports(base, added, allow_added_config=True)
    assert verdict is True and allowed == ["config.extra"]
    assert math.isfinite(base["sim_time_s"])
